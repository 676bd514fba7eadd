"""Sub-command ``tvsmc reproduce [NAME ...|all] [--out DIR] [--json] [--no-figures]``: the built-ins.

The paper's experiments (built-in scenarios), their figures, metrics tables, claims and report;
the built-in comparisons (``compare``, ``compare_ur5``) run as ``tvsmc compare`` does. Output
and exit status as ``tvsmc simulate`` (:mod:`tvsmc.cli.simulate`).
"""

from __future__ import annotations

import sys

from .compare import reproduce_builtin
from .simulate import add_output_options, run_scenarios


def add_commands(sub) -> None:
    """Register ``reproduce`` on the sub-parser set."""
    r = sub.add_parser("reproduce", help="re-do the paper's experiments: figures, tables, claims, report",
                       description="Run built-in scenarios (default: all) and write per scenario a figure "
                                   "(PNG, PDF) and a metrics table (CSV, JSON), plus report.md, report.html "
                                   "and summary.json. Exit status 1 if a claim fails.")
    r.add_argument("names", nargs="*", metavar="NAME", help="scenario names or 'all' (default: all)")
    add_output_options(r)
    r.set_defaults(func=cmd_reproduce)


def names(requested: list[str]) -> list[str]:
    """The built-in scenarios to run for ``requested`` (``[]`` or ``["all"]``: every runnable one)."""
    from .. import scenarios

    known = scenarios.names()
    if not requested or requested == ["all"]:
        runnable = []
        for n in known:
            why = scenarios.missing(n)
            if why is None:
                runnable.append(n)
            else:
                print(f"tvsmc: skipped {n}: it {why}", file=sys.stderr)
        return runnable
    if "all" in requested:
        raise ValueError("reproduce: give 'all' alone or a list of scenario names")
    for n in requested:
        kind = scenarios.kind(n)
        if kind in ("sweep", "tune"):
            raise ValueError(f"reproduce: {n!r} is a {'sweep' if kind == 'sweep' else 'tuning study'}, not a scenario: "
                             f"run it with tvsmc {kind} {n} --out DIR")
        if n not in known:
            raise ValueError(f"reproduce: scenario {n!r} is not a built-in; available: "
                             f"{', '.join(known + list(scenarios.COMPARISONS))} (or 'all')")
        why = scenarios.missing(n)
        if why is not None:
            raise ValueError(f"reproduce: scenario {n!r} {why}")
    return list(dict.fromkeys(requested))


def cmd_reproduce(args) -> int:
    from .. import scenarios
    from .simulate import out_dir

    out_dir(args)  # --out checked before anything runs
    comparisons = list(dict.fromkeys(n for n in args.names if n in scenarios.COMPARISONS))  # tvsmc reproduce compare
    rest = [n for n in args.names if n not in scenarios.COMPARISONS]
    todo = names(rest) if rest or not comparisons else []  # every name checked before anything runs
    codes = [reproduce_builtin(n, args) for n in comparisons]
    if todo or not comparisons:
        codes.append(run_scenarios([scenarios.load(n) for n in todo], args))
    return max(codes)
