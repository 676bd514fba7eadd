"""A fair comparison of control laws: each law's main gain tuned to one settling time, then one experiment.

A comparison file is a closed-loop scenario (same schema as ``tvsmc simulate``, one case per
law, ``[controller] type = ...``) with a ``[compare]`` table::

    [compare]
    target = "TVSMC"          # label of the case that sets the target settling time, or a number [s]
    tolerance = 0.01          # |t_s / target - 1| that counts as tuned
    xtol = 0.002              # tolerance of the root-finder on log(gain)
    maxiter = 30              # evaluations of the root-finder per law
    [compare.tune]            # label -> the gain to tune and its bracket
    SMC = { gain = "lam", lo = 5.0, hi = 200.0 }

**Tuning** (:func:`tune_gain`): the settling time of a run is the largest over the joints of
the 5 % settling time (:func:`tvsmc.metrics.settling_time`, into 5 % of |e(0)|); the gain g,
one scalar for every joint, is found by Brent's method (:func:`scipy.optimize.brentq`) on
log g of ``t_s(g) - target``. A run that does not settle within the horizon, or does not
finish, counts as t_s = 2 T (slower than any target). ``gain = "wn"`` is the bandwidth of
computed torque (Kp = wn^2, Kd = 2 wn) and of PD + gravity (the same, scaled by the model's
M_ii at the target); ``gain = "L"`` is super-twisting's perturbation-rate bound (k1 = 1.5 sqrt(L),
k2 = 1.1 L, Levant 2003); any other name is a field of the law's class, set on every joint.

**Metrics** per law and joint (:func:`law_metrics`): IAE, ITAE, settling time, approach time
(as :mod:`tvsmc.reproduce`), peak |u|, RMS u, control energy int u^2 dt, total variation of u
(chattering), final |e|, time at the torque limit and the reaching time of s; the pure
functions below compute the new ones from sampled signals.

**Claims** (computed): the target law's peak torque against each law's at equal settling
time, which laws reach the torque limits, which have a reaching phase (|s(0)| > 1e-6).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import metrics as mt
from ._io import atomic_write_text
from .control import ComputedTorque, Controller, PDGravity, SuperTwistingSMC
from .experiment_config import CaseSpec, Scenario, parse_scenario
from .sim import Experiment, SimulationResult, simulate

__all__ = ["control_energy", "rms", "time_at_limit", "reaching_time", "has_reaching_phase", "law_metrics",
           "with_gain", "tune_gain", "TuneResult", "LawOutcome", "Comparison", "load_comparison", "run_comparison",
           "write_comparison", "COMPARE_METRICS"]

#: Per-joint metrics of a comparison, in table order.
COMPARE_METRICS = ("iae", "itae", "settling_time", "approach_time", "peak_torque", "rms_torque", "energy",
                   "total_variation", "final_error", "time_at_limit", "reaching_time", "s0")
_UNITS = {"iae": "rad s", "itae": "rad s^2", "settling_time": "s", "approach_time": "s", "peak_torque": "N m",
          "rms_torque": "N m", "energy": "N^2 m^2 s", "total_variation": "N m", "final_error": "rad",
          "time_at_limit": "s", "reaching_time": "s", "s0": "law's unit of s"}
REACHING_S0 = 1e-6  # |s(0)| above this: the law has a reaching phase


# --------------------------------------------------------------------------- metrics (pure)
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


def has_reaching_phase(s0, atol: float = REACHING_S0) -> np.ndarray:
    """|s(0)| > atol per joint: the motion does not start on the sliding surface."""
    return np.abs(np.asarray(s0, dtype=float)) > atol


def law_metrics(res: SimulationResult, limit, T: float = 1.0, fraction: float = 0.05,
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


# --------------------------------------------------------------------------- tuning
def with_gain(ex: Experiment, gain: str, value: float) -> Experiment:
    """The experiment with its controller's ``gain`` set to ``value`` on every joint.

    ``"wn"``: computed torque's or PD + gravity's bandwidth (critically damped; see the module
    docstring); otherwise a field of the controller's class.
    """
    ctl = ex.controller
    if gain == "wn":
        if isinstance(ctl, ComputedTorque):
            new = ComputedTorque.from_bandwidth(ctl.model, value)
        elif isinstance(ctl, PDGravity):
            new = PDGravity.from_bandwidth(ctl.model, value, ex.reference.sample(np.array([ex.config.T]))[0][0])
        elif type(ctl).with_gain is not Controller.with_gain:   # a law's own bandwidth (IntegralSMC)
            new = ctl.with_gain(gain, value)
        else:
            raise ValueError(f"compare: gain = 'wn' is invalid for {type(ctl).__name__}: it is the bandwidth of "
                             "ComputedTorque and PDGravity only")
    elif gain == "L":
        if not isinstance(ctl, SuperTwistingSMC):
            raise ValueError(f"compare: gain = 'L' is invalid for {type(ctl).__name__}: it is the perturbation-rate "
                             "bound of SuperTwistingSMC only")
        new = dataclasses.replace(ctl, k1=1.5 * math.sqrt(value), k2=1.1 * value)
    else:
        names = {f.name for f in dataclasses.fields(ctl) if f.init and f.name != "model"}
        if gain not in names and type(ctl).with_gain is not Controller.with_gain:
            # a law's own derived gain (e.g. the promised time's "speed" of the issue-16 laws)
            return dataclasses.replace(ex, controller=ctl.with_gain(gain, value))
        if gain not in names:
            raise ValueError(f"compare: gain = {gain!r} is invalid for {type(ctl).__name__}: must be one of "
                             f"{sorted(names | ({'wn'} if isinstance(ctl, (ComputedTorque, PDGravity)) else {'L'} if isinstance(ctl, SuperTwistingSMC) else set()))}")
        new = dataclasses.replace(ctl, **{gain: float(value)})
    return dataclasses.replace(ex, controller=new)


def _settling(ex: Experiment, fraction: float) -> tuple[float, SimulationResult]:
    res = simulate(ex)
    if not res.ok:
        return 2.0 * ex.config.T, res
    ts = float(np.max(mt.settling_time(res.t, res.e, fraction=fraction)))
    return (ts if math.isfinite(ts) else 2.0 * ex.config.T), res


@dataclass(frozen=True, slots=True)
class TuneResult:
    """The tuned gain, the settling time it gives, how many runs it took, whether it is within tolerance."""

    gain: float
    settling_time: float
    evaluations: int
    converged: bool
    #: (g_below, ts_below, g_above, ts_above) when t_s jumps over the target between two gains
    #: closer than the root-finder's tolerance: no gain of this law settles at the target
    jump: tuple | None = None


def tune_gain(ex: Experiment, gain: str, target: float, lo: float, hi: float, tolerance: float = 0.01,
              xtol: float = 2e-3, maxiter: int = 30, fraction: float = 0.05) -> TuneResult:
    """The gain in [lo, hi] whose run settles (largest 5 % settling time over the joints) at ``target``.

    Brent's method on log(gain) (the settling time must fall as the gain grows across the
    bracket: t_s(lo) > target > t_s(hi)); then, of all gains tried, the one closest to the target.

    Raises
    ------
    ValueError
        If the bracket does not contain the target (the message gives t_s at both ends).
    """
    from scipy.optimize import brentq

    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"compare: the bracket of {gain!r} is invalid: must satisfy 0 < lo < hi (got lo = {lo}, hi = {hi})")
    tried: dict[float, float] = {}

    def f(lg):
        g = math.exp(lg)
        ts, _ = _settling(with_gain(ex, gain, g), fraction)
        tried[g] = ts
        return ts - target

    flo, fhi = f(math.log(lo)), f(math.log(hi))
    if not (flo > 0 > fhi):
        raise ValueError(f"compare: {gain} in [{lo:g}, {hi:g}] does not bracket the target settling time {target:.4g} s: "
                         f"t_s({lo:g}) = {flo + target:.4g} s, t_s({hi:g}) = {fhi + target:.4g} s (2 T = not settled); "
                         "widen the bracket")
    try:
        brentq(f, math.log(lo), math.log(hi), xtol=xtol, maxiter=maxiter, disp=False)
    except RuntimeError:  # pragma: no cover - disp=False returns instead of raising
        pass
    g = min(tried, key=lambda k: abs(tried[k] - target))
    ts = tried[g]
    converged = abs(ts / target - 1.0) <= tolerance
    jump = None
    if not converged:
        below = max((k for k in tried if tried[k] > target), default=None)   # largest gain still too slow
        above = min((k for k in tried if tried[k] < target), default=None)   # smallest gain already too fast
        if below is not None and above is not None and below < above and math.log(above / below) <= 2.0 * xtol:
            jump = (below, tried[below], above, tried[above])
    return TuneResult(g, ts, len(tried), converged, jump)


# --------------------------------------------------------------------------- the comparison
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
    if isinstance(path_or_text, str) and "\n" in path_or_text:
        text, src = path_or_text, source or "<text>"
    else:
        src = source or str(path_or_text)
        try:
            text = Path(path_or_text).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"{src}: cannot read the file: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{src}: invalid TOML: {exc}") from None
    scn = dataclasses.replace(parse_scenario(data, src), source=src)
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


def run_comparison(scenario: Scenario, cfg: dict, progress: Callable[[int], None] | None = None) -> Comparison:
    """Tune every law of ``cfg["tune"]`` to the target settling time, run all, compute metrics and claims."""
    fraction = scenario.cases[0].settings["metrics"]["settling_fraction"]
    target_label = cfg["target"] if isinstance(cfg["target"], str) else None
    ts_by_label: dict[str, tuple] = {}
    if target_label is not None:
        ts, res = _settling(scenario.case(target_label).experiment, fraction)
        ts_by_label[target_label] = (None, None, ts, None, 1, res, None)
        target = ts
    else:
        target = float(cfg["target"])
    for case in scenario.cases:
        if case.label in ts_by_label:
            continue
        ex = case.experiment
        if case.label in cfg["tune"]:
            gain, lo, hi = cfg["tune"][case.label]
            try:
                tr = tune_gain(ex, gain, target, lo, hi, cfg["tolerance"], cfg["xtol"], cfg["maxiter"], fraction)
            except ValueError as exc:
                raise ValueError(f"compare.tune.{case.label}: {str(exc).removeprefix('compare: ')}") from None
            ex = with_gain(ex, gain, tr.gain)
            ts, res = _settling(ex, fraction)
            ts_by_label[case.label] = (gain, tr.gain, ts, abs(ts / target - 1.0) <= cfg["tolerance"], tr.evaluations, res,
                                       tr.jump)
        else:
            ts, res = _settling(ex, fraction)
            ts_by_label[case.label] = (None, None, ts, None, 1, res, None)
        if progress is not None:
            progress(1)
    laws = []
    for case in scenario.cases:
        gain, g, ts, tuned, evals, res, jump = ts_by_label[case.label]
        mset = case.settings["metrics"]
        lim = case.experiment.hardware.torque_limit
        joints = _joints(law_metrics(res, lim, mset["T"], fraction, mset["approach_fraction"])) if res.ok else ()
        laws.append(LawOutcome(case.label, _law_name(case), gain, g, ts if ts < 2 * case.experiment.config.T else math.inf,
                               tuned, evals, joints, res, jump))
    laws = tuple(laws)
    return Comparison(scenario, target_label, target, cfg["tolerance"], laws, _claims(laws, target_label, cfg["tolerance"]))


def _vals(law: LawOutcome, key: str) -> np.ndarray:
    return np.array([np.nan if j[key] is None else j[key] for j in law.joints], dtype=float)


def _g(a) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in np.atleast_1d(a)) + ")"


def _claims(laws, target_label, tol) -> tuple[dict, ...]:
    out = []
    by = {law.label: law for law in laws}
    if target_label is not None and by[target_label].joints:
        a = by[target_label]
        pa = _vals(a, "peak_torque")
        untuned = [law for law in laws if law.tuned is False or (law.tuned is not None and not law.joints)]
        # a law whose settling time jumps over the target (e.g. a steady error that sits at the
        # band) has no gain that settles there: reported as such, not as a failure of the tuner
        jumps = [law for law in untuned if law.jump is not None and law.joints]
        failed = [law for law in untuned if law not in jumps]
        out.append({"claim": f"every tuned law settles at the target within {100 * tol:g} % (where some gain can)",
                    "passed": not failed,
                    "evidence": "not within tolerance: " + (", ".join(
                        f"{law.label} ({law.gain_name} = {law.gain:.4g}: t_s = {law.settling_time:.4g} s)"
                        for law in failed) or "none") + "; no gain settles at the target: " + (", ".join(
                        f"{law.label} (t_s jumps from {law.jump[1]:.4g} s at {law.gain_name} = {law.jump[0]:.4g} to "
                        f"{law.jump[3]:.4g} s at {law.jump[2]:.4g})" for law in jumps) or "none")})
        for law in laws:
            if law.label == target_label or not law.joints or law in untuned:
                continue
            pb = _vals(law, "peak_torque")
            same = law.tuned is not False and abs(law.settling_time / a.settling_time - 1.0) <= tol
            out.append({"claim": f"{target_label} needs less peak torque than {law.label} at equal settling time",
                        "passed": bool(same and np.all(pa < pb)),
                        "evidence": f"settling time {a.settling_time:.4g} s vs {law.settling_time:.4g} s; peak |u| "
                                    f"{_g(pa)} vs {_g(pb)} N m (ratio {_g(pa / pb)})"})
        at = [law.label for law in laws if law.joints and np.any(_vals(law, "time_at_limit") > 0)]
        out.append({"claim": f"{target_label} stays within the torque limits", "passed": target_label not in at,
                    "evidence": "laws that reach the limits: " + (", ".join(
                        f"{lab} {_g(_vals(by[lab], 'time_at_limit'))} s" for lab in at) or "none")})
        reach = [law.label for law in laws if law.joints and np.any(has_reaching_phase(_vals(law, "s0")))]
        none = [law.label for law in laws if law.joints and np.all(np.isfinite(_vals(law, "s0")))
                and not np.any(has_reaching_phase(_vals(law, "s0")))]
        out.append({"claim": f"{target_label} has no reaching phase (|s(0)| <= {REACHING_S0:g})",
                    "passed": target_label in none,
                    "evidence": f"reaching phase: {', '.join(reach) or 'none'}; none: {', '.join(none) or 'none'}; "
                                "no sliding variable: " + (", ".join(law.label for law in laws if law.joints and
                                                                     np.all(np.isnan(_vals(law, 's0')))) or "none")})
    return tuple(out)


# --------------------------------------------------------------------------- output
def _record(c: Comparison) -> dict:
    return {"name": c.name, "target_case": c.target_label, "target_settling_time": c.target,
            "tolerance": c.tolerance,
            "laws": [{"label": law.label, "law": law.law, "gain_name": law.gain_name, "gain": law.gain,
                      "settling_time": law.settling_time if math.isfinite(law.settling_time) else None,
                      "tuned": law.tuned, "evaluations": law.evaluations, "status": str(law.result.status),
                      "joints": list(law.joints)} for law in c.laws],
            "claims": list(c.claims)}


def _csv(c: Comparison) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "law", "gain_name", "gain", "tuned", "joint", *COMPARE_METRICS])
    for law in c.laws:
        for j, jm in enumerate(law.joints):
            w.writerow([law.label, law.law, law.gain_name or "", "" if law.gain is None else repr(law.gain),
                        "" if law.tuned is None else law.tuned, j + 1,
                        *("" if jm[k] is None else repr(jm[k]) for k in COMPARE_METRICS)])
    return buf.getvalue()


_COLS = (("settling_time", "t_s [s]", "{:.4g}"), ("approach_time", "approach [s]", "{:.3g}"),
         ("iae", "IAE", "{:.4g}"), ("itae", "ITAE", "{:.4g}"), ("peak_torque", "peak abs(u) [N m]", "{:.4g}"),
         ("rms_torque", "RMS u [N m]", "{:.3g}"), ("energy", "int u^2", "{:.3g}"),
         ("total_variation", "TV(u) [N m]", "{:.3g}"), ("final_error", "final abs(e)", "{:.2e}"),
         ("time_at_limit", "at limit [s]", "{:.3g}"), ("reaching_time", "reaching [s]", "{:.3g}"))


def table_rows(c: Comparison) -> tuple[list[str], list[list[str]]]:
    """The comparison table: header and one row per law and joint (strings)."""
    head = ["case", "gain", "joint"] + [h for _, h, _ in _COLS]
    rows = []
    for law in c.laws:
        g = "target" if law.label == c.target_label else ("-" if law.gain is None else f"{law.gain_name} = {law.gain:.4g}"
                                                          + ("" if law.tuned else " (not within tolerance)"))
        if not law.joints:
            rows.append([law.label, g, "-", str(law.result.status)] + ["-"] * (len(_COLS) - 1))
        for j, jm in enumerate(law.joints):
            rows.append([law.label, g, str(j + 1)] + ["-" if jm[k] is None else f.format(jm[k]) for k, _, f in _COLS])
    return head, rows


def markdown(c: Comparison) -> str:
    """The table and the claims as Markdown."""
    head, rows = table_rows(c)
    md = [f"# Comparison of control laws: {c.scenario.title or c.name}", "",
          c.scenario.description.replace("\n", " "), "",
          f"Target settling time (5 %, largest over the joints): {c.target:.4g} s"
          + (f" (that of {c.target_label})" if c.target_label else "") + f"; tolerance {100 * c.tolerance:g} %.", "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    md += ["| " + " | ".join(r) + " |" for r in rows]
    md += ["", "## Claims (computed)", ""]
    md += [f"- **{'PASS' if cl['passed'] else 'FAIL'}** {cl['claim']}. {cl['evidence']}." for cl in c.claims]
    md += ["", "Metrics: IAE, ITAE over [0, metrics.T]; t_s into 5 % of abs(e(0)); approach = t_s(5 %) - t_s(20 %); "
           "peak, RMS, int u^2 dt and total variation of the applied torque; time at limit of the command; "
           "reaching time: first entry of abs(s) into 5 % of abs(s(0)) (0: no reaching phase).", ""]
    return "\n".join(md)


def figure(c: Comparison, t_torque: float = 0.2, t_error: float = 1.0):
    """Errors, torques (first ``t_torque`` s) and sliding variables s of every law; (fig, axes)."""
    import matplotlib.pyplot as plt

    n = c.laws[0].result.e.shape[1]
    fig, axes = plt.subplots(3, n, figsize=(5 * n, 8.5), constrained_layout=True, squeeze=False)
    for law in c.laws:
        r = law.result
        k = max(1, r.t.size // 4000)
        t = r.t[::k]
        for j in range(n):
            we, wu = t <= t_error, t <= t_torque
            axes[0, j].plot(t[we], r.e[::k, j][we], label=law.label, lw=1)
            axes[1, j].plot(t[wu], r.u[::k, j][wu], label=law.label, lw=1)
            s = r.diagnostics.get("s")
            if s is not None:
                axes[2, j].plot(t[we], s[::k, j][we], label=law.label, lw=1)
    for j in range(n):
        for i, lab in enumerate((f"e{j + 1} [rad]", f"u{j + 1} [N m]", f"s{j + 1} (law's unit)")):
            axes[i, j].set_ylabel(lab)
            axes[i, j].set_xlabel("t [s]")
            axes[i, j].grid(True, alpha=0.3)
        axes[2, j].set_yscale("symlog", linthresh=1e-2)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{c.scenario.title or c.name}: laws tuned to t_s = {c.target:.3g} s")
    return fig, axes


def write_comparison(c: Comparison, out_dir, figures: bool = True) -> dict[str, Path]:
    """Write ``<out>/<name>/{metrics.csv, metrics.json, report.md, <name>.png, <name>.pdf}`` atomically."""
    d = Path(out_dir) / c.name
    paths = {"csv": d / "metrics.csv", "json": d / "metrics.json", "md": d / "report.md"}
    atomic_write_text(paths["csv"], _csv(c))
    atomic_write_text(paths["json"], json.dumps(_record(c), indent=2) + "\n")
    if figures:
        import matplotlib.pyplot as plt

        from .plotting import save_figure

        fig, _ = figure(c)
        try:
            for ext in ("png", "pdf"):
                paths[ext] = d / f"{c.name}.{ext}"
                save_figure(fig, paths[ext])
        finally:
            plt.close(fig)
    atomic_write_text(paths["md"], markdown(c) + (f"\n![{c.name}]({c.name}.png)\n" if figures else ""))
    return paths


def summary(c: Comparison) -> dict:
    """The JSON object ``tvsmc compare --json`` prints."""
    return _record(c)
