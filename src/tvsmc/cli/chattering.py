"""``tvsmc reproduce chattering``: the built-in study with a runner of its own (:mod:`tvsmc.chattering`)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

__all__ = ["run_study"]


def run_study(name: str, args) -> int:
    """Run the built-in study ``name``: metrics.csv, claims, figure under ``--out``; exit 0 when every claim passes."""
    from .. import scenarios
    from ..chattering import claims_text, load_chattering, run_chattering, write_chattering
    from .common import use_file_backend
    from .simulate import out_dir

    scn, claims = load_chattering(scenarios.text(name), f"{name}.toml")
    out = out_dir(args)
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
