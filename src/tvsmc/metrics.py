"""Indices of performance: pure functions of sampled signals or of closed forms.

Sampled signals have time as the first axis: ``x`` of shape ``(n_steps,)`` or
``(n_steps, n)``; the result has the trailing shape (one value per joint).

* IAE = int_0^T |e| dt and ITAE = int_0^T t |e| dt (paper section 4, T = 1 s);
* settling time into a band (default 5 % of |e(0)|);
* peak magnitude max |x|;
* total variation sum |x[k+1] - x[k]| of a control signal (per second of run it is the
  ``chattering`` metric of :mod:`tvsmc.sim.result`).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ._jit import jit
from ._validation import as_float_array, require

__all__ = [
    "iae",
    "itae",
    "iae_exact",
    "itae_exact",
    "settling_time",
    "peak",
    "total_variation",
]


def _sampled(owner: str, t, x, T: float | None):
    t = as_float_array(owner, "t", t)
    x = as_float_array(owner, "x", x)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{owner}: t must be a 1-D array of at least 2 samples, got shape {t.shape}")
    if x.shape[:1] != t.shape:
        raise ValueError(f"{owner}: x has shape {x.shape}; its first axis must match t's length {t.size}")
    require(np.diff(t) > 0, owner, "t", t, "be strictly increasing")
    if T is not None:
        T = float(as_float_array(owner, "T", T))
        require(T > t[0], owner, "T", T, f"be > t[0] = {t[0]}")
        require(T <= t[-1] + 1e-12 * max(1.0, abs(t[-1])), owner, "T", T, f"be <= t[-1] = {t[-1]} (the signal's end)")
        t, x = _truncate(t, x, T)
    return t, x


def _truncate(t, x, T):
    """Samples on [t[0], T], with x interpolated linearly at T (unchecked)."""
    keep = t < T
    xT = np.array([np.interp(T, t, col) for col in x.reshape(t.size, -1).T]).reshape(x.shape[1:])
    return np.concatenate([t[keep], [T]]), np.concatenate([x[keep], xT[None]], axis=0)


def iae(t, x, T: float | None = 1.0) -> np.ndarray:
    """Integral of absolute error over [t[0], T] by the trapezoidal rule.

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
        Sample times, strictly increasing.
    x : ndarray, shape (n_steps,) or (n_steps, n)
        Error samples.
    T : float or None
        Upper limit (default 1 s, the paper's); ``None`` integrates over all samples. The
        signal is interpolated linearly at T.
    """
    t, x = _sampled("iae", t, x, T)
    return _iae(t, x)


def _iae(t, x):
    from scipy.integrate import trapezoid  # imported on first use: scipy.integrate costs 0.3 s to import

    return trapezoid(np.abs(x), t, axis=0)


def _itae(t, x):
    from scipy.integrate import trapezoid

    w = t.reshape((-1,) + (1,) * (x.ndim - 1))
    return trapezoid(w * np.abs(x), t, axis=0)


def itae(t, x, T: float | None = 1.0) -> np.ndarray:
    """Integral of time-weighted absolute error over [t[0], T] (trapezoidal rule)."""
    t, x = _sampled("itae", t, x, T)
    return _itae(t, x)


def _exact(fun: Callable[[float], np.ndarray], T: float, points: Sequence[float], weight: bool) -> np.ndarray:
    from scipy import integrate

    pts = sorted(p for p in points if 0.0 < p < T)
    edges = [0.0, *pts, T]
    probe = np.asarray(fun(0.0), dtype=float)
    out = np.zeros(probe.shape)
    for idx in np.ndindex(probe.shape):
        def integrand(s, idx=idx):
            v = abs(float(np.asarray(fun(s))[idx]))
            return s * v if weight else v

        total = 0.0
        for a, b in zip(edges[:-1], edges[1:]):
            val, _ = integrate.quad(integrand, a, b, epsabs=1e-14, epsrel=1e-12, limit=400)
            total += val
        out[idx] = total
    return out


def iae_exact(error: Callable[[float], np.ndarray], T: float = 1.0, points: Sequence[float] = ()) -> np.ndarray:
    """IAE of a closed-form error by adaptive quadrature (QUADPACK via scipy.integrate.quad).

    Parameters
    ----------
    error : callable
        ``error(t)`` for scalar t, returning a scalar or an array of shape (n,), e.g.
        :meth:`tvsmc.TimeVaryingForcing.error`.
    T : float
        Upper limit, > 0 (default 1 s).
    points : sequence of float
        Break points where the closed form changes branch (tn, tf), used as interval edges.
    """
    T = float(as_float_array("iae_exact", "T", T))
    require(T > 0, "iae_exact", "T", T, "be > 0")
    return _exact(error, T, points, weight=False)


def itae_exact(error: Callable[[float], np.ndarray], T: float = 1.0, points: Sequence[float] = ()) -> np.ndarray:
    """ITAE of a closed-form error by adaptive quadrature; see :func:`iae_exact`."""
    T = float(as_float_array("itae_exact", "T", T))
    require(T > 0, "itae_exact", "T", T, "be > 0")
    return _exact(error, T, points, weight=True)


def settling_time(t, x, band=None, fraction: float = 0.05, reference=None) -> np.ndarray:
    """First time after which |x| stays within the band, per joint.

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
    x : ndarray, shape (n_steps,) or (n_steps, n)
    band : float or ndarray, shape (n,), optional
        Half-width of the band. Default ``fraction * |reference|``.
    fraction : float
        Fraction of ``|reference|`` used when ``band`` is not given (default 5 %).
    reference : float or ndarray, optional
        Size the band refers to; default the initial value ``x[0]``.

    Returns
    -------
    ndarray
        The time at which |x| last crosses into the band, by linear interpolation between
        the last sample outside and the first sample inside; ``t[0]`` if x never leaves it;
        ``inf`` if the last sample is still outside.
    """
    t, x = _sampled("settling_time", t, x, None)
    if band is None:
        require(0.0 < float(as_float_array("settling_time", "fraction", fraction)) < 1.0, "settling_time", "fraction",
                fraction, "satisfy 0 < fraction < 1")
        ref = x[0] if reference is None else as_float_array("settling_time", "reference", reference)
        band = fraction * np.abs(ref)
    band = np.broadcast_to(as_float_array("settling_time", "band", band), x.shape[1:])
    require(band >= 0, "settling_time", "band", band, "be >= 0")
    return _settling_time(t, x, band)


def _settling_time(t, x, band):
    ax = np.abs(x).reshape(t.size, -1)
    bd = band.reshape(-1)
    out = np.empty(ax.shape[1])
    for j in range(ax.shape[1]):
        outside = np.flatnonzero(ax[:, j] > bd[j])
        if outside.size == 0:
            out[j] = t[0]
            continue
        i = outside[-1]
        if i == t.size - 1:
            out[j] = np.inf
            continue
        a0, a1 = ax[i, j], ax[i + 1, j]
        frac = (a0 - bd[j]) / (a0 - a1) if a0 != a1 else 1.0
        out[j] = t[i] + frac * (t[i + 1] - t[i])
    return out.reshape(x.shape[1:])


def peak(x) -> np.ndarray:
    """Peak magnitude max |x| over the first (time) axis."""
    return _peak(as_float_array("peak", "x", x))


def _peak(x):
    return np.max(np.abs(x), axis=0)


def total_variation(x) -> np.ndarray:
    """Total variation sum_k |x[k+1] - x[k]| over the time axis (``chattering`` is this per second)."""
    return _total_variation(as_float_array("total_variation", "x", x))


def _total_variation(x):
    return np.sum(np.abs(np.diff(x, axis=0)), axis=0)


# --------------------------------------------------------------------------- compiled
# The batch's metrics, computed in the compiled, GIL-free part of a member's run (issue 19):
# the same definitions as the NumPy functions above (tested against them on the same recorded
# signals in tests/test_metrics_compiled.py), on trusted simulator arrays.

#: Rows of :func:`run_metrics`' output, in order (the names of ``tvsmc.sim.result.METRIC_NAMES``).
RUN_METRIC_ROWS = ("iae", "itae", "settling_time", "peak_torque", "sigma0", "final_error", "chattering")


@jit
def run_metrics(t, q, q_d, u, diag, sigma_row, T, fraction, out):
    """Per-joint metrics of a finished run, in compiled code (no GIL held): fills ``out``.

    Parameters
    ----------
    t : ndarray, shape (R,)
        Sample times, strictly increasing, R >= 1.
    q, q_d : ndarray, shape (R, n)
        True and reference angles; e = q - q_d.
    u : ndarray, shape (R, n)
        Applied torque.
    diag : ndarray, shape (R, n_diag, n)
        The law's diagnostics; row ``sigma_row`` is sigma (``-1``: the law has none: NaN).
    T : float
        Horizon of IAE and ITAE (the run's end if shorter).
    fraction : float
        Settling band as a fraction of |e(0)|.
    out : ndarray, shape (7, n)
        Rows :data:`RUN_METRIC_ROWS`, the definitions of
        :func:`tvsmc.sim.result.result_metrics`: trapezoidal IAE and ITAE on [t0, T] with e
        interpolated linearly at T (as :func:`iae`), :func:`settling_time` into
        ``fraction`` |e(0)|, :func:`peak` of u, |sigma(0)|, |e(end)|, :func:`total_variation`
        of u per second of run.
    """
    R, n = q.shape
    Tm = min(T, t[R - 1])
    duration = t[R - 1] - t[0]
    if duration == 0.0:
        duration = 1.0
    # the samples kept by _truncate: t < Tm, then Tm itself
    m = 0
    while m < R and t[m] < Tm:
        m += 1
    for j in range(n):
        # IAE and ITAE: trapezoid over (t[0..m-1], Tm) of |e| and t |e|
        eT = _interp_at(Tm, t, q, q_d, j)  # np.interp(Tm, t, e[:, j])
        iae = 0.0
        itae = 0.0
        if m == 0:
            prev_t = Tm
            prev_a = abs(eT)
        else:
            prev_t = t[0]
            prev_a = abs(q[0, j] - q_d[0, j])
            for k in range(1, m):
                tk = t[k]
                ak = abs(q[k, j] - q_d[k, j])
                dt = tk - prev_t
                iae += dt * (ak + prev_a) / 2.0
                itae += dt * (tk * ak + prev_t * prev_a) / 2.0
                prev_t, prev_a = tk, ak
            aT = abs(eT)
            dt = Tm - prev_t
            iae += dt * (aT + prev_a) / 2.0
            itae += dt * (Tm * aT + prev_t * prev_a) / 2.0
        out[0, j] = iae
        out[1, j] = itae
        # settling time into fraction |e(0)|: the last sample outside the band
        band = fraction * abs(q[0, j] - q_d[0, j])
        last = -1
        for k in range(R - 1, -1, -1):
            if abs(q[k, j] - q_d[k, j]) > band:
                last = k
                break
        if last < 0:
            out[2, j] = t[0]
        elif last == R - 1:
            out[2, j] = np.inf
        else:
            a0 = abs(q[last, j] - q_d[last, j])
            a1 = abs(q[last + 1, j] - q_d[last + 1, j])
            frac = (a0 - band) / (a0 - a1) if a0 != a1 else 1.0
            out[2, j] = t[last] + frac * (t[last + 1] - t[last])
        # peak torque and chattering (total variation of u per second)
        pk = abs(u[0, j])
        tv = 0.0
        for k in range(1, R):
            a = abs(u[k, j])
            if a > pk:
                pk = a
            tv += abs(u[k, j] - u[k - 1, j])
        out[3, j] = pk
        out[4, j] = abs(diag[0, sigma_row, j]) if sigma_row >= 0 else np.nan
        out[5, j] = abs(q[R - 1, j] - q_d[R - 1, j])
        out[6, j] = tv / duration


@jit
def _interp_at(x, t, q, q_d, j):
    """np.interp(x, t, e[:, j]) for t[0] <= x <= t[-1], e = q - q_d (numpy's formula)."""
    R = t.size
    if x >= t[R - 1]:
        return q[R - 1, j] - q_d[R - 1, j]
    if x <= t[0]:
        return q[0, j] - q_d[0, j]
    lo = 0
    hi = R - 1
    while hi - lo > 1:  # t[lo] <= x < t[hi]
        mid = (lo + hi) // 2
        if t[mid] <= x:
            lo = mid
        else:
            hi = mid
    y0 = q[lo, j] - q_d[lo, j]
    y1 = q[hi, j] - q_d[hi, j]
    slope = (y1 - y0) / (t[hi] - t[lo])
    return slope * (x - t[lo]) + y0
