"""Start-up benchmark of tvsmc (issue 14 item 10): import times in fresh interpreters.

Each command runs in a new ``python`` process, interleaved with the others (A B C ... A B C
...), so background load hits all of them alike; the figure is the median wall time of the
whole process, and its ratio to ``import numba`` (the floor of anything that compiles) and to
an empty interpreter, taken pair by pair in the same round:

* ``python -c pass``: the interpreter alone;
* ``import numba``: what any compiled call must pay once;
* ``import tvsmc``: target <= 0.3 s with a warm cache (names resolve on first access);
* the whole public API (``from tvsmc import Experiment, simulate, ...``): report only;
* ``tvsmc --help``: the CLI's usage, which needs no numba.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_startup.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
TARGET_IMPORT_S = 0.3

COMMANDS = {
    "python -c pass": "pass",
    "import numba": "import numba",
    "import tvsmc": "import tvsmc",
    "public API": "from tvsmc import Experiment, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm, "
                  "simulate, simulate_batch",
    "tvsmc --help": "import sys; sys.argv = ['tvsmc', '--help']\nfrom tvsmc.cli import main\ntry:\n    main()\n"
                    "except SystemExit:\n    pass",
}


def _time(code: str, env: dict) -> float:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{code!r} failed:\n{p.stderr}")
    return dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC)] + ([os.environ["PYTHONPATH"]]
                                                                      if os.environ.get("PYTHONPATH") else [])))
    print(f"tvsmc start-up benchmark: python {sys.version.split()[0]}, cpus {os.cpu_count()}, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for code in COMMANDS.values():   # warm-up: the OS file cache, __pycache__, numba's cache index
        _time(code, env)
    ts = {k: [] for k in COMMANDS}
    for _ in range(args.repeats):
        for k, code in COMMANDS.items():
            ts[k].append(_time(code, env))
    base, nb = ts["python -c pass"], ts["import numba"]
    print(f"{'command':<16} {'median s':>9} {'min s':>7} {'/ numba':>8} {'- python s':>10}")
    for k, v in ts.items():
        r = statistics.median(a / b for a, b in zip(v, nb))
        d = statistics.median(a - b for a, b in zip(v, base))
        print(f"{k:<16} {statistics.median(v):9.3f} {min(v):7.3f} {r:8.2f} {d:10.3f}")
    imp = statistics.median(ts["import tvsmc"])
    print(f"import tvsmc: {imp:.3f} s median, target <= {TARGET_IMPORT_S} s: {'PASS' if imp <= TARGET_IMPORT_S else 'MISS'} "
          f"(ratio to target {imp / TARGET_IMPORT_S:.2f})")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
