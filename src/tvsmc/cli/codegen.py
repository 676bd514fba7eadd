"""Sub-command ``tvsmc codegen CONFIG.toml [--case LABEL] --out DIR [--float32] [--pipeline] [--force]``.

Writes the controller of one case of a scenario file as portable C99 (``tvsmc_controller.h``,
``tvsmc_controller.c``, ``example_main.c``, ``Makefile``; see docs/codegen.md); ``--pipeline`` adds the
case's on-target hardware (sensor estimator, DAC) around it as one ``tvsmc_step``
(``tvsmc_pipeline.h`` / ``.c``, ``pipeline_main.c``; :mod:`tvsmc.codegen.pipeline`). Bad input (an
unknown case, a scenario without a controller, a controller or plant codegen does not support,
files that exist without ``--force``, an unwritable folder) prints one line
``tvsmc: error: codegen: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_commands(sub) -> None:
    """Register ``codegen`` on the sub-parser set."""
    g = sub.add_parser("codegen", help="write a scenario case's controller as portable C99 (embedded targets)",
                       description="Write tvsmc_controller.h/.c (init and step of the designed controller, the "
                                   "design baked in as constants), example_main.c and a Makefile into DIR. "
                                   "Double by default; --float32 for a single-precision FPU (Cortex-M4F).")
    g.add_argument("config", metavar="CONFIG.toml", help="scenario file (as for tvsmc simulate), or a built-in name")
    g.add_argument("--case", metavar="LABEL", help="the case whose controller to write (required when the file "
                                                     "has more than one case)")
    g.add_argument("--out", metavar="DIR", required=True, help="output folder (created if missing)")
    g.add_argument("--float32", action="store_true", help="tvsmc_real is float instead of double")
    g.add_argument("--pipeline", action="store_true",
                   help="also write the on-target pipeline of the case's hardware: encoder counts in, sensor "
                        "estimator, law, DAC codes out, as one tvsmc_step (tvsmc_pipeline.h/.c)")
    g.add_argument("--force", action="store_true", help="overwrite existing files in DIR")
    g.set_defaults(func=cmd_codegen)


def _load_cases(config: str):
    """The scenario of a promise or chattering comparison (file or built-in), whose cases carry
    their gains as written: any of them can be generated. None for any other file (a ``[compare]``
    file is refused by :func:`~tvsmc.cli.simulate.load_for_simulate`: its gains are tuned first)."""
    from .common import comparison_source

    table, src, source = comparison_source("codegen", config)
    if table == "chattering":
        from ..chattering import load_chattering
        return load_chattering(src, source)[0]
    if table == "promise":
        from ..promise import load_promise
        return load_promise(src, source)[0]
    return None


def cmd_codegen(args: argparse.Namespace) -> int:
    from ..codegen import generate, write_code
    from .common import check_out
    from .simulate import load_for_simulate

    check_out("codegen", args.out)
    scn = _load_cases(args.config) or load_for_simulate("codegen", args.config)
    if scn.kind != "closed_loop":
        raise ValueError(f"codegen: {args.config}: kind = {scn.kind!r} has no controller to generate; codegen needs a "
                         "closed-loop scenario (kind = 'closed_loop')")
    labels = [c.label for c in scn.cases]
    if args.case is None:
        if len(labels) != 1:
            raise ValueError(f"codegen: --case is required: {args.config} has {len(labels)} cases: "
                             f"{', '.join(map(repr, labels))}")
        case = scn.cases[0]
    else:
        if args.case not in labels:
            raise ValueError(f"codegen: --case {args.case!r} is not a case of {args.config}; cases: "
                             f"{', '.join(map(repr, labels))}")
        case = scn.case(args.case)
    try:
        source = f"{Path(args.config).name}, case {case.label!r}"
        if getattr(args, "pipeline", False):
            from ..codegen.pipeline import generate_pipeline

            ex = case.experiment
            code = generate_pipeline(ex.controller, ex.hardware, ex.config.Ts, float32=args.float32, source=source)
        else:
            code = generate(case.experiment.controller, float32=args.float32, source=source)
        files = write_code(code, args.out, force=args.force)
    except ValueError as exc:
        raise ValueError(f"codegen: {exc}") from None
    print(f"codegen: {code.description}, {'float' if code.float32 else 'double'}, case {case.label!r}:")
    for f in files:
        print(f"  {f}")
    print(f"build: make -C {args.out}   (example_main; 'make lib' for a shared library, 'make arm' for a Cortex-M4F"
          + ("; 'make pipeline' for pipeline_main, 'make arm-pipeline' for the pipeline's Cortex-M4F objects)"
             if getattr(args, "pipeline", False) else ")"))
    return 0
