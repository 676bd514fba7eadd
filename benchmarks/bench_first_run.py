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

(e) with ``--against SRC`` (another source tree's ``src``, e.g. an earlier commit unpacked by
    ``git archive``): (a) and (b) for this tree and that one *at the same time*, one process per
    core, each with its own empty cache, ``--pairs`` times; prints each pair and the ratio
    this / that. On a shared machine whose speed drifts by tens of percent from one minute to the
    next, two runs side by side see the same drift, so their ratio is the figure to trust.
(f) with ``--lookups`` (and ``--against SRC`` for a second column): in a first ``simulate`` of
    each arm, numba's lookups of overload implementations (``_OverloadFunctionTemplate._get_impl``,
    timed by a wrapper in the child process), their total time, and how often a ``Flags.values()``
    dict was built for them (numba's class; the package's ``_Flags`` keeps its own, counted apart).
    Counts are exact; the times move with the machine like everything else.
(g) with ``--inliner`` (and ``--against SRC``): in a first ``simulate`` of each arm, the time
    numba's IR inliner spends deep-copying the callee's blocks (``InlineWorker.inline_ir``'s
    ``copy_ir``), and the number of block copies; the package's ``_InlinerCopy`` copies the
    blocks of one callee with one memo.

Run from the repository root (the ``urdf`` extra for (b) and (c))::

    PYTHONPATH=src python benchmarks/bench_first_run.py [--skip-reproduce] [--skip-file | --only-file]
    PYTHONPATH=src python benchmarks/bench_first_run.py --against /tmp/base/src [--pairs 4]
    PYTHONPATH=src python benchmarks/bench_first_run.py --lookups [--against /tmp/base/src]
    PYTHONPATH=src python benchmarks/bench_first_run.py --inliner [--against /tmp/base/src]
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


LOOKUPS = """
import sys, time
from numba.core import targetconfig
from numba.core.typing import templates
count, spent, built = [0], [0.0], {}
get_impl, values = templates._OverloadFunctionTemplate._get_impl, targetconfig.TargetConfig.values

def timed_get_impl(self, args, kws):
    t0 = time.perf_counter()
    try:
        return get_impl(self, args, kws)
    finally:
        spent[0] += time.perf_counter() - t0
        count[0] += 1

def counted_values(self):
    built[type(self).__name__] = built.get(type(self).__name__, 0) + 1
    return values(self)

templates._OverloadFunctionTemplate._get_impl = timed_get_impl
targetconfig.TargetConfig.values = counted_values
from tvsmc import scenarios, simulate
try:
    from tvsmc._jit import _Flags
    memo = _Flags._values_memo

    def counted_memo(self):
        if getattr(self, "_memo", None) is None:
            built["_Flags"] = built.get("_Flags", 0) + 1
        return memo(self)

    _Flags._values_memo = counted_memo
except ImportError:  # a tree without it
    pass
ex = scenarios.load(sys.argv[1]).cases[int(sys.argv[2])].experiment
t0 = time.perf_counter()
assert simulate(ex).ok
print(count[0], f"{spent[0]:.3f}", f"{time.perf_counter() - t0:.3f}", *(f"{k}={v}" for k, v in sorted(built.items())))
"""


INLINER = """
import copy, sys, time, types
spent, calls = [0.0], [0]

def timed(x, memo=None):
    t0 = time.perf_counter()
    try:
        return copy.deepcopy(x, memo)
    finally:
        spent[0] += time.perf_counter() - t0
        calls[0] += 1

shim = types.SimpleNamespace(deepcopy=timed, copy=copy.copy)
try:   # this tree: the package's stand-in, timed where it calls copy.deepcopy
    from tvsmc import _jit
    _jit._install_inliner_copy()
    _jit._copy_module = shim
except AttributeError:   # a tree without it: numba's inliner calls copy.deepcopy itself
    from numba.core import inline_closurecall
    inline_closurecall.copy = shim
from tvsmc import scenarios, simulate
ex = scenarios.load(sys.argv[1]).cases[int(sys.argv[2])].experiment
t0 = time.perf_counter()
assert simulate(ex).ok
print(calls[0], f"{spent[0]:.3f}", f"{time.perf_counter() - t0:.3f}")
"""


def _child(script: str, scenario: str, case: int, src: str) -> list[str]:
    """Run ``script`` for one first ``simulate`` in a new process with an empty cache, on the tree ``src``."""
    with tempfile.TemporaryDirectory() as cache:
        p = subprocess.run([sys.executable, "-c", script, scenario, str(case)], env=_env(cache, src),
                           capture_output=True, text=True, timeout=1800)
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    return p.stdout.split()


def inliner(scenario: str, case: int, src: str) -> str:
    """(g): the inliner's block copies in a first ``simulate`` from an empty cache, for the tree ``src``."""
    n, spent, sim = _child(INLINER, scenario, case, src)
    return f"{int(n):,} block copies in {float(spent):.2f} s (simulate {float(sim):.1f} s)"


def lookups(scenario: str, case: int, src: str) -> str:
    """(f): numba's overload lookups in a first ``simulate`` from an empty cache, for the tree ``src``."""
    n, spent, sim, *built = _child(LOOKUPS, scenario, case, src)
    return f"{int(n):,} lookups in {float(spent):.2f} s (simulate {float(sim):.1f} s); values() dicts built: " \
        f"{', '.join(built) or 'none'}"


def _env(cache: str, src: str = str(SRC)) -> dict:
    path = os.pathsep.join([src] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))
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


def paired_first_simulate(scenario: str, case: int, other_src: str, pairs: int) -> list[tuple[float, float]]:
    """(this tree's, the other tree's) first ``simulate`` seconds, both processes started together."""
    out = []
    for _ in range(pairs):
        with tempfile.TemporaryDirectory() as c1, tempfile.TemporaryDirectory() as c2:
            envs = [_env(c1), _env(c2, other_src)]
            procs = [subprocess.Popen([sys.executable, "-c", FIRST, scenario, str(case)], env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True) for env in envs]
            res = [p.communicate(timeout=1800) for p in procs]
            for p, (_, err) in zip(procs, res):
                if p.returncode != 0:
                    raise RuntimeError(err)
            out.append(tuple(float(o.split()[1]) for o, _ in res))
    return out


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
    ap.add_argument("--against", metavar="SRC", help="(e) alone: side by side with the source tree SRC")
    ap.add_argument("--pairs", type=int, default=4, help="pairs of (e) per arm (default 4)")
    ap.add_argument("--lookups", action="store_true", help="(f) alone: numba's overload lookups (with --against: "
                    "that tree too)")
    ap.add_argument("--inliner", action="store_true", help="(g) alone: numba's inliner's block copies (with "
                    "--against: that tree too)")
    args = ap.parse_args(argv)
    print(f"first runs from an empty numba cache: cpus {os.cpu_count()}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.lookups or args.inliner:
        trees = [("this tree", str(SRC))] + ([(args.against, args.against)] if args.against else [])
        for name, scenario, case in (("two-link simulate", "step", 1), ("UR5 simulate", "ur5", 0)):
            for label, src in trees:
                figure = lookups(scenario, case, src) if args.lookups else inliner(scenario, case, src)
                print(f"{name:<22} {label}: {figure}")
        return 0
    if args.against:
        for name, scenario, case in (("two-link simulate", "step", 1), ("UR5 simulate", "ur5", 0)):
            pairs = paired_first_simulate(scenario, case, args.against, args.pairs)
            for mine, theirs in pairs:
                print(f"{name:<22} this tree {mine:6.2f} s, {args.against}: {theirs:6.2f} s, ratio {mine / theirs:.3f}")
            r = sorted(m / t for m, t in pairs)
            print(f"{name:<22} ratio this / that: median {r[len(r) // 2]:.3f}, range {r[0]:.3f}-{r[-1]:.3f}")
        return 0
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
