"""Run a planned sweep into its output folder, resuming what is already there.

:func:`run_sweep` takes the lock of ``DIR``, checks that ``DIR`` holds this sweep (same
definition hash) or nothing, writes the manifest, skips every run whose run key is already
in a part file, and writes each finished chunk as a new part file. Killing it at any moment
loses at most the chunks in flight.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from .._jit import package_stamp
from .._version import __version__
from .plan import Plan
from .runner import metric_columns, run_case, run_chunk, run_one
from .spec import canonical_json
from .store import Store, arrow_schema

__all__ = ["SweepOutcome", "run_sweep", "resolve_out", "warm_up"]


@dataclass(frozen=True, slots=True)
class SweepOutcome:
    """What a call of :func:`run_sweep` did."""

    out: Path
    n_runs: int
    n_skipped: int
    n_run: int
    n_failed: int
    elapsed: float
    engine: dict
    jit: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"out": str(self.out), "runs": self.n_runs, "skipped": self.n_skipped, "run": self.n_run,
                "failed": self.n_failed, "elapsed": self.elapsed,
                "runs_per_s": self.n_run / self.elapsed if self.elapsed > 0 else None,
                "engine": self.engine, "jit": self.jit}


def resolve_out(plan: Plan, out, on_change: str = "refuse") -> Path:
    """The folder to write: ``out``, or with ``on_change = "beside"`` and another sweep in ``out``,
    the sibling ``out-<definition hash[:12]>``.

    Raises
    ------
    ValueError
        ``out`` holds a different sweep (``on_change = "refuse"``), or files that are not a sweep.
    """
    if on_change not in ("refuse", "beside"):
        raise ValueError(f"sweep: --on-change = {on_change!r} is invalid: must be 'refuse' or 'beside'")
    out = Path(out)
    store = Store(out)
    if store.is_foreign():
        raise ValueError(f"sweep: --out {out} is a folder that holds no sweep (no sweep.json): give an empty or new folder")
    if store.holds_other(plan.definition):
        old = store.manifest()["definition"]
        if on_change == "refuse":
            raise ValueError(f"sweep: --out {out} holds a different sweep (definition {old[:12]}, this one "
                             f"{plan.definition[:12]}): give another --out, or --on-change beside to write "
                             f"{out.name}-{plan.definition[:12]} next to it")
        out = out.with_name(f"{out.name}-{plan.definition[:12]}")
        if Store(out).is_foreign() or Store(out).holds_other(plan.definition):
            raise ValueError(f"sweep: {out} exists and holds something else")
    return out


def warm_up(plan: Plan, workers: int | None = None) -> None:
    """Compile (or load from numba's cache) the closed loop in this process with a 3-period run.

    First, when the sweep's cases (the first run of each) use two or more combinations of parts
    that the cache does not hold yet, those are compiled side by side on ``workers`` processes
    (default: one per CPU; :func:`tvsmc.warm.warm_ahead`) instead of one after the other
    inside the runs. A failed warm-up is a warning; the runs then compile what they need.
    """
    import warnings

    from ..warm import warm_ahead

    firsts: dict = {}
    for r in plan.runs:
        firsts.setdefault(r.case, r)
    cases = []
    for r in firsts.values():
        try:
            cases.append((r.case, run_case(plan.doc, plan.source, r.case, r.applied, plan.n_joints).experiment))
        except ValueError:  # an invalid combination: the run's own row says so
            continue
    try:
        warm_ahead(cases, workers=workers)
    except Exception as exc:  # the runs compile what is missing
        warnings.warn(f"sweep: the warm-up failed ({type(exc).__name__}: {exc}); compiling as the runs go",
                      stacklevel=2)
    run = plan.runs[0]
    Ts = 1e-4
    run_one(plan.doc, plan.source, run.case, {**run.applied, "simulation.T": 3 * Ts, "simulation.Ts": Ts,
                                               "metrics.T": 3 * Ts}, plan.n_joints)


def _chunks(plan: Plan, todo, size: int):
    for i in range(0, len(todo), size):
        runs = todo[i:i + size]
        yield {"doc": plan.doc, "source": plan.source, "n_joints": plan.n_joints, "params": list(plan.columns),
               "runs": [(r.index, r.key, r.case, r.overrides, r.applied) for r in runs]}


def run_sweep(plan: Plan, out, engine, chunk: int = 64, progress=None, on_change: str = "refuse",
              warm: bool = True) -> SweepOutcome:
    """Run every run of ``plan`` not yet in ``out``.

    Parameters
    ----------
    plan : Plan
        From :func:`tvsmc.sweep.make_plan`.
    out : path
        Output folder (created).
    engine : LocalEngine or DaskEngine
    chunk : int
        Runs per task and per part file (default 64).
    progress : callable, optional
        ``progress(n_done_now, n_todo)`` after each chunk.
    on_change : {"refuse", "beside"}
        What to do when ``out`` holds a different sweep (see :func:`resolve_out`).
    warm : bool
        Run a 3-period simulation in this process first when there is work (default True): the
        compiled loop is then in numba's disk cache before any worker process needs it (the
        cases' combinations compiled side by side first, :func:`warm_up`).
    """
    import pyarrow as pa

    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"sweep: --chunk = {chunk!r} is invalid: must be an integer >= 1")
    t0 = time.perf_counter()
    out = resolve_out(plan, out, on_change)
    store = Store(out)
    store.lock()
    try:
        mcols = metric_columns(plan.n_joints)
        schema = arrow_schema(plan.value_types, mcols)
        stamp = package_stamp()
        m = store.manifest()
        if m is not None and m.get("source_stamp") != stamp:
            # rows computed by other code would mix silently with this code's: refuse (issue 14, item 9)
            raise ValueError(f"sweep: --out {out} holds runs computed by other tvsmc sources (source stamp "
                             f"{str(m.get('source_stamp'))[:12]}..., this installation {stamp[:12]}...): resuming would "
                             "mix results of two versions of the code; give another --out")
        if m is None:
            store.write_manifest({"name": plan.name, "definition": plan.definition, "source": plan.source,
                                  "tvsmc": __version__, "source_stamp": stamp, "runs": len(plan.runs), "duplicates": plan.duplicates,
                                  "params": list(plan.columns), "value_types": plan.value_types,
                                  "metric_columns": mcols, "n_joints": plan.n_joints,
                                  "document": json.loads(canonical_json({**plan.doc, "sweep": plan.spec.raw}))})
        done = store.done_keys()
        planned = {r.key for r in plan.runs}
        stale = done - planned
        if stale:
            # same document, other runs: the schema's defaults (a tvsmc upgrade) changed the
            # merged configurations, so the rows on disk are not this sweep's
            raise ValueError(f"sweep: --out {out} holds {len(stale)} rows whose configuration this sweep does not "
                             f"plan (written by tvsmc {store.manifest().get('tvsmc')}; the defaults may have changed): "
                             "give another --out")
        todo = [r for r in plan.runs if r.key not in done]
        n_skipped = len(plan.runs) - len(todo)
        n_run = n_failed = 0
        jit = []
        if todo:
            if warm:
                warm_up(plan)  # compile the loop (or load it from numba's cache) here, so no worker compiles it
            if progress is not None:
                progress(0, len(todo))
            for res in engine.map_unordered(run_chunk, _chunks(plan, todo, chunk)):
                cols = res["columns"]
                for name, t in plan.value_types.items():
                    if t == "json":
                        cols[name] = [canonical_json(v) for v in cols[name]]
                    elif t == "float":
                        cols[name] = [float(v) for v in cols[name]]
                store.write_part(pa.Table.from_pydict(cols, schema=schema), min(cols["index"]))
                k = len(cols["key"])
                n_run += k
                n_failed += k - sum(cols["ok"])
                if res.get("jit") is not None:
                    jit.append(res["jit"])
                if progress is not None:
                    progress(k, len(todo))
    finally:
        store.unlock()
    return SweepOutcome(out, len(plan.runs), n_skipped, n_run, n_failed, time.perf_counter() - t0,
                        engine.describe(), jit)
