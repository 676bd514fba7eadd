"""The compiled interface of the hardware roles: sensor, actuator, delay and disturbance.

Each hardware model is a :class:`typing.NamedTuple` class of its own (its compiled model);
its module registers, with ``numba.extending.overload`` and :func:`tvsmc._jit.is_model`,
implementations of the functions of its role below. The loop (:mod:`tvsmc.sim.kernel`) calls
only these, so a new sensor, actuator, delay or disturbance model is one new file here.

Sensor (measures q and q' once per control period):

* ``sensor_make_data(model, q0)`` -> per-run state (e.g. encoder zero, tachometer timers);
* ``sensor_measure(model, data, k, t, Ts, q, qd, u, qm, qdm)``: the measurement at period k,
  t = k Ts, into ``qm`` and ``qdm`` (n,); ``u`` (n,) is the torque applied to the plant over
  the period that just ended (zeros at k = 0), for model-based observers;
* ``sensor_substep(model, data, qa, qb, ta, tb)``: the plant moved from qa at ta to qb at tb
  (one integrator sub-step; e.g. a tachometer records the encoder edges crossed).

Actuator (command to applied torque, within the period):

* ``actuator_apply(model, u_cmd, u)``: limits, quantisation.

Delay (when the command of period k reaches the actuator):

* ``delay_make_data(model, n)`` -> per-run state; ``delay_push(model, data, u_in, u_out)``:
  ``u_in`` computed now, ``u_out`` what the actuator receives this period.

Disturbance (torques on the plant, evaluated at every integrator stage):

* ``disturbance_add(model, q, qd, tau)``: add the disturbance torque into ``tau`` (n,).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .._registry import define_role

__all__ = ["HardwareComponent", "Sensor", "Actuator", "Delay", "Disturbance", "sensor_make_data", "sensor_measure",
           "sensor_substep", "actuator_apply", "delay_make_data", "delay_push", "disturbance_add"]


class HardwareComponent(ABC):
    """Base of the hardware components (sensor, actuator, delay, disturbance).

    Contract of a subclass:

    1. A frozen dataclass whose configuration keys are :func:`tvsmc.param` fields, validated
       in ``__post_init__`` (a bad value raises ``ValueError`` naming the field); a per-joint
       field is a scalar (every joint) or an array of shape (n,).
    2. ``n`` : int or None, the joint count its per-joint arrays fix (None: any).
    3. ``compiled(n)`` : its compiled model (a NamedTuple of its own class) for an arm of n
       joints; the class is registered with :func:`tvsmc.register` under its role, which
       writes the role's compiled functions (below) for that model.
    4. ``to_dict()`` : its parameters as plain values, with ``type`` its registered name.
    """

    __slots__ = ()

    @property
    def n(self) -> int | None:
        ns = {np.size(v) for v in self._arrays() if np.ndim(v) == 1}
        return ns.pop() if len(ns) == 1 else None

    def _arrays(self):
        import dataclasses

        return [getattr(self, f.name) for f in dataclasses.fields(self) if isinstance(getattr(self, f.name), np.ndarray)]

    @abstractmethod
    def compiled(self, n: int):
        """The compiled model for n joints."""

    def to_dict(self) -> dict:
        import dataclasses

        return {"type": getattr(type(self), "registered_name", type(self).__name__),
                **{f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}}


class Sensor(HardwareComponent):
    """Measures (q, q') once per control period (role ``sensor``)."""

    __slots__ = ()


class Actuator(HardwareComponent):
    """Turns the command into the applied torque: limits, quantisation (role ``actuator``).

    Provides ``torque_limit`` : ndarray, shape (n,), or None (no limits).
    """

    __slots__ = ()


class Delay(HardwareComponent):
    """When the command computed at t_k reaches the actuator (role ``delay``)."""

    __slots__ = ()


class Disturbance(HardwareComponent):
    """Torques on the plant at every integrator stage, part of d of (1) (role ``disturbance``)."""

    __slots__ = ()


def _compiled_only(name):
    raise TypeError(f"{name} runs inside compiled code only: it dispatches on a hardware model's compiled type "
                    "(tvsmc.hardware.Hardware.compiled())")


def sensor_make_data(model, q0):
    """Per-run sensor state (compiled only)."""
    _compiled_only("sensor_make_data")


def sensor_measure(model, data, k, t, Ts, q, qd, u, qm, qdm):
    """Measurement of period k into qm, qdm (compiled only)."""
    _compiled_only("sensor_measure")


def sensor_substep(model, data, qa, qb, ta, tb):
    """Record the motion qa -> qb over [ta, tb] (compiled only)."""
    _compiled_only("sensor_substep")


def actuator_apply(model, u_cmd, u):
    """Applied torque from the command (compiled only)."""
    _compiled_only("actuator_apply")


def delay_make_data(model, n):
    """Per-run delay line (compiled only)."""
    _compiled_only("delay_make_data")


def delay_push(model, data, u_in, u_out):
    """Command computed now in, command reaching the actuator out (compiled only)."""
    _compiled_only("delay_push")


def disturbance_add(model, q, qd, tau):
    """Add the disturbance torque into tau (compiled only)."""
    _compiled_only("disturbance_add")


def _no_substep(model, data, qa, qb, ta, tb):
    pass


def _no_data(model, n):
    return 0


define_role("sensor", Sensor, {"make_data": (sensor_make_data, None), "measure": (sensor_measure, None),
                               "substep": (sensor_substep, _no_substep)},
            doc="measures the joint angles and rates once per control period")
define_role("actuator", Actuator, {"apply": (actuator_apply, None)},
            doc="the applied torque from the command: limits, quantisation")
define_role("delay", Delay, {"make_data": (delay_make_data, _no_data), "push": (delay_push, None)},
            doc="when the command computed at t_k reaches the actuator")
define_role("disturbance", Disturbance, {"add": (disturbance_add, None)},
            doc="torques on the plant evaluated at every integrator stage (part of d of (1))")
