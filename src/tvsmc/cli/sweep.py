"""Sub-command ``tvsmc sweep CONFIG.toml --out DIR [--report] [--json]``: many runs into a dataset.

The runs of the scenario's ``[sweep]`` table into a Parquet dataset in DIR, resuming what DIR
already holds; local threads by default, Dask with ``--scheduler tcp://HOST:PORT`` or
``--dask-workers N``. CONFIG may also be the name of a built-in (``tf_payload_sweep``).
Exit status: 0 when done, 2 on bad input (one line ``tvsmc: error: ...``, nothing written).
"""

from __future__ import annotations

import json

import math

from .common import check_out, check_workers, load_document, need_sweep_extra, progress_bar


def add_commands(sub) -> None:
    """Register ``sweep`` on the sub-parser set."""
    s = sub.add_parser("sweep", help="grid / Monte Carlo sweep of a scenario into a Parquet dataset (resumable)",
                       description="Run every run of the scenario's [sweep] table (docs/sweep.md) and write one "
                                   "row per run to DIR/runs/*.parquet. Running it again skips the rows already "
                                   "written. Needs the 'sweep' extra.")
    s.add_argument("config", metavar="CONFIG.toml", help="scenario file with a [sweep] table, or a built-in name")
    s.add_argument("--out", metavar="DIR", required=True, help="output folder (the dataset, manifest and report)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="local engine: threads (default: all cores)")
    g.add_argument("--scheduler", metavar="ADDR", help="Dask engine: address of a running scheduler, tcp://HOST:PORT")
    g.add_argument("--dask-workers", type=int, metavar="N", help="Dask engine: start a LocalCluster of N worker processes")
    s.add_argument("--scheduler-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for --scheduler (default 10)")
    s.add_argument("--chunk", type=int, default=64, help="runs per task and per part file (default 64)")
    s.add_argument("--on-change", choices=("refuse", "beside"), default="refuse",
                   help="DIR holds a different sweep: refuse (default) or write to DIR-<hash> beside it")
    s.add_argument("--report", action="store_true", help="also write DIR/report/ (figures, report.html, summary.json)")
    s.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    s.set_defaults(func=cmd_sweep)


def make_engine(args):
    """The engine of ``--scheduler``, ``--dask-workers`` or ``--workers``."""
    from ..sweep.engines import DaskEngine, LocalEngine

    if args.scheduler is not None:
        return DaskEngine(scheduler=args.scheduler, timeout=args.scheduler_timeout)
    if args.dask_workers is not None:
        return DaskEngine(n_workers=args.dask_workers)
    return LocalEngine(args.workers)


def cmd_sweep(args) -> int:
    need_sweep_extra()
    from ..sweep import make_plan, run_sweep
    from ..sweep.run import resolve_out

    check_out("sweep", args.out)
    check_workers("sweep", args.workers)
    check_workers("sweep", args.dask_workers, "--dask-workers")
    if not (math.isfinite(args.scheduler_timeout) and args.scheduler_timeout > 0):
        raise ValueError(f"sweep: --scheduler-timeout = {args.scheduler_timeout:g} is invalid: must be a number of "
                         "seconds > 0")
    if isinstance(args.chunk, bool) or args.chunk < 1:
        raise ValueError(f"sweep: --chunk = {args.chunk} is invalid: must be an integer >= 1")
    doc, source = load_document("sweep", args.config)
    plan = make_plan(doc, source)
    resolve_out(plan, args.out, args.on_change)  # refuse a changed sweep before starting an engine
    engine = make_engine(args)
    bar = progress_bar(args, "sweep", "run")

    def progress(k, total):
        if bar is not None:
            bar.total = total
            bar.update(k)

    try:
        outcome = run_sweep(plan, args.out, engine, chunk=args.chunk, progress=progress, on_change=args.on_change)
    finally:
        if bar is not None:
            bar.close()
        engine.close()
    summary = outcome.to_dict()
    if args.report:
        from ..sweep.sweep_report import write_sweep_report

        summary["report"] = write_sweep_report(outcome.out)
    if args.json:
        print(json.dumps(summary, default=str))
    else:
        rate = f", {summary['runs_per_s']:.1f} runs/s" if summary["runs_per_s"] else ""
        print(f"sweep {plan.name}: {outcome.n_runs} runs, {outcome.n_skipped} already in {outcome.out}, "
              f"{outcome.n_run} run now ({outcome.n_failed} did not finish) in {outcome.elapsed:.1f} s{rate}")
        if args.report:
            rep = summary["report"]
            print(f"report: {rep['html']}")
            for line in rep.get("answer_lines", []):
                print("  " + line)
    return 0
