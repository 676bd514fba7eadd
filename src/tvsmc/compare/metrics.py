"""Metrics of a comparison (:mod:`tvsmc.compare`): pure functions of sampled signals.

Every function takes the sample times ``t`` (n_samples,) and a signal (n_samples, ...) of a
zero-order-held command and returns one value per joint. :func:`law_metrics` gathers them with
the simulator's own metrics (:meth:`tvsmc.SimulationResult.metrics`) for one run.
"""

from __future__ import annotations

import numpy as np

from .. import metrics as mt
from ..claims import REACHING_S0, has_reaching_phase

__all__ = ["control_energy", "rms", "time_at_limit", "reaching_time", "has_reaching_phase", "law_metrics",
           "COMPARE_METRICS", "UNITS", "REACHING_S0"]

#: Per-joint metrics of a comparison, in table order.
COMPARE_METRICS = ("iae", "itae", "settling_time", "approach_time", "peak_torque", "rms_torque", "energy",
                   "total_variation", "final_error", "time_at_limit", "reaching_time", "s0")
#: Unit of every metric of :data:`COMPARE_METRICS`.
UNITS = {"iae": "rad s", "itae": "rad s^2", "settling_time": "s", "approach_time": "s", "peak_torque": "N m",
         "rms_torque": "N m", "energy": "N^2 m^2 s", "total_variation": "N m", "final_error": "rad",
         "time_at_limit": "s", "reaching_time": "s", "s0": "law's unit of s"}


def _zoh_weights(t: np.ndarray) -> np.ndarray:
    """Duration each sample is held (zero-order hold): t[k+1] - t[k], the last sample none."""
    w = np.zeros(t.size)
    w[:-1] = np.diff(t)
    return w


def _signal(owner: str, t, x):
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(f"{owner}: t must be a strictly increasing 1-D array of at least 2 samples")
    if x.shape[:1] != t.shape:
        raise ValueError(f"{owner}: x has shape {x.shape}; its first axis must match t's length {t.size}")
    return t, x


def control_energy(t, u) -> np.ndarray:
    """int u^2 dt of a zero-order-held command: sum_k u[k]^2 (t[k+1] - t[k]), per joint [N^2 m^2 s]."""
    t, u = _signal("control_energy", t, u)
    w = _zoh_weights(t).reshape((-1,) + (1,) * (u.ndim - 1))
    return np.sum(w * u * u, axis=0)


def rms(t, u) -> np.ndarray:
    """Root mean square sqrt(int u^2 dt / (t[-1] - t[0])) of a zero-order-held signal, per joint."""
    t, u = _signal("rms", t, u)
    return np.sqrt(control_energy(t, u) / (t[-1] - t[0]))


def time_at_limit(t, u_cmd, limit, rtol: float = 1e-9) -> np.ndarray:
    """Time the command spends at or beyond the torque limit, per joint [s].

    ``sum_k (t[k+1] - t[k]) [|u_cmd[k]| >= limit (1 - rtol)]``; 0 everywhere if ``limit`` is None.
    """
    t, u = _signal("time_at_limit", t, u_cmd)
    if limit is None:
        return np.zeros(u.shape[1:])
    lim = np.broadcast_to(np.asarray(limit, dtype=float), u.shape[1:])
    w = _zoh_weights(t).reshape((-1,) + (1,) * (u.ndim - 1))
    return np.sum(w * (np.abs(u) >= lim * (1.0 - rtol)), axis=0)


def reaching_time(t, s, fraction: float = 0.05, atol: float = REACHING_S0) -> np.ndarray:
    """First time |s| enters the band max(fraction |s(0)|, atol), per joint [s].

    0 when |s(0)| is already inside (no reaching phase); linear interpolation between the
    last sample outside and the first inside; ``inf`` if |s| never enters the band.
    """
    t, s = _signal("reaching_time", t, s)
    a = np.abs(s).reshape(t.size, -1)
    out = np.empty(a.shape[1])
    for j in range(a.shape[1]):
        band = max(fraction * a[0, j], atol)
        inside = np.flatnonzero(a[:, j] <= band)
        if inside.size == 0:
            out[j] = np.inf
        elif inside[0] == 0:
            out[j] = t[0]
        else:
            k = inside[0]
            a0, a1 = a[k - 1, j], a[k, j]
            out[j] = t[k - 1] + (a0 - band) / (a0 - a1) * (t[k] - t[k - 1])
    return out.reshape(s.shape[1:])


def law_metrics(res, limit, T: float = 1.0, fraction: float = 0.05,
                approach: float = 0.2) -> dict[str, np.ndarray]:
    """Every metric of :data:`COMPARE_METRICS` of one finished run, arrays of shape (n,).

    ``reaching_time`` and ``s0`` use the law's sliding variable ``s`` (NaN for laws without one).
    """
    m = res.metrics(min(T, float(res.t[-1])), fraction)
    n = res.e.shape[1]
    with np.errstate(invalid="ignore"):
        m["approach_time"] = mt.settling_time(res.t, res.e, fraction=fraction) - mt.settling_time(res.t, res.e,
                                                                                                  fraction=approach)
    m["rms_torque"] = rms(res.t, res.u)
    m["energy"] = control_energy(res.t, res.u)
    m["total_variation"] = mt.total_variation(res.u)
    m["time_at_limit"] = time_at_limit(res.t, res.u_cmd, limit)
    s = res.diagnostics.get("s")
    m["reaching_time"] = reaching_time(res.t, s) if s is not None else np.full(n, np.nan)
    m["s0"] = np.abs(s[0]) if s is not None else np.full(n, np.nan)
    return {k: np.asarray(m[k], dtype=float) for k in COMPARE_METRICS}
