"""Tuning one law's main gain to a target settling time (:mod:`tvsmc.compare`).

The settling time of a run is the largest over the joints of the 5 % settling time
(:func:`tvsmc.metrics.settling_time`, into 5 % of |e(0)|); the gain g, one scalar for every
joint, is found by Brent's method (:func:`scipy.optimize.brentq`) on log g of
``t_s(g) - target``. A run that does not settle within the horizon, or does not finish, counts
as t_s = 2 T (slower than any target).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import metrics as mt
from ..sim import Experiment, SimulationResult, simulate

__all__ = ["with_gain", "settling", "tune_gain", "TuneResult"]


def with_gain(ex: Experiment, gain: str, value: float) -> Experiment:
    """The experiment with its controller's ``gain`` set to ``value`` on every joint.

    :meth:`tvsmc.control.base.Controller.with_gain` of the law: a field of its class, or the
    derived main gain it documents (``"wn"``: computed torque's and PD + gravity's bandwidth,
    Kp = wn^2, Kd = 2 wn, PD + gravity scaled by the model's M_ii at the reference's end point;
    ``"L"``: super-twisting's perturbation-rate bound, k1 = 1.5 sqrt(L), k2 = 1.1 L, Levant 2003).
    """
    q_ref = ex.reference.sample(np.array([ex.config.T]))[0][0]
    try:
        new = ex.controller.with_gain(gain, float(value), q_ref)
    except ValueError as exc:
        raise ValueError(f"compare: {exc}") from None
    return dataclasses.replace(ex, controller=new)


def settling(ex: Experiment, fraction: float) -> tuple[float, SimulationResult]:
    """(largest settling time over the joints, the run); 2 T when it does not settle or finish."""
    res = simulate(ex)
    if not res.ok:
        return 2.0 * ex.config.T, res
    ts = float(np.max(mt.settling_time(res.t, res.e, fraction=fraction)))
    return (ts if math.isfinite(ts) else 2.0 * ex.config.T), res


@dataclass(frozen=True, slots=True)
class TuneResult:
    """The tuned gain, the settling time it gives, how many runs it took, whether it is within tolerance."""

    gain: float
    settling_time: float
    evaluations: int
    converged: bool
    #: (g_below, ts_below, g_above, ts_above) when t_s jumps over the target between two gains
    #: closer than the root-finder's tolerance: no gain of this law settles at the target
    jump: tuple | None = None


def tune_gain(ex: Experiment, gain: str, target: float, lo: float, hi: float, tolerance: float = 0.01,
              xtol: float = 2e-3, maxiter: int = 30, fraction: float = 0.05) -> TuneResult:
    """The gain in [lo, hi] whose run settles (largest 5 % settling time over the joints) at ``target``.

    Brent's method on log(gain) (the settling time must fall as the gain grows across the
    bracket: t_s(lo) > target > t_s(hi)); then, of all gains tried, the one closest to the target.

    Raises
    ------
    ValueError
        If the bracket does not contain the target (the message gives t_s at both ends).
    """
    from scipy.optimize import brentq

    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"compare: the bracket of {gain!r} is invalid: must satisfy 0 < lo < hi (got lo = {lo}, hi = {hi})")
    tried: dict[float, float] = {}

    def f(lg):
        g = math.exp(lg)
        ts, _ = settling(with_gain(ex, gain, g), fraction)
        tried[g] = ts
        return ts - target

    flo, fhi = f(math.log(lo)), f(math.log(hi))
    if not (flo > 0 > fhi):
        raise ValueError(f"compare: {gain} in [{lo:g}, {hi:g}] does not bracket the target settling time {target:.4g} s: "
                         f"t_s({lo:g}) = {flo + target:.4g} s, t_s({hi:g}) = {fhi + target:.4g} s (2 T = not settled); "
                         "widen the bracket")
    try:
        brentq(f, math.log(lo), math.log(hi), xtol=xtol, maxiter=maxiter, disp=False)
    except RuntimeError:  # pragma: no cover - disp=False returns instead of raising
        pass
    g = min(tried, key=lambda k: abs(tried[k] - target))
    ts = tried[g]
    converged = abs(ts / target - 1.0) <= tolerance
    jump = None
    if not converged:
        below = max((k for k in tried if tried[k] > target), default=None)   # largest gain still too slow
        above = min((k for k in tried if tried[k] < target), default=None)   # smallest gain already too fast
        if below is not None and above is not None and below < above and math.log(above / below) <= 2.0 * xtol:
            jump = (below, tried[below], above, tried[above])
    return TuneResult(g, ts, len(tried), converged, jump)
