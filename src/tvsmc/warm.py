"""Warm the disk cache: compile the loop for the built-in scenarios' component combinations once.

A first run in a fresh environment spends nearly all of its time compiling: numba compiles one
machine-code loop per combination of component types (plant, law, sensor, actuator, delay,
disturbance, integrator) and keeps it in its disk cache (``NUMBA_CACHE_DIR``, or the package's
``__pycache__``), keyed to every source file of the package (:mod:`tvsmc._jit`). :func:`warm`
does that work ahead, for every distinct combination that the built-in scenarios, the
chattering study, the comparisons and the promise comparison use, on several processes at once (compiling holds the GIL, processes do not share
it), so that ``tvsmc reproduce ...``, a user's first ``simulate`` of the same parts and a test
session start from a warm cache. Each combination runs a four-period experiment with the
scenario's own parts; what it compiles is the same machine code as the full run's (the
horizon is data, not a type).

Also compiled per combination: the batch's metrics (:func:`tvsmc.metrics.run_metrics`) and the
law's Python step (:meth:`tvsmc.control.base.Controller.step`, with arrays).

A stamp file in the cache directory records a finished warm-up of the same names for the
current sources (:func:`tvsmc._jit.package_stamp`), so :func:`warm` returns at once when
nothing changed since (``force=True`` runs it anyway).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Callable

__all__ = ["warm", "jobs", "stamp_path"]


def _scenario_doc(name: str) -> dict:
    import tomllib

    from . import scenarios

    doc = tomllib.loads(scenarios.text(name))
    for table in ("compare", "sweep", "tune", "chattering", "promise"):  # the runners' own tables: not cases
        doc.pop(table, None)
    return doc


def _builtins() -> list[str]:
    from . import scenarios

    return [*scenarios.names(), *scenarios.RUNNERS, *scenarios.COMPARISONS, *scenarios.PROMISES]


def _short(ex):
    """The experiment over four control periods (same parts, same compiled types)."""
    cfg = ex.config
    short = dataclasses.replace(cfg, T=4.0 * cfg.Ts, record_every=1)
    return dataclasses.replace(ex, config=short)


def _signature(ex) -> str:
    import numba

    parts = (ex.plant.compiled(), ex.controller.compiled(), *ex.hardware.compiled(ex.plant.n), ex.config.integrator.compiled())
    return repr(tuple(numba.typeof(p) for p in parts))


def jobs(names: list[str] | None = None) -> tuple[list[tuple[str, int, str]], list[str]]:
    """The distinct combinations of the built-ins ``names`` (default all scenarios and comparisons).

    Returns
    -------
    todo : list of (scenario, case index, case label)
        One case per distinct combination of compiled component types, UR5-sized arms first
        (the longest compiles start first).
    skipped : list of str
        Built-ins that cannot run here, with the reason (e.g. the ``urdf`` extra missing).
    """
    from . import scenarios

    todo, skipped, seen = [], [], set()
    for name in (names or _builtins()):
        why = scenarios.missing(name)
        if why is not None:
            skipped.append(f"{name}: {why}")
            continue
        sc = _scenario(name)
        for i, case in enumerate(sc.cases):
            if case.experiment is None:  # an ideal motion (closed form): nothing to compile
                continue
            sig = _signature(case.experiment)
            if sig not in seen:
                seen.add(sig)
                todo.append((name, i, case.label, case.experiment.plant.n))
    todo.sort(key=lambda j: -j[3])
    return [j[:3] for j in todo], skipped


@functools.lru_cache(maxsize=None)
def _scenario(name: str):
    from .experiment_config import parse_scenario

    return parse_scenario(_scenario_doc(name), source=f"{name}.toml")


def _run_job(name: str, index: int, step: bool = True) -> tuple[str, int, float]:
    """Compile (or load) one combination: simulate, batch metrics and (``step``) the Python step."""
    import numpy as np

    from .sim import simulate, simulate_batch

    t0 = time.perf_counter()
    ex = _short(_scenario(name).cases[index].experiment)
    res = simulate(ex)
    simulate_batch([ex], workers=1, T=ex.config.T)
    if not step:
        return name, index, time.perf_counter() - t0
    ctl = ex.controller
    z = np.zeros(ex.plant.n)
    ref = (np.ascontiguousarray(res.q_d[0]), z, z)
    state = ctl.init(0.0, np.ascontiguousarray(res.q_meas[0]), np.ascontiguousarray(res.qd_meas[0]), ref)
    ctl.step(0.0, np.ascontiguousarray(res.q_meas[0]), np.ascontiguousarray(res.qd_meas[0]), ref, state)
    return name, index, time.perf_counter() - t0


def stamp_path(names: list[str] | None = None) -> Path:
    """The file that marks a finished warm-up of ``names`` (None: all) for these sources."""
    import hashlib

    import numba

    from ._jit import package_stamp

    root = numba.config.CACHE_DIR or str(Path(__file__).resolve().parent / "__pycache__")
    which = hashlib.sha256("\0".join(sorted(names or ["*"])).encode()).hexdigest()[:8]
    return Path(root) / f"tvsmc-warm-{package_stamp()[:16]}-{which}.done"


def _covering(stamp: Path, step: bool) -> list[Path]:
    """Stamps whose warm-up covers the one of ``stamp``: itself, and a warm-up of every built-in
    (with the Python step, or without it when ``step`` is off)."""
    return [stamp, stamp_path(None), *(() if step else (stamp_path(["*", "--no-step"]),))]


def warm(names: list[str] | None = None, workers: int | None = None, force: bool = False,
         progress: Callable[[str], None] | None = None, step: bool = True) -> dict:
    """Compile the loop for every distinct component combination of the built-ins, in parallel.

    Parameters
    ----------
    names : list of str, optional
        Built-in scenarios or comparisons (default: all of them).
    workers : int, optional
        Processes (default ``os.cpu_count()``); 1 runs in this process.
    force : bool
        Run even if the stamp says these sources were warmed already.
    progress : callable, optional
        Called with one line of text per finished combination.
    step : bool
        Also compile each law's Python step (:meth:`tvsmc.control.base.Controller.step`).

    Returns
    -------
    dict
        ``{"combinations": int, "skipped": [...], "seconds": float, "already_warm": bool}``.
    """
    say = progress or (lambda line: None)
    known = set(_builtins())
    for n in names or ():
        if n not in known:
            raise ValueError(f"warm: scenario {n!r} is invalid: must be one of " + ", ".join(sorted(known)))
    workers = (os.cpu_count() or 1) if workers is None else workers
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"warm: workers = {workers!r} is invalid: must be an integer >= 1")
    stamp = stamp_path(names if step else [*(names or ["*"]), "--no-step"])
    if not force and any(p.exists() for p in _covering(stamp, step)):
        return {"combinations": 0, "skipped": [], "seconds": 0.0, "already_warm": True}
    t0 = time.perf_counter()
    todo, skipped = jobs(names)
    for line in skipped:
        say(f"skipped {line}")
    if workers == 1 or len(todo) <= 1:
        for name, i, label in todo:
            _, _, dt = _run_job(name, i, step)
            say(f"{name} [{label}]: {dt:.1f} s")
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")  # a clean interpreter: no inherited threads or numba state
        with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
            futs = {pool.submit(_run_job, name, i, step): (name, label) for name, i, label in todo}
            for fut in as_completed(futs):
                name, label = futs[fut]
                _, _, dt = fut.result()
                say(f"{name} [{label}]: {dt:.1f} s")
    from ._io import atomic_write_text

    stamp.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(stamp, "".join(f"{n} {i} {lab}\n" for n, i, lab in todo))
    return {"combinations": len(todo), "skipped": skipped, "seconds": time.perf_counter() - t0,
            "already_warm": False}
