"""The chattering study (:mod:`tvsmc.chattering`): ``tvsmc reproduce chattering`` (the built-in) and
``tvsmc compare FILE`` of a file with a ``[chattering]`` table (:mod:`tvsmc.cli.compare`)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

__all__ = ["run_study", "run_file"]


def run_study(name: str, args) -> int:
    """Run the built-in study ``name``: metrics.csv, claims, figure under ``--out``; exit 0 when every claim passes."""
    from .. import scenarios

    return run_file(scenarios.text(name), f"{name}.toml", args, name)


def run_file(path_or_text, source: str | None, args, name: str | None = None) -> int:
    """Run a chattering study (a file or TOML text); its files go to ``--out``/<name>/ (default:
    the study's own ``name``)."""
    from ..chattering import claims_text, load_chattering, run_chattering, write_chattering
    from .common import use_file_backend, warm_cases
    from .simulate import out_dir

    out = out_dir(args)  # checked before the file is read
    scn, claims = load_chattering(path_or_text, source)
    warm_cases(args.command, [scn], args)
    name = name or scn.name
    t0 = time.perf_counter()
    outcome = run_chattering(scn, claims)
    if out is not None:
        if not args.no_figures:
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
