"""A warm ``tvsmc reproduce`` (issue 19: where users wait): the figures drawn side by side or not.

With the numba cache warm, most of ``tvsmc reproduce`` is drawing: each scenario's figure is
saved as PNG and PDF. This times the whole command, in new processes, on the paper's scenarios
(``fig1 step payload tf tn circle`` and ``ur5`` when the urdf extra is installed):

* baseline: ``--figure-workers 1`` (every figure in the command's own process, one after the other);
* default: one figure process per CPU.

The two alternate (``--repeats`` pairs, after one warm-up run of each that also fills the numba
cache); the figures are ``--figure-workers 1``'s to the byte (PNG) and the metrics tables are
identical. Prints the medians, the best runs and the paired ratio.

Then, in this process, the saving of the same scenarios' figures (PNG and PDF, CPU time of the
saves alone): ``tvsmc.plotting.save_figures``, which computes a constrained layout once for both
files, against two ``save_figure`` calls (the layout computed at every draw), alternating; the
PNGs must be the same bytes.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_reproduce.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import filecmp
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
NAMES = ["fig1", "step", "payload", "tf", "tn", "circle"] + (["ur5"] if importlib.util.find_spec("pinocchio") else [])


def run(out: Path, figure_workers: int | None) -> float:
    cmd = [sys.executable, "-m", "tvsmc.cli", "reproduce", *NAMES, "--out", str(out)]
    if figure_workers is not None:
        cmd += ["--figure-workers", str(figure_workers)]
    path = os.pathsep.join([str(SRC)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=path), capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1):   # 1: a claim failed, which is a result, not a crash
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"tvsmc reproduce {' '.join(NAMES)}, warm cache: cpus {os.cpu_count()}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        outs = {1: Path(tmp) / "serial", None: Path(tmp) / "side_by_side"}
        for w, out in outs.items():
            run(out, w)   # warm-up (compiles what the cache lacks)
        walls = {1: [], None: []}
        for _ in range(args.repeats):
            for w, out in outs.items():
                walls[w].append(run(out, w))
        same_png = all(filecmp.cmp(outs[1] / n / f"{n}.png", outs[None] / n / f"{n}.png", shallow=False) for n in NAMES)
        same_tables = all(filecmp.cmp(outs[1] / n / "metrics.csv", outs[None] / n / "metrics.csv", shallow=False)
                          for n in NAMES)
    base, new = statistics.median(walls[1]), statistics.median(walls[None])
    ratio = statistics.median(a / b for a, b in zip(walls[1], walls[None]))
    print(f"{'--figure-workers 1 (baseline)':<34} median {base:6.2f} s   best {min(walls[1]):6.2f} s")
    print(f"{'default (one process per CPU)':<34} median {new:6.2f} s   best {min(walls[None]):6.2f} s")
    print(f"paired ratio baseline / default: {ratio:.2f}x; PNG figures identical: {same_png}; metrics.csv identical: "
          f"{same_tables}")
    same_saved = figure_saving(args.repeats)
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0 if same_png and same_tables and same_saved else 1


def figure_saving(repeats: int) -> bool:
    """CPU time of saving the scenarios' figures: save_figures against two save_figure calls."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tvsmc import scenarios
    from tvsmc.plotting import save_figure, save_figures
    from tvsmc.reproduce import _figure, run_scenario

    outcomes = [run_scenario(scenarios.load(n)) for n in NAMES]
    cpu = {"two save_figure calls": [], "save_figures": []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            for mode in (list(cpu) if k % 2 == 0 else list(cpu)[::-1]):
                d = Path(tmp) / mode.replace(" ", "_")
                d.mkdir(exist_ok=True)
                total = 0.0
                for o in outcomes:
                    fig = _figure(o)
                    paths = [d / f"{o.name}.png", d / f"{o.name}.pdf"]
                    c0 = time.process_time()
                    if mode == "save_figures":
                        save_figures(fig, paths)
                    else:
                        for path in paths:
                            save_figure(fig, path)
                    total += time.process_time() - c0
                    plt.close(fig)
                cpu[mode].append(total)
        a, b = (Path(tmp) / m.replace(" ", "_") for m in cpu)
        same = all(filecmp.cmp(a / f"{n}.png", b / f"{n}.png", shallow=False) for n in NAMES)
    base, new = (cpu[m] for m in cpu)
    print(f"saving the {len(NAMES)} figures (PNG + PDF), CPU s: two save_figure calls median "
          f"{statistics.median(base):.2f} (best {min(base):.2f}), save_figures median {statistics.median(new):.2f} "
          f"(best {min(new):.2f}); paired ratio {statistics.median(x / y for x, y in zip(base, new)):.2f}x; "
          f"PNG identical: {same}")
    return same


if __name__ == "__main__":
    sys.exit(main())
