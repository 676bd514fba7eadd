"""Run one chunk of a sweep: parse each run's scenario, simulate it, and make its row.

:func:`run_chunk` is what every engine executes (a local thread or a Dask worker process): it
takes plain data (the base document and the runs), so it pickles cheaply, and returns plain
columns. Each run is parsed by the schema (full validation) and simulated by
:func:`tvsmc.sim.simulate_batch` with the run's own metrics horizon. On top of the simulator's
per-joint metrics it computes, from the commanded torque ``u_cmd`` (before the limits and the
DAC) of the same run:

* ``peak_command`` = max_k |u_cmd_k|  [N m];
* ``limit_ratio``  = peak_command / torque_limit (NaN without limits): <= 1 means the
  motors were never asked for more than they can give;
* ``time_at_limit``: the time the command spends at or beyond the torque limit [s]
  (:func:`tvsmc.compare.metrics.time_at_limit`, the one definition).

(The applied torque is clipped to the limit, so its peak, ``peak_torque``, can never show a
design that needs more.)
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from ..compare.metrics import time_at_limit
from ..experiment_config import parse_scenario
from ..sim import simulate_batch
from .spec import METRICS, apply_overrides

__all__ = ["run_chunk", "run_one", "jit_stats", "metric_columns"]


def metric_columns(n_joints: int) -> list[str]:
    """``<metric>_<joint>`` for every metric and joint (joints from 1, as in the paper)."""
    return [f"{m}_{j + 1}" for m in METRICS for j in range(n_joints)]


def _limits(hardware, n: int) -> np.ndarray:
    """The run's torque limits (n,) [N m], inf without limits (from the built hardware)."""
    lim = hardware.torque_limit
    if lim is None:
        return np.full(n, np.inf)
    return np.broadcast_to(np.asarray(lim, dtype=float), (n,))


def run_case(doc: dict, source: str, case: str, overrides: dict, n_joints: int):
    """The parsed case (its ``experiment`` and ``settings``) of one run: the case ``case`` of ``doc``
    with the run's swept values set; a :class:`ValueError` for an invalid combination."""
    d = apply_overrides(doc, overrides, None, n_joints)
    d["cases"] = [c for c in d["cases"] if isinstance(c, dict) and c.get("label") == case]
    return parse_scenario(d, source).cases[0]


def run_one(doc: dict, source: str, case: str, overrides: dict, n_joints: int, detail: bool = False):
    """Parse and simulate one run; return (status, {metric: array (n,)} or {}, elapsed [s]), and
    with ``detail`` also the message (``"ok"``, ``"state bound exceeded at step 812 ..."``, or the
    schema's error for an invalid combination, whose status is ``"invalid"``)."""
    t0 = time.perf_counter()
    try:
        cs = run_case(doc, source, case, overrides, n_joints)
    except ValueError as exc:
        out = ("invalid", {}, time.perf_counter() - t0)
        return out + (str(exc),) if detail else out
    T = cs.settings["metrics"]["T"]
    br = simulate_batch([cs.experiment], workers=1, keep="trajectories", record_every=1, T=T)[0]
    mets: dict = {}
    if br.ok:
        mets = {k: np.asarray(v, dtype=float) for k, v in br.metrics.items()}
        u_cmd = np.abs(br.result.u_cmd)
        n = u_cmd.shape[1]
        lim = _limits(cs.experiment.hardware, n)
        peak = u_cmd.max(axis=0)
        mets["peak_command"] = peak
        mets["limit_ratio"] = np.where(np.isfinite(lim), peak / lim, np.nan)
        mets["time_at_limit"] = time_at_limit(br.result.t, br.result.u_cmd, np.where(np.isfinite(lim), lim, np.inf))
    status = str(br.status)
    out = (status, mets, time.perf_counter() - t0)
    return out + (str(getattr(br, "message", status)),) if detail else out


def jit_stats() -> dict | None:
    """Compile statistics of the closed loop in this process (numba ``Dispatcher.stats`` of
    :data:`tvsmc.sim.kernel.COMPILED`): ``cache_hits``, the loops (one per combination of component
    types) loaded from the disk cache; ``cache_misses``, the signatures of any of its compiled parts
    compiled here."""
    try:
        from ..sim import kernel

        loop = kernel.COMPILED["periods"].stats
        return {"pid": os.getpid(), "cache_hits": int(sum(loop.cache_hits.values())),
                "cache_misses": int(sum(sum(f.stats.cache_misses.values()) for f in kernel.COMPILED.values()))}
    except Exception:  # pragma: no cover - the kernel may be renamed by a refactor
        return None


def run_chunk(task: dict) -> dict:
    """Run a chunk; ``task`` holds ``doc``, ``source``, ``n_joints`` and ``runs``: a list of
    ``(index, key, case, overrides, applied)`` (see :class:`tvsmc.sweep.plan.Run`). Returns ``{"columns": {name: list}, "jit": ...}``.

    A run the schema rejects (an invalid combination of values) or that diverges gets its
    status and NaN metrics; the others are unaffected.
    """
    n = task["n_joints"]
    cols: dict[str, list] = {"key": [], "index": [], "case": [], "status": [], "message": [], "ok": [], "elapsed": []}
    mcols = metric_columns(n)
    for c in mcols:
        cols[c] = []
    params = task.get("params", [])
    for p in params:
        cols[p] = []
    for index, key, case, ovr, applied in task["runs"]:
        status, mets, elapsed, message = run_one(task["doc"], task["source"], case, applied, n, detail=True)
        cols["key"].append(key)
        cols["index"].append(index)
        cols["case"].append(case)
        cols["status"].append(status)
        cols["message"].append(message)
        cols["ok"].append(status == "ok")
        cols["elapsed"].append(elapsed)
        for p in params:
            cols[p].append(ovr[p])
        for m in METRICS:
            v = mets.get(m)
            for j in range(n):
                x = math.nan if v is None or j >= len(v) else float(v[j])
                cols[f"{m}_{j + 1}"].append(x)
    return {"columns": cols, "jit": jit_stats()}

