"""One runner for every scenario: run the cases, compute the metrics, check the claims, write it all.

For a scenario (:class:`tvsmc.experiment_config.Scenario`) :func:`run_scenario` runs the
closed-loop cases with :func:`tvsmc.simulate_batch` (or evaluates the closed forms of the ideal
sliding motion), computes per case and joint the indices below, and checks each of the
scenario's claims against them (:func:`tvsmc.claims.check_claims`: PASS or FAIL is computed,
never written). :func:`write_scenario` writes the figure (PNG and PDF) and the metrics table (CSV
and JSON); :func:`tvsmc.scenario_report.write_scenario_report` (re-exported here) writes
``report.md`` and a self-contained ``report.html``; every file is written atomically (:mod:`tvsmc._io`).

Metrics (per case and joint; see ``docs/config.md``):

* ``iae``, ``itae``: int |e| dt and int t |e| dt over [0, metrics.T] (paper section 4);
* ``settling_time``: last entry of |e| into ``settling_fraction`` (5 %) of |e(0)| [s];
* ``approach_time``: settling time into 5 % minus settling time into ``approach_fraction``
  (20 %) of |e(0)| [s]: how long the last part of the approach takes. REA-GSMC's double pole
  creeps up on the target (e ~ t exp(-c t)); TVSMC's raised-cosine forcing lands on it at tf.
  This is the "less sluggish near the target" metric;
* ``peak_torque``: max |u| of the applied torque [N m];
* ``final_error``: |e| at the end of the run [rad];
* ``chattering``: total variation of u per second [N m / s];
* ``sigma0``, ``max_sigma``, ``final_sigma``: |sigma(0)|, max |sigma| over the run and |sigma|
  at its end [rad/s].

A closed-loop case whose error grows far beyond its start is marked *diverging*
(:attr:`CaseOutcome.diverging`): the result's :attr:`~tvsmc.SimulationResult.runaway` flag, max
|e_j| over the run above ``RUNAWAY_GROWTH`` (5) times max(|e_j(0)|, ``ERROR_FLOOR`` = 0.05 rad)
on some joint j (:mod:`tvsmc.sim.result`). The table and the report say so, its claims fail and
the command line exits with status 1. (Every built-in stays at a growth of 1.00 within 0.2 %;
``controller.c = [1e5, 1e5]`` reaches 19.5.)

For the ideal motion (``kind = "ideal"``) there is one joint, the scalar ideal error; IAE and
ITAE are exact (adaptive quadrature of the closed form), the others come from 20001 samples;
``peak_torque``, ``chattering``, ``sigma0`` and ``max_sigma`` do not apply (None).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import metrics as mt
from ._io import atomic_write_text
from ._validation import require_int
from .experiment_config import Scenario
from .claims import check_claims
from .outcomes import JOINT_METRICS, UNITS, CaseOutcome, ClaimOutcome, ScenarioOutcome
from .scenario_report import (figure_title, metrics_csv, parameter_line, report_paths, scenario_record, summary,
                              write_scenario_report)
from .sim import SimulationResult, simulate_batch
from .sim.result import ERROR_FLOOR, RUNAWAY_GROWTH
from .trajectories import CircleReference, two_link_fk

__all__ = ["CaseOutcome", "ClaimOutcome", "ScenarioOutcome", "JOINT_METRICS", "UNITS", "run_scenario", "check_claims",
           "write_scenario", "write_scenario_report", "summary", "reproduce", "parameter_line", "figure_title",
           "invalidate", "report_paths", "scenario_paths"]

_IDEAL_SAMPLES = 20001


# --------------------------------------------------------------------------- running
def _check_scenario(owner: str, name: str, scenario) -> None:
    if not isinstance(scenario, Scenario):
        hint = (f"; for the built-in, tvsmc.scenarios.load({scenario!r})" if isinstance(scenario, str) else
                "; load one with tvsmc.experiment_config.load_scenario(path) or tvsmc.scenarios.load(name)")
        raise TypeError(f"{owner}: {name} = {scenario!r} is invalid: must be a tvsmc.experiment_config.Scenario{hint}")



def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _approach(t, e, settle: float, start: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):  # never settled: inf - inf -> nan -> None
        return mt.settling_time(t, e, fraction=settle) - mt.settling_time(t, e, fraction=start)


def _divergence(res: SimulationResult) -> str:
    """``""``, or why the run counts as diverging (:attr:`tvsmc.SimulationResult.runaway`)."""
    if not res.runaway:
        return ""
    g = res.error_growth()
    j = int(np.argmax(g))
    scale = max(float(abs(res.e[0, j])), ERROR_FLOOR)
    return (f"joint {j + 1}: max |e| = {float(np.max(np.abs(res.e[:, j]))):.4g} rad > {RUNAWAY_GROWTH:g} x "
            f"max(|e(0)|, {ERROR_FLOOR:g} rad) = {RUNAWAY_GROWTH * scale:.4g} rad")


def _closed_loop_outcome(case, br, T: float) -> CaseOutcome:
    s = case.settings
    mset = s["metrics"]
    res = br.result
    if br.status != "ok" or res is None:  # the message says where the run stopped
        why = str(getattr(br, "message", "") or br.status)
        return CaseOutcome(case.label, case.law, case.forcing, case.tf, case.tn, case.payload, why, (), {}, res)
    T = min(mset["T"], float(res.t[-1]))
    m = res.metrics(T, mset["settling_fraction"])
    m["approach_time"] = _approach(res.t, res.e, mset["settling_fraction"], mset["approach_fraction"])
    has_sigma = "sigma" in res.diagnostics
    m["max_sigma"] = mt.peak(res.sigma) if has_sigma else np.full(res.e.shape[1], np.nan)
    m["final_sigma"] = np.abs(res.sigma[-1]) if has_sigma else np.full(res.e.shape[1], np.nan)
    joints = tuple({k: _num(m[k][j]) for k in JOINT_METRICS} for j in range(res.e.shape[1]))
    extras = {"error_growth": _num(np.max(res.error_growth()))}
    ref = case.experiment.reference
    if isinstance(ref, CircleReference):
        plant = case.experiment.plant
        ce = ref.contour_error(two_link_fk(res.q, plant.l1, plant.l2))
        after = res.t >= mset["contour_after"]
        extras["contour_max_after"] = _num(ce[after].max()) if np.any(after) else None
        extras["contour_iae"] = _num(mt.iae(res.t, ce, T))
    return CaseOutcome(case.label, case.law, case.forcing, case.tf, case.tn, case.payload, "ok", joints, extras, res,
                       _divergence(res))


def _ode_error_after(fn, tf: float, T: float) -> float:
    """max |e| over [tf, T] of the sliding motion e' = -c e + f solved numerically.

    An independent route to the finite-time claim: the closed form is exactly zero after tf by
    construction, so the evidence comes from scipy.integrate.solve_ivp (DOP853, rtol 1e-12,
    atol 1e-14) of the ODE driven by the forcing function alone, from e(0) = e0.
    """
    from scipy.integrate import solve_ivp

    c = float(fn.c)
    breaks = [0.0, *[b for b in fn.breakpoints() if 0.0 < b < T], T] if hasattr(fn, "breakpoints") else [0.0, T]
    e = float(fn.e0)
    worst = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        t_eval = np.linspace(a, b, 201) if b > tf else None
        sol = solve_ivp(lambda s, y: -c * y + float(fn.value(s)), (a, b), [e], method="DOP853", rtol=1e-12,
                        atol=1e-14, t_eval=t_eval, dense_output=False)
        if t_eval is not None:
            worst = max(worst, float(np.max(np.abs(sol.y[0][sol.t >= tf]))))
        e = float(sol.y[0, -1])
    return worst


def _ideal_outcome(case, T_override: float | None) -> CaseOutcome:
    d, mset = case.settings["ideal"], case.settings["metrics"]
    fn = case.ideal
    T = d["T"] if T_override is None else min(d["T"], T_override)
    TI = min(mset["T"], T)
    t = np.linspace(0.0, T, _IDEAL_SAMPLES)
    e = np.asarray(fn.error(t), dtype=float).reshape(-1, 1)
    pts = fn.breakpoints() if hasattr(fn, "breakpoints") else ()
    joint = {"iae": _num(mt.iae_exact(fn.error, TI, pts)), "itae": _num(mt.itae_exact(fn.error, TI, pts)),
             "settling_time": _num(mt.settling_time(t, e, fraction=mset["settling_fraction"])[0]),
             "approach_time": _num(_approach(t, e, mset["settling_fraction"], mset["approach_fraction"])[0]),
             "peak_torque": None, "final_error": _num(abs(e[-1, 0])), "chattering": None, "sigma0": None,
             "max_sigma": None, "final_sigma": None}
    extras = {"peak_f": _num(np.max(np.abs(fn.value(t))))}
    if case.tf is not None and case.tf <= T:
        extras["e_after_tf"] = _num(_ode_error_after(fn, case.tf, T))
    return CaseOutcome(case.label, case.law, case.forcing, case.tf, case.tn, None, "ok", (joint,), extras, None)


def run_scenario(scenario: Scenario, T: float | None = None, workers: int | None = None,
                 progress: Callable[[int], None] | None = None) -> ScenarioOutcome:
    """Run every case of ``scenario`` and check its claims (no files written).

    Parameters
    ----------
    scenario : Scenario
    T : float, optional
        Shorter horizon [s] for every case (e.g. to keep tests fast); IAE and ITAE then cover
        [0, min(metrics.T, T)]. Claims may fail on a horizon shorter than the scenario's.
    workers : int, optional
        Threads for :func:`tvsmc.simulate_batch` (default: all cores).
    progress : callable, optional
        Called with 1 after each case.

    Raises
    ------
    TypeError
        If ``scenario`` is not a :class:`~tvsmc.experiment_config.Scenario` (a built-in's name
        is loaded with :func:`tvsmc.scenarios.load`).
    """
    _check_scenario("run_scenario", "scenario", scenario)
    if T is not None and (isinstance(T, bool) or not isinstance(T, (int, float)) or not T > 0 or not math.isfinite(T)):
        raise ValueError(f"run_scenario: T = {T!r} is invalid: must be a finite number > 0 [s] (or None)")
    if scenario.kind == "ideal":
        cases = []
        for c in scenario.cases:
            cases.append(_ideal_outcome(c, T))
            if progress is not None:
                progress(1)
    else:
        exps = []
        for c in scenario.cases:
            ex = c.experiment
            if T is not None and T < ex.config.T:
                ex = replace(ex, config=replace(ex.config, T=float(T)))
            exps.append(ex)
        hor = min(c.settings["metrics"]["T"] for c in scenario.cases)
        hor = min(hor, *(ex.config.T for ex in exps))
        brs = simulate_batch(exps, workers=workers, keep="trajectories", record_every=1, T=hor, progress=progress)
        cases = [_closed_loop_outcome(c, br, T or math.inf) for c, br in zip(scenario.cases, brs)]
    cases = tuple(cases)
    return ScenarioOutcome(scenario, cases, check_claims(scenario, cases))


# --------------------------------------------------------------------------- output
def _figure(outcome: ScenarioOutcome):
    from . import plotting

    scn = outcome.scenario
    pl = scn.cases[0].settings["plot"]
    if scn.kind == "ideal":
        T = min(c.settings["ideal"]["T"] for c in scn.cases)
        fig, _ = plotting.plot_ideal([c.ideal for c in scn.cases], [c.label for c in scn.cases], T=T, zoom=pl["zoom"],
                                     title=figure_title(scn))
        return fig
    ok = [(c, sc) for c, sc in zip(outcome.cases, scn.cases) if c.result is not None and len(c.result.t) > 1]
    k = scn.cases[0].settings["simulation"]["record_every"]
    res = [c.result.decimate(k) for c, _ in ok]
    labels = [c.label for c, _ in ok]
    ref = scn.cases[0].experiment.reference
    if isinstance(ref, CircleReference):
        plant = scn.cases[0].experiment.plant
        bound = [cl.params["max"] for cl in scn.claims if cl.type == "contour_error"]
        fig, _ = plotting.plot_circle(res, labels, ref, plant.l1, plant.l2, t_torque=pl["t_torque"],
                                      t_error=pl["t_error"], title=figure_title(scn),
                                      transient=scn.cases[0].settings["metrics"]["contour_after"],
                                      threshold=min(bound) if bound else None)
    else:
        tfs = sorted({float(v) for sc in scn.cases if sc.tf is not None for v in np.atleast_1d(sc.tf)})
        own = [None if sc.tf is None else float(np.max(sc.tf)) for _, sc in ok]
        fig, _ = plotting.plot_results(res, labels, t_torque=pl["t_torque"], t_error=pl["t_error"],
                                       title=figure_title(scn), tf=tfs, nominal=_nominal(scn), case_tf=own)
    return fig


def _nominal(scn: Scenario) -> str | None:
    """The case a ``robust`` claim compares with (the controller's model), for the legend."""
    for cl in scn.claims:
        if cl.type == "robust":
            return cl.params["reference"]
    return None


def write_scenario(outcome: ScenarioOutcome, out_dir: str | Path, figures: bool = True,
                   progress: Callable[[int], None] | None = None) -> dict[str, Path]:
    """Write ``<out>/<name>/{<name>.png, <name>.pdf, metrics.csv, metrics.json}`` (atomically).

    Returns a dict kind -> path (``png``, ``pdf``, ``csv``, ``json``).
    """
    sp = scenario_paths(out_dir, outcome.name)
    paths = {"csv": sp["csv"], "json": sp["json"]}
    atomic_write_text(paths["csv"], metrics_csv(outcome))
    atomic_write_text(paths["json"], json.dumps(scenario_record(outcome, full=True), indent=2) + "\n")
    if figures:
        paths.update(_save_figures(outcome, out_dir))
        if progress is not None:
            progress(1)
    return paths


def _save_figures(outcome: ScenarioOutcome, out_dir: str | Path) -> dict[str, Path]:
    """Draw the scenario's figure and write it as ``<out>/<name>/<name>.png`` and ``.pdf`` (atomically)."""
    import matplotlib.pyplot as plt

    from .plotting import save_figures

    sp = scenario_paths(out_dir, outcome.name)
    fig = _figure(outcome)
    try:
        save_figures(fig, [sp["png"], sp["pdf"]])
    finally:
        plt.close(fig)
    return {"png": sp["png"], "pdf": sp["pdf"]}


def _figure_worker(params: dict | None = None) -> None:
    """A figure process draws with matplotlib's Agg backend (files only) and the caller's settings."""
    import matplotlib

    if params:
        matplotlib.rcParams.update(params)
    matplotlib.use("Agg")


def _run_and_write(scenarios: Sequence[Scenario], out_dir: str | Path | None, figures: bool, T: float | None,
                   workers: int | None, figure_workers: int, progress: Callable[[int], None] | None):
    """Run each scenario and write its files (:func:`write_scenario`): (outcomes, files or None).

    With two or more figures to draw and ``figure_workers``, the figures are drawn side by side on
    that many processes. Drawing is most of a warm ``reproduce``: ``tvsmc reproduce all`` spent 11
    of its 13 s on the seven figures, one after the other (``benchmarks/bench_reproduce.py``). The
    processes are new interpreters (spawned: no inherited threads or numba state) with this
    process's matplotlib settings, started before the runs so that their imports overlap them;
    each gets its outcome pickled and writes the files :func:`write_scenario` would. The tables
    are written here. A figure that fails raises here, as it would in one process (no report is
    written then).
    """
    n_proc = min(figure_workers, len(scenarios)) if figures and out_dir is not None else 1
    if n_proc < 2:
        outcomes = [run_scenario(s, T=T, workers=workers, progress=progress) for s in scenarios]
        files = None if out_dir is None else [write_scenario(o, out_dir, figures=figures, progress=progress)
                                              for o in outcomes]
        return outcomes, files
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    import matplotlib

    ctx = multiprocessing.get_context("spawn")
    # the caller's matplotlib settings (a style, rc_context) go with the processes: the same figures
    params = {k: v for k, v in matplotlib.rcParams.items() if k != "backend"}
    with ProcessPoolExecutor(max_workers=n_proc, mp_context=ctx, initializer=_figure_worker,
                             initargs=(params,)) as pool:
        for _ in range(n_proc):
            pool.submit(_figure_worker)   # a no-op: each submit starts a process, whose imports overlap the runs
        outcomes = [run_scenario(s, T=T, workers=workers, progress=progress) for s in scenarios]
        # the largest figures (the longest trajectories) first, so that the processes end together
        order = sorted(range(len(outcomes)), key=lambda i: -sum(
            0 if c.result is None else c.result.t.size for c in outcomes[i].cases))
        jobs = {pool.submit(_save_figures, outcomes[i], out_dir): i for i in order}
        files = [write_scenario(o, out_dir, figures=False) for o in outcomes]
        try:
            for job in as_completed(jobs):
                files[jobs[job]].update(job.result())
                if progress is not None:
                    progress(1)
        except BaseException:
            for job in jobs:
                job.cancel()
            raise
    return outcomes, files


def scenario_paths(out_dir: str | Path, name: str) -> dict[str, Path]:
    """``png``, ``pdf``, ``csv``, ``json``: the files :func:`write_scenario` writes for ``name``."""
    d = Path(out_dir) / name
    return {"png": d / f"{name}.png", "pdf": d / f"{name}.pdf", "csv": d / "metrics.csv", "json": d / "metrics.json"}


def invalidate(out_dir: str | Path, names: Sequence[str]) -> list[Path]:
    """Before a run into ``out_dir``: delete what it will replace, and stale temporary files.

    Removes the report files (:func:`report_paths`) and, for each scenario in ``names``, its
    figure and tables (:func:`scenario_paths`), so that an interrupted run leaves no report
    or table that disagrees with the data beside it; and the temporary files of earlier runs
    that were killed (:func:`tvsmc._io.remove_stale_temporaries`). Other files are left alone.

    Returns
    -------
    list of Path
        What was deleted.
    """
    from ._io import remove_stale_temporaries

    out = Path(out_dir)
    gone = []
    for p in [*report_paths(out).values(), *(q for n in names for q in scenario_paths(out, n).values())]:
        try:
            p.unlink()
            gone.append(p)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise OSError(f"cannot replace {p}: {exc.strerror or exc}") from None
    for d in [out, *(out / n for n in names)]:
        gone += remove_stale_temporaries(d)
    return gone


def reproduce(scenarios: Sequence[Scenario], out_dir: str | Path | None, figures: bool = True,
              T: float | None = None, progress: Callable[[int], None] | None = None,
              workers: int | None = None, figure_workers: int = 1) -> list[ScenarioOutcome]:
    """Run the scenarios, then (if ``out_dir`` is given) write their files and the report.

    With ``out_dir``, :func:`invalidate` first deletes the report and the files of these
    scenarios from an earlier run. ``progress`` is called with 1 per case and per figure:
    ``sum(len(s.cases) + figures)`` in all. ``workers`` (default: one per CPU) is the number of
    threads of each scenario's batch. ``figure_workers`` > 1 draws the figures side by side on
    that many new (spawned) processes, as ``tvsmc reproduce`` does (``--figure-workers``): a
    script that asks for it must keep its own top-level code under ``if __name__ ==
    "__main__":``, as any spawned process pool needs.
    """
    import time

    if isinstance(scenarios, (str, Scenario)) or not isinstance(scenarios, (list, tuple)):
        raise TypeError(f"reproduce: scenarios = {scenarios!r} is invalid: must be a list of "
                        "tvsmc.experiment_config.Scenario")
    for i, s in enumerate(scenarios):
        _check_scenario("reproduce", f"scenarios[{i}]", s)
    require_int("reproduce", "figure_workers", figure_workers)
    names = [s.name for s in scenarios]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"reproduce: scenario name {dup[0]!r} given twice: each writes <out>/{dup[0]}/")
    t0 = time.perf_counter()
    if out_dir is not None:
        invalidate(out_dir, names)
    outcomes, files = _run_and_write(scenarios, out_dir, figures, T, workers, figure_workers, progress)
    if out_dir is not None:
        write_scenario_report(outcomes, out_dir, files, elapsed=time.perf_counter() - t0)
    return outcomes
