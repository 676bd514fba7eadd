"""The hardware of an experiment as a composition of components: sensor, actuator, delay, disturbance.

The paper's arm (spec section 5) runs a 12.2 kHz loop on a DSP with 8192-count encoders, a
digital tachometer that times encoder pulses, a 12-bit DAC and current-regulated amplifiers.
:class:`Hardware` holds one component per role, each a registered class of its own file
(:mod:`~tvsmc.hardware.sensor` encoders and rate sources, :mod:`~tvsmc.hardware.dac` limits and
DAC, :mod:`~tvsmc.hardware.delay` computation delay, :mod:`~tvsmc.hardware.friction`, part of
d); :meth:`Hardware.paper` and :meth:`Hardware.ideal` build the two standard sets. A new
sensor (e.g. a velocity estimator) is a new component passed as ``sensor=...``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._params import params_eq, params_hash
from .base import Actuator, Delay, Disturbance, Sensor
from .dac import TorqueDac
from .delay import MAX_DELAY_PERIODS, PeriodDelay
from .friction import Friction
from .sensor import VELOCITY_MODES, EncoderSensor

__all__ = ["Hardware", "VELOCITY_MODES", "MAX_DELAY_PERIODS", "PAPER_TORQUE_LIMIT", "PAPER_FRICTION", "FLAT_KEYS", "STANDARD_COMPONENTS"]

#: Peak torques of the paper's 400 W and 100 W motors [N m]: an **assumption** of spec section 5.
PAPER_TORQUE_LIMIT = (3.82, 0.955)
#: Friction of the paper's arm (Coulomb [N m], viscous [N m s/rad]), within the paper's D.
PAPER_FRICTION = {"coulomb": (0.03, 0.006), "viscous": (0.01, 0.002)}

#: The flat settings of earlier versions -> (role, field of that role's standard component).
FLAT_KEYS = {"counts_per_rev": ("sensor", "counts_per_rev"), "velocity": ("sensor", "velocity"),
             "tach_clock_hz": ("sensor", "tach_clock_hz"), "tach_timeout": ("sensor", "tach_timeout"),
             "torque_limit": ("actuator", "torque_limit"), "dac_bits": ("actuator", "dac_bits"),
             "delay_periods": ("delay", "periods"), "coulomb": ("disturbance", "coulomb"),
             "viscous": ("disturbance", "viscous"), "friction_velocity": ("disturbance", "friction_velocity")}
#: The standard component of each role (what the flat settings configure).
STANDARD_COMPONENTS = {"sensor": EncoderSensor, "actuator": TorqueDac, "delay": PeriodDelay, "disturbance": Friction}
_BASES = {"sensor": Sensor, "actuator": Actuator, "delay": Delay, "disturbance": Disturbance}


@dataclass(frozen=True, slots=True, eq=False)
class Hardware:
    """Measurement, actuation, delay and disturbance of the simulated experiment.

    Parameters
    ----------
    sensor : Sensor
        Default: 8192-count encoders with the pulse-timing tachometer (:class:`EncoderSensor`).
    actuator : Actuator
        Default: no torque limits, so no DAC (:class:`TorqueDac`).
    delay : Delay
        Default: none (:class:`PeriodDelay` of 0 periods).
    disturbance : Disturbance
        Default: no friction (:class:`Friction` of 0).

    The defaults fit any arm; :meth:`paper` is the paper's two-link hardware (limits and
    friction of its motors), :meth:`ideal` exact measurement and actuation.

    Examples
    --------
    >>> from tvsmc.hardware.sensor import EncoderSensor
    >>> hw = Hardware.paper(sensor=EncoderSensor(4096, "difference"))
    >>> hw.torque_limit.tolist(), hw.sensor.counts_per_rev
    ([3.82, 0.955], 4096)
    """

    sensor: Sensor = field(default_factory=EncoderSensor)
    actuator: Actuator = field(default_factory=TorqueDac)
    delay: Delay = field(default_factory=PeriodDelay)
    disturbance: Disturbance = field(default_factory=Friction)

    def __post_init__(self) -> None:
        for role, base in _BASES.items():
            v = getattr(self, role)
            if not isinstance(v, base):
                raise ValueError(f"Hardware: {role} = {v!r} is invalid: must be a tvsmc.hardware {base.__name__} "
                                 f"component (e.g. {STANDARD_COMPONENTS[role].__name__}())")
        ns = {c.n for c in self.components() if c.n is not None}
        if len(ns) > 1:
            raise ValueError("Hardware: the components' per-joint arrays disagree on the number of joints: "
                             + ", ".join(f"{r} n = {getattr(self, r).n}" for r in _BASES if getattr(self, r).n))

    @classmethod
    def paper(cls, **settings) -> "Hardware":
        """The paper's hardware (spec section 5), with flat settings or components overriding it.

        Flat settings (:data:`FLAT_KEYS`: ``counts_per_rev``, ``velocity``, ``tach_clock_hz``,
        ``tach_timeout``, ``torque_limit``, ``dac_bits``, ``delay_periods``, ``coulomb``,
        ``viscous``, ``friction_velocity``) set fields of the standard components; a component
        (``sensor=...``) replaces one.
        """
        base = {"sensor": {}, "actuator": {"torque_limit": np.array(PAPER_TORQUE_LIMIT)}, "delay": {},
                "disturbance": {k: np.array(v) for k, v in PAPER_FRICTION.items()}}
        return cls._compose(base, settings, "Hardware.paper")

    @classmethod
    def ideal(cls, n: int | None = None, **settings) -> "Hardware":
        """Exact measurements, no DAC, no torque limits, no delay and no friction.

        ``n`` is accepted for symmetry with per-joint settings; the ideal components fit any n.
        """
        base = {"sensor": {"counts_per_rev": None, "velocity": "ideal"}, "actuator": {}, "delay": {},
                "disturbance": {}}
        return cls._compose(base, settings, "Hardware.ideal")

    @classmethod
    def _compose(cls, base: dict, settings: dict, owner: str) -> "Hardware":
        parts = {}
        for name in settings:
            if name not in FLAT_KEYS and name not in _BASES:
                raise TypeError(f"{owner}: {name!r} is not a setting; allowed: "
                                + ", ".join(sorted([*FLAT_KEYS, *_BASES])))
        for role, kwargs in base.items():
            if role in settings:
                flat = [k for k in settings if FLAT_KEYS.get(k, ("",))[0] == role]
                if flat:
                    raise TypeError(f"{owner}: give {role} or its settings {flat}, not both")
                parts[role] = settings[role]
                continue
            kw = dict(kwargs)
            kw.update({FLAT_KEYS[k][1]: v for k, v in settings.items() if FLAT_KEYS.get(k, ("",))[0] == role})
            try:
                parts[role] = STANDARD_COMPONENTS[role](**kw)
            except ValueError as exc:
                msg = str(exc).split(": ", 1)[-1]   # name the setting the caller gave (delay_periods, not periods)
                for flat, (r, fname) in FLAT_KEYS.items():
                    if r == role and flat in settings and msg.startswith(f"{fname} = "):
                        msg = flat + msg[len(fname):]
                raise ValueError(f"{owner}: {msg}") from None
        return cls(**parts)

    def components(self) -> tuple:
        """(sensor, actuator, delay, disturbance)."""
        return (self.sensor, self.actuator, self.delay, self.disturbance)

    @property
    def n(self) -> int | None:
        """The joint count the components' per-joint arrays fix, or None (any arm)."""
        ns = [c.n for c in self.components() if c.n is not None]
        return ns[0] if ns else None

    @property
    def torque_limit(self) -> np.ndarray | None:
        """The actuator's per-joint torque limits [N m], or None (no limits)."""
        lim = getattr(self.actuator, "torque_limit", None)
        return None if lim is None else np.atleast_1d(np.asarray(lim, dtype=float))

    def compiled(self, n: int) -> tuple:
        """The compiled models (sensor, actuator, delay, disturbance) for an arm of n joints."""
        out = []
        for role in _BASES:
            try:
                out.append(getattr(self, role).compiled(n))
            except ValueError as exc:
                raise ValueError(f"Hardware.{role}: {exc}") from None
        return tuple(out)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name).to_dict() for f in dataclasses.fields(self)}

    __eq__ = params_eq
    __hash__ = params_hash
