"""The equal-promised-time comparison (:mod:`tvsmc.promise`): ``tvsmc reproduce compare_promise`` (the
built-in) and ``tvsmc compare FILE`` of a file with a ``[promise]`` table (:mod:`tvsmc.cli.compare`)."""

from __future__ import annotations

import json

__all__ = ["reproduce_builtin", "run_file"]


def reproduce_builtin(name: str, args) -> int:
    """``tvsmc reproduce compare_promise``: run the built-in, write its files, print the table (or JSON)."""
    from .. import scenarios

    return run_file(scenarios.text(name), f"{name}.toml", args)


def run_file(path_or_text, source: str | None, args) -> int:
    """Run a promise comparison (a file or TOML text), write its files, print the table (or JSON)."""
    import sys
    import time

    from ..promise import load_promise, record, run_promise, table_rows, write_promise
    from .common import warm_cases
    from .simulate import out_dir

    t0 = time.perf_counter()
    out = out_dir(args)  # checked before the file is read
    scn, cfg, doc = load_promise(path_or_text, source)
    warm_cases(args.command, [scn], args)
    p = run_promise(scn, cfg, doc)
    paths = {} if out is None else write_promise(p, out, figures=not getattr(args, "no_figures", False))
    if args.json:
        print(json.dumps(record(p)))
    else:
        head, rows = table_rows(p)
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        print(f"{p.name}: promise {cfg['time']:g} s")
        print("  " + "  ".join(h.ljust(w) for h, w in zip(head, widths)))
        for r in rows:
            print("  " + "  ".join(v.ljust(w) for v, w in zip(r, widths)))
        for c in p.claims:
            print(f"  {'PASS' if c['passed'] else 'FAIL'}  {c['claim']}")
        where = f"report: {paths['md']}" if paths else "no files written"
        print(f"{where} ({time.perf_counter() - t0:.1f} s)", file=sys.stdout)
    return 0 if all(c["passed"] for c in p.claims) else 1
