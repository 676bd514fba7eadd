"""Terminal-time design of TVSMC from the ideal sliding motion.

The peak control demand of the ideal sliding motion is set by the peak error acceleration
e'' = -c e' + f' (paper section 4: smaller tf or tn, larger peak control). This module gives

* the forward design :func:`design`: for (c, e0, de0, tf, tn), alpha (14), IAE, ITAE,
  peak |f| and peak |e''|;
* the inverse designs :func:`min_terminal_time` (smallest tf for a given tn / tf ratio) and
  :func:`min_switching_time` (smallest tn for a given tf) whose peak |e''| stays within a
  bound, solved to 1e-6 s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize

from ._validation import as_float_array, require
from .forcing import TimeVaryingForcing
from .metrics import iae_exact, itae_exact

__all__ = ["Design", "design", "peak_error_accel", "min_terminal_time", "min_switching_time"]

_GRID = 801  # samples per piece for locating the peak before refining it


@dataclass(frozen=True, slots=True)
class Design:
    """One TVSMC design of a single joint and its ideal-motion figures (SI units)."""

    c: float
    e0: float
    de0: float
    tf: float
    tn: float
    alpha: float
    iae: float
    itae: float
    peak_f: float
    peak_error_accel: float

    def to_dict(self) -> dict:
        return asdict(self)


def _scalar(owner: str, name: str, value) -> float:
    arr = as_float_array(owner, name, value)
    if arr.ndim != 0:
        raise ValueError(f"{owner}: {name} must be a scalar, got shape {arr.shape}")
    return float(arr)


def _peak_abs(fn, a: float, b: float, scalar) -> float:
    """max |g(t)| on [a, b] for a smooth g: dense grid, then a bounded 1-D refinement."""
    t = np.linspace(a, b, _GRID)
    g = np.abs(scalar(t))
    i = int(np.argmax(g))
    best = float(g[i])
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
    if hi > lo:
        res = optimize.minimize_scalar(lambda s: -abs(float(scalar(s))), bounds=(lo, hi), method="bounded",
                                       options={"xatol": 1e-12 * max(1.0, b)})
        best = max(best, -float(res.fun))
    return best


def peak_error_accel(fn: TimeVaryingForcing) -> float:
    """Peak |e''(t)| over t >= 0 of a scalar TVSMC design (zero after tf)."""
    tn, tf = float(fn.tn), float(fn.tf)
    return max(_peak_abs(fn, 0.0, tn, fn.error_accel), _peak_abs(fn, tn, tf, fn.error_accel))


def design(c, e0, de0, tf, tn, T: float = 1.0) -> Design:
    """Forward design: alpha by (14) and the ideal-motion figures of one joint.

    Parameters
    ----------
    c, e0, de0, tf, tn : float
        As in :class:`tvsmc.TimeVaryingForcing`.
    T : float
        Horizon of IAE and ITAE (default 1 s, the paper's).

    Returns
    -------
    Design
        ``peak_f`` = max |f| = max(|k|, |k - alpha|) (f is monotone in sin and cos on each
        piece); ``peak_error_accel`` = max |e''| by a grid search refined by bounded
        minimisation.
    """
    owner = "design"
    vals = {name: _scalar(owner, name, v) for name, v in (("c", c), ("e0", e0), ("de0", de0), ("tf", tf), ("tn", tn))}
    T = _scalar(owner, "T", T)
    require(T > 0, owner, "T", T, "be > 0")
    fn = TimeVaryingForcing(**vals)
    k, alpha = float(fn.k), float(fn.alpha)
    pts = fn.breakpoints()
    return Design(
        **vals,
        alpha=alpha,
        iae=float(iae_exact(fn.error, T, pts)),
        itae=float(itae_exact(fn.error, T, pts)),
        peak_f=max(abs(k), abs(k - alpha)),
        peak_error_accel=peak_error_accel(fn),
    )


def _need_motion(owner: str, e0: float, de0: float) -> None:
    """e0 = de0 = 0: the error is zero from the start and stays so for every tf (e'' = 0): the
    inverse design has no smallest tf or tn to find (the search would return its first grid point)."""
    if e0 == 0.0 and de0 == 0.0:
        raise ValueError(f"{owner}: e0 = 0 and de0 = 0 is invalid for an inverse design: the error is zero from the "
                         "start, every tf meets any bound; give the initial error e0 (or de0) of the motion to design")


def _first_feasible(xs: np.ndarray, peak_of, bound: float):
    """Index of the first x in xs with peak_of(x) <= bound, or None."""
    for i, x in enumerate(xs):
        if peak_of(x) <= bound:
            return i
    return None


def _bisect(peak_of, lo: float, hi: float, bound: float, xtol: float) -> float:
    """Smallest x in (lo, hi] with peak_of(x) <= bound, given peak_of(lo) > bound >= peak_of(hi)."""
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        if peak_of(mid) <= bound:
            hi = mid
        else:
            lo = mid
    return hi


def min_terminal_time(c, e0, de0, max_error_accel, tn_ratio: float = 0.5, tf_max: float = 100.0,
                      xtol: float = 1e-6) -> Design:
    """Smallest tf, with tn = tn_ratio * tf, whose peak |e''| stays within ``max_error_accel``.

    The search scans a logarithmic grid of tf in [1e-4, tf_max] s for the first feasible
    value and bisects between it and its infeasible predecessor to ``xtol`` (default 1e-6 s).
    The returned tf is feasible; tf - xtol is not.

    Raises
    ------
    ValueError
        If no tf up to ``tf_max`` meets the bound (the message gives the smallest peak found).
    """
    owner = "min_terminal_time"
    c, e0, de0 = (_scalar(owner, n, v) for n, v in (("c", c), ("e0", e0), ("de0", de0)))
    A = _scalar(owner, "max_error_accel", max_error_accel)
    r = _scalar(owner, "tn_ratio", tn_ratio)
    tf_max = _scalar(owner, "tf_max", tf_max)
    require(A > 0, owner, "max_error_accel", A, "be > 0 [rad/s^2]")
    require((r > 0) & (r < 1), owner, "tn_ratio", r, "satisfy 0 < tn_ratio < 1")
    require(tf_max > 1e-4, owner, "tf_max", tf_max, "be > 1e-4 s")
    _need_motion(owner, e0, de0)

    def peak_of(tf: float) -> float:
        return peak_error_accel(TimeVaryingForcing(c, e0, de0, tf, r * tf))

    grid = np.geomspace(1e-4, tf_max, 241)
    i = _first_feasible(grid, peak_of, A)
    if i is None:
        best = min(peak_of(x) for x in grid[-5:])
        raise ValueError(
            f"{owner}: no terminal time tf <= tf_max = {tf_max} s meets max_error_accel = {A} rad/s^2 "
            f"(peak |e''| is still {best:.6g} rad/s^2 at tf = {tf_max} s); raise the bound or tf_max"
        )
    if i == 0:  # peak |e''| grows without bound as tf -> 0: bisect towards 0
        tf = _bisect(lambda x: peak_of(x) if x > 0 else np.inf, 0.0, float(grid[0]), A, min(xtol, 1e-3 * float(grid[0])))
    else:
        tf = _bisect(peak_of, float(grid[i - 1]), float(grid[i]), A, xtol)
    return design(c, e0, de0, tf, r * tf)


def min_switching_time(c, e0, de0, tf, max_error_accel, xtol: float = 1e-6) -> Design:
    """Smallest tn in (0, tf) whose peak |e''| stays within ``max_error_accel``, for a given tf.

    Scans tn over (0, tf) on a fine grid for the first feasible value, then bisects to
    ``xtol`` (default 1e-6 s). Raises ``ValueError`` where no tn meets the bound.
    """
    owner = "min_switching_time"
    c, e0, de0, tf = (_scalar(owner, n, v) for n, v in (("c", c), ("e0", e0), ("de0", de0), ("tf", tf)))
    A = _scalar(owner, "max_error_accel", max_error_accel)
    require(A > 0, owner, "max_error_accel", A, "be > 0 [rad/s^2]")
    require(tf > 0, owner, "tf", tf, "be > 0")
    _need_motion(owner, e0, de0)

    def peak_of(tn: float) -> float:
        return peak_error_accel(TimeVaryingForcing(c, e0, de0, tf, tn))

    grid = tf * np.linspace(1e-3, 1 - 1e-3, 400)
    i = _first_feasible(grid, peak_of, A)
    if i is None:
        best = min(peak_of(x) for x in grid)
        raise ValueError(
            f"{owner}: no switching time 0 < tn < tf = {tf} s meets max_error_accel = {A} rad/s^2 "
            f"(the smallest peak |e''| over tn is {best:.6g} rad/s^2); raise the bound or tf"
        )
    if i == 0:
        lo = 0.0
        tn = _bisect(lambda x: peak_of(x) if x > 0 else np.inf, lo, float(grid[0]), A, xtol)
    else:
        tn = _bisect(peak_of, float(grid[i - 1]), float(grid[i]), A, xtol)
    return design(c, e0, de0, tf, tn)
