"""Models of the experiment's hardware: encoder, tachometer, DAC, torque limits, friction.

The paper's arm (spec section 5) runs a 12.2 kHz loop on a DSP with 8192-count encoders, a
digital tachometer that times encoder pulses, a 12-bit DAC and current-regulated amplifiers.
:class:`Hardware` holds the settings; the compiled functions here are used by the
simulator's inner loop.

Models (all per joint):

* **Encoder**: the count is ``round((q - q(0)) / delta)``, delta = 2 pi / counts_per_rev,
  so the encoder is zeroed at the start and q(0) sits mid-cell; q_meas = q(0) + count delta.
  Edges lie at q(0) + (j + 1/2) delta.
* **Tachometer** (``velocity="tachometer"``, the default): a timer measures the interval
  between successive encoder edges; the time of an edge within a plant sub-step is found by
  linear interpolation of q and rounded to the timer clock (``tach_clock_hz``; 0 = exact).
  The reported speed is delta / (last interval) with the direction of the last edge; an edge
  that reverses the direction restarts the timing (the rate passed through zero), and the
  reading is 0 until the next edge in the same direction. While no
  new edge arrives, the speed cannot exceed delta / (time since the last edge), so the report
  is the smaller of the two; after ``tach_timeout`` without an edge it is 0.
* ``velocity="difference"``: (q_meas[k] - q_meas[k-1]) / Ts (quantum delta / Ts, very noisy).
* ``velocity="ideal"``: the true rate.
* **Torque**: the command is clipped to +-``torque_limit`` and quantised by a bipolar
  ``dac_bits`` DAC spanning +-``torque_limit``: u = round(u / lsb) lsb with
  lsb = torque_limit / 2^(bits - 1), clipped to the representable codes.
* **Friction** (part of the unknown disturbance d): tau_f = -(Fc tanh(qd / v_s) + Fv qd),
  a Coulomb term smoothed over ``friction_velocity`` v_s, plus viscous friction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .._validation import as_float_array, per_joint, require, require_int

__all__ = ["Hardware", "VELOCITY_MODES"]

VELOCITY_MODES = {"ideal": 0, "difference": 1, "tachometer": 2}


@dataclass(frozen=True, slots=True)
class Hardware:
    """Measurement, actuation and friction settings of the simulated experiment.

    Parameters
    ----------
    counts_per_rev : int or None
        Encoder counts per revolution after quadrature (default 8192: 2048-line encoders);
        ``None`` measures angles exactly.
    velocity : {"tachometer", "difference", "ideal"}
        How joint rates are measured (see module notes).
    tach_clock_hz : float
        Clock of the pulse timer [Hz] (default 10 MHz, at least 100 kHz); 0 times edges exactly.
    tach_timeout : float
        Time without an edge after which the tachometer reports 0 [s] (default 0.02 s).
    dac_bits : int or None
        DAC resolution (default 12); ``None`` applies the command unquantised.
    torque_limit : ndarray, shape (n,) or None
        Per-joint peak torques [N m] (default (3.82, 0.955), an **assumption** of spec
        section 5 for the 400 W and 100 W motors); ``None`` disables limits (and the DAC).
    coulomb : ndarray, shape (n,)
        Coulomb friction levels Fc [N m] (default (0.03, 0.006), within the paper's D).
    viscous : ndarray, shape (n,)
        Viscous friction coefficients Fv [N m s/rad] (default (0.01, 0.002)).
    friction_velocity : float
        Smoothing velocity v_s of the Coulomb term [rad/s] (default 0.01).
    n : int
        Number of joints (default 2).
    """

    counts_per_rev: int | None = 8192
    velocity: str = "tachometer"
    tach_clock_hz: float = 10e6
    tach_timeout: float = 0.02
    dac_bits: int | None = 12
    torque_limit: np.ndarray | None = field(default_factory=lambda: np.array([3.82, 0.955]))
    coulomb: np.ndarray = field(default_factory=lambda: np.array([0.03, 0.006]))
    viscous: np.ndarray = field(default_factory=lambda: np.array([0.01, 0.002]))
    friction_velocity: float = 0.01
    n: int = 2

    def __post_init__(self) -> None:
        o = "Hardware"
        n = self.n
        require_int(o, "n", n)
        require_int(o, "counts_per_rev", self.counts_per_rev, or_none=True)
        if self.velocity not in VELOCITY_MODES:
            raise ValueError(f"{o}: velocity = {self.velocity!r} is invalid: must be one of {sorted(VELOCITY_MODES)}")
        if self.velocity != "ideal" and self.counts_per_rev is None:
            raise ValueError(f"{o}: velocity = {self.velocity!r} needs an encoder: set counts_per_rev or use velocity = 'ideal'")
        for name in ("tach_clock_hz", "tach_timeout", "friction_velocity"):
            val = float(as_float_array(o, name, getattr(self, name)))
            if name == "tach_clock_hz":
                require((val == 0) | (val >= 1e5), o, name, val,
                        "be 0 (exact timing) or >= 1e5 Hz (the timer must resolve encoder pulses well within a period)")
            else:
                require(val > 0, o, name, val, "be > 0")
            object.__setattr__(self, name, val)
        require_int(o, "dac_bits", self.dac_bits, 2, 32, or_none=True)
        if self.dac_bits is not None:
            if self.torque_limit is None:
                raise ValueError(f"{o}: dac_bits needs torque_limit (the DAC spans +-torque_limit)")
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", per_joint(o, "torque_limit", self.torque_limit, n, lambda a: a > 0, "be > 0 [N m]"))
        object.__setattr__(self, "coulomb", per_joint(o, "coulomb", self.coulomb, n, lambda a: a >= 0, "be >= 0 [N m]"))
        object.__setattr__(self, "viscous", per_joint(o, "viscous", self.viscous, n, lambda a: a >= 0, "be >= 0 [N m s/rad]"))

    @classmethod
    def ideal(cls, n: int = 2) -> "Hardware":
        """Exact measurements, no DAC, no torque limits and no friction."""
        return cls(counts_per_rev=None, velocity="ideal", dac_bits=None, torque_limit=None,
                   coulomb=np.zeros(n), viscous=np.zeros(n), n=n)

    def packed(self) -> np.ndarray:
        """Settings as one float array for the compiled loop.

        Layout: [delta (0 = exact), velocity mode, tach clock period (0 = exact), tach timeout,
        dac lsb scale (0 = none), limits on (0/1), friction velocity, limit (n), Fc (n), Fv (n)].
        """
        n = self.n
        delta = 0.0 if self.counts_per_rev is None else 2.0 * math.pi / self.counts_per_rev
        clock = 0.0 if self.tach_clock_hz == 0 else 1.0 / self.tach_clock_hz
        dac = 0.0 if self.dac_bits is None else 1.0 / 2.0 ** (self.dac_bits - 1)
        lim = np.full(n, np.inf) if self.torque_limit is None else self.torque_limit
        return np.concatenate([[delta, VELOCITY_MODES[self.velocity], clock, self.tach_timeout, dac,
                                0.0 if self.torque_limit is None else 1.0, self.friction_velocity],
                               lim, self.coulomb, self.viscous]).astype(float)


HW_HEAD = 7  # scalar entries before the per-joint arrays in Hardware.packed()


@njit(cache=True, nogil=True, error_model="numpy")
def apply_actuator(u_cmd, hw, u_out):
    """Torque limits and DAC quantisation: u_out from the command u_cmd."""
    n = u_cmd.size
    limits_on = hw[5] != 0.0
    dac = hw[4]
    for i in range(n):
        u = u_cmd[i]
        if limits_on:
            lim = hw[HW_HEAD + i]
            u = min(lim, max(-lim, u))
            if dac > 0.0:
                lsb = lim * dac
                code = math.floor(u / lsb + 0.5)
                top = 1.0 / dac
                code = min(top - 1.0, max(-top, code))
                u = code * lsb
        u_out[i] = u


@njit(cache=True, nogil=True, error_model="numpy")
def friction(qd, hw, i):
    """Friction torque on joint i (enters the dynamics as part of d)."""
    n = (hw.size - HW_HEAD) // 3
    fc = hw[HW_HEAD + n + i]
    fv = hw[HW_HEAD + 2 * n + i]
    return -(fc * math.tanh(qd / hw[6]) + fv * qd)


@njit(cache=True, nogil=True, error_model="numpy")
def encoder_count(q, q_zero, delta):
    """Encoder count of angle q (zeroed at q_zero)."""
    return math.floor((q - q_zero) / delta + 0.5)


@njit(cache=True, nogil=True, error_model="numpy")
def _edge_time(q_edge, qa, qb, ta, tb, clock):
    """Time at which the line (ta, qa) -> (tb, qb) crosses q_edge, on the timer's clock."""
    te = ta + (q_edge - qa) / (qb - qa) * (tb - ta)
    if clock > 0.0:
        te = math.floor(te / clock) * clock
    return te


@njit(cache=True, nogil=True, error_model="numpy")
def tach_edges(qa, qb, ta, tb, q_zero, delta, clock, tach, i):
    """Record encoder edges crossed by joint i between sub-step samples (ta, qa) -> (tb, qb).

    ``tach`` rows: 0 count, 1 time of last edge, 2 last interval, 3 direction, 4 edges seen.
    Only the last two edges of a sub-step matter to the reading, so the work is O(1) however
    many edges were crossed. Edges of count boundary j lie at q_zero + (j + 1/2) delta.
    """
    if not (math.isfinite(qa) and math.isfinite(qb)):
        return
    ca = encoder_count(qa, q_zero, delta)
    cb = encoder_count(qb, q_zero, delta)
    if cb == ca:
        return
    d = 1.0 if cb > ca else -1.0
    te = _edge_time(q_zero + (cb - 0.5 * d) * delta, qa, qb, ta, tb, clock)  # the last edge crossed
    if abs(cb - ca) >= 2.0:
        # at least two edges in this sub-step, both in direction d: their interval is the reading
        tach[2, i] = te - _edge_time(q_zero + (cb - 1.5 * d) * delta, qa, qb, ta, tb, clock)
        tach[4, i] = max(tach[4, i], 1.0) + 2.0
    elif d != tach[3, i] and tach[3, i] != 0.0:
        # reversal: the new edge is the one just crossed the other way, so the interval says
        # nothing about speed (the rate passed through zero); start timing afresh
        tach[4, i] = 1.0
    else:
        tach[2, i] = te - tach[1, i]
        tach[4, i] += 1.0
    tach[1, i] = te
    tach[3, i] = d
    tach[0, i] = cb


@njit(cache=True, nogil=True, error_model="numpy")
def tach_velocity(t, delta, timeout, tach, i):
    """Tachometer reading of joint i at time t (see module notes).

    The start of the run counts as an edge (the timer is reset there), so the first real
    edge already gives an interval; before it the reading is 0.
    """
    if tach[4, i] < 2.0:
        return 0.0
    since = t - tach[1, i]
    if since > timeout:
        return 0.0
    interval = max(tach[2, i], since)
    if interval <= 0.0:
        return 0.0
    return tach[3, i] * delta / interval
