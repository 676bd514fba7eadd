"""The report of a sweep: distributions, worst cases, failure rate, sensitivity, the answer.

:func:`write_sweep_report` reads a sweep folder and writes ``DIR/report/``:

* ``distributions.png``: a histogram of each metric per joint (finished runs);
* ``sensitivity.png``: Spearman rank correlation of each metric (per joint) with each numeric
  swept parameter (finished runs; NaN where a column is constant);
* ``question.png`` (when the sweep has a ``[sweep.question]``): the worst case of each
  constraint's metric against the minimised key, one line per ``per`` value, with the bound;
* ``summary.json`` and a self-contained ``report.html`` (figures embedded).
"""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path

import numpy as np

from .._io import atomic_write_text
from .question import answer_question, joint_columns
from .spec import parse_sweep
from .store import Store, read_results

__all__ = ["write_sweep_report", "sensitivity", "summarise"]

_SHOWN = ("iae", "itae", "settling_time", "peak_torque", "peak_command", "limit_ratio", "time_at_limit",
          "final_error", "chattering")


def sensitivity(df, params, metrics=None):
    """Spearman rank correlation, DataFrame (param x ``metric_joint``), over the finished runs."""
    import pandas as pd
    from scipy.stats import spearmanr

    ok = df[df["ok"]]
    cols = [c for m in (metrics or _SHOWN) for c in joint_columns(df, m)]
    rows = {}
    for p in params:
        if p not in ok or not np.issubdtype(ok[p].dtype, np.number):
            continue
        x = ok[p].to_numpy(dtype=float)
        rho = {}
        for c in cols:
            y = ok[c].to_numpy(dtype=float)
            m = np.isfinite(x) & np.isfinite(y)
            if m.sum() < 3 or np.ptp(x[m]) == 0 or np.ptp(y[m]) == 0:
                rho[c] = math.nan
            else:
                rho[c] = float(spearmanr(x[m], y[m]).statistic)
        rows[p] = rho
    return pd.DataFrame.from_dict(rows, orient="index", columns=cols)


def _png(fig, path: Path) -> Path:
    from ..plotting import save_figure

    save_figure(fig, path)
    return path


def _distributions(df, path: Path):
    from matplotlib.figure import Figure

    mets = [m for m in _SHOWN if joint_columns(df, m)]
    ok = df[df["ok"]]
    n = len(joint_columns(df, mets[0])) if mets else 1
    fig = Figure(figsize=(3.0 * n + 1, 1.9 * len(mets)))
    axes = fig.subplots(len(mets), n, squeeze=False)
    for i, m in enumerate(mets):
        for j, c in enumerate(joint_columns(df, m)):
            ax = axes[i][j]
            v = ok[c].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                ax.hist(v, bins=min(30, max(5, int(np.sqrt(v.size)))), color="C0", alpha=0.8)
            ax.set_title(c, fontsize=8)
            ax.set_xlabel(c + _unit(c), fontsize=7)
            ax.set_ylabel("runs", fontsize=7)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    return _png(fig, path)


def _sensitivity_fig(rho, path: Path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(max(6, 0.45 * rho.shape[1] + 2), 0.5 * rho.shape[0] + 2))
    ax = fig.subplots()
    im = ax.imshow(rho.to_numpy(dtype=float), vmin=-1, vmax=1, cmap="RdBu_r", aspect="auto")
    ax.set_xticks(range(rho.shape[1]), rho.columns, rotation=70, fontsize=7)
    ax.set_yticks(range(rho.shape[0]), rho.index, fontsize=8)
    fig.colorbar(im, ax=ax, label="Spearman rank correlation")
    fig.tight_layout()
    return _png(fig, path)


def _question_fig(df, q, ans, path: Path):
    from matplotlib.figure import Figure

    from .question import reduce_joints

    fig = Figure(figsize=(5.5 * len(q.constraints), 3.6))
    axes = fig.subplots(1, len(q.constraints), squeeze=False)[0]
    groups = [((), df)] if not q.per else list(df.groupby(list(q.per), sort=True))
    for ax, c in zip(axes, q.constraints):
        for gval, g in groups:
            v = reduce_joints(g, c.metric, c.joint)
            w = g.assign(_v=np.where(g["ok"], v, np.inf)).groupby(q.minimise)["_v"].max()
            lab = ", ".join(f"{k} = {x:g}" if isinstance(x, float) else f"{k} = {x}"
                            for k, x in zip(q.per, gval if isinstance(gval, tuple) else (gval,))) or "all"
            ax.plot(w.index, np.minimum(w.to_numpy(), 1e9), marker="o", ms=3, label=lab, clip_on=True)
        ax.axhline(c.max, color="k", ls="--", lw=1, label=f"bound {c.max:g}")
        ax.set_xlabel(q.minimise)
        ax.set_ylabel(f"worst {c.metric}{_unit(c.metric)}" + (f" (joint {c.joint})" if c.joint else " (max over joints)"))
        if c.max > 0:  # linear, cut at 3x the bound so that the crossing is readable
            ax.set_ylim(0, 3 * c.max)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _png(fig, path)


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def summarise(df, params) -> dict:
    """Failure rate, per-metric quantiles and the worst runs (with their parameters)."""
    n = len(df)
    failed = df[~df["ok"]]
    stats = {}
    for m in _SHOWN:
        for c in joint_columns(df, m):
            v = df.loc[df["ok"], c].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            stats[c] = None if not v.size else {q: float(x) for q, x in zip(
                ("min", "p05", "median", "p95", "max"), np.quantile(v, [0, 0.05, 0.5, 0.95, 1.0]))}
    worst = {}
    for m in ("iae", "limit_ratio", "peak_command", "time_at_limit", "settling_time"):
        cols = joint_columns(df, m)
        if not cols:
            continue
        s = df.assign(_w=df[cols].max(axis=1)).loc[df["ok"]].sort_values("_w", ascending=False).head(5)
        worst[m] = [{"index": int(r["index"]), "case": r["case"], **{p: _plain(r[p]) for p in params},
                     "value": float(r["_w"])} for _, r in s.iterrows()]
    statuses = {}
    for st in failed["status"]:
        statuses[str(st)] = statuses.get(str(st), 0) + 1
    return {"runs": n, "failed": int(len(failed)), "failure_rate": (len(failed) / n) if n else None,
            "failures_by_kind": statuses, "metrics": stats, "worst": worst}


def _plain(v):
    return v.item() if hasattr(v, "item") else v


def _answer_lines(ans: dict) -> list[str]:
    lines = []
    cons = " and ".join(f"{c['metric']} <= {c['max']:g}" + (f" (joint {c['joint']})" if c["joint"] else "")
                        for c in ans["constraints"])
    for g in ans["groups"]:
        per = ", ".join(f"{k} = {_fmt(v)}" for k, v in g["per"].items()) or "all runs"
        if g["answer"] is None:
            lines.append(f"{per}: no {ans['minimise']} on the grid meets {cons} for every run")
        else:
            worst = ", ".join(f"worst {k} = {v:.4g}" for k, v in g["worst"].items())
            below = "" if g["next_below"] is None else (f"; at {g['next_below']:g}: " + ", ".join(
                f"worst {k} = {v:.4g}" for k, v in g["worst_below"].items()))
            lines.append(f"{per}: smallest {ans['minimise']} = {g['answer']:g} ({worst}{below})"
                         + ("" if g["threshold"] else "; NOTE: some larger values fail"))
    if ans["best"] is not None:
        b = ans["best"]
        per = ", ".join(f"{k} = {_fmt(v)}" for k, v in b["per"].items())
        lines.append(f"best over {', '.join(ans['per']) or 'the sweep'}: {ans['minimise']} = {b['answer']:g}"
                     + (f" with {per}" if per else ""))
    return lines


def write_sweep_report(out) -> dict:
    """Write ``out/report/`` (see the module docstring); return its paths and the answer lines."""
    store = Store(out)
    man = store.manifest()
    if man is None:
        raise ValueError(f"sweep: {out} holds no sweep (no sweep.json)")
    df = read_results(out).to_pandas()
    params = man["params"]
    rdir = Path(out) / "report"
    summ = summarise(df, params)
    figs = {"distributions": _distributions(df, rdir / "distributions.png")}
    rho = sensitivity(df, params)
    if rho.shape[0] and rho.shape[1]:
        figs["sensitivity"] = _sensitivity_fig(rho, rdir / "sensitivity.png")
    spec = parse_sweep(man["document"]["sweep"])
    answer, lines = None, []
    if spec.question is not None:
        q = spec.question
        counts = {}
        from .plan import make_plan

        for r in make_plan(man["document"], man["source"]).runs:  # planned runs per design point
            k = tuple(r.overrides[p] for p in q.per) + (r.overrides[q.minimise],)
            counts[k] = counts.get(k, 0) + 1
        answer = answer_question(df, q, counts)
        lines = _answer_lines(answer)
        figs["question"] = _question_fig(df, q, answer, rdir / "question.png")
    summary = {"name": man["name"], "definition": man["definition"], **summ,
               "sensitivity": {p: {c: (None if math.isnan(v) else v) for c, v in row.items()} for p, row in rho.iterrows()},
               "answer": answer, "answer_lines": lines}
    atomic_write_text(rdir / "summary.json", json.dumps(summary, indent=1, default=_plain) + "\n")
    html_path = rdir / "report.html"
    atomic_write_text(html_path, _html(man, summ, rho, lines, figs))
    return {"html": str(html_path), "summary": str(rdir / "summary.json"), "figures": {k: str(v) for k, v in figs.items()},
            "answer": answer, "answer_lines": lines, "failure_rate": summ["failure_rate"]}


#: Unit of every metric a sweep records (axis labels and table headers).
UNITS = {"iae": "rad s", "itae": "rad s^2", "settling_time": "s", "peak_torque": "N m", "peak_command": "N m",
         "limit_ratio": "1", "time_at_limit": "s", "final_error": "rad", "chattering": "N m/s", "sigma0": "rad/s"}


def _unit(column: str) -> str:
    """``[unit]`` of a ``<metric>_<joint>`` column ("" when unknown)."""
    metric = column.rsplit("_", 1)[0] if column.rsplit("_", 1)[-1].isdigit() else column
    return f" [{UNITS[metric]}]" if metric in UNITS else ""


def _table(head, rows) -> str:
    return ("<div class='wide'><table><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in head) + "</tr>"
            + "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in r) + "</tr>" for r in rows)
            + "</table></div>")


def _html(man, summ, rho, lines, figs) -> str:
    e = html.escape
    h = [f"<h1>tvsmc sweep: {e(man['name'])}</h1>",
         f"<p>{summ['runs']} runs ({summ['failed']} did not finish, failure rate "
         f"{_fmt(summ['failure_rate'] or 0.0)}); definition <code>{e(man['definition'][:16])}</code>; swept: "
         f"{e(', '.join(man['params']))}. Rows: <code>runs/*.parquet</code>.</p>"]
    if lines:
        h.append("<h2>Design question</h2><ul>" + "".join(f"<li>{e(x)}</li>" for x in lines) + "</ul>")
    if summ["failures_by_kind"]:
        h.append("<h2>Failures</h2>" + _table(["kind", "runs"], summ["failures_by_kind"].items()))
    for name, title in (("question", "Worst case against the design key"), ("distributions", "Distributions"),
                        ("sensitivity", "Sensitivity (Spearman rank correlation)")):
        if name in figs:
            b64 = base64.b64encode(Path(figs[name]).read_bytes()).decode("ascii")
            h.append(f"<h2>{title}</h2><img alt='{name}' src='data:image/png;base64,{b64}'>")
    h.append("<h2>Metric quantiles (finished runs)</h2>")
    h.append(_table(["metric [unit]", "min", "p05", "median", "p95", "max"],
                    [[c + _unit(c)] + ([s[k] for k in ("min", "p05", "median", "p95", "max")] if s else ["-"] * 5)
                     for c, s in summ["metrics"].items()]))
    for m, rows in summ["worst"].items():
        if rows:
            keys = [k for k in rows[0] if k != "value"]
            h.append(f"<h2>Worst runs by {e(m)} (max over joints)</h2>")
            h.append(_table(keys + [m + _unit(m)], [[r[k] for k in keys] + [r["value"]] for r in rows]))
    if rho.shape[0]:
        h.append("<h2>Rank correlations</h2>")
        h.append(_table(["param"] + list(rho.columns), [[p] + list(r) for p, r in rho.iterrows()]))
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;font-size:12px}"
             "td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}.wide{overflow-x:auto;max-width:100%}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>tvsmc sweep {e(man['name'])}</title>"
            f"<style>{style}</style></head><body>{''.join(h)}</body></html>\n")


