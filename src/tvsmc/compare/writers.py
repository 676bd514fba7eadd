"""Writing a comparison: ``metrics.csv``, ``metrics.json``, ``report.md``, the figure, the console table."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from .._io import atomic_write_text
from .comparison import Comparison
from .metrics import COMPARE_METRICS

__all__ = ["table_rows", "markdown", "figure", "write_comparison", "summary", "record", "metrics_csv"]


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
    atomic_write_text(paths["csv"], metrics_csv(c))
    atomic_write_text(paths["json"], json.dumps(record(c), indent=2) + "\n")
    if figures:
        import matplotlib.pyplot as plt

        from ..plotting import save_figure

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
    return record(c)
