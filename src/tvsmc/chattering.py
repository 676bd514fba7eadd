"""The built-in study ``chattering`` (issue 15): explicit vs implicit switching x velocity source.

The scenario (``tvsmc/scenarios/chattering.toml``) is an ordinary closed-loop scenario plus a
``[chattering]`` table of claims. :func:`run_chattering` runs every case and computes, per case
and joint (the run's record at every control period):

* ``tv_per_s``: total variation of the applied torque per second after tf,
  sum_k |u_(k+1) - u_k| / (T - tf) [N m / s] (tf: the TVSMC terminal time of the case);
* ``sigma_amp``: max |sigma| after tf [rad/s];
* ``vel_rms``: RMS of the velocity estimate's error qd_meas - qd over the run [rad/s];
* ``iae``: int_0^T_m |e| dt with T_m the scenario's ``metrics.T`` [rad s];
* ``final_error``: |e| at the end [rad].

Claims (``[[chattering.claims]]``), every joint must satisfy them:

* ``less_chattering``: tv_per_s(case) <= tv_per_s(baseline) / tv_ratio and
  iae(case) <= (1 + iae_increase) iae(baseline);
* ``velocity_error``: vel_rms(case) <= ratio * vel_rms(baseline).

A claim that fails is reported as FAIL with its numbers. :func:`write_chattering` writes
``metrics.csv``, ``claims.txt`` and the figure ``chattering.png`` (torque and sigma of joint 1
after tf, explicit vs implicit, per rate) atomically.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import atomic_write_bytes, atomic_write_text
from .experiment_config import parse_scenario, read_scenario_file
from .sim import simulate

__all__ = ["ChatteringOutcome", "load_chattering", "run_chattering", "write_chattering", "METRICS"]

#: metric key -> (column header, unit)
METRICS = {"tv_per_s": ("TV(u)/s after tf", "N m/s"), "sigma_amp": ("max|sigma| after tf", "rad/s"),
           "vel_rms": ("RMS velocity error", "rad/s"), "iae": ("IAE", "rad s"), "final_error": ("final |e|", "rad")}
_CLAIM_KEYS = {"less_chattering": {"case", "baseline", "tv_ratio", "iae_increase", "text", "type"},
               "velocity_error": {"case", "baseline", "ratio", "text", "type"}}


@dataclass(frozen=True)
class ChatteringOutcome:
    """Per-case metrics (label -> key -> ndarray (n,)), the claims (text, passed, evidence), the runs."""

    metrics: dict
    claims: tuple
    results: dict

    @property
    def passed(self) -> int:
        return sum(ok for _, ok, _ in self.claims)


def load_chattering(path_or_text, source: str | None = None):
    """(scenario, claims) from the study's file or TOML text; a bad claim names its key.

    Read by :func:`tvsmc.experiment_config.read_scenario_file`, the one reader (named errors for
    a missing file or invalid TOML; a relative ``plant.urdf`` resolves against the file's folder).
    """
    data, source, base_dir = read_scenario_file(path_or_text, source)
    table = data.pop("chattering", None)
    scn = parse_scenario(data, source, base_dir)
    labels = {c.label for c in scn.cases}
    claims = []
    for i, cl in enumerate((table or {}).get("claims", [])):
        where = f"{source}: chattering.claims[{i}]"
        ctype = cl.get("type")
        if ctype not in _CLAIM_KEYS:
            raise ValueError(f"{where}.type = {ctype!r} is invalid: must be one of "
                             + ", ".join(repr(k) for k in _CLAIM_KEYS))
        for k in cl:
            if k not in _CLAIM_KEYS[ctype]:
                raise ValueError(f"{where}.{k} is not a known key; allowed: {', '.join(sorted(_CLAIM_KEYS[ctype]))}")
        for k in ("case", "baseline"):
            if cl.get(k) not in labels:
                raise ValueError(f"{where}.{k} = {cl.get(k)!r} is invalid: must be a case label")
        for k in _CLAIM_KEYS[ctype] - {"case", "baseline", "text", "type"}:
            v = cl.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                raise ValueError(f"{where}.{k} = {v!r} is invalid: must be a number >= 0")
        claims.append(dict(cl))
    return scn, claims


def _case_metrics(case, res, T_metrics: float) -> dict:
    t, Ts = res.t, res.t[1] - res.t[0]
    tf = float(np.max(case.tf)) if case.tf is not None else 0.0
    after = t >= tf
    span = t[-1] - tf
    return {"tv_per_s": np.abs(np.diff(res.u[after], axis=0)).sum(axis=0) / span,
            "sigma_amp": np.abs(res.sigma[after]).max(axis=0),
            "vel_rms": np.sqrt(np.mean((res.qd_meas - res.qd) ** 2, axis=0)),
            "iae": np.abs(res.e[t <= T_metrics + 1e-12]).sum(axis=0) * Ts,
            "final_error": np.abs(res.e[-1])}


def _fmt(a) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in np.atleast_1d(a)) + ")"


def _check(cl: dict, m: dict) -> tuple[bool, str]:
    a, b = m[cl["case"]], m[cl["baseline"]]
    if cl["type"] == "less_chattering":
        ratio = b["tv_per_s"] / np.maximum(a["tv_per_s"], 1e-300)
        iae_rel = a["iae"] / b["iae"] - 1.0
        ok = bool(np.all(ratio >= cl["tv_ratio"]) and np.all(iae_rel <= cl["iae_increase"]))
        return ok, (f"TV(u)/s {_fmt(a['tv_per_s'])} vs {_fmt(b['tv_per_s'])} N m/s: cut {_fmt(ratio)}x "
                    f"(need >= {cl['tv_ratio']:g}x); IAE change {_fmt(100 * iae_rel)} % (allowed <= "
                    f"{100 * cl['iae_increase']:g} %)")
    ratio = a["vel_rms"] / b["vel_rms"]
    ok = bool(np.all(ratio <= cl["ratio"]))
    return ok, (f"RMS velocity error {_fmt(a['vel_rms'])} vs {_fmt(b['vel_rms'])} rad/s: ratio {_fmt(ratio)} "
                f"(need <= {cl['ratio']:g})")


def run_chattering(scn, claims, T: float | None = None) -> ChatteringOutcome:
    """Run every case of the study; metrics and computed claims (module notes).

    ``T`` overrides the simulated horizon (a shorter run for tests); it must exceed every tf.
    """
    import dataclasses

    T_metrics = float(scn.cases[0].settings["metrics"]["T"])
    metrics, results = {}, {}
    for case in scn.cases:
        ex = case.experiment
        if T is not None:
            ex = dataclasses.replace(ex, config=dataclasses.replace(ex.config, T=T))
        res = simulate(ex)
        if not res.ok:
            raise RuntimeError(f"chattering: case {case.label!r} failed: {res.message}")
        results[case.label] = res
        metrics[case.label] = _case_metrics(case, res, min(T_metrics, res.t[-1]))
    out = tuple((cl.get("text") or f"{cl['type']}: {cl['case']} vs {cl['baseline']}", *_check(cl, metrics))
                for cl in claims)
    return ChatteringOutcome(metrics, out, results)


def metrics_csv(outcome: ChatteringOutcome) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "joint", *(f"{METRICS[k][0]} [{METRICS[k][1]}]" for k in METRICS)])
    for label, m in outcome.metrics.items():
        for j in range(np.size(m["iae"])):
            w.writerow([label, j + 1, *(f"{m[k][j]:.6g}" for k in METRICS)])
    return buf.getvalue()


def claims_text(outcome: ChatteringOutcome) -> str:
    lines = [f"{'PASS' if ok else 'FAIL'}  {text}\n      {ev}" for text, ok, ev in outcome.claims]
    lines.append(f"claims: {outcome.passed} of {len(outcome.claims)} PASS")
    return "\n".join(lines) + "\n"


def _figure(outcome: ChatteringOutcome):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = sorted({lab.split("/")[0] for lab in outcome.results}, key=lambda r: -float(r.rstrip("k") or 0))
    fig, axes = plt.subplots(2, len(rates), figsize=(6 * len(rates), 6), squeeze=False, sharex=True)
    for col, rate in enumerate(rates):
        for disc, style in (("explicit", "-"), ("implicit", "-")):
            lab = f"{rate}/{disc}/tachometer"
            if lab not in outcome.results:
                continue
            r = outcome.results[lab]
            m = (r.t >= 0.8) & (r.t <= 0.9)
            axes[0, col].plot(r.t[m], r.u[m, 0], style, lw=0.8, label=f"{disc} switch")
            axes[1, col].plot(r.t[m], r.sigma[m, 0], style, lw=0.8, label=f"{disc} switch")
        axes[0, col].set_title(f"{rate}Hz loop, tachometer, joint 1, after tf")
        axes[0, col].set_ylabel("u1 [N m]")
        axes[1, col].set_ylabel("sigma1 [rad/s]")
        axes[1, col].set_xlabel("t [s]")
        axes[0, col].legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_chattering(outcome: ChatteringOutcome, out_dir, figures: bool = True) -> list[Path]:
    """Write metrics.csv, claims.txt (and chattering.png) under ``out_dir`` atomically; the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [atomic_write_text(out / "metrics.csv", metrics_csv(outcome)),
             atomic_write_text(out / "claims.txt", claims_text(outcome))]
    if figures:
        fig = _figure(outcome)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        import matplotlib.pyplot as plt

        plt.close(fig)
        paths.append(atomic_write_bytes(out / "chattering.png", buf.getvalue()))
    return paths
