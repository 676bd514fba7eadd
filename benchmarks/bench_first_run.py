"""First runs in a fresh environment (issue 19, target 1): the time a new user waits for compiling.

Each figure is one new ``python`` process with an empty ``NUMBA_CACHE_DIR`` of its own (nothing
compiled yet), on an otherwise idle machine:

(a) the paper's two-link experiment (the ``step`` scenario's TVSMC case): whole-process wall
    time and the first ``simulate`` call alone (target <= 4 s);
(b) the built-in ``ur5`` scenario's first case (6-joint tree from its URDF, GSMC with its
    payload regressor): the same two figures (target <= 15 s);
(c) ``tvsmc reproduce compare_ur5 --no-figures``, compiling as the runs go
    (``--warm-workers 1``) and with the default warm-up that first compiles its combinations on
    one process per CPU; the two runs' metrics files must be byte-identical (target <= 25 s);
(d) ``tvsmc compare my_compare.toml --no-figures``: a user's file (the built-in ``compare``, the
    two-link arm's laws, written out by ``tvsmc scenarios --write``), compiling as the runs go
    (``--warm-workers 1``) and with the default warm-up of the file's combinations
    (:func:`tvsmc.warm.warm_experiments`); metrics byte-identical again (no target of its own).

Run from the repository root (the ``urdf`` extra for (b) and (c))::

    PYTHONPATH=src python benchmarks/bench_first_run.py [--skip-reproduce] [--skip-file | --only-file]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
TARGETS = {"two-link simulate": 4.0, "UR5 simulate": 15.0, "reproduce compare_ur5": 25.0}

FIRST = """
import time, sys
t0 = time.perf_counter()
from tvsmc import scenarios, simulate
ex = scenarios.load(sys.argv[1]).cases[int(sys.argv[2])].experiment
t1 = time.perf_counter()
res = simulate(ex)
t2 = time.perf_counter()
assert res.ok, res.status
print(f"{t2 - t0:.3f} {t2 - t1:.3f}")
"""


def _env(cache: str) -> dict:
    path = os.pathsep.join([str(SRC)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))
    return dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=path)


def first_simulate(scenario: str, case: int) -> tuple[float, float]:
    """(whole process, first simulate) wall seconds from an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", FIRST, scenario, str(case)], env=_env(cache), capture_output=True,
                           text=True, timeout=1800)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            raise RuntimeError(p.stderr)
        return wall, float(p.stdout.split()[1])


def _timed_command(args: list[str], warm_workers: int | None, result: Path) -> float:
    """Wall seconds of ``python -m tvsmc.cli ARGS`` from an empty cache; ``result`` must exist after it
    (exit status 0 or 1: the claims)."""
    cmd = [sys.executable, "-m", "tvsmc.cli", *args, "--no-figures"]
    if warm_workers is not None:
        cmd += ["--warm-workers", str(warm_workers)]
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        p = subprocess.run(cmd, env=_env(cache), capture_output=True, text=True, timeout=3600)
        wall = time.perf_counter() - t0
    if p.returncode not in (0, 1) or not result.exists():
        raise RuntimeError(f"{' '.join(cmd)} failed (exit status {p.returncode}):\n{p.stderr}")
    return wall


def first_reproduce(warm_workers: int | None, out: Path) -> float:
    """Wall seconds of ``tvsmc reproduce compare_ur5`` from an empty cache."""
    return _timed_command(["reproduce", "compare_ur5", "--out", str(out)], warm_workers,
                          out / "compare_ur5" / "metrics.json")


def first_compare_file(warm_workers: int | None, out: Path) -> float:
    """Wall seconds of ``tvsmc compare FILE`` (the built-in comparison written to a file) from an empty cache."""
    out.mkdir(parents=True)
    cfg = out / "my_compare.toml"
    subprocess.run([sys.executable, "-m", "tvsmc.cli", "scenarios", "--write", "compare", str(cfg)], env=_env(str(out)),
                   check=True, capture_output=True)
    return _timed_command(["compare", str(cfg), "--out", str(out / "res")], warm_workers,
                          out / "res" / "my_compare" / "metrics.json")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-reproduce", action="store_true", help="leave out (c), the longest")
    ap.add_argument("--only-file", action="store_true", help="(d) alone")
    ap.add_argument("--skip-file", action="store_true", help="leave out (d)")
    args = ap.parse_args(argv)
    print(f"first runs from an empty numba cache: cpus {os.cpu_count()}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows = []
    if not args.only_file:
        wall, sim = first_simulate("step", 1)
        rows.append(("two-link simulate", f"process {wall:.1f} s, simulate {sim:.1f} s", sim))
        wall, sim = first_simulate("ur5", 0)
        rows.append(("UR5 simulate", f"process {wall:.1f} s, simulate {sim:.1f} s", wall))
    if not (args.skip_reproduce or args.only_file):
        with tempfile.TemporaryDirectory() as tmp:
            serial = first_reproduce(1, Path(tmp) / "serial")
            warmed = first_reproduce(None, Path(tmp) / "warmed")
            same = all((Path(tmp) / "serial" / "compare_ur5" / f).read_bytes()
                       == (Path(tmp) / "warmed" / "compare_ur5" / f).read_bytes()
                       for f in ("metrics.csv", "metrics.json"))
        rows.append(("reproduce compare_ur5",
                     f"--warm-workers 1: {serial:.1f} s; default ({os.cpu_count()} processes warm first): "
                     f"{warmed:.1f} s ({serial / warmed:.2f}x); metrics identical: {same}", warmed))
    if not args.skip_file:
        with tempfile.TemporaryDirectory() as tmp:
            serial = first_compare_file(1, Path(tmp) / "serial")
            warmed = first_compare_file(None, Path(tmp) / "warmed")
            same = all((Path(tmp) / "serial" / "res" / "my_compare" / f).read_bytes()
                       == (Path(tmp) / "warmed" / "res" / "my_compare" / f).read_bytes()
                       for f in ("metrics.csv", "metrics.json"))
        rows.append(("compare FILE",
                     f"--warm-workers 1: {serial:.1f} s; default ({os.cpu_count()} processes warm first): "
                     f"{warmed:.1f} s ({serial / warmed:.2f}x); metrics identical: {same}", warmed))
    for name, text, fig in rows:
        target = TARGETS.get(name)
        verdict = "" if target is None else f"  (target <= {target:g} s: {'PASS' if fig <= target else 'MISS'})"
        print(f"{name:<22} {text}{verdict}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
