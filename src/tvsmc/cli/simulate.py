"""Sub-command ``tvsmc simulate CONFIG.toml [--out DIR] [--json] [--no-figures]``: a user's own scenario.

Same schema and same outputs as ``tvsmc reproduce`` (:mod:`tvsmc.cli.reproduce`), whose runner
:func:`run_scenarios` lives here.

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

from .common import (COMPARISON_TABLES, DEFAULT_OUT, add_figure_option, add_warm_option, check_out, config_source,
                     figure_workers, progress_bar, use_file_backend, warm_cases, warm_workers)


def add_commands(sub) -> None:
    """Register ``simulate`` on the sub-parser set."""
    s = sub.add_parser("simulate", help="run your own scenario file (same schema as the built-ins)",
                       description="Run the scenario in CONFIG.toml (schema: docs/config.md; start from "
                                   "'tvsmc scenarios --write step my.toml') and write its figure, tables and report.")
    s.add_argument("config", metavar="CONFIG.toml", help="scenario file")
    add_output_options(s)
    s.set_defaults(func=cmd_simulate)


def add_output_options(p: argparse.ArgumentParser) -> None:
    """``--out``, ``--json``, ``--no-figures``, ``--warm-workers``, ``--figure-workers``: the options of
    ``simulate`` and ``reproduce``."""
    p.add_argument("--out", metavar="DIR", default=None,
                   help=f"output folder (default: {DEFAULT_OUT}; with --json: none, nothing is written)")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else (no progress bar; "
                   "writes files only with --out)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (tables and report only)")
    add_warm_option(p)
    add_figure_option(p)


def out_dir(args) -> str | None:
    """The output folder: ``--out`` (checked: :func:`tvsmc.cli.common.check_out`), else ``results``;
    none under ``--json`` without ``--out`` (nothing is written)."""
    if args.out is None:
        return None if args.json else DEFAULT_OUT
    return check_out(args.command, args.out)


def run_scenarios(scns, args) -> int:
    """Run and write the scenarios ``scns`` with the options of ``simulate``/``reproduce``; the exit status."""
    from pathlib import Path

    from ..reproduce import reproduce, summary

    out = out_dir(args)
    figures = out is not None and not args.no_figures
    if figures:
        use_file_backend()
    total = sum(len(s.cases) for s in scns) + (len(scns) if figures else 0)
    bar = progress_bar(args, "tvsmc", "step", total)
    created = out is not None and not Path(out).exists()
    t0 = time.perf_counter()
    warm_cases(args.command, scns, args)
    try:
        outcomes = reproduce(scns, out, figures=figures, progress=None if bar is None else bar.update,
                             figure_workers=figure_workers(args.command, args))
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t0
    if args.json:
        print(json.dumps(summary(outcomes)))
    else:
        print_outcomes(outcomes, out, elapsed, created)
    failed = [f"{o.name}/{c.label}: {c.status}" for o in outcomes for c in o.cases if c.status != "ok"]
    for line in failed:
        print(f"tvsmc: case did not finish: {line}", file=sys.stderr)
    diverging = [f"{o.name}/{c.label}: {c.diverging}" for o in outcomes for c in o.cases if c.diverging]
    for line in diverging:
        print(f"tvsmc: case diverging: {line}", file=sys.stderr)
    return 0 if all(o.passed for o in outcomes) and not failed and not diverging else 1


def print_outcomes(outcomes, out, elapsed: float, created: bool = False) -> None:
    """The console table of the scenarios' metrics and claims."""
    cols = (("IAE [rad s]", "iae", ".4g", 12), ("ITAE [rad s^2]", "itae", ".4g", 14),
            ("t_s 5% [s]", "settling_time", ".4g", 10), ("peak|u| [N m]", "peak_torque", ".4g", 13),
            ("final|e| [rad]", "final_error", ".2e", 14))
    for o in outcomes:
        print(f"{o.name}: {o.scenario.title or o.name}")
        lw = max([16, *(len(c.label) for c in o.cases)])  # long labels keep the columns aligned
        print(f"  {'case':<{lw}} {'joint':>5} " + " ".join(f"{h:>{w}}" for h, _, _, w in cols))
        for c in o.cases:
            if c.status != "ok":
                print(f"  {c.label:<{lw}} {c.status}")
            if c.diverging:
                print(f"  {c.label:<{lw}} DIVERGING: {c.diverging}")
            for j, m in enumerate(c.joints):
                cells = " ".join(f"{'-':>{w}}" if m[k] is None else f"{m[k]:>{w}{fmt}}" for _, k, fmt, w in cols)
                print(f"  {c.label:<{lw}} {j + 1 if o.scenario.kind != 'ideal' else 'e':>5} {cells}")
        for c in o.claims:
            print(f"  {'PASS' if c.passed else 'FAIL'}  {c.claim}")
    n_pass = sum(c.passed for o in outcomes for c in o.claims)
    n_all = sum(len(o.claims) for o in outcomes)
    where = "no files written" if out is None else f"report: {out}/report.html" + (f" (created {out})" if created else "")
    print(f"claims: {n_pass} of {n_all} PASS; {where} ({elapsed:.1f} s)")


def load_for_simulate(command: str, config: str):
    """The scenario of CONFIG (a file or a built-in's name) for ``simulate``/``codegen``.

    A comparison file (a ``[compare]``, ``[promise]`` or ``[chattering]`` table) is refused: it is
    run by ``tvsmc compare``, which tunes or groups its laws first and checks its own claims
    (``simulate`` would run the cases alone and check none of them).
    """
    from .. import scenarios
    from ..experiment_config import load_scenario, read_scenario_file

    where, builtin = config_source(command, config)
    if builtin:
        return scenarios.load(config)
    doc, _, _ = read_scenario_file(where)  # the one reader (its errors name the file)
    table = next((t for t in COMPARISON_TABLES if t in doc), None)
    if table is not None:
        raise ValueError(f"{command}: {config} is a comparison file ([{table}] table): run it with "
                         f"tvsmc compare {config}")
    return load_scenario(where)


def cmd_simulate(args) -> int:
    out_dir(args)  # --out, --warm-workers and --figure-workers checked before the file is read
    warm_workers("simulate", args)
    figure_workers("simulate", args)
    return run_scenarios([load_for_simulate("simulate", args.config)], args)
