"""Equal promised time (issue 16): laws whose settling time is a design parameter, set to one promise.

TVSMC's terminal time tf (Lu, Chiu and Chen 2010), the predefined-time bound Tc (Sanchez-Torres
et al. 2018), the prescribed time T (Song et al. 2017) and the fixed-time bound T_max (Polyakov
2012, computed from the gains) are each *promises* of a settling time. A promise comparison is a
scenario whose cases are such laws, plus::

    [promise]
    time = 0.8              # s: every case's promise must equal it (checked when the file is read)
    samples = 32            # Monte Carlo draws of the true payload (common to every law)
    payload = [0.1, 0.5]    # kg: uniform range of the true payload (the models keep theirs)
    seed = 0

:func:`run_promise` runs every case once (the nominal experiment) and reports, per law: the
actual 5 % settling time (largest over the joints) against the promise, peak and RMS torque,
IAE, the time the command spends at the torque limit; then it runs the Monte Carlo over the
payload through the sweep engine (:mod:`tvsmc.sweep`: :func:`~tvsmc.sweep.make_plan`,
:func:`~tvsmc.sweep.run_sweep`) and reports the fraction of runs that keep the promise (a run
keeps it when it finishes and its 5 % settling time is at most ``time``). Claims are computed
from those numbers, for TVSMC against each other law; a claim TVSMC loses is a FAIL with the
numbers. ``tvsmc reproduce compare_promise`` runs the built-in.
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import atomic_write_text
from .experiment_config import Scenario, parse_scenario, read_scenario_file

__all__ = ["load_promise", "run_promise", "promised_time", "write_promise", "PromiseOutcome"]

_KEYS = ("time", "samples", "payload", "seed", "workers")


def promised_time(ctl) -> float | None:
    """The settling time a law promises by design [s], or None for a law without one."""
    from .control import FixedTimeSMC, PredefinedTimeSMC, PrescribedTimeControl, SlidingModeController

    if isinstance(ctl, SlidingModeController):
        return float(np.max(ctl.tf)) if ctl.forcing == "time_varying" else None
    if isinstance(ctl, (FixedTimeSMC, PredefinedTimeSMC, PrescribedTimeControl)):
        return float(ctl.T_max)
    return None


def _num(path, v, ok, allowed, integer=False):
    good = not isinstance(v, bool) and isinstance(v, int if integer else (int, float))
    if not good or not (math.isfinite(v) and ok(v)):
        raise ValueError(f"{path} = {v!r} is invalid: must {allowed}")
    return int(v) if integer else float(v)


def load_promise(path_or_text, source: str | None = None) -> tuple[Scenario, dict, dict]:
    """Read a promise comparison (a file or TOML text): (scenario, the checked [promise] table,
    the document without it). Read by :func:`tvsmc.experiment_config.read_scenario_file`, the one
    reader (a relative ``plant.urdf`` resolves against the file's folder).

    Raises
    ------
    ValueError
        ``"{source}: promise.time = ... is invalid: ..."`` (or another key), or a case whose law
        has no promised time or promises another one.
    """
    doc, source, base_dir = read_scenario_file(path_or_text, source)
    raw = doc.pop("promise", None)
    if not isinstance(raw, dict):
        raise ValueError(f"{source}: promise is required: a [promise] table with time (the promised settling time)")
    unknown = sorted(set(raw) - set(_KEYS))
    if unknown:
        raise ValueError(f"{source}: promise.{unknown[0]} is not a known key; allowed: {', '.join(_KEYS)}")
    if "time" not in raw:
        raise ValueError(f"{source}: promise.time is required: the promised settling time [s]")
    try:
        cfg = {"time": _num("promise.time", raw["time"], lambda x: x > 0, "be > 0 [s]"),
               "samples": _num("promise.samples", raw.get("samples", 32), lambda x: 1 <= x <= 100_000,
                               "be an integer in [1, 100000]", integer=True),
               "seed": _num("promise.seed", raw.get("seed", 0), lambda x: x >= 0, "be an integer >= 0", integer=True),
               "workers": _num("promise.workers", raw.get("workers", 1), lambda x: x >= 1, "be an integer >= 1",
                               integer=True)}
        pay = raw.get("payload", [0.1, 0.5])
        if not (isinstance(pay, list) and len(pay) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                 for x in pay) and 0 <= pay[0] < pay[1]):
            raise ValueError(f"promise.payload = {pay!r} is invalid: must be [lo, hi] with 0 <= lo < hi [kg]")
        cfg["payload"] = (float(pay[0]), float(pay[1]))
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    scn = parse_scenario(copy.deepcopy(doc), source, base_dir)
    if scn.cases[0].experiment.config.T < cfg["time"]:
        raise ValueError(f"{source}: promise.time = {cfg['time']:g} is invalid: must be <= simulation.T = "
                         f"{scn.cases[0].experiment.config.T:g} [s]")
    for i, case in enumerate(scn.cases):
        pt = promised_time(case.experiment.controller)
        where = f"{source}: cases[{i}] ({case.label!r}).controller"
        if pt is None:
            raise ValueError(f"{where}: type = {case.settings['controller']['type']!r} is invalid here: the law has no "
                             "promised settling time (use gsmc with forcing = 'time_varying', predefined_time, "
                             "prescribed_time or fixed_time)")
        if abs(pt / cfg["time"] - 1.0) > 1e-9:
            raise ValueError(f"{where}: promises {pt:.6g} s, not promise.time = {cfg['time']:g} s: set its tf / Tc / T "
                             "(or, for fixed_time, the gains: T_max = 1/(alpha1 (1-a1)) + 1/(beta1 (b1-1)) + "
                             "1/(alpha2 (1-a2)) + 1/(beta2 (b2-1)))")
    return scn, cfg, doc


@dataclass(frozen=True, slots=True)
class LawPromise:
    """One law: its nominal run's metrics (per joint) and its Monte Carlo record."""

    label: str
    law: str
    promise: float
    settling_time: float            # largest over the joints [s] (inf: not settled)
    joints: tuple                   # per joint: metric -> float
    kept: bool
    mc_runs: int
    mc_kept: int
    mc_settling: tuple              # the Monte Carlo's settling times (largest over the joints), run order
    result: object

    @property
    def mc_fraction(self) -> float:
        return self.mc_kept / self.mc_runs if self.mc_runs else float("nan")


@dataclass(frozen=True, slots=True)
class PromiseOutcome:
    """Everything :func:`run_promise` computed."""

    scenario: Scenario
    cfg: dict
    laws: tuple
    claims: tuple
    payloads: tuple                 # the Monte Carlo's payload draws (common to every law)

    @property
    def name(self) -> str:
        return self.scenario.name


_METRICS = ("settling_time", "peak_torque", "rms_torque", "iae", "time_at_limit")


def _monte_carlo(doc: dict, cfg: dict, labels, out: Path | None):
    """Fraction of runs that keep the promise, per case, through the sweep engine."""
    from .sweep import make_plan, read_results, run_sweep
    from .sweep.engines import LocalEngine

    sdoc = copy.deepcopy(doc)
    sdoc["sweep"] = {"sampler": "random", "samples": cfg["samples"], "seed": cfg["seed"],
                     "params": [{"key": "plant.payload", "dist": "uniform", "lo": cfg["payload"][0],
                                 "hi": cfg["payload"][1]}]}
    plan = make_plan(sdoc, f"{doc.get('name', 'promise')} (Monte Carlo)")
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(tmp) / "sweep" if out is None else out
        run_sweep(plan, where, LocalEngine(cfg["workers"]), chunk=max(1, cfg["samples"]))
        table = read_results(where).to_pydict()
    n = plan.n_joints
    rows = len(table["case"])
    out_by = {lab: [] for lab in labels}
    for r in range(rows):
        ts = max((table[f"settling_time_{j + 1}"][r] for j in range(n)), key=lambda v: -math.inf if v is None else v)
        ts = math.inf if ts is None or not math.isfinite(ts) or not table["ok"][r] else float(ts)
        out_by[table["case"][r]].append(ts)
    payloads = tuple(sorted({float(p) for p in table["plant.payload"]}))
    return out_by, payloads


def run_promise(scn: Scenario, cfg: dict, doc: dict, sweep_out: Path | None = None) -> PromiseOutcome:
    """Run the nominal experiment of every case and the Monte Carlo over the payload; compute the claims."""
    from .compare import law_metrics
    from .sim import simulate

    fraction = scn.cases[0].settings["metrics"]["settling_fraction"]
    T_promise = cfg["time"]
    mc, payloads = _monte_carlo(doc, cfg, [c.label for c in scn.cases], sweep_out)
    laws = []
    for case in scn.cases:
        ex = case.experiment
        res = simulate(ex)
        mset = case.settings["metrics"]
        if res.ok:
            m = law_metrics(res, ex.hardware.torque_limit, mset["T"], fraction, mset["approach_fraction"])
            joints = tuple({k: float(m[k][j]) for k in _METRICS} for j in range(res.e.shape[1]))
            ts = max(j["settling_time"] for j in joints)
        else:
            joints, ts = (), math.inf
        ts_mc = mc[case.label]
        kept = sum(1 for v in ts_mc if v <= T_promise)
        laws.append(LawPromise(case.label, case.settings["controller"]["type"], promised_time(ex.controller), ts, joints,
                               bool(res.ok and ts <= T_promise), len(ts_mc), kept, tuple(ts_mc), res))
    laws = tuple(laws)
    return PromiseOutcome(scn, cfg, laws, _claims(laws, T_promise, cfg), payloads)


def _vals(law, key):
    return np.array([j[key] for j in law.joints], dtype=float)


def _g(a) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in np.atleast_1d(a)) + ")"


def _claims(laws, T, cfg, target: str = "TVSMC") -> tuple:
    by = {law.label: law for law in laws}
    if target not in by:
        return ()
    a = by[target]
    out = [{"claim": f"{target} keeps its promise ({T:g} s) in the nominal run", "passed": a.kept,
            "evidence": f"5 % settling time {a.settling_time:.4g} s (largest over the joints)"}]
    lo, hi = cfg["payload"]
    for law in laws:
        if law is a:
            continue
        out.append({"claim": f"{target} keeps the promise under the payload error (uniform {lo:g}-{hi:g} kg) at least "
                             f"as often as {law.label}",
                    "passed": a.mc_fraction >= law.mc_fraction,
                    "evidence": f"kept in {a.mc_kept} of {a.mc_runs} runs ({100 * a.mc_fraction:.0f} %) vs "
                                f"{law.mc_kept} of {law.mc_runs} ({100 * law.mc_fraction:.0f} %)"})
        if a.joints and law.joints:
            pa, pb = _vals(a, "peak_torque"), _vals(law, "peak_torque")
            out.append({"claim": f"{target} needs less peak torque than {law.label} at the same promise",
                        "passed": bool(np.all(pa < pb)),
                        "evidence": f"peak |u| {_g(pa)} vs {_g(pb)} N m; settling time {a.settling_time:.4g} s vs "
                                    f"{law.settling_time:.4g} s (promise {T:g} s)"})
    at = [law for law in laws if law.joints and np.any(_vals(law, "time_at_limit") > 0)]
    out.append({"claim": f"{target} stays within the torque limits at the same promise",
                "passed": a not in at and bool(a.joints),
                "evidence": "laws at the limit: " + (", ".join(f"{law.label} {_g(_vals(law, 'time_at_limit'))} s"
                                                           for law in at) or "none")})
    return tuple(out)


# --------------------------------------------------------------------------- output
def table_rows(p: PromiseOutcome) -> tuple[list[str], list[list[str]]]:
    head = ["case", "promise [s]", "t_s [s]", "kept", "joint", "peak abs(u) [N m]", "RMS u [N m]", "IAE [rad s]",
            "at limit [s]", "MC kept"]
    rows = []
    for law in p.laws:
        for j, m in enumerate(law.joints or ({k: math.nan for k in _METRICS},)):
            rows.append([law.label, f"{law.promise:.4g}", f"{law.settling_time:.4g}", "yes" if law.kept else "NO",
                         str(j + 1), f"{m['peak_torque']:.4g}", f"{m['rms_torque']:.3g}", f"{m['iae']:.4g}",
                         f"{m['time_at_limit']:.4g}", f"{law.mc_kept}/{law.mc_runs} ({100 * law.mc_fraction:.0f} %)"])
    return head, rows


def record(p: PromiseOutcome) -> dict:
    def num(x):
        return None if not math.isfinite(x) else x
    return {"name": p.name, "promise": p.cfg["time"], "payload_range": list(p.cfg["payload"]),
            "samples": p.cfg["samples"], "seed": p.cfg["seed"], "payloads": list(p.payloads),
            "laws": [{"label": law.label, "law": law.law, "promise": law.promise, "settling_time": num(law.settling_time),
                      "kept": law.kept, "joints": [{k: num(v) for k, v in j.items()} for j in law.joints],
                      "monte_carlo": {"runs": law.mc_runs, "kept": law.mc_kept, "fraction": law.mc_fraction,
                                      "settling_times": [num(v) for v in law.mc_settling]}}
                     for law in p.laws],
            "claims": list(p.claims)}


def markdown(p: PromiseOutcome) -> str:
    s = p.scenario
    head, rows = table_rows(p)
    lo, hi = p.cfg["payload"]
    md = [f"# Equal promised time: {s.title or s.name}", "", s.description.replace("\n", " "), "",
          f"Promise: {p.cfg['time']:g} s for every law; kept when the 5 % settling time (largest over the joints) is "
          f"at most the promise. Monte Carlo: {p.cfg['samples']} draws of the true payload, uniform in [{lo:g}, {hi:g}] "
          f"kg (seed {p.cfg['seed']}), the same draws for every law, through the sweep engine.", "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    md += ["| " + " | ".join(r) + " |" for r in rows]
    md += ["", "## Claims (computed)", ""]
    md += [f"- **{'PASS' if c['passed'] else 'FAIL'}** {c['claim']}. {c['evidence']}." for c in p.claims]
    return "\n".join(md) + "\n"


def figure(p: PromiseOutcome):
    """Largest |e_j| / |e_j(0)| against t with the promise, and the Monte Carlo's kept fraction; (fig, axes)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for law in p.laws:
        r = law.result
        if r is None or not r.t.size:
            continue
        k = max(1, r.t.size // 4000)
        rel = np.max(np.abs(r.e[::k]) / np.maximum(np.abs(r.e[0]), 1e-12), axis=1)
        axes[0].semilogy(r.t[::k], np.maximum(rel, 1e-6), lw=1, label=f"{law.label} (t_s {law.settling_time:.3g} s)")
    axes[0].axvline(p.cfg["time"], color="k", ls="--", lw=1, label=f"promise {p.cfg['time']:g} s")
    axes[0].axhline(0.05, color="gray", ls=":", lw=1)
    axes[0].set_xlabel("t [s]")
    axes[0].set_ylabel("max_j |e_j| / |e_j(0)|")
    axes[0].grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    labels = [law.label for law in p.laws]
    axes[1].bar(labels, [100 * law.mc_fraction for law in p.laws])
    axes[1].set_ylabel("runs that keep the promise [%]")
    axes[1].set_ylim(0, 100)
    lo, hi = p.cfg["payload"]
    axes[1].set_title(f"payload uniform {lo:g}-{hi:g} kg, {p.cfg['samples']} draws")
    fig.suptitle(f"{p.scenario.title or p.name}")
    return fig, axes


def write_promise(p: PromiseOutcome, out_dir, figures: bool = True) -> dict[str, Path]:
    """Write ``<out>/<name>/{metrics.json, report.md, <name>.png, <name>.pdf}`` atomically."""
    d = Path(out_dir) / p.name
    paths = {"json": d / "metrics.json", "md": d / "report.md"}
    atomic_write_text(paths["json"], json.dumps(record(p), indent=2) + "\n")
    if figures:
        import matplotlib.pyplot as plt

        from .plotting import save_figures

        fig, _ = figure(p)
        try:
            for ext in ("png", "pdf"):
                paths[ext] = d / f"{p.name}.{ext}"
            save_figures(fig, [paths["png"], paths["pdf"]])
        finally:
            plt.close(fig)
    atomic_write_text(paths["md"], markdown(p) + (f"\n![{p.name}]({p.name}.png)\n" if figures else ""))
    return paths
