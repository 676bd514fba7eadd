"""Writing a comparison: ``metrics.csv``, ``metrics.json``, ``report.md``, the figure, the console table."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from .._io import atomic_write_text
from .comparison import Comparison
from .metrics import COMPARE_METRICS, UNITS

__all__ = ["table_rows", "markdown", "figure", "write_comparison", "summary", "record", "metrics_csv", "report_html"]


def record(c: Comparison) -> dict:
    """The ``metrics.json`` object (and what ``tvsmc compare --json`` prints)."""
    return {"name": c.name, "target_case": c.target_label, "target_settling_time": c.target,
            "tolerance": c.tolerance,
            "laws": [{"label": law.label, "law": law.law, "gain_name": law.gain_name, "gain": law.gain,
                      "settling_time": law.settling_time if math.isfinite(law.settling_time) else None,
                      "tuned": law.tuned, "evaluations": law.evaluations, "status": str(law.result.status),
                      "joints": list(law.joints)} for law in c.laws],
            "claims": list(c.claims)}


def metrics_csv(c: Comparison) -> str:
    """The ``metrics.csv`` of a comparison: a row per law and joint."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "law", "gain_name", "gain", "tuned", "joint", *(f"{k} [{UNITS[k]}]" for k in COMPARE_METRICS)])
    for law in c.laws:
        for j, jm in enumerate(law.joints):
            w.writerow([law.label, law.law, law.gain_name or "", "" if law.gain is None else repr(law.gain),
                        "" if law.tuned is None else law.tuned, j + 1,
                        *("" if jm[k] is None else repr(jm[k]) for k in COMPARE_METRICS)])
    return buf.getvalue()


_COLS = (("settling_time", "t_s [s]", "{:.4g}"), ("approach_time", "approach [s]", "{:.3g}"),
         ("iae", "IAE [rad s]", "{:.4g}"), ("itae", "ITAE [rad s^2]", "{:.4g}"),
         ("peak_torque", "peak abs(u) [N m]", "{:.4g}"), ("rms_torque", "RMS u [N m]", "{:.3g}"),
         ("energy", "int u^2 [N^2 m^2 s]", "{:.3g}"), ("total_variation", "TV(u) [N m]", "{:.3g}"),
         ("final_error", "final abs(e) [rad]", "{:.2e}"),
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


def _untunable(c: Comparison, law) -> str:
    """Why a law is not at the target settling time ("" when it is, or is the target)."""
    if law.jump is not None:
        return "no gain settles at the target"
    if law.tuned is False:
        return "not within tolerance"
    return ""


def figure(c: Comparison, t_torque: float = 0.2, t_error: float = 1.0):
    """Errors, torques (first ``t_torque`` s, with the torque limits) and sliding variables s of every
    law; a law not at the target settling time says so in the legend; (fig, axes)."""
    import matplotlib.pyplot as plt

    n = c.laws[0].result.e.shape[1]
    lim = c.scenario.cases[0].experiment.hardware.torque_limit
    fig, axes = plt.subplots(3, n, figsize=(5 * n, 8.5), constrained_layout=True, squeeze=False)
    for law in c.laws:
        r = law.result
        if r is None or len(r.t) < 2:
            continue
        why = _untunable(c, law)
        name = f"{law.label} ({why})" if why else law.label
        k = max(1, r.t.size // 4000)
        t = r.t[::k]
        for j in range(n):
            we, wu = t <= t_error, t <= t_torque
            style = {"lw": 1, "ls": "--" if why else "-"}
            axes[0, j].plot(t[we], r.e[::k, j][we], label=name, **style)
            axes[1, j].plot(t[wu], r.u[::k, j][wu], label=name, **style)
            s = r.diagnostics.get("s")
            if s is not None:
                axes[2, j].plot(t[we], s[::k, j][we], label=name, **style)
    if lim is not None:
        limits = np.broadcast_to(np.asarray(lim, dtype=float), (n,))
        for j in range(n):
            for sgn in (1, -1):
                axes[1, j].axhline(sgn * limits[j], color="r", lw=0.9, ls=":",
                                   label="torque limit" if sgn > 0 and j == 0 else None)
    for j in range(n):
        for i, lab in enumerate((f"e{j + 1} [rad]", f"u{j + 1} [N m]", f"s{j + 1} (law's unit)")):
            axes[i, j].set_ylabel(lab)
            axes[i, j].set_xlabel("t [s]")
            axes[i, j].grid(True, alpha=0.3)
        axes[2, j].set_yscale("symlog", linthresh=1e-2)
    axes[0, 0].legend(fontsize=7)
    if lim is not None:
        axes[1, 0].legend(handles=[h for h, lab in zip(*axes[1, 0].get_legend_handles_labels())
                                   if lab == "torque limit"], fontsize=7)
    fig.suptitle(f"{c.scenario.title or c.name}\nevery law tuned to the settling time t_s = {c.target:.3g} s "
                 "(dashed: a law that cannot be)")
    return fig, axes


def write_comparison(c: Comparison, out_dir, figures: bool = True) -> dict[str, Path]:
    """Write ``<out>/<name>/{metrics.csv, metrics.json, report.md, report.html, <name>.png, <name>.pdf}`` atomically."""
    d = Path(out_dir) / c.name
    paths = {"csv": d / "metrics.csv", "json": d / "metrics.json", "md": d / "report.md"}
    atomic_write_text(paths["csv"], metrics_csv(c))
    atomic_write_text(paths["json"], json.dumps(record(c), indent=2) + "\n")
    if figures:
        import matplotlib.pyplot as plt

        from ..plotting import save_figures

        fig, _ = figure(c)
        try:
            for ext in ("png", "pdf"):
                paths[ext] = d / f"{c.name}.{ext}"
            save_figures(fig, [paths["png"], paths["pdf"]])
        finally:
            plt.close(fig)
    atomic_write_text(paths["md"], markdown(c) + (f"\n![{c.name}]({c.name}.png)\n" if figures else ""))
    paths["html"] = d / "report.html"
    atomic_write_text(paths["html"], report_html(c, paths.get("png")))
    return paths


def report_html(c: Comparison, png: Path | None = None) -> str:
    """A self-contained ``report.html`` (the figure embedded), like the other commands' reports."""
    import base64
    import html

    head, rows = table_rows(c)
    h = [f"<h1>Comparison of control laws: {html.escape(c.scenario.title or c.name)}</h1>",
         f"<p>{html.escape(c.scenario.description)}</p>",
         f"<p>Target settling time (5 %, largest over the joints): {c.target:.4g} s"
         + (f" (that of {html.escape(c.target_label)})" if c.target_label else "")
         + f"; tolerance {100 * c.tolerance:g} %.</p>", "<h2>Claims (computed)</h2><ul>"]
    h += [f"<li><b class='{'pass' if cl['passed'] else 'fail'}'>{'PASS' if cl['passed'] else 'FAIL'}</b> "
          f"{html.escape(cl['claim'])}. <span class='ev'>{html.escape(cl['evidence'])}.</span></li>" for cl in c.claims]
    h.append("</ul>")
    if png is not None:
        b64 = base64.b64encode(Path(png).read_bytes()).decode("ascii")
        h.append(f"<img alt='{html.escape(c.name)}' src='data:image/png;base64,{b64}'>")
    h.append("<div class='wide'><table><tr>" + "".join(f"<th>{html.escape(x)}</th>" for x in head) + "</tr>"
             + "".join("<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in r) + "</tr>" for r in rows)
             + "</table></div>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.4}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 6px;font-size:85%}"
             "th{background:#eee}img{max-width:100%}.wide{overflow-x:auto}.pass{color:#070}.fail{color:#b00}"
             ".ev{color:#555;font-size:90%}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>tvsmc compare {html.escape(c.name)}"
            f"</title><style>{style}</style></head><body>{''.join(h)}</body></html>\n")


def summary(c: Comparison) -> dict:
    """The JSON object ``tvsmc compare --json`` prints."""
    return record(c)
