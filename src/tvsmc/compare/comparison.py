"""A comparison: the file's ``[compare]`` table, the tuned laws, their metrics and claims."""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable

from .._validation import require_int
from ..claims import comparison_claims
from ..experiment_config import CaseSpec, Scenario, parse_scenario, read_scenario_file
from ..sim import SimulationResult
from .metrics import COMPARE_METRICS, law_metrics
from .tuning import settling, tune_gain, with_gain

__all__ = ["LawOutcome", "Comparison", "load_comparison", "run_comparison"]


@dataclass(frozen=True, slots=True)
class LawOutcome:
    """One law of a comparison: its gain, settling time and metrics per joint."""

    label: str
    law: str
    gain_name: str | None
    gain: float | None
    settling_time: float
    tuned: bool | None          # None: the target law (not tuned)
    evaluations: int
    joints: tuple               # per joint: metric -> float or None
    result: SimulationResult | None
    jump: tuple | None = None   # TuneResult.jump: no gain of this law settles at the target


@dataclass(frozen=True, slots=True)
class Comparison:
    """Everything :func:`run_comparison` computed."""

    scenario: Scenario
    target_label: str | None
    target: float
    tolerance: float
    laws: tuple[LawOutcome, ...]
    claims: tuple[dict, ...]

    @property
    def name(self) -> str:
        return self.scenario.name


_COMPARE_KEYS = {"target", "tolerance", "xtol", "maxiter", "tune"}


def load_comparison(path_or_text, source: str | None = None) -> tuple[Scenario, dict]:
    """Parse a comparison file: (the scenario, the validated ``[compare]`` table).

    Raises
    ------
    ValueError
        Naming the key (``compare.tune.SMC.lo``) for a bad ``[compare]`` value, as
        :func:`tvsmc.experiment_config.load_scenario` does for the rest.
    """
    data, src, base_dir = read_scenario_file(path_or_text, source)  # the one reader: relative paths work
    scn = dataclasses.replace(parse_scenario(data, src, base_dir), source=src)
    c = data.get("compare")
    if not isinstance(c, dict):
        raise ValueError(f"{src}: compare is required: a [compare] table with target and [compare.tune]")
    for k in c:
        if k not in _COMPARE_KEYS:
            raise ValueError(f"{src}: compare.{k} is not a known key; allowed: {', '.join(sorted(_COMPARE_KEYS))}")
    labels = [cs.label for cs in scn.cases]
    target = c.get("target")
    if not ((isinstance(target, str) and target in labels)
            or (isinstance(target, (int, float)) and not isinstance(target, bool) and target > 0)):
        raise ValueError(f"{src}: compare.target = {target!r} is invalid: must be a case label ({', '.join(labels)}) "
                         "or a settling time > 0 [s]")
    out = {"target": target}
    for k, default, ok, allowed in (("tolerance", 0.01, lambda v: 0 < v < 1, "a number in (0, 1)"),
                                    ("xtol", 2e-3, lambda v: 0 < v < 1, "a number in (0, 1)"),
                                    ("maxiter", 30, lambda v: isinstance(v, int) and v >= 1, "an integer >= 1")):
        v = c.get(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not ok(v):
            raise ValueError(f"{src}: compare.{k} = {v!r} is invalid: must be {allowed}")
        out[k] = v
    tune = c.get("tune", {})
    if not isinstance(tune, dict):
        raise ValueError(f"{src}: compare.tune = {tune!r} is invalid: must be a table of case label = {{ gain, lo, hi }}")
    out["tune"] = {}
    for lab, spec in tune.items():
        p = f"compare.tune.{lab}"
        if lab not in labels:
            raise ValueError(f"{src}: {p} is invalid: {lab!r} is not a case label ({', '.join(labels)})")
        if lab == target:
            raise ValueError(f"{src}: {p} is invalid: the target case is not tuned")
        if not isinstance(spec, dict) or set(spec) != {"gain", "lo", "hi"}:
            raise ValueError(f"{src}: {p} = {spec!r} is invalid: must be a table {{ gain = name, lo = number, hi = number }}")
        if not isinstance(spec["gain"], str):
            raise ValueError(f"{src}: {p}.gain = {spec['gain']!r} is invalid: must be a gain name")
        for b in ("lo", "hi"):
            v = spec[b]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 < v < math.inf):
                raise ValueError(f"{src}: {p}.{b} = {v!r} is invalid: must be a number > 0")
        if not spec["lo"] < spec["hi"]:
            raise ValueError(f"{src}: {p}.lo = {spec['lo']!r} is invalid: must be < {p}.hi = {spec['hi']!r}")
        try:
            with_gain(scn.case(lab).experiment, spec["gain"], spec["lo"])
        except ValueError as exc:
            raise ValueError(f"{src}: {p}.gain: {exc}") from None
        out["tune"][lab] = (spec["gain"], float(spec["lo"]), float(spec["hi"]))
    return scn, out


def _joints(m: dict) -> tuple:
    def num(x):
        x = float(x)
        return x if math.isfinite(x) else None
    n = len(next(iter(m.values())))
    return tuple({k: num(m[k][j]) for k in COMPARE_METRICS} for j in range(n))


def _law_name(case: CaseSpec) -> str:
    ctl = case.settings["controller"]
    if ctl["type"] == "gsmc":
        return {"none": "gsmc (f = 0)", "exponential": "gsmc (REA)", "time_varying": "gsmc (TVSMC)"}[ctl["forcing"]]
    return ctl["type"]


def run_comparison(scenario: Scenario, cfg: dict, progress: Callable[[int], None] | None = None,
                   workers: int | None = None) -> Comparison:
    """Tune every law of ``cfg["tune"]`` to the target settling time, run all, compute metrics and claims.

    The laws are tuned side by side on ``workers`` threads (default: one per CPU; the compiled
    loop releases the GIL): each law's tuning depends on the target alone, so the outcome is the
    same, bit for bit, as one after the other (``workers=1``). An error names the first failing
    law in the file's order.
    """
    require_int("run_comparison", "workers", workers, or_none=True)
    fraction = scenario.cases[0].settings["metrics"]["settling_fraction"]
    target_label = cfg["target"] if isinstance(cfg["target"], str) else None
    ts_by_label: dict[str, tuple] = {}
    if target_label is not None:
        ts, res = settling(scenario.case(target_label).experiment, fraction)
        ts_by_label[target_label] = (None, None, ts, None, 1, res, None)
        target = ts
    else:
        target = float(cfg["target"])

    def run_case(case: CaseSpec) -> tuple:
        ex = case.experiment
        if case.label not in cfg["tune"]:
            ts, res = settling(ex, fraction)
            return None, None, ts, None, 1, res, None
        gain, lo, hi = cfg["tune"][case.label]
        try:
            tr = tune_gain(ex, gain, target, lo, hi, cfg["tolerance"], cfg["xtol"], cfg["maxiter"], fraction)
        except ValueError as exc:
            raise ValueError(f"compare.tune.{case.label}: {str(exc).removeprefix('compare: ')}") from None
        ex = with_gain(ex, gain, tr.gain)
        ts, res = settling(ex, fraction)
        return gain, tr.gain, ts, abs(ts / target - 1.0) <= cfg["tolerance"], tr.evaluations, res, tr.jump

    def job(case: CaseSpec) -> tuple:
        out = run_case(case)
        if progress is not None:
            progress(1)
        return out

    todo = [case for case in scenario.cases if case.label not in ts_by_label]
    workers = min((os.cpu_count() or 1) if workers is None else workers, max(len(todo), 1))
    if workers == 1:
        ts_by_label.update((case.label, job(case)) for case in todo)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(job, case) for case in todo]
            try:
                ts_by_label.update((case.label, f.result()) for case, f in zip(todo, futures))
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
    laws = []
    for case in scenario.cases:
        gain, g, ts, tuned, evals, res, jump = ts_by_label[case.label]
        mset = case.settings["metrics"]
        lim = case.experiment.hardware.torque_limit
        joints = _joints(law_metrics(res, lim, mset["T"], fraction, mset["approach_fraction"])) if res.ok else ()
        laws.append(LawOutcome(case.label, _law_name(case), gain, g, ts if ts < 2 * case.experiment.config.T else math.inf,
                               tuned, evals, joints, res, jump))
    laws = tuple(laws)
    return Comparison(scenario, target_label, target, cfg["tolerance"], laws, comparison_claims(laws, target_label, cfg["tolerance"]))
