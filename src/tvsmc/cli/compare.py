"""Sub-command ``tvsmc compare CONFIG.toml``: control laws tuned to one settling time, then compared.

* ``tvsmc compare CONFIG.toml [--out DIR] [--json] [--no-figures]``: a comparison file (a
  scenario with a ``[compare]`` table, :mod:`tvsmc.compare`); start from
  ``tvsmc scenarios --write compare my.toml``;
* ``tvsmc reproduce compare``: the built-in comparison (:func:`reproduce_builtin`, used by :mod:`tvsmc.cli.reproduce`).

Writes ``DIR/<name>/{metrics.csv, metrics.json, report.md, <name>.png, <name>.pdf}`` and prints
the table and the claims (or one JSON object with ``--json``). Exit status 0 when every claim
passes, 1 when one fails, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def add_commands(sub) -> None:
    """Register ``compare`` on the sub-parser set."""
    c = sub.add_parser("compare", help="tune control laws to one settling time, then compare them",
                       description="Tune each law's main gain so that its 5 % settling time equals the target "
                                   "(within compare.tolerance), run all on the same experiment, and write the "
                                   "table (CSV, JSON, Markdown), the figure and the computed claims.")
    c.add_argument("config", metavar="CONFIG.toml", help="comparison file (a scenario with a [compare] table)")
    c.add_argument("--out", metavar="DIR", default="results", help="output folder (default: results)")
    c.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    c.add_argument("--no-figures", action="store_true", help="skip the figure")
    c.set_defaults(func=cmd_compare)


def run_compare(scn, cfg, args) -> int:
    """Tune, run and write one comparison with the options of ``compare``; the exit status."""
    from ..compare import run_comparison, summary, table_rows, write_comparison

    t0 = time.perf_counter()
    bar = None
    if not args.json:
        from tqdm import tqdm

        bar = tqdm(total=len(scn.cases), desc="tvsmc compare", unit="law", file=sys.stderr, delay=1.0, leave=False)
    try:
        comp = run_comparison(scn, cfg, progress=None if bar is None else bar.update)
    finally:
        if bar is not None:
            bar.close()
    paths = write_comparison(comp, args.out, figures=not args.no_figures)
    if args.json:
        print(json.dumps(summary(comp)))
    else:
        head, rows = table_rows(comp)
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        print(f"{comp.name}: target settling time {comp.target:.4g} s")
        print("  " + "  ".join(h.ljust(w) for h, w in zip(head, widths)))
        for r in rows:
            print("  " + "  ".join(v.ljust(w) for v, w in zip(r, widths)))
        for cl in comp.claims:
            print(f"  {'PASS' if cl['passed'] else 'FAIL'}  {cl['claim']}")
        print(f"report: {paths['md']} ({time.perf_counter() - t0:.1f} s)")
    return 0 if all(cl["passed"] for cl in comp.claims) else 1


def cmd_compare(args: argparse.Namespace) -> int:
    from ..compare import load_comparison

    scn, cfg = load_comparison(args.config)
    return run_compare(scn, cfg, args)


def reproduce_builtin(name: str, args: argparse.Namespace) -> int:
    """Run the built-in comparison ``name`` (``tvsmc reproduce compare``) with reproduce's options."""
    from .. import scenarios
    from ..compare import load_comparison

    why = scenarios.missing(name)  # e.g. compare_ur5 without the urdf extra (as reproduce does for ur5)
    if why is not None:
        raise ValueError(f"reproduce: scenario {name!r} {why}")
    scn, cfg = load_comparison(scenarios.text(name), source=f"{name}.toml")
    return run_compare(scn, cfg, args)
