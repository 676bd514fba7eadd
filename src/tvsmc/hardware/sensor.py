"""The joint sensor of the loop: encoder angles and a rate from one of three velocity models.

* ``velocity = "tachometer"`` (:mod:`tvsmc.hardware.tachometer`): pulse timing;
* ``velocity = "difference"``: (q_meas[k] - q_meas[k-1]) / Ts, 0 at k = 0 (quantum delta / Ts);
* ``velocity = "ideal"``: the true rate.

Angles come from the encoder (:mod:`tvsmc.hardware.encoder`), or are exact when delta = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, require, require_int
from .base import Sensor
from .encoder import encoder_angle
from .tachometer import tach_edges, tach_velocity

__all__ = ["EncoderSensor", "JointSensorModel", "VELOCITY_MODES"]

VELOCITY_MODES = {"ideal": 0, "difference": 1, "tachometer": 2}


class JointSensorModel(NamedTuple):
    """Compiled sensor: encoder step delta [rad] (0 exact), velocity mode, timer clock [s], timeout [s]."""

    delta: float
    mode: int
    clock: float
    timeout: float


def _make_data(model, q0):
    # one array (no per-field reference counting): rows 0-4 the tachometer's state
    # (tvsmc.hardware.tachometer), row 5 the encoder's zero q(0), row 6 the previous q_meas
    n = q0.size
    data = np.zeros((7, n))
    for i in range(n):
        data[4, i] = 1.0  # the start counts as an edge: the pulse timer is reset there
        data[5, i] = q0[i]
        data[6, i] = q0[i]
    return data


def _measure(model, data, k, t, Ts, q, qd, u, qm, qdm):
    for i in range(q.size):
        qm[i] = encoder_angle(q[i], data[5, i], model.delta)
        if model.mode == 0:
            qdm[i] = qd[i]
        elif model.mode == 1:
            qdm[i] = 0.0 if k == 0 else (qm[i] - data[6, i]) / Ts
        else:
            qdm[i] = tach_velocity(t, model.delta, model.timeout, data, i)
        data[6, i] = qm[i]


def _substep(model, data, qa, qb, ta, tb):
    if model.mode == 2:
        for i in range(qa.size):
            tach_edges(qa[i], qb[i], ta, tb, data[5, i], model.delta, model.clock, data, i)


@register("sensor", "encoder", model=JointSensorModel, make_data=_make_data, measure=_measure, substep=_substep)
@dataclass(frozen=True, slots=True, eq=False)
class EncoderSensor(Sensor):
    """Incremental encoders with a joint-rate source (spec section 5).

    Parameters
    ----------
    counts_per_rev : int or None
        Encoder counts per revolution after quadrature (default 8192: 2048-line encoders);
        ``None`` measures angles exactly.
    velocity : {"tachometer", "difference", "ideal"}
        How joint rates are measured (module notes).
    tach_clock_hz : float
        Clock of the tachometer's pulse timer [Hz] (0: exact timing; otherwise >= 1e5).
    tach_timeout : float
        Time without an encoder edge after which the tachometer reads 0 [s], > 0.

    Examples
    --------
    >>> EncoderSensor(velocity="magic")
    Traceback (most recent call last):
    ...
    ValueError: EncoderSensor: velocity = 'magic' is invalid: must be one of 'difference', 'ideal', 'tachometer'
    """

    counts_per_rev: int | None = param(8192, kind="int", lo=1, allow_false=True,
                                       doc="encoder counts per revolution after quadrature (false: exact angles, "
                                           "then velocity must be 'ideal')")
    velocity: str = param("tachometer", kind="str", choices=("tachometer", "difference", "ideal"),
                          doc="how joint rates are measured")
    tach_clock_hz: float = param(10e6, unit="Hz", lo=0,
                                 doc="clock of the tachometer's pulse timer (0: exact timing; otherwise at least 1e5)")
    tach_timeout: float = param(0.02, unit="s", lo=0, lo_open=True,
                                doc="time without an encoder edge after which the tachometer reads 0")

    def __post_init__(self) -> None:
        o = "EncoderSensor"
        require_int(o, "counts_per_rev", self.counts_per_rev, or_none=True)
        if self.velocity not in VELOCITY_MODES:
            raise ValueError(f"{o}: velocity = {self.velocity!r} is invalid: must be one of "
                             + ", ".join(repr(v) for v in sorted(VELOCITY_MODES)))
        if self.velocity != "ideal" and self.counts_per_rev is None:
            raise ValueError(f"{o}: velocity = {self.velocity!r} needs an encoder: set counts_per_rev or use "
                             "velocity = 'ideal'")
        clock = float(as_float_array(o, "tach_clock_hz", self.tach_clock_hz))
        require((clock == 0) | (clock >= 1e5), o, "tach_clock_hz", clock,
                "be 0 (exact timing) or >= 1e5 Hz (the timer must resolve encoder pulses well within a period)")
        timeout = float(as_float_array(o, "tach_timeout", self.tach_timeout))
        require(timeout > 0, o, "tach_timeout", timeout, "be > 0 [s]")
        object.__setattr__(self, "tach_clock_hz", clock)
        object.__setattr__(self, "tach_timeout", timeout)

    @property
    def resolution(self) -> float:
        """One encoder count [rad] (0: exact angles)."""
        return 0.0 if self.counts_per_rev is None else 2.0 * math.pi / self.counts_per_rev

    def compiled(self, n: int) -> JointSensorModel:
        clock = 0.0 if self.tach_clock_hz == 0 else 1.0 / self.tach_clock_hz
        return JointSensorModel(self.resolution, VELOCITY_MODES[self.velocity], clock, self.tach_timeout)

    __eq__ = params_eq
    __hash__ = params_hash
