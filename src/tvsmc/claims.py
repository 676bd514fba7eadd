"""Claims: PASS or FAIL computed from the metrics, never written (scenarios and comparisons).

* :func:`check_claims`: the ``[[claims]]`` of a scenario (their schema: ``CLAIM_SCHEMA`` of
  :mod:`tvsmc.config_schema`) against the case outcomes of :func:`tvsmc.reproduce.run_scenario`;
* :func:`comparison_claims`: the claims that :func:`tvsmc.compare.run_comparison` computes for
  laws tuned to one settling time (peak torque at equal settling time, torque limits, reaching
  phase).

Evidence strings give the numbers that decided each verdict.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .experiment_config import Scenario
from .outcomes import CaseOutcome, ClaimOutcome

__all__ = ["check_claims", "comparison_claims", "has_reaching_phase", "REACHING_S0"]

#: |s(0)| above this: the law has a reaching phase (it does not start on its sliding surface).
REACHING_S0 = 1e-6


def _g(x) -> str:
    """``0.1234`` for one value, ``(0.1234, 5.678)`` for several (4 significant digits)."""
    a = np.atleast_1d(np.asarray(x, dtype=float))
    return "(" + ", ".join(f"{v:.4g}" for v in a) + ")" if a.size > 1 else f"{a[0]:.4g}"


def has_reaching_phase(s0, atol: float = REACHING_S0) -> np.ndarray:
    """|s(0)| > atol per joint: the motion does not start on the sliding surface."""
    return np.abs(np.asarray(s0, dtype=float)) > atol


# --------------------------------------------------------------------------- a scenario's [[claims]]
def _per_joint(case, key: str) -> np.ndarray:
    """A metric of a case (or of a comparison's law) per joint, NaN where it is None."""
    return np.array([np.nan if j[key] is None else j[key] for j in case.joints], dtype=float)


def _phi(scenario: Scenario, label: str, n: int) -> np.ndarray:
    """The boundary-layer thickness phi of a case, per joint [rad/s]."""
    return np.broadcast_to(np.asarray(scenario.case(label).settings["controller"]["phi"], dtype=float), (n,))


def _claim(spec, by: dict[str, CaseOutcome], scenario: Scenario) -> tuple[bool, str]:
    p = spec.params
    labels = p.get("cases") or [p[k] for k in ("case", "baseline", "reference") if k in p]
    labels = list(dict.fromkeys(labels + [p[k] for k in ("case", "baseline", "reference") if k in p]))
    broken = [f"{lab}: {by[lab].status}" for lab in labels if by[lab].status != "ok"]
    if broken:
        return False, "run did not finish: " + "; ".join(broken)
    wild = [f"{lab}: {by[lab].diverging}" for lab in labels if by[lab].diverging]
    if wild:
        return False, "diverging: " + "; ".join(wild)
    t = spec.type
    if t == "no_reaching_phase":
        parts, ok = [], True
        for lab in p["cases"]:
            phi = _phi(scenario, lab, len(by[lab].joints))
            s0, sm, se = (_per_joint(by[lab], k) for k in ("sigma0", "max_sigma", "final_sigma"))
            ratio, end = sm / phi, se / phi
            ok &= bool(np.all(s0 <= p["sigma0_max"]) and np.all(ratio <= p["sigma_phi_max"]))
            rising = " (at its largest at the end: still rising)" if np.any((se >= sm) & (sm > 0)) else ""
            parts.append(f"{lab}: |sigma(0)| = {_g(s0)} rad/s, max |sigma| / phi = {_g(ratio)}, "
                         f"at the end {_g(end)}{rising}")
        return ok, "; ".join(parts)
    if t in ("less_peak_torque", "less_sluggish"):
        a, b = by[p["case"]], by[p["baseline"]]
        if t == "less_sluggish":
            ta, tb = _per_joint(a, "approach_time"), _per_joint(b, "approach_time")
            return bool(np.all(ta < tb)), f"approach time {_g(ta)} s vs {_g(tb)} s"
        sa, sb = _per_joint(a, "settling_time"), _per_joint(b, "settling_time")
        pa, pb = _per_joint(a, "peak_torque"), _per_joint(b, "peak_torque")
        same = bool(np.all(np.abs(sa - sb) <= p["settling_tolerance"] * sb))
        less = bool(np.all(pa <= p["peak_ratio"] * pb))
        return same and less, (f"settling time {_g(sa)} s vs {_g(sb)} s; peak |u| {_g(pa)} vs {_g(pb)} N m "
                               f"(ratio {_g(pa / pb)})")
    if t == "robust":
        ref = _per_joint(by[p["reference"]], p["metric"])
        rel = np.array([np.abs(_per_joint(by[lab], p["metric"]) - ref) / np.abs(ref) for lab in p["cases"]])
        worst = float(np.max(rel))
        vals = "; ".join(f"{lab}: {_g(_per_joint(by[lab], p['metric']))}" for lab in p["cases"])
        return worst < p["tolerance"], f"{p['metric']} {vals}; largest relative change {100 * worst:.2f} %"
    if t == "monotone":
        v = np.array([_per_joint(by[lab], p["metric"]) for lab in p["cases"]])
        d = np.diff(v, axis=0)
        ok = bool(np.all(np.isfinite(v)) and np.all(d > 0 if p["order"] == "increasing" else d < 0))
        return ok, f"{p['metric']}: " + "; ".join(f"{lab}: {_g(row)}" for lab, row in zip(p["cases"], v))
    if t == "finite_time":
        vals = [by[lab].extras.get("e_after_tf") for lab in p["cases"]]
        ok = all(v is not None and v <= p["tol"] for v in vals)
        return ok, "max |e| over [tf, T]: " + "; ".join(
            f"{lab}: {'n/a' if v is None else f'{v:.3g}'}" for lab, v in zip(p["cases"], vals))
    if t == "contour_error":
        vals = [by[lab].extras.get("contour_max_after") for lab in p["cases"]]
        ok = all(v is not None and v < p["max"] for v in vals)
        return ok, "max contour error after the transient: " + "; ".join(
            f"{lab}: {'n/a' if v is None else f'{v * 1e3:.3g} mm'}" for lab, v in zip(p["cases"], vals))
    raise AssertionError(t)  # pragma: no cover


def check_claims(scenario: Scenario, cases: Sequence[CaseOutcome]) -> tuple[ClaimOutcome, ...]:
    """PASS or FAIL of each of the scenario's claims, computed from the case metrics."""
    by = {c.label: c for c in cases}
    out = []
    for spec in scenario.claims:
        with np.errstate(invalid="ignore", divide="ignore"):
            passed, evidence = _claim(spec, by, scenario)
        out.append(ClaimOutcome(spec.text, bool(passed), evidence, spec.type))
    return tuple(out)


# --------------------------------------------------------------------------- a comparison's claims
def _gv(a) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in np.atleast_1d(a)) + ")"


def comparison_claims(laws: Sequence, target_label: str | None, tol: float) -> tuple[dict, ...]:
    """The computed claims of a comparison: ``{"claim", "passed", "evidence"}`` each.

    ``laws`` are :class:`tvsmc.compare.LawOutcome`; none when the target is a number (no law
    to hold the claims against) or the target law did not finish.
    """
    out = []
    by = {law.label: law for law in laws}
    if target_label is not None and by[target_label].joints:
        a = by[target_label]
        pa = _per_joint(a, "peak_torque")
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
            pb = _per_joint(law, "peak_torque")
            same = law.tuned is not False and abs(law.settling_time / a.settling_time - 1.0) <= tol
            out.append({"claim": f"{target_label} needs less peak torque than {law.label} at equal settling time",
                        "passed": bool(same and np.all(pa < pb)),
                        "evidence": f"settling time {a.settling_time:.4g} s vs {law.settling_time:.4g} s; peak |u| "
                                    f"{_gv(pa)} vs {_gv(pb)} N m (ratio {_gv(pa / pb)})"})
        at = [law.label for law in laws if law.joints and np.any(_per_joint(law, "time_at_limit") > 0)]
        out.append({"claim": f"{target_label} stays within the torque limits", "passed": target_label not in at,
                    "evidence": "laws that reach the limits: " + (", ".join(
                        f"{lab} {_gv(_per_joint(by[lab], 'time_at_limit'))} s" for lab in at) or "none")})
        reach = [law.label for law in laws if law.joints and np.any(has_reaching_phase(_per_joint(law, "s0")))]
        none = [law.label for law in laws if law.joints and np.all(np.isfinite(_per_joint(law, "s0")))
                and not np.any(has_reaching_phase(_per_joint(law, "s0")))]
        out.append({"claim": f"{target_label} has no reaching phase (|s(0)| <= {REACHING_S0:g})",
                    "passed": target_label in none,
                    "evidence": f"reaching phase: {', '.join(reach) or 'none'}; none: {', '.join(none) or 'none'}; "
                                "no sliding variable: " + (", ".join(law.label for law in laws if law.joints and
                                                                     np.all(np.isnan(_per_joint(law, 's0')))) or "none")})
    return tuple(out)
