"""Sub-command ``tvsmc reproduce [NAME ...|all] [--out DIR] [--json] [--no-figures]``: the built-ins.

The paper's experiments (built-in scenarios), their figures, metrics tables, claims and report;
the built-in comparisons (``compare``, ``compare_ur5``) run as ``tvsmc compare`` does. Output
and exit status as ``tvsmc simulate`` (:mod:`tvsmc.cli.simulate`).
"""

from __future__ import annotations

import sys

from .compare import reproduce_builtin
from .chattering import run_study
from .promise import reproduce_builtin as reproduce_promise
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


def warm_first(names: list[str], args) -> None:
    """Compile the loops of the built-ins ``names`` ahead, on ``--warm-workers`` processes.

    A first run compiles one loop per combination of component types, which holds the GIL; on
    several processes the combinations compile side by side (:func:`tvsmc.warm.warm`, without the
    laws' Python step). Nothing happens when the cache is warm for these sources (the warm-up's
    stamp), with one worker, or for names the warm-up does not know.
    A failed warm-up is reported on stderr and the runs compile as they go.
    """
    from .. import warm as wm
    from .common import warm_workers

    workers = warm_workers("reproduce", args)
    known = set(wm._builtins())
    names = [n for n in names if n in known]
    if workers == 1 or not names:
        return
    say = (lambda line: None) if args.json else (lambda line: print(f"tvsmc: compiled {line}", file=sys.stderr))
    try:
        out = wm.warm(names, workers=workers, step=False, progress=say)
    except Exception as exc:  # the runs below compile what is missing, and report their own errors
        print(f"tvsmc: the warm-up failed ({type(exc).__name__}: {exc}); compiling as the runs go", file=sys.stderr)
        return
    if not out["already_warm"] and not args.json:
        print(f"tvsmc: compiled {out['combinations']} combinations on {min(workers, out['combinations'])} processes "
              f"in {out['seconds']:.1f} s (once for these sources)", file=sys.stderr)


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
                             f"{', '.join(known + list(scenarios.RUNNERS) + list(scenarios.COMPARISONS) + list(scenarios.PROMISES))} (or 'all')")
        why = scenarios.missing(n)
        if why is not None:
            raise ValueError(f"reproduce: scenario {n!r} {why}")
    return list(dict.fromkeys(requested))


def cmd_reproduce(args) -> int:
    from .. import scenarios
    from .simulate import out_dir

    from .common import figure_workers

    out_dir(args)  # --out and --figure-workers checked before anything runs
    figure_workers("reproduce", args)
    special = set(scenarios.COMPARISONS) | set(scenarios.PROMISES) | set(scenarios.RUNNERS)
    comparisons = list(dict.fromkeys(n for n in args.names if n in scenarios.COMPARISONS))  # tvsmc reproduce compare
    promises = list(dict.fromkeys(n for n in args.names if n in scenarios.PROMISES))  # ... compare_promise
    studies = list(dict.fromkeys(n for n in args.names if n in scenarios.RUNNERS))  # ... chattering
    rest = [n for n in args.names if n not in special]
    every = not args.names or args.names == ["all"]
    if every:
        studies = list(scenarios.RUNNERS)   # 'all' includes the studies with their own runner
    named = comparisons or promises or studies
    todo = names(rest) if rest or every or not named else []  # every name checked before anything runs
    parts = [(None, lambda: run_scenarios([scenarios.load(n) for n in todo], args))] if todo or every or not named \
        else []
    warm_first([*todo, *comparisons, *promises, *studies], args)
    parts += [("comparisons", lambda n=n: reproduce_builtin(n, args)) for n in comparisons]
    parts += [("promises", lambda n=n: reproduce_promise(n, args)) for n in promises]
    parts += [("studies", lambda n=n: run_study(n, args)) for n in studies]
    if not args.json or len(parts) == 1:
        return max(run() for _, run in parts)
    # --json: one JSON object on stdout, the scenarios' {"scenarios": [...]} with the other
    # built-ins' objects under "comparisons", "promises" and "studies"
    import contextlib
    import io
    import json

    merged: dict = {"scenarios": []}
    codes = []
    for key, run in parts:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            codes.append(run())
        obj = json.loads(buf.getvalue())
        if key is None:
            merged["scenarios"] = obj["scenarios"]
        else:
            merged.setdefault(key, []).append(obj)
    print(json.dumps(merged))
    return max(codes)
