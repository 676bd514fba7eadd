"""Sub-command ``tvsmc warm [NAME ...] [--workers N] [--force] [--json]``.

Compiles, once, the machine code of every distinct component combination of the built-in
scenarios and comparisons (or of the ones named) into numba's disk cache (``NUMBA_CACHE_DIR``
or the package's ``__pycache__``), on several processes: afterwards the first ``tvsmc
reproduce``, ``tvsmc simulate`` of the same parts or a test session starts warm. A second run
with unchanged sources returns at once (``--force`` runs it again). See :mod:`tvsmc.warm`.
"""

from __future__ import annotations

import argparse
import json
import sys


def add_commands(sub) -> None:
    """Register ``warm`` on the sub-parser set."""
    w = sub.add_parser("warm", help="compile the loop for the built-in scenarios once (warm the disk cache)",
                       description="Compile the closed loop, the batch metrics and the Python step for every "
                                   "distinct combination of components in the built-in scenarios and comparisons "
                                   "(or the NAMEs given) into numba's disk cache, on several processes. Later runs "
                                   "of the same parts load the machine code instead of compiling it.")
    w.add_argument("names", nargs="*", metavar="NAME", help="built-in scenarios, studies or comparisons (default: all)")
    w.add_argument("--workers", type=int, default=None, help="processes (default: the number of CPUs)")
    w.add_argument("--force", action="store_true", help="compile even if these sources were warmed already")
    w.add_argument("--no-step", action="store_true", help="skip the laws' Python step (Controller.step)")
    w.add_argument("--json", action="store_true", help="print one JSON object")
    w.set_defaults(func=_cmd_warm)


def _cmd_warm(args: argparse.Namespace) -> int:
    from ..warm import warm

    say = None if args.json else (lambda line: print(line, flush=True))
    out = warm(args.names or None, workers=args.workers, force=args.force, progress=say, step=not args.no_step)
    if args.json:
        print(json.dumps(out))
    elif out["already_warm"]:
        print("warm: the cache is already warm for these sources (--force to compile again)")
    else:
        print(f"warm: {out['combinations']} combinations in {out['seconds']:.1f} s", file=sys.stdout)
    return 0
