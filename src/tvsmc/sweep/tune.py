"""``tvsmc tune``: an Optuna search for the best design over a declared space.

A tuning study is a scenario plus::

    [tune]
    trials = 40                  # complete trials per study (a resumed study runs the rest)
    seed = 0
    sampler = "tpe"              # tpe | nsga2 (default: tpe for one objective, nsga2 for several)
    case = "TVSMC"               # the scenario case to tune (default: the first)
    objectives = [{ key = "controller.tf" }]          # minimise a design key, or a metric:
    #   { metric = "iae", over = "max", joint = 1, direction = "minimize" }
    constraints = [{ metric = "limit_ratio", max = 1.0 }, { metric = "time_at_limit", max = 0.0 }]

    [[tune.space]]               # the search space: a float range (log = true for log-uniform) ...
    key = "controller.tf"
    lo = 0.3
    hi = 1.2
    # ... or values = [...] (categorical)

    [tune.robust]                # what every trial is judged over: a [sweep]-style table
    params = [{ key = "plant.payload", values = [0.0, 0.25, 0.5] }]

    [[tune.variants]]            # optional: one study per variant, with some keys fixed
    label = "tn = tf/2"
    set = { "controller.tn_ratio" = 0.5 }

A metric objective or constraint is reduced over joints (the worst, or ``joint``) and then
over the robust runs (``over = "max"``, the worst case, by default; or ``"mean"``). A run that
does not finish makes the trial infeasible. Constraints are passed to the sampler
(``Trial.set_constraint``: feasible when every ``value - max <= 0``). Trials are stored in
``DIR/study.db`` (Optuna's SQLite storage, one study per variant named by the definition
hash), so an interrupted study resumes; a trial left running by a kill is marked failed.
"""

from __future__ import annotations

import copy
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._io import atomic_write_text
from ..experiment_config import parse_scenario
from .plan import definition_hash, make_plan
from .runner import run_one
from .spec import (MetricBound, apply_overrides, base_document, get_in, has_in, merge_settings, parse_bound, set_in,
                   split_key)
from .toml_out import dumps

__all__ = ["TuneSpec", "parse_tune", "run_tune"]


@dataclass(frozen=True, slots=True)
class Objective:
    key: str | None
    metric: str | None
    joint: int | None
    over: str
    direction: str

    @property
    def name(self) -> str:
        return self.key or (f"{self.over} {self.metric}" + (f"_{self.joint}" if self.joint else ""))


@dataclass(frozen=True, slots=True)
class Dim:
    key: str
    lo: float | None = None
    hi: float | None = None
    log: bool = False
    values: tuple = ()


@dataclass(frozen=True, slots=True)
class TuneSpec:
    trials: int
    seed: int
    sampler: str
    case: str | None
    objectives: tuple[Objective, ...]
    constraints: tuple[MetricBound, ...]
    space: tuple[Dim, ...]
    robust: dict
    variants: tuple[tuple[str, dict], ...]


def _known(path, table, allowed):
    for k in table:
        if k not in allowed:
            raise ValueError(f"{path}.{k} is not a known key; allowed here: {', '.join(allowed)}")


def _objective(path: str, raw, space_keys: set) -> Objective:
    if not isinstance(raw, dict):
        raise ValueError(f"{path} = {raw!r} is invalid: must be a table {{metric = ...}} or {{key = ...}}")
    _known(path, raw, ("key", "metric", "joint", "over", "direction"))
    direction = raw.get("direction", "minimize")
    if direction not in ("minimize", "maximize"):
        raise ValueError(f"{path}.direction = {direction!r} is invalid: must be 'minimize' or 'maximize'")
    if "key" in raw:
        if raw["key"] not in space_keys:
            raise ValueError(f"{path}.key = {raw['key']!r} is invalid: must be a key of tune.space: "
                             f"{', '.join(sorted(space_keys))}")
        return Objective(raw["key"], None, None, "max", direction)
    b = parse_bound(path, {k: v for k, v in raw.items() if k in ("metric", "joint")}, False)
    over = raw.get("over", "max")
    if over not in ("max", "mean"):
        raise ValueError(f"{path}.over = {over!r} is invalid: must be 'max' (worst case) or 'mean'")
    return Objective(None, b.metric, b.joint, over, direction)


def _dim(path: str, raw) -> Dim:
    if not isinstance(raw, dict):
        raise ValueError(f"{path} = {raw!r} is invalid: must be a table with key and lo, hi or values")
    _known(path, raw, ("key", "lo", "hi", "log", "values"))
    split_key(f"{path}.key", raw.get("key"))
    if "values" in raw:
        if not isinstance(raw["values"], list) or not raw["values"]:
            raise ValueError(f"{path}.values = {raw['values']!r} is an empty set: must list at least one value")
        return Dim(raw["key"], values=tuple(raw["values"]))
    lo, hi = raw.get("lo"), raw.get("hi")
    for n, v in (("lo", lo), ("hi", hi)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{path}.{n} = {v!r} is invalid: must be a finite number")
    if not lo < hi:
        raise ValueError(f"{path}.lo = {lo!r}, hi = {hi!r} is an empty range: must satisfy lo < hi")
    log = raw.get("log", False)
    if log and lo <= 0:
        raise ValueError(f"{path}.lo = {lo!r} is invalid: must be > 0 with log = true")
    return Dim(raw["key"], float(lo), float(hi), bool(log))


def parse_tune(table, path: str = "tune", settings: dict | None = None) -> TuneSpec:
    """Validate a ``[tune]`` table (named errors, as :func:`tvsmc.sweep.parse_sweep`).

    ``settings`` (a parsed case's, :attr:`tvsmc.experiment_config.CaseSpec.settings`): every
    ``tune.space`` key must name one of its keys (checked before the objectives that refer to them).
    """
    if not isinstance(table, dict):
        raise ValueError(f"{path} = {table!r} is invalid: must be a table ([tune])")
    _known(path, table, ("trials", "seed", "sampler", "case", "objectives", "constraints", "space", "robust", "variants"))
    trials, seed = table.get("trials", 40), table.get("seed", 0)
    for n, v, lo in (("trials", trials, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"{path}.{n} = {v!r} is invalid: must be an integer >= {lo}")
    raw_space = table.get("space")
    if not isinstance(raw_space, list) or not raw_space:
        raise ValueError(f"{path}.space = {raw_space!r} is invalid: must be a non-empty array of tables ([[tune.space]])")
    space = tuple(_dim(f"{path}.space[{i}]", d) for i, d in enumerate(raw_space))
    keys = {d.key for d in space}
    if len(keys) != len(space):
        raise ValueError(f"{path}.space: each key may appear once")
    if settings is not None:
        for i, d in enumerate(space):
            sec, name, _ = split_key(f"{path}.space[{i}].key", d.key)
            if not isinstance(settings.get(sec), dict) or not has_in(settings[sec], name):
                known = sorted(settings[sec]) if isinstance(settings.get(sec), dict) else sorted(settings)
                raise ValueError(f"{path}.space[{i}].key = {d.key!r} is not a key of the scenario; "
                                 f"{'keys of [' + sec + ']' if isinstance(settings.get(sec), dict) else 'sections'}: "
                                 f"{', '.join(known)}")
    raw_obj = table.get("objectives")
    if not isinstance(raw_obj, list) or not raw_obj:
        raise ValueError(f"{path}.objectives = {raw_obj!r} is invalid: must be a non-empty array of tables")
    objectives = tuple(_objective(f"{path}.objectives[{i}]", o, keys) for i, o in enumerate(raw_obj))
    raw_con = table.get("constraints", [])
    if not isinstance(raw_con, list):
        raise ValueError(f"{path}.constraints = {raw_con!r} is invalid: must be an array of tables")
    constraints = tuple(parse_bound(f"{path}.constraints[{i}]", c, True) for i, c in enumerate(raw_con))
    sampler = table.get("sampler", "tpe" if len(objectives) == 1 else "nsga2")
    if sampler not in ("tpe", "nsga2"):
        raise ValueError(f"{path}.sampler = {sampler!r} is invalid: must be 'tpe' or 'nsga2'")
    case = table.get("case")
    if case is not None and not isinstance(case, str):
        raise ValueError(f"{path}.case = {case!r} is invalid: must be a case label")
    robust = table.get("robust", {})
    if not isinstance(robust, dict):
        raise ValueError(f"{path}.robust = {robust!r} is invalid: must be a table like [sweep]")
    variants = []
    for i, v in enumerate(table.get("variants", [{"label": "all", "set": {}}])):
        p = f"{path}.variants[{i}]"
        if not isinstance(v, dict) or not isinstance(v.get("label"), str) or not isinstance(v.get("set", {}), dict):
            raise ValueError(f"{p} = {v!r} is invalid: must be a table with a label and an optional set = {{key = value}}")
        _known(p, v, ("label", "set"))
        for k in v.get("set", {}):
            split_key(f"{p}.set key", k)
        variants.append((v["label"], dict(v.get("set", {}))))
    return TuneSpec(trials, seed, sampler, case, objectives, constraints, space, robust, tuple(variants))


# --------------------------------------------------------------------------- evaluation
def _reduce(mets: list[dict], metric: str, joint: int | None, over: str) -> float:
    vals = []
    for m in mets:
        if not m:
            return math.nan  # a run that did not finish
        v = np.asarray(m[metric], dtype=float)
        vals.append(float(v[joint - 1]) if joint else float(np.max(v)))
    return float(np.max(vals) if over == "max" else np.mean(vals))


def _robust_points(doc: dict, source: str, spec: TuneSpec, case: str) -> list[dict]:
    if not spec.robust:
        return [{}]
    plan = make_plan({**doc, "sweep": {**spec.robust, "cases": [case]}}, f"{source} (tune.robust)")
    return [r.applied for r in plan.runs]


def _label(point: dict) -> str:
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in point.items()) or "nominal"


def _evaluate(doc, source, case, n, design: dict, points: list[dict], workers: int):
    from concurrent.futures import ThreadPoolExecutor

    def one(p):
        status, mets, _ = run_one(doc, source, case, {**design, **p}, n)
        return status, mets

    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, points))


def run_tune(doc: dict, source: str, out, workers: int | None = None, trials: int | None = None,
             compare=None, progress=None) -> dict:
    """Run (or resume) the study of ``doc["tune"]`` into ``out``; see the module docstring.

    Returns
    -------
    dict
        ``{"studies": [{"label", "best": {"params", "values", ...}, "best_toml", "confirmed"}], "lines": [...]}``.
    """
    import os

    try:
        import optuna
    except ImportError:
        raise ValueError("tune: needs optuna: pip install 'tvsmc[sweep]'") from None
    if "tune" not in doc:
        raise ValueError(f"{source}: no [tune] table: add one (see docs/sweep.md)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"tune: workers = {workers!r} is invalid: must be an integer >= 1 (or None: all cores)")
    base = base_document(doc)
    scn = parse_scenario(base, source)
    try:
        spec = parse_tune(doc["tune"], settings=scn.cases[0].settings)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    if trials is not None:
        if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
            raise ValueError(f"tune: --trials = {trials!r} is invalid: must be an integer >= 1")
        spec = TuneSpec(trials, *[getattr(spec, f) for f in TuneSpec.__slots__[1:]])
    workers = workers or os.cpu_count() or 1
    case = spec.case or scn.cases[0].label
    if case not in [c.label for c in scn.cases]:
        raise ValueError(f"{source}: tune.case = {case!r} is invalid: must name a case: {', '.join(c.label for c in scn.cases)}")
    cs = scn.case(case)
    n = cs.experiment.plant.n
    points = _robust_points(base, source, spec, case)
    # check the space's ends and the variants' values against the schema before writing anything
    for d in spec.space:
        for v in (d.values or (d.lo, d.hi)):
            _check(base, source, case, {d.key: v}, cs.settings, n, f"tune.space {d.key}")
    for label, st in spec.variants:
        _check(base, source, case, st, cs.settings, n, f"tune.variants {label!r}")
    sweep_answer = _sweep_answer(compare) if compare is not None else None  # a bad --compare stops before the study
    defn = definition_hash(doc)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"tune: --out {out} cannot be made: {exc.strerror or exc}") from None
    storage = f"sqlite:///{(out / 'study.db').resolve()}"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    results = []
    import logging

    quiet = _NoInterruptTraceback()  # on the handlers: the record is logged by a child logger of "optuna"
    handlers = logging.getLogger("optuna").handlers + logging.getLogger().handlers
    for h in handlers:
        h.addFilter(quiet)
    try:
        for label, fixed in spec.variants:
            results.append(_study(optuna, spec, base, source, case, n, cs.settings, points, label, fixed, storage,
                                  defn, out, workers, progress))
    finally:
        for h in handlers:
            h.removeFilter(quiet)
    lines = _lines(results, spec, sweep_answer)
    report = _write_tune_report(out, results, spec, lines, sweep_answer)
    return {"out": str(out), "definition": defn, "studies": results, "compare": sweep_answer, "lines": lines,
            "report": report}


def _check(base, source, case, ovr, settings, n, what):
    d = apply_overrides(base, ovr, settings, n)
    d["cases"] = [c for c in d["cases"] if c.get("label") == case]
    try:
        parse_scenario(d, source)
    except ValueError as exc:
        raise ValueError(f"tune: {what}: {exc}") from None


def _study(optuna, spec, base, source, case, n, settings, points, label, fixed, storage, defn, out, workers, progress):
    from optuna.trial import TrialState

    dims = [d for d in spec.space if d.key not in fixed]
    name = f"{base.get('name', 'tune')}-{label}-{defn[:12]}"

    directions = [o.direction for o in spec.objectives]
    study = optuna.create_study(study_name=name, storage=storage, load_if_exists=True, directions=directions)
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        study._storage.set_trial_state_values(t._trial_id, TrialState.FAIL)  # left by a killed run
    done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    seed = spec.seed + len(study.trials)  # a resumed study does not repeat its first draws
    if spec.sampler == "tpe":
        sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(10, max(2, spec.trials // 4)),
                                             multivariate=True)
    else:
        sampler = optuna.samplers.NSGAIISampler(seed=seed, population_size=max(4, min(20, spec.trials // 4)))
    study.sampler = sampler

    def objective(trial):
        design = dict(fixed)
        for d in dims:
            design[d.key] = (trial.suggest_categorical(d.key, list(d.values)) if d.values
                             else trial.suggest_float(d.key, d.lo, d.hi, log=d.log))
        merged = merge_settings(settings, design, n)  # indexed keys (K[1]) -> whole values
        design = {k: get_in(merged[split_key(k, k)[0]], split_key(k, k)[1]) for k in design}
        design = {f"{split_key(k, k)[0]}.{split_key(k, k)[1]}": v for k, v in design.items()}
        res = _evaluate(base, source, case, n, design, points, workers)
        mets = [m for _, m in res]
        vals = []
        for o in spec.objectives:
            v = float(design[o.key]) if o.key else _reduce(mets, o.metric, o.joint, o.over)
            vals.append(v if math.isfinite(v) else 1e9)
        cons = [(_reduce(mets, c.metric, c.joint, "max") - c.max) for c in spec.constraints]
        cons = [c if math.isfinite(c) else 1e9 for c in cons] or [0.0 if all(s == "ok" for s, _ in res) else 1.0]
        if any(s != "ok" for s, _ in res):
            cons = [max(c, 1.0) for c in cons]
        for i, c in enumerate(cons):  # feasible when every value <= 0 (read by TPE and NSGA-II)
            trial.set_constraint(f"c{i}", float(c))
        trial.set_user_attr("constraints", cons)
        trial.set_user_attr("feasible", all(c <= 0 for c in cons))
        trial.set_user_attr("design", design)
        for m in ("iae", "limit_ratio", "peak_command", "time_at_limit", "peak_torque"):
            trial.set_user_attr(f"worst_{m}", _reduce(mets, m, None, "max"))
        trial.set_user_attr("runs", [{"point": p, "status": s, **{k: [float(x) for x in v] for k, v in m.items()}}
                                     for p, (s, m) in zip(points, res)])
        if progress is not None:
            progress(1)
        return vals[0] if len(vals) == 1 else vals

    if spec.trials > done:
        study.optimize(objective, n_trials=spec.trials - done)
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    feas = [t for t in complete if t.user_attrs.get("feasible")]
    front = _front(feas, directions)
    best = min(front, key=lambda t: t.values[0] if directions[0] == "minimize" else -t.values[0]) if front else None
    entry = {"label": label, "study": name, "fixed": fixed, "trials": len(complete), "feasible": len(feas),
             "objectives": [o.name for o in spec.objectives],
             "front": [{"number": t.number, "values": t.values, "design": t.user_attrs["design"]} for t in front]}
    safe = re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_") or "study"
    _write_trials(out / f"trials-{safe}.csv", complete, spec)
    entry["pareto_png"] = str(_pareto(out / f"pareto-{safe}.png", complete, front, label,
                                      [o.name for o in spec.objectives]))
    if best is not None:
        entry["best"] = {"number": best.number, "values": best.values, "design": best.user_attrs["design"],
                         "worst_iae": best.user_attrs["worst_iae"], "worst_limit_ratio": best.user_attrs["worst_limit_ratio"],
                         "runs": best.user_attrs["runs"]}
        path = out / f"best-{safe}.toml"
        entry["best_toml"] = str(_write_best(path, base, case, best.user_attrs["design"], points, label, spec))
        entry["confirmed"] = _confirm(path, spec, best.user_attrs["runs"])
    else:
        entry["best"] = None
    return entry


def _front(trials, directions):
    def dominates(a, b):
        sa = [v if d == "minimize" else -v for v, d in zip(a.values, directions)]
        sb = [v if d == "minimize" else -v for v, d in zip(b.values, directions)]
        return all(x <= y for x, y in zip(sa, sb)) and any(x < y for x, y in zip(sa, sb))
    return [t for t in trials if not any(dominates(o, t) for o in trials if o is not t)]


def _write_best(path: Path, base: dict, case: str, design: dict, points: list[dict], label: str, spec) -> Path:
    doc = apply_overrides({k: v for k, v in base.items() if k != "cases"}, design)
    doc["name"] = (str(base.get("name", "tune")) + "-best")[:60]
    doc["title"] = f"Best design of tvsmc tune ({label}): " + _label(design)
    doc["description"] = ("Written by tvsmc tune: the best feasible design, one case per point of tune.robust. "
                          "Run it with: tvsmc simulate " + path.name)
    src = next(c for c in base["cases"] if c.get("label") == case)
    cases = []
    for p in points:
        d = copy.deepcopy(src)
        d["label"] = _label(p)
        for k, v in p.items():
            sec, name, _ = split_key(k, k)
            set_in(d.setdefault(sec, {}), name, v)
        for k, v in design.items():  # the design wins over the case's own values
            sec, name, _ = split_key(k, k)
            if has_in(d.get(sec, {}), name):
                set_in(d[sec], name, v)
        cases.append(d)
    doc["cases"] = cases
    parse_scenario(doc, str(path))  # it must be a valid scenario
    atomic_write_text(path, dumps(doc, header=f"tvsmc tune: best design ({label}); run: tvsmc simulate {path.name}"))
    return path


def _confirm(path: Path, spec, runs: list[dict]) -> dict:
    """Re-run the written scenario through the schema and the simulator: same metrics, constraints met."""
    import tomllib

    from .runner import run_one as _run

    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    scn = parse_scenario(doc, str(path))
    n = scn.cases[0].experiment.plant.n
    max_dev, ok = 0.0, True
    for c, r in zip(scn.cases, runs):
        status, mets, _ = _run(doc, str(path), c.label, {}, n)
        ok &= status == "ok"
        if status == "ok" and r["status"] == "ok":
            max_dev = max(max_dev, float(np.max(np.abs(np.asarray(mets["iae"]) - np.asarray(r["iae"])))))
            for b in spec.constraints:
                v = np.asarray(mets[b.metric], dtype=float)
                ok &= bool((v[b.joint - 1] if b.joint else v.max()) <= b.max)
    return {"ok": bool(ok and max_dev <= 1e-12), "max_iae_deviation": max_dev}


def _write_trials(path: Path, trials, spec) -> None:
    import csv
    import io

    buf = io.StringIO()
    keys = sorted({k for t in trials for k in t.user_attrs.get("design", {})})
    w = csv.writer(buf)
    w.writerow(["number", *keys, *[o.name for o in spec.objectives], "feasible", "worst_iae", "worst_limit_ratio",
                "worst_time_at_limit"])
    for t in trials:
        d = t.user_attrs.get("design", {})
        w.writerow([t.number, *[d.get(k) for k in keys], *t.values, t.user_attrs.get("feasible"),
                    t.user_attrs.get("worst_iae"), t.user_attrs.get("worst_limit_ratio"),
                    t.user_attrs.get("worst_time_at_limit")])
    atomic_write_text(path, buf.getvalue())


def _pareto(path: Path, trials, front, label: str, objectives=()) -> Path:
    """Left: the first objective (what the study minimises, e.g. ``controller.tf``) against the worst
    limit ratio of every trial, the chosen designs marked; right: worst IAE against the same."""
    from matplotlib.figure import Figure

    from ..plotting import save_figure

    fig = Figure(figsize=(11, 4.2))
    ax0, ax = fig.subplots(1, 2)
    name = objectives[0] if objectives else "objective"
    for feas, col, lab in ((False, "0.6", "infeasible"), (True, "C0", "feasible")):
        pts = [(t.user_attrs["worst_limit_ratio"], t.values[0]) for t in trials
               if bool(t.user_attrs.get("feasible")) == feas and t.values
               and math.isfinite(t.user_attrs.get("worst_limit_ratio", math.nan))]
        if pts:
            x, y = zip(*pts)
            ax0.scatter(x, y, s=12, c=col, label=lab)
    if front:
        ax0.scatter([t.user_attrs["worst_limit_ratio"] for t in front], [t.values[0] for t in front], s=40,
                    facecolors="none", edgecolors="C3", label="best (objective front)")
    ax0.axvline(1.0, color="k", ls="--", lw=1, label="limit")
    ax0.set_xlabel("worst peak |u_cmd| / torque limit")
    ax0.set_ylabel(f"objective: {name}")
    ax0.set_title(f"tvsmc tune {label}: what the study minimises", fontsize=9)
    ax0.grid(alpha=0.3)
    ax0.legend(fontsize=7)
    for feas, col, lab in ((False, "0.6", "infeasible"), (True, "C0", "feasible")):
        pts = [(t.user_attrs["worst_limit_ratio"], t.user_attrs["worst_iae"]) for t in trials
               if bool(t.user_attrs.get("feasible")) == feas and math.isfinite(t.user_attrs.get("worst_iae", math.nan))]
        if pts:
            x, y = zip(*pts)
            ax.scatter(x, y, s=12, c=col, label=lab)
    fp = sorted((t.user_attrs["worst_limit_ratio"], t.user_attrs["worst_iae"]) for t in trials
                if t.user_attrs.get("feasible") and math.isfinite(t.user_attrs.get("worst_iae", math.nan)))
    nd, best = [], math.inf  # non-dominated in (peak torque / limit, IAE)
    for x, y in fp:
        if y < best:
            nd.append((x, y))
            best = y
    if nd:
        ax.plot(*zip(*nd), "C3-", marker="o", ms=4, label="Pareto front (feasible)")
    ax.axvline(1.0, color="k", ls="--", lw=1)
    ax.set_xlabel("worst peak |u_cmd| / torque limit (over joints and robust runs)")
    ax.set_ylabel("worst IAE [rad s]")
    ax.set_title(f"tvsmc tune {label}: IAE against the torque demand", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return path


class _NoInterruptTraceback:
    """A logging filter: Optuna's "Trial N failed ... KeyboardInterrupt" record (with its
    traceback) and its "failed with value None" echo are dropped; Ctrl-C then ends the command
    with one line, ``tvsmc: interrupted``."""

    def filter(self, record) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        msg = record.getMessage()
        # the exception that failed a trial ends the command itself (one line); its echo goes
        return not isinstance(exc, KeyboardInterrupt) and "KeyboardInterrupt" not in msg \
            and "failed with value None" not in msg


def _sweep_answer(sweep_dir) -> dict:
    from .sweep_report import write_sweep_report

    if not isinstance(sweep_dir, (str, Path)) or not str(sweep_dir).strip():
        raise ValueError(f"tune: --compare {sweep_dir!r} is invalid: give a sweep's output folder")
    if not (Path(sweep_dir) / "sweep.json").is_file():
        raise ValueError(f"tune: --compare {sweep_dir} is not a sweep folder (no sweep.json): give the --out folder "
                         "of a tvsmc sweep")
    p = Path(sweep_dir) / "report" / "summary.json"
    if not p.exists():
        write_sweep_report(sweep_dir)
    ans = json.loads(p.read_text(encoding="utf-8")).get("answer")
    if ans is None:
        raise ValueError(f"tune: --compare {sweep_dir}: the sweep has no [sweep.question] to compare with")
    return ans


def _lines(results, spec, sweep) -> list[str]:
    lines = []
    for r in results:
        head = f"tune {r['label']}: {r['trials']} trials, {r['feasible']} feasible"
        if r["best"] is None:
            lines.append(head + "; no feasible design found")
            continue
        b = r["best"]
        design = _label({k: v for k, v in b["design"].items()})
        lines.append(f"{head}; best {design} (objectives {', '.join(f'{v:.4g}' for v in b['values'])}; worst IAE "
                     f"{b['worst_iae']:.4g}, worst limit ratio {b['worst_limit_ratio']:.4g}); wrote {r['best_toml']} "
                     f"(re-run {'confirms' if r['confirmed']['ok'] else 'DOES NOT confirm'} it)")
        if sweep is not None:
            lines.append("  " + _compare_line(r, sweep))
    return lines


def _compare_line(r, sweep) -> str:
    key = sweep["minimise"]
    fixed = r["fixed"]
    group = None
    if sweep["per"] and all(k in fixed for k in sweep["per"]):
        group = next((g for g in sweep["groups"] if all(math.isclose(float(g["per"][k]), float(fixed[k]))
                                                        for k in sweep["per"])), None)
        where = ", ".join(f"{k} = {fixed[k]}" for k in sweep["per"])
    else:
        group, where = sweep["best"], "best over " + ", ".join(sweep["per"])
    tuned = r["best"]["design"].get(key)
    if group is None or group.get("answer") is None:
        return f"sweep ({where}): no answer on its grid; tune: {key} = {tuned:.4g}"
    grid = sorted(group["grid"])
    i = grid.index(group["answer"])
    lo = grid[i - 1] if i > 0 else None
    step = grid[i] - lo if lo is not None else math.nan
    per = ", ".join(f"{k} = {v}" for k, v in group["per"].items())
    # the sweep brackets the threshold in (lo, answer]; tune's feasible optimum should lie above lo
    # and, if it converged, within one grid step of the answer
    agree = lo is not None and lo < tuned <= group["answer"] + step + 1e-9
    bracket = f"({lo:g}, {group['answer']:g}]" if lo is not None else f"<= {group['answer']:g}"
    return (f"sweep ({where}{'; ' + per if per and where.startswith('best') else ''}): smallest {key} on the grid "
            f"{group['answer']:g}, threshold in {bracket}; tune: {key} = {tuned:.4g} ({tuned - group['answer']:+.3g}): "
            + ("consistent (within one grid step)" if agree else "NOT consistent (differ by more than one grid step)"))


def _write_tune_report(out: Path, results, spec, lines, sweep) -> str:
    import base64
    import html

    h = ["<h1>tvsmc tune</h1><ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in lines) + "</ul>"]
    for r in results:
        h.append(f"<h2>{html.escape(r['label'])}</h2>")
        b64 = base64.b64encode(Path(r["pareto_png"]).read_bytes()).decode("ascii")
        h.append(f"<img alt='pareto' src='data:image/png;base64,{b64}'>")
        if r["best"]:
            b = r["best"]
            rows = [(k, f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in b["design"].items()]
            rows += [(f"objective {o}", f"{v:.6g}") for o, v in zip(r["objectives"], b["values"])]
            rows += [("worst IAE [rad s]", f"{b['worst_iae']:.4g}"),
                     ("worst peak |u_cmd| / torque limit", f"{b['worst_limit_ratio']:.4g}")]
            h.append("<h3>Best design</h3><table><tr><th>key</th><th>value</th></tr>"
                     + "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in rows)
                     + "</table>")
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>tvsmc tune</title>"
            "<style>body{font-family:sans-serif;max-width:1000px;margin:auto}img{max-width:100%}"
            "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px}</style></head><body>"
            + "".join(h) + "</body></html>\n")
    atomic_write_text(out / "report.html", page)
    atomic_write_text(out / "summary.json", json.dumps({"studies": results, "compare": sweep,
                                                        "lines": lines}, indent=1, default=str) + "\n")
    return str(out / "report.html")

