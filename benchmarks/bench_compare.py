"""The built-in comparisons' tuning, one law after the other or side by side (issue 19: where users wait).

``tvsmc compare`` tunes each law's gain until its settling time meets the target (Brent's method
on whole closed-loop runs), then runs every law. The laws' tunings are independent, and the
compiled loop releases the GIL, so :func:`tvsmc.compare.run_comparison` runs them on one thread
per CPU. This times ``run_comparison`` in this process, warm cache, for the built-in ``compare``
(two-link arm) and ``compare_ur5`` (the UR5, with the urdf extra), ``workers=1`` (the baseline)
alternating with the default, and checks that both give the same gains, settling times and
metrics, bit for bit.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_compare.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import importlib.resources
import importlib.util
import os
import statistics
import sys
import time

from tvsmc.compare import load_comparison, run_comparison

NAMES = ["compare"] + (["compare_ur5"] if importlib.util.find_spec("pinocchio") else [])


def fingerprint(comp) -> list:
    return [(law.label, law.gain, law.settling_time, law.evaluations, law.joints) for law in comp.laws]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"run_comparison, warm cache: cpus {os.cpu_count()}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    same = True
    for name in NAMES:
        scn, cfg = load_comparison(str(importlib.resources.files("tvsmc.scenarios") / f"{name}.toml"))
        ref = fingerprint(run_comparison(scn, cfg, workers=1))   # warm-up (compiles what the cache lacks)
        walls = {1: [], None: []}
        for _ in range(args.repeats):
            for w in walls:
                t0 = time.perf_counter()
                comp = run_comparison(scn, cfg, workers=w)
                walls[w].append(time.perf_counter() - t0)
                same &= fingerprint(comp) == ref
        ratio = statistics.median(a / b for a, b in zip(walls[1], walls[None]))
        print(f"{name:<12} {len(scn.cases)} laws: workers=1 median {statistics.median(walls[1]):6.2f} s "
              f"(best {min(walls[1]):.2f}); one per CPU median {statistics.median(walls[None]):6.2f} s "
              f"(best {min(walls[None]):.2f}); paired ratio {ratio:.2f}x")
    print(f"same gains, settling times and metrics, bit for bit: {same}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
