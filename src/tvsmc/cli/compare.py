"""Sub-command ``tvsmc compare CONFIG.toml``: control laws tuned to one settling time, then compared.

* ``tvsmc compare CONFIG.toml [--out DIR] [--json] [--no-figures]``: a comparison file (a
  scenario with a ``[compare]`` table, :mod:`tvsmc.compare`), or a built-in comparison's name;
  start from ``tvsmc scenarios --write compare my.toml``. The two other comparisons run here too:
  a ``[promise]`` file (laws at one promised time, :mod:`tvsmc.promise`; built-in
  ``compare_promise``) and a ``[chattering]`` file (switching x velocity source,
  :mod:`tvsmc.chattering`; built-in ``chattering``);
* ``tvsmc reproduce compare``: the built-in comparison (:func:`reproduce_builtin`, used by
  :mod:`tvsmc.cli.reproduce`).

Writes ``DIR/<name>/{metrics.csv, metrics.json, report.md, report.html, <name>.png, <name>.pdf}``
(``DIR`` = ``results`` unless ``--out``; nothing under ``--json`` without ``--out``) and prints
the table and the claims (or one JSON object with ``--json``). Exit status 0 when every claim
passes, 1 when one fails, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import time

from .common import (DEFAULT_OUT, add_warm_option, comparison_source, config_source, progress_bar, use_file_backend,
                     warm_cases, warm_workers)


def add_commands(sub) -> None:
    """Register ``compare`` on the sub-parser set."""
    c = sub.add_parser("compare", help="tune control laws to one settling time, then compare them",
                       description="Tune each law's main gain so that its 5 % settling time equals the target "
                                   "(within compare.tolerance), run all on the same experiment, and write the "
                                   "table (CSV, JSON, Markdown, HTML), the figure and the computed claims.")
    c.add_argument("config", metavar="CONFIG.toml", help="comparison file (a scenario with a [compare], [promise] "
                                                         "or [chattering] table), or a built-in comparison's name")
    c.add_argument("--out", metavar="DIR", default=None,
                   help=f"output folder (default: {DEFAULT_OUT}; with --json: none, nothing is written)")
    c.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    c.add_argument("--no-figures", action="store_true", help="skip the figure")
    add_warm_option(c)
    c.set_defaults(func=cmd_compare)


def run_compare(scn, cfg, args) -> int:
    """Tune, run and write one comparison with the options of ``compare``; the exit status."""
    from ..compare import run_comparison, summary, table_rows, write_comparison
    from .simulate import out_dir

    out = out_dir(args)  # checked before any law is tuned
    t0 = time.perf_counter()
    warm_cases(args.command, [scn], args)
    bar = progress_bar(args, "tvsmc compare", "law", len(scn.cases))
    try:
        comp = run_comparison(scn, cfg, progress=None if bar is None else bar.update)
    finally:
        if bar is not None:
            bar.close()
    paths = None
    if out is not None:
        figures = not args.no_figures
        if figures:
            use_file_backend()
        paths = write_comparison(comp, out, figures=figures)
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
        where = "no files written" if paths is None else f"report: {paths.get('html', paths['md'])}"
        print(f"{where} ({time.perf_counter() - t0:.1f} s)")
    return 0 if all(cl["passed"] for cl in comp.claims) else 1


def load_builtin_or_file(command: str, config: str):
    """(scenario, [compare] table) of a comparison file or a built-in comparison's name."""
    from .. import scenarios
    from ..compare import load_comparison

    where, builtin = config_source(command, config)
    if builtin:
        if scenarios.kind(config) != "comparison":
            raise ValueError(f"{command}: {config!r} is a built-in {scenarios.kind(config)}, not a comparison: run it "
                             f"with tvsmc {scenarios.command(config)} {config}; built-in comparisons: "
                             f"{', '.join(scenarios.COMPARISONS)}")
        why = scenarios.missing(config)  # e.g. compare_ur5 without the urdf extra
        if why is not None:
            raise ValueError(f"{command}: scenario {config!r} {why}")
        return load_comparison(scenarios.text(config), source=f"{config}.toml")
    return load_comparison(where)


def cmd_compare(args: argparse.Namespace) -> int:
    from .simulate import out_dir

    out_dir(args)  # --out and --warm-workers checked before the file is read
    warm_workers("compare", args)
    table, src, source = comparison_source("compare", args.config)
    if table == "promise":
        from .promise import run_file
        return run_file(src, source, args)
    if table == "chattering":
        from .chattering import run_file
        return run_file(src, source, args)
    scn, cfg = load_builtin_or_file("compare", args.config)
    return run_compare(scn, cfg, args)


def reproduce_builtin(name: str, args: argparse.Namespace) -> int:
    """Run the built-in comparison ``name`` (``tvsmc reproduce compare``) with reproduce's options."""
    scn, cfg = load_builtin_or_file("reproduce", name)
    return run_compare(scn, cfg, args)
