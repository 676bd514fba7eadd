"""Sub-commands that run closed-loop simulations: ``reproduce``, ``simulate`` and ``scenarios``.

* ``tvsmc reproduce [NAME ...|all] [--out DIR] [--json]``: the paper's experiments (built-in
  scenarios), their figures, metrics tables, claims and report;
* ``tvsmc simulate CONFIG.toml [--out DIR] [--json]``: a user's own scenario, same schema and
  same outputs;
* ``tvsmc scenarios [--show NAME] [--write NAME FILE]``: list the built-ins, print one, or write
  one out as the starting point of one's own.

Where output goes: ``--out DIR`` (default ``results``) receives ``DIR/<name>/`` per scenario and
``DIR/report.{md,html}``, ``DIR/summary.json``; with ``--json`` and no ``--out`` nothing is
written (the JSON on stdout is the whole output). Before a run writes into a used folder it
deletes the report and the files of the scenarios it will re-run, so an interrupted run never
leaves a report that disagrees with the data beside it.

Exit status: 0 when every claim passes, 1 when a claim fails or a case does not finish or
diverges, 2 on bad input (one line ``tvsmc: error: ...``, printed by :func:`tvsmc.cli.main`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def add_commands(sub) -> None:
    """Register ``simulate``, ``reproduce`` and ``scenarios`` on the sub-parser set."""
    r = sub.add_parser("reproduce", help="re-do the paper's experiments: figures, tables, claims, report",
                       description="Run built-in scenarios (default: all) and write per scenario a figure "
                                   "(PNG, PDF) and a metrics table (CSV, JSON), plus report.md, report.html "
                                   "and summary.json. Exit status 1 if a claim fails.")
    r.add_argument("names", nargs="*", metavar="NAME", help="scenario names or 'all' (default: all)")
    _common(r)
    r.set_defaults(func=_cmd_reproduce)

    s = sub.add_parser("simulate", help="run your own scenario file (same schema as the built-ins)",
                       description="Run the scenario in CONFIG.toml (schema: docs/config.md; start from "
                                   "'tvsmc scenarios --write step my.toml') and write its figure, tables and report.")
    s.add_argument("config", metavar="CONFIG.toml", help="scenario file")
    _common(s)
    s.set_defaults(func=_cmd_simulate)

    c = sub.add_parser("scenarios", help="list the built-in scenarios, or write one out",
                       description="Without options, list the built-in scenarios.")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--show", metavar="NAME", help="print the TOML of a built-in scenario")
    g.add_argument("--write", nargs=2, metavar=("NAME", "FILE"), help="write a built-in scenario to FILE")
    c.add_argument("--force", action="store_true", help="with --write: overwrite an existing FILE")
    c.set_defaults(func=_cmd_scenarios)


DEFAULT_OUT = "results"


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default=None,
                   help=f"output folder (default: {DEFAULT_OUT}; with --json: none, nothing is written)")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else (no progress bar; "
                   "writes files only with --out)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (tables and report only)")


def _names(requested: list[str]) -> list[str]:
    from . import scenarios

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
        if n not in known:
            raise ValueError(f"reproduce: scenario {n!r} is not a built-in; available: {', '.join(known)} (or 'all')")
        why = scenarios.missing(n)
        if why is not None:
            raise ValueError(f"reproduce: scenario {n!r} {why}")
    return list(dict.fromkeys(requested))


def _out_dir(args) -> str | None:
    """The output folder: ``--out``, else ``results`` (none under ``--json``); '' is rejected."""
    if args.out is None:
        return None if args.json else DEFAULT_OUT
    if not args.out.strip():
        raise ValueError(f"{args.command}: --out '' is empty: give a folder, e.g. --out {DEFAULT_OUT}")
    from pathlib import Path

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"{args.command}: --out {args.out} is not a folder")
    return args.out


def _run(scns, args) -> int:
    from pathlib import Path

    from .reproduce import reproduce, summary

    out = _out_dir(args)
    figures = out is not None and not args.no_figures
    if figures:
        from .cli import use_file_backend

        use_file_backend()
    total = sum(len(s.cases) for s in scns) + (len(scns) if figures else 0)
    bar = None
    if not args.json and sys.stderr.isatty():  # no \r frames in logs and pipes
        from tqdm import tqdm

        bar = tqdm(total=total, desc="tvsmc", unit="step", file=sys.stderr, delay=1.0, leave=False)
    created = out is not None and not Path(out).exists()
    t0 = time.perf_counter()
    try:
        outcomes = reproduce(scns, out, figures=figures, progress=None if bar is None else bar.update)
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t0
    if args.json:
        print(json.dumps(summary(outcomes)))
    else:
        _print_text(outcomes, out, elapsed, created)
    failed = [f"{o.name}/{c.label}: {c.status}" for o in outcomes for c in o.cases if c.status != "ok"]
    for line in failed:
        print(f"tvsmc: case did not finish: {line}", file=sys.stderr)
    diverging = [f"{o.name}/{c.label}: {c.diverging}" for o in outcomes for c in o.cases if c.diverging]
    for line in diverging:
        print(f"tvsmc: case diverging: {line}", file=sys.stderr)
    return 0 if all(o.passed for o in outcomes) and not failed and not diverging else 1


def _print_text(outcomes, out, elapsed: float, created: bool = False) -> None:
    cols = (("IAE [rad s]", "iae", ".4g", 12), ("ITAE [rad s^2]", "itae", ".4g", 14),
            ("t_s 5% [s]", "settling_time", ".4g", 10), ("peak|u| [N m]", "peak_torque", ".4g", 13),
            ("final|e| [rad]", "final_error", ".2e", 14))
    for o in outcomes:
        print(f"{o.name}: {o.scenario.title or o.name}")
        print(f"  {'case':<16} {'joint':>5} " + " ".join(f"{h:>{w}}" for h, _, _, w in cols))
        for c in o.cases:
            if c.status != "ok":
                print(f"  {c.label:<16} {c.status}")
            if c.diverging:
                print(f"  {c.label:<16} DIVERGING: {c.diverging}")
            for j, m in enumerate(c.joints):
                cells = " ".join(f"{'-':>{w}}" if m[k] is None else f"{m[k]:>{w}{fmt}}" for _, k, fmt, w in cols)
                print(f"  {c.label:<16} {j + 1 if o.scenario.kind != 'ideal' else 'e':>5} {cells}")
        for c in o.claims:
            print(f"  {'PASS' if c.passed else 'FAIL'}  {c.claim}")
    n_pass = sum(c.passed for o in outcomes for c in o.claims)
    n_all = sum(len(o.claims) for o in outcomes)
    where = "no files written" if out is None else f"report: {out}/report.html" + (f" (created {out})" if created else "")
    print(f"claims: {n_pass} of {n_all} PASS; {where} ({elapsed:.1f} s)")


def _cmd_reproduce(args) -> int:
    from . import scenarios

    # issue 15: the chattering study has its own runner; 'all' includes it
    runners = [n for n in args.names if n in scenarios.RUNNERS]
    if not args.names or args.names == ["all"]:
        runners = list(scenarios.RUNNERS)
    names = [n for n in args.names if n not in scenarios.RUNNERS]
    if runners:
        if names == [] and args.names and args.names != ["all"]:
            return max(_run_study(n, args) for n in dict.fromkeys(runners))
        code = _cmd_reproduce_rest(names, args)
        return max([code, *(_run_study(n, args) for n in dict.fromkeys(runners))])
    return _cmd_reproduce_rest(names, args)


def _run_study(name: str, args) -> int:
    """A built-in study with its own runner (tvsmc.chattering): metrics.csv, claims.txt, figure."""
    from pathlib import Path

    from . import scenarios
    from .chattering import claims_text, load_chattering, run_chattering, write_chattering

    scn, claims = load_chattering(scenarios.text(name), f"{name}.toml")
    out = _out_dir(args)
    t0 = time.perf_counter()
    outcome = run_chattering(scn, claims)
    if out is not None:
        if not args.no_figures:
            from .cli import use_file_backend

            use_file_backend()
        write_chattering(outcome, Path(out) / name, figures=not args.no_figures)
    if args.json:
        print(json.dumps({"name": name, "claims": [{"claim": t, "passed": ok, "evidence": ev}
                                                   for t, ok, ev in outcome.claims]}))
    else:
        print(f"{name}: {scn.title}")
        sys.stdout.write(claims_text(outcome))
        where = "no files written" if out is None else f"files: {Path(out) / name}"
        print(f"{where} ({time.perf_counter() - t0:.1f} s)")
    return 0 if outcome.passed == len(outcome.claims) else 1


def _cmd_reproduce_rest(names, args) -> int:
    from . import scenarios

    comparisons = [n for n in names if n in scenarios.COMPARISONS]  # issue 7: tvsmc reproduce compare
    names = [n for n in names if n not in scenarios.COMPARISONS]
    if comparisons:
        from ._cli_compare import reproduce_builtin

        codes = [reproduce_builtin(n, args) for n in dict.fromkeys(comparisons)]
        return max([*codes, _run([scenarios.load(n) for n in _names(names)], args) if names else 0])
    return _run([scenarios.load(n) for n in _names(names)], args)


def _cmd_simulate(args) -> int:
    from .experiment_config import load_scenario

    return _run([load_scenario(args.config)], args)


def _cmd_scenarios(args) -> int:
    from pathlib import Path

    from . import scenarios
    from ._io import atomic_write_text

    if args.show:
        sys.stdout.write(scenarios.text(args.show))
        return 0
    if args.write:
        from ._io import missing_folders
        from .cli import say_written

        name, dest = args.write
        text = scenarios.text(name)
        if not dest.strip():
            raise ValueError("scenarios: --write FILE '' is empty: give a file name such as my.toml")
        path = Path(dest)
        if path.is_dir():
            raise ValueError(f"scenarios: --write {dest} is a folder: give a file name such as {path / 'my.toml'}")
        if path.exists() and not args.force:
            raise ValueError(f"scenarios: {dest} exists; pass --force to overwrite it")
        mine = own_name(path)
        text = rename_scenario(text, mine)
        created = missing_folders(path)
        atomic_write_text(path, text)
        say_written(dest, created)
        import tomllib

        run = next((c for c in ("sweep", "tune") if c in tomllib.loads(text)), "simulate")  # a study, or not
        print(f'its name is "{mine}" (results go to <out>/{mine}/); edit it, then run: tvsmc {run} {dest}')
        return 0
    for name in scenarios.names():
        why = scenarios.missing(name)
        print(f"{name:<8} {scenarios.title(name)}" + ("" if why is None else f" ({why})"))
    for name in scenarios.studies():  # sweeps and tuning studies: tvsmc sweep / tvsmc tune NAME
        print(f"{name:<8} {scenarios.title(name)}")
    return 0


def own_name(path) -> str:
    """A scenario name from a file name: ``My Run.toml`` -> ``my_run`` (lower case, ``[a-z0-9_-]``)."""
    import re
    from pathlib import Path

    stem = re.sub(r"[^a-z0-9_-]+", "_", Path(path).stem.lower()).strip("_-")
    return stem or "mine"


def rename_scenario(text: str, name: str) -> str:
    """``text`` with its top-level ``name = "..."`` line replaced by ``name``.

    A scenario written out keeps the built-in's name otherwise, and ``tvsmc simulate`` would
    write over the reproduction's ``<out>/<built-in>/`` folder.
    """
    import re

    new, n = re.subn(r'^name = "[^"\n]*"', f'name = "{name}"', text, count=1, flags=re.MULTILINE)
    if n != 1:  # pragma: no cover - every built-in has a name line
        raise AssertionError("built-in scenario without a name line")
    return new
