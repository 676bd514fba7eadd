"""A scenario run's tables and report: parameters read from a scenario, records, CSV, ``report.md`` / ``.html``.

The output side of :mod:`tvsmc.reproduce` (``tvsmc reproduce`` and ``tvsmc simulate``; a
sweep's report is :mod:`tvsmc.sweep.sweep_report`): :func:`parameter_line` (the parameters that
every figure title and report heading shows, read from the configuration), the metrics records
(``metrics.json``, ``summary.json``, :func:`summary`), the CSV table with a unit in every
header, and :func:`write_scenario_report`. Every file is written atomically (:mod:`tvsmc._io`).
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import html
import io
import json
from pathlib import Path
from typing import Sequence

import numpy as np

from ._io import atomic_write_text
from .experiment_config import Scenario
from .outcomes import JOINT_METRICS, JSON_JOINT_KEYS, UNITS, CaseOutcome, ScenarioOutcome
from .sim.result import ERROR_FLOOR, RUNAWAY_GROWTH

__all__ = ["parameter_line", "figure_title", "summary", "scenario_record", "metrics_csv", "write_scenario_report",
           "report_paths"]

def _g(x) -> str:
    a = np.atleast_1d(np.asarray(x, dtype=float))
    return "(" + ", ".join(f"{v:.4g}" for v in a) + ")" if a.size > 1 else f"{a[0]:.4g}"


def _values(vals, unit: str, fmt: str = "{:.4g}") -> str | None:
    """'0.8 s' when every case shares the value, '0.6 / 0.8 / 1 s' when they differ; None if absent."""
    shown = []
    for v in vals:
        if v is None:
            continue
        if isinstance(v, str):
            shown += [v] if v not in shown else []
            continue
        a = np.atleast_1d(np.asarray(v, dtype=float))
        txt = fmt.format(a[0]) if np.all(a == a[0]) else "(" + ", ".join(fmt.format(x) for x in a) + ")"
        if txt not in shown:
            shown.append(txt)
    if not shown:
        return None
    return " / ".join(shown) + (f" {unit}" if unit else "")


def parameter_line(scenario: Scenario) -> str:
    """The scenario's main parameters, read from its configuration (shared values once, differing
    ones as ``a / b / c`` in case order), e.g. ``c = 10 1/s, tf = 0.8 s, tn = 0.4 s, payload 0.2 kg
    (model 0.2 kg), step q_d - q0 = (1, 1) rad, T = 1 s``.

    Figure titles and report headings use it, so they follow every edit of the file.
    """
    cs = scenario.cases
    parts = []

    def add(label, vals, unit, fmt="{:.4g}"):
        txt = _values(vals, unit, fmt)
        if txt is not None:
            parts.append(f"{label}{txt}")

    if scenario.kind == "ideal":
        d = [c.settings["ideal"] for c in cs]
        add("c = ", [x["c"] for x in d], "1/s")
        add("e0 = ", [x["e0"] for x in d], "rad")
        add("de0 = ", [x["de0"] for x in d], "rad/s")
        add("tf = ", [c.tf for c in cs], "s")
        add("tn = ", [c.tn for c in cs], "s")
        return ", ".join(parts)
    ctl = [c.settings["controller"] for c in cs]
    add("c = ", [x.get("c") for x in ctl], "1/s")     # keys of the law (other laws have other keys)
    add("tf = ", [c.tf for c in cs], "s")
    add("tn = ", [c.tn for c in cs], "s")
    add("phi = ", [x.get("phi") for x in ctl], "rad/s")
    pay = _values([c.payload for c in cs], "kg")
    model = _values([x.get("model_payload") for x in ctl], "kg")
    parts.append(f"payload {pay} (model {model})")
    refs = [c.settings["reference"] for c in cs]
    if all(r["type"] == "circle" for r in refs):
        add("circle r = ", [r["radius"] for r in refs], "m")
        add("omega = ", [r["omega"] for r in refs], "rad/s")
    else:
        q0 = [c.experiment.config.q0 for c in cs]
        steps = [np.asarray(c.experiment.reference.q_d, dtype=float) - a for c, a in zip(cs, q0)]
        add("step q_d - q0 = ", ["(" + ", ".join(f"{x:.3g}" for x in st) + ")" for st in steps], "rad")
    add("T = ", [c.settings["simulation"]["T"] for c in cs], "s")
    return ", ".join(parts)


def figure_title(scenario: Scenario) -> str:
    """Title (or name) on the first line, :func:`parameter_line` on the second."""
    return f"{scenario.title or scenario.name}\n{parameter_line(scenario)}"


def _case_record(c: CaseOutcome, full: bool) -> dict:
    rec = {"label": c.label, "law": c.law, "forcing": c.forcing, "tf": c.tf, "tn": c.tn, "payload": c.payload}
    keys = JOINT_METRICS if full else JSON_JOINT_KEYS
    rec["joints"] = [{k: j[k] for k in keys} for j in c.joints]
    if full:
        rec["status"] = c.status
        rec["diverging"] = c.diverging
        rec["extras"] = dict(c.extras)
    return rec


def scenario_record(o: ScenarioOutcome, full: bool) -> dict:
    """A scenario's record: ``metrics.json`` (``full``) or its entry of ``summary.json``."""
    rec = {"name": o.name}
    if full:
        rec.update(title=o.scenario.title, parameters=parameter_line(o.scenario), description=o.scenario.description,
                   kind=o.scenario.kind, source=o.scenario.source, units=dict(UNITS))
    rec["cases"] = [_case_record(c, full) for c in o.cases]
    rec["claims"] = [({"claim": c.claim, "passed": c.passed, "evidence": c.evidence, "type": c.type} if full
                      else {"claim": c.claim, "passed": c.passed}) for c in o.claims]
    return rec


def summary(outcomes: Sequence[ScenarioOutcome]) -> dict:
    """The object ``tvsmc reproduce --json`` prints (schema fixed by issue 4).

    ``{"scenarios": [{"name", "cases": [{"label", "forcing", "tf", "tn", "payload", "joints":
    [{"iae", "itae", "settling_time", "peak_torque", "final_error"}, ...]}], "claims":
    [{"claim", "passed"}]}]}``; a value that does not apply or is not finite is null.
    """
    return {"scenarios": [scenario_record(o, full=False) for o in outcomes]}


def metrics_csv(o: ScenarioOutcome) -> str:
    """The ``metrics.csv`` of one scenario: a row per case and joint, a unit in every header."""
    buf = io.StringIO()
    extras = sorted({k for c in o.cases for k in c.extras})
    w = csv.writer(buf, lineterminator="\n")
    def head(k):
        return f"{k} [{UNITS[k]}]" if k in UNITS else k

    w.writerow(["scenario", "case", "law", "forcing", *(head(k) for k in ("tf", "tn", "payload")), "status", "diverging",
                "joint", *(head(k) for k in JOINT_METRICS), *(head(k) for k in extras)])

    def cell(v):
        if v is None:
            return ""
        if isinstance(v, list):
            return ";".join(repr(x) for x in v)
        return repr(v) if isinstance(v, float) else str(v)

    for c in o.cases:
        for j, jm in enumerate(c.joints or [{}]):
            w.writerow([o.name, c.label, c.law, cell(c.forcing), cell(c.tf), cell(c.tn), cell(c.payload), c.status, c.diverging, j + 1,
                        *(cell(jm.get(k)) for k in JOINT_METRICS), *(cell(c.extras.get(k)) for k in extras)])
    return buf.getvalue()


_HEAD = ("case", "law", "forcing", "tf [s]", "tn [s]", "payload [kg]", "joint", "IAE [rad s]", "ITAE [rad s^2]",
         "t_s 5 % [s]", "approach [s]", "peak abs(u) [N m]", "final abs(e) [rad]", "chattering [N m/s]")


def _rows(o: ScenarioOutcome) -> list[list[str]]:
    def f(v, fmt="{:.4g}"):
        return "-" if v is None else fmt.format(v)

    def lst(v):
        return "-" if v is None else _g(v)

    rows = []
    for c in o.cases:
        head = [c.label, c.law, c.forcing or "-", lst(c.tf), lst(c.tn), lst(c.payload)]
        if c.status != "ok":
            rows.append(head + ["-", c.status] + ["-"] * (len(_HEAD) - 8))
        if c.diverging:
            rows.append(head + ["-", "DIVERGING: " + c.diverging] + ["-"] * (len(_HEAD) - 8))
        for j, m in enumerate(c.joints):
            rows.append(head + [str(j + 1) if o.scenario.kind != "ideal" else "e", f(m["iae"]), f(m["itae"]),
                         f(m["settling_time"]), f(m["approach_time"]), f(m["peak_torque"]), f(m["final_error"], "{:.2e}"),
                         f(m["chattering"], "{:.3g}")])
    return rows


def _extras_lines(o: ScenarioOutcome) -> list[str]:
    names = {"error_growth": (f"error growth max |e| / max(|e(0)|, {ERROR_FLOOR:g} rad)", 1.0, ""),
             "contour_max_after": ("max contour error after the transient", 1e3, "mm"),
             "contour_iae": ("contour IAE", 1e3, "mm s"), "e_after_tf": ("max |e| over [tf, T]", 1.0, "rad"),
             "peak_f": ("peak |f|", 1.0, "rad/s")}
    out = []
    for c in o.cases:
        parts = [f"{names[k][0]} = {v * names[k][1]:.4g} {names[k][2]}".rstrip() for k, v in c.extras.items()
                 if v is not None]
        if parts:
            out.append(f"{c.label}: " + ", ".join(parts))
    return out


_METRIC_NOTES = """IAE and ITAE: int |e| dt and int t |e| dt over [0, metrics.T] (1 s). t_s: last entry of |e| into 5 % of
|e(0)|. Approach: t_s(5 %) - t_s(20 %), the time the last part of the approach takes (the "less sluggish near
the target" metric). Peak |u|: applied torque. Final |e|: at the end of the run. Chattering: total variation
of u per second. Fig. 1 has one joint, the scalar ideal error of e' = -c e + f; its IAE and ITAE are exact."""


def _md_cell(text) -> str:
    return "-" if text is None else str(text).replace("|", "\\|")


_PAPER = ("Lu, Chiu and Chen, Time-varying sliding-mode control for finite-time convergence, Electrical "
          "Engineering 92 (2010) 257-268")


def _heading(outcomes: Sequence[ScenarioOutcome]) -> tuple[str, str]:
    """The report's title and its source sentence, from what was run.

    Only unmodified built-ins are "the paper's experiments"; a user's scenario is headed by its
    own title and cited by its file.
    """
    if outcomes and all(o.scenario.builtin for o in outcomes):
        return ("tvsmc: the paper's experiments in simulation",
                f"The built-in scenarios ({', '.join(o.name for o in outcomes)}) re-do the experiments of {_PAPER}.")
    if len(outcomes) == 1:
        title = f"tvsmc: {outcomes[0].scenario.title or outcomes[0].name}"
    else:
        title = "tvsmc: " + ", ".join(o.name for o in outcomes)
    srcs = "; ".join(f"{o.name} from {o.scenario.source}{' (built-in)' if o.scenario.builtin else ''}"
                     for o in outcomes)
    return title, f"Scenarios: {srcs}. Control laws after {_PAPER}."


def _other_folders(out: Path, outcomes: Sequence[ScenarioOutcome]) -> list[str]:
    """Scenario folders in ``out`` left from earlier runs (not part of this report)."""
    mine = {o.name for o in outcomes}
    try:
        return sorted(p.name for p in out.iterdir() if p.is_dir() and p.name not in mine
                      and (p / "metrics.json").exists())
    except OSError:
        return []


def write_scenario_report(outcomes: Sequence[ScenarioOutcome], out_dir: str | Path, files: Sequence[dict],
                 elapsed: float | None = None) -> dict[str, Path]:
    """Write ``report.md``, a self-contained ``report.html`` (figures embedded) and ``summary.json``.

    The heading and each section's title come from the scenarios (:func:`_heading`,
    :func:`parameter_line`); folders of other scenarios found in ``out_dir`` are named as not
    part of this report.
    """
    from ._version import __version__

    out = Path(out_dir)
    n_pass = sum(c.passed for o in outcomes for c in o.claims)
    n_all = sum(len(o.claims) for o in outcomes)
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    took = f" in {elapsed:.1f} s" if elapsed is not None else ""
    title, source = _heading(outcomes)
    wild = [f"{o.name}/{c.label}" for o in outcomes for c in o.cases if c.diverging]
    unfinished = [f"{o.name}/{c.label}" for o in outcomes for c in o.cases if c.status != "ok"]
    intro = (f"Generated by tvsmc {__version__} on {stamp}{took}. {source} "
             f"Claims: {n_pass} of {n_all} PASS (computed from the metrics).")
    warn = ([f"Diverging cases (max |e| > {RUNAWAY_GROWTH:g} x max(|e(0)|, {ERROR_FLOOR:g} rad) on a joint): "
             f"{', '.join(wild)}."] if wild else []) + ([f"Cases that did not finish: {', '.join(unfinished)}."]
                                                        if unfinished else [])
    others = _other_folders(out, outcomes)
    if others:
        warn.append(f"Not part of this report (folders from an earlier run in {out}): {', '.join(others)}.")
    md = [f"# {title}", "", intro, ""] + [f"**Warning.** {w}" for w in warn] + (["" ] if warn else [])
    md += ["## Claims", "", "| scenario | claim | result |", "|---|---|---|"]
    md += [f"| {o.name} | {_md_cell(c.claim)} | **{'PASS' if c.passed else 'FAIL'}** |" for o in outcomes for c in o.claims]
    hp = [f"<h1>{html.escape(title)}</h1><p>{html.escape(intro)}</p>"]
    hp += [f"<p class='fail'>Warning. {html.escape(w)}</p>" for w in warn]
    hp += ["<h2>Claims</h2>", "<table id='claims'><tr><th>scenario</th><th>claim</th><th>result</th></tr>"]
    hp += [f"<tr><td>{html.escape(o.name)}</td><td>{html.escape(c.claim)}</td><td class='{'pass' if c.passed else 'fail'}'>"
           f"{'PASS' if c.passed else 'FAIL'}</td></tr>" for o in outcomes for c in o.claims]
    hp.append("</table>")
    for o, f in zip(outcomes, files):
        s = o.scenario
        params = parameter_line(s)
        md += ["", f"## {s.title or s.name} (`{s.name}`)", "", f"Parameters: {params}.", "",
               s.description.replace("\n", " "), ""]
        hp.append(f"<h2>{html.escape(s.title or s.name)} (<code>{html.escape(s.name)}</code>)</h2>"
                  f"<p>Parameters: {html.escape(params)}.</p><p>{html.escape(s.description)}</p>")
        if "png" in f:
            rel = Path(f["png"]).relative_to(out).as_posix()
            md += [f"![{s.name}]({rel})", "", f"Figure: [{rel}]({rel}), [PDF]({Path(f['pdf']).relative_to(out).as_posix()})", ""]
            b64 = base64.b64encode(Path(f["png"]).read_bytes()).decode("ascii")
            hp.append(f"<img alt='{html.escape(s.name)}' src='data:image/png;base64,{b64}'>")
        rows = _rows(o)
        md += ["| " + " | ".join(_HEAD) + " |", "|" + "---|" * len(_HEAD)]
        md += ["| " + " | ".join(_md_cell(v) for v in r) + " |" for r in rows]
        hp.append("<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in _HEAD) + "</tr>"
                  + "".join("<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in r) + "</tr>" for r in rows) + "</table>")
        ex = _extras_lines(o)
        if ex:
            md += [""] + [f"- {line}" for line in ex]
            hp.append("<ul>" + "".join(f"<li>{html.escape(line)}</li>" for line in ex) + "</ul>")
        md += ["", f"Tables: [{s.name}/metrics.csv]({s.name}/metrics.csv), [{s.name}/metrics.json]({s.name}/metrics.json)", ""]
        md += [f"- **{'PASS' if c.passed else 'FAIL'}** {c.claim}. {c.evidence}." for c in o.claims]
        hp.append("<ul>" + "".join(f"<li><b class='{'pass' if c.passed else 'fail'}'>{'PASS' if c.passed else 'FAIL'}"
                                   f"</b> {html.escape(c.claim)}. <span class='ev'>{html.escape(c.evidence)}.</span></li>"
                                   for c in o.claims) + "</ul>")
    md += ["", "## Metrics", "", _METRIC_NOTES.replace("\n", " "), ""]
    hp.append(f"<h2>Metrics</h2><p>{html.escape(_METRIC_NOTES)}</p>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.4}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;font-size:90%}"
             "th{background:#eee}img{max-width:100%}.pass{color:#070;font-weight:bold}.fail{color:#b00;font-weight:bold}"
             ".ev{color:#555;font-size:90%}")
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>tvsmc report</title>"
            f"<style>{style}</style></head><body>{''.join(hp)}</body></html>\n")
    paths = report_paths(out)
    atomic_write_text(paths["summary"], json.dumps(summary(outcomes), indent=2) + "\n")
    atomic_write_text(paths["md"], "\n".join(md) + "\n")
    atomic_write_text(paths["html"], page)
    return paths


def report_paths(out_dir: str | Path) -> dict[str, Path]:
    """``md``, ``html``, ``summary``: the report files of an output folder."""
    out = Path(out_dir)
    return {"md": out / "report.md", "html": out / "report.html", "summary": out / "summary.json"}
