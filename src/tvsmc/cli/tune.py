"""Sub-command ``tvsmc tune CONFIG.toml --out DIR [--json]``: an Optuna study over a declared space.

The study of the scenario's ``[tune]`` table, resumable from DIR/study.db; writes the best design
as a scenario TOML. CONFIG may also be the name of a built-in (``tf_payload_tune``).
Exit status: 0 when done, 1 when a study finds no feasible design, 2 on bad input (one line ``tvsmc: error: ...``, nothing written).
"""

from __future__ import annotations

import json

import sys

from .common import check_out, check_workers, load_document, need_sweep_extra, progress_bar


def add_commands(sub) -> None:
    """Register ``tune`` on the sub-parser set."""
    t = sub.add_parser("tune", help="Optuna search for the best design over a declared space (resumable)",
                       description="Run the Optuna study of the scenario's [tune] table (docs/sweep.md): TPE for one "
                                   "objective, NSGA-II for several; trials are stored in DIR/study.db so an "
                                   "interrupted study resumes. Writes DIR/best.toml (run it with tvsmc simulate), "
                                   "trials.csv, pareto.png and report.html. Needs the 'sweep' extra.")
    t.add_argument("config", metavar="CONFIG.toml", help="scenario file with a [tune] table, or a built-in name")
    t.add_argument("--out", metavar="DIR", required=True, help="output folder")
    t.add_argument("--workers", type=int, help="threads for the runs of one trial (default: all cores)")
    t.add_argument("--trials", type=int, help="override tune.trials (total complete trials per study)")
    t.add_argument("--compare", metavar="SWEEP_DIR", help="a sweep folder whose design answer the report compares")
    t.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    t.set_defaults(func=cmd_tune)


def cmd_tune(args) -> int:
    need_sweep_extra()
    from ..sweep.tune import run_tune

    check_out("tune", args.out)
    check_workers("tune", args.workers)
    doc, source = load_document("tune", args.config)
    bar = progress_bar(args, "tune", "trial")
    try:
        result = run_tune(doc, source, args.out, workers=args.workers, trials=args.trials,
                          compare=args.compare, progress=None if bar is None else bar.update)
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(result, default=str))
    else:
        for line in result["lines"]:
            print(line)
    infeasible = [r["label"] for r in result["studies"] if r["best"] is None]
    for label in infeasible:  # like a failed claim: the question asked has no answer
        print(f"tvsmc: tune {label}: no feasible design found", file=sys.stderr)
    return 1 if infeasible else 0
