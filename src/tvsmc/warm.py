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

:func:`warm_experiments` does the same for any experiments, a user's own file and plug-ins
included (``tvsmc simulate FILE`` and ``tvsmc compare FILE`` call it when the file has several
combinations the cache does not hold yet). It keeps one stamp per combination (its component
types, the package's sources and the files of its plug-in components), which :func:`warm`
writes too. A stamp only decides whether to compile ahead: numba's own cache index still
decides what runs, so a stale or missing stamp costs time, never correctness.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Callable

__all__ = ["warm", "warm_experiments", "warm_ahead", "pending", "jobs", "stamp_path", "combination_stamp"]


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


def _types(ex) -> tuple:
    """The numba types of the experiment's compiled parts: what the loop is specialised on."""
    import numba

    parts = (ex.plant.compiled(), ex.controller.compiled(), *ex.hardware.compiled(ex.plant.n), ex.config.integrator.compiled())
    return tuple(numba.typeof(p) for p in parts)


def _signature(ex) -> str:
    return repr(_types(ex))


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


def _compile(ex, step: bool) -> float:
    """Compile (or load) one combination: simulate, batch metrics and (``step``) the Python step;
    the seconds it took. ``ex`` is already short (:func:`_short`)."""
    import numpy as np

    from .sim import simulate, simulate_batch

    t0 = time.perf_counter()
    res = simulate(ex)
    simulate_batch([ex], workers=1, T=ex.config.T)
    if step:
        ctl = ex.controller
        z = np.zeros(ex.plant.n)
        ref = (np.ascontiguousarray(res.q_d[0]), z, z)
        state = ctl.init(0.0, np.ascontiguousarray(res.q_meas[0]), np.ascontiguousarray(res.qd_meas[0]), ref)
        ctl.step(0.0, np.ascontiguousarray(res.q_meas[0]), np.ascontiguousarray(res.qd_meas[0]), ref, state)
    return time.perf_counter() - t0


def _run_job(name: str, index: int, step: bool = True) -> tuple[str, int, float]:
    """Compile (or load) the combination of a built-in's case (parsed again in a worker process)."""
    return name, index, _compile(_short(_scenario(name).cases[index].experiment), step)


def _cache_root() -> Path:
    import numba

    return Path(numba.config.CACHE_DIR or str(Path(__file__).resolve().parent / "__pycache__"))


def stamp_path(names: list[str] | None = None) -> Path:
    """The file that marks a finished warm-up of ``names`` (None: all) for these sources."""
    import hashlib

    from ._jit import package_stamp

    which = hashlib.sha256("\0".join(sorted(names or ["*"])).encode()).hexdigest()[:8]
    return _cache_root() / f"tvsmc-warm-{package_stamp()[:16]}-{which}.done"


def combination_stamp(ex, step: bool = False) -> Path | None:
    """The file that marks the combination of ``ex`` as compiled for these sources (``step``: with
    the law's Python step), or None when a part of it is never cached (a plug-in defined where there
    is no file, e.g. ``python -c``).

    Keyed to the parts' numba types and classes, :func:`tvsmc._jit.package_stamp` and the files of
    the plug-in components among the parts (:func:`tvsmc._jit.plugin_sources`): an edit to any of
    them is a new stamp.
    """
    import hashlib

    from ._jit import package_stamp, plugin_sources

    types = _types(ex)
    plugins = plugin_sources(types)
    if any(not digest for _, digest in plugins):
        return None
    classes = [(repr(t), f"{c.__module__}.{c.__qualname__}" if (c := getattr(t, "instance_class", None)) else "")
               for t in types]
    key = hashlib.sha256(repr((package_stamp(), classes, plugins)).encode()).hexdigest()[:24]
    return _cache_root() / f"tvsmc-combo-{key}{'-step' if step else ''}.done"


def _combination_done(stamp: Path) -> bool:
    """A combination's stamp, or the one of a warm-up that also compiled its Python step."""
    return stamp.exists() or (not stamp.name.endswith("-step.done")
                              and stamp.with_name(stamp.name[:-len(".done")] + "-step.done").exists())


def pending(experiments, step: bool = False) -> list[tuple[str, object, Path]]:
    """The distinct combinations of ``experiments`` that no stamp marks as compiled yet.

    Parameters
    ----------
    experiments : iterable of (label, Experiment)
        ``Experiment`` None (an ideal motion) is skipped.
    step : bool
        Count the law's Python step as part of a combination.

    Returns
    -------
    list of (label, Experiment, stamp)
        The first experiment of each combination, shortened to four control periods.
    """
    out, seen = [], set()
    for label, ex in experiments:
        if ex is None:
            continue
        stamp = combination_stamp(ex, step)
        if stamp is None or stamp in seen or _combination_done(stamp):
            continue
        seen.add(stamp)
        out.append((label, _short(ex), stamp))
    out.sort(key=lambda j: -j[1].plant.n)   # the longest compiles start first
    return out


def _write_stamp(stamp: Path, text: str) -> None:
    from ._io import atomic_write_text

    stamp.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(stamp, text)


def _pool(workers: int, n_jobs: int):
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # a clean interpreter: no inherited threads or numba state
    return ProcessPoolExecutor(max_workers=min(workers, n_jobs), mp_context=ctx)


def _check_workers(command: str, workers):
    workers = (os.cpu_count() or 1) if workers is None else workers
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"{command}: workers = {workers!r} is invalid: must be an integer >= 1")
    return workers


def warm_experiments(experiments, workers: int | None = None, progress: Callable[[str], None] | None = None,
                     step: bool = False) -> dict:
    """Compile the combinations of ``experiments`` that the cache does not hold yet, in parallel.

    For a user's own experiments (a scenario file, plug-in components): each distinct combination
    of component types that :func:`pending` finds is compiled once, on up to ``workers``
    processes (default ``os.cpu_count()``; 1: in this process), into the disk cache, and its
    stamp is written. A plug-in component must be importable by its module's name (the worker
    processes import it to unpickle the experiment).

    Parameters
    ----------
    experiments : iterable of (label, Experiment)
    workers, progress, step
        As for :func:`warm`.

    Returns
    -------
    dict
        ``{"combinations": int, "seconds": float, "already_warm": bool}``.
    """
    workers = _check_workers("warm_experiments", workers)
    return _compile_pending(pending(experiments, step), workers, progress, step)


def _compile_pending(todo, workers: int, progress, step: bool) -> dict:
    """Compile :func:`pending`'s ``todo`` (in this process, or pickled to ``workers`` processes,
    where a plug-in component's class is imported by its module's name) and write each stamp."""
    say = progress or (lambda line: None)
    if not todo:
        return {"combinations": 0, "seconds": 0.0, "already_warm": True}
    t0 = time.perf_counter()
    if workers == 1 or len(todo) == 1:
        for label, ex, stamp in todo:
            dt = _compile(ex, step)
            _write_stamp(stamp, f"{label}\n")
            say(f"{label}: {dt:.1f} s")
    else:
        with _pool(workers, len(todo)) as pool:
            futs = {pool.submit(_compile, ex, step): (label, stamp) for label, ex, stamp in todo}
            for fut in as_completed(futs):
                label, stamp = futs[fut]
                dt = fut.result()
                _write_stamp(stamp, f"{label}\n")
                say(f"{label}: {dt:.1f} s")
    return {"combinations": len(todo), "seconds": time.perf_counter() - t0, "already_warm": False}


def warm_ahead(experiments, workers: int | None = None, progress: Callable[[str], None] | None = None) -> dict | None:
    """Before a run of ``experiments``: :func:`warm_experiments` when it pays, else None.

    It pays when two or more combinations are missing from the cache and there are two or more
    ``workers``: the run itself would compile a single one as fast, and one worker compiles them
    one after the other as the run does. Used by ``tvsmc simulate``, ``compare`` and sweeps.
    """
    workers = _check_workers("warm", workers)
    if workers == 1:
        return None
    todo = pending(experiments)
    if len(todo) < 2:
        return None
    return _compile_pending(todo, workers, progress, False)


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
    workers = _check_workers("warm", workers)
    stamp = stamp_path(names if step else [*(names or ["*"]), "--no-step"])
    if not force and any(p.exists() for p in _covering(stamp, step)):
        return {"combinations": 0, "skipped": [], "seconds": 0.0, "already_warm": True}
    t0 = time.perf_counter()
    todo, skipped = jobs(names)
    for line in skipped:
        say(f"skipped {line}")
    def done(name, i, label, dt):
        combo = combination_stamp(_scenario(name).cases[i].experiment, step)
        if combo is not None:
            _write_stamp(combo, f"{name} {i} {label}\n")
        say(f"{name} [{label}]: {dt:.1f} s")

    if workers == 1 or len(todo) <= 1:
        for name, i, label in todo:
            _, _, dt = _run_job(name, i, step)
            done(name, i, label, dt)
    else:
        with _pool(workers, len(todo)) as pool:
            futs = {pool.submit(_run_job, name, i, step): (name, i, label) for name, i, label in todo}
            for fut in as_completed(futs):
                name, i, label = futs[fut]
                _, _, dt = fut.result()
                done(name, i, label, dt)
    _write_stamp(stamp, "".join(f"{n} {i} {lab}\n" for n, i, lab in todo))
    return {"combinations": len(todo), "skipped": skipped, "seconds": time.perf_counter() - t0,
            "already_warm": False}
