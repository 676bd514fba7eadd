"""``Controller.step`` from Python (issue 19 item 3): per-call time for every law, arrays and lists.

For each law of the two-link arm (every registered law of the package; the eight of
``tests/test_laws.py`` with their tuned gains, the others with their defaults), after warm-up, the
median over batches of 500 calls of ``ctl.step(t, q, qd, (q_d, qd_d, qdd_d), state)`` with

* ``arrays``: float64 NumPy vectors (the fast path);
* ``lists``: Python lists of floats (the list path);

and, in the same process and interleaved, two floors that no Python-side step can beat: a
compiled no-op called with the same arguments (``entry floor``: numba's unboxing of the
model and the nine arrays), and three ``np.empty`` (the fresh outputs). Target: <= 2 us per
call for every law and both input kinds. The paper's control period is 81.92 us.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_step.py [--calls 100000]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numba
import numpy as np

from tvsmc import (ComputedTorque, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                   SlidingModeController, SuperTwistingSMC, TerminalSMC, TwoLinkArm)
from tvsmc._registry import components

TARGET_US = 2.0
Q0 = np.array([-math.pi / 2, 0.0])


def laws():
    arm = TwoLinkArm(payload=0.2)
    return {
        "gsmc (TVSMC)": SlidingModeController(arm, "time_varying", tf=0.8, tn=0.4),
        "smc": ConventionalSMC(arm, lam=20.0, K=0.12),
        "terminal": TerminalSMC(arm, eta=10.0),
        "nonsingular_terminal": NonsingularTerminalSMC(arm, eta=60.0),
        "fast_terminal": FastTerminalSMC(arm, eta=40.0),
        "super_twisting": SuperTwistingSMC(arm, c=10.0, k1=15.0, k2=150.0),
        "computed_torque": ComputedTorque.from_bandwidth(arm, 20.0),
        "pd_gravity": PDGravity.from_bandwidth(arm, 20.0, Q0 + 1.0),
        # the laws added since, with their defaults (every registered law: the target is for each)
        **{name: cls(arm) for name, cls in sorted(components("controller").items())
           if cls.__module__.startswith("tvsmc.") and name not in _TUNED},
    }


#: The laws above built with tuned gains (the others run with their class defaults).
_TUNED = ("gsmc", "smc", "terminal", "nonsingular_terminal", "fast_terminal", "super_twisting", "computed_torque",
          "pd_gravity")


@numba.njit(nogil=False)
def _noop(model, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    return 0


def per_call(fn, calls: int, batch: int = 500) -> float:
    for _ in range(2000):
        fn()
    ts = []
    for _ in range(max(1, calls // batch)):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        ts.append((time.perf_counter() - t0) / batch)
    return statistics.median(ts) * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=100_000)
    args = ap.parse_args(argv)
    print(f"Controller.step benchmark: python {sys.version.split()[0]}, numba {numba.__version__}, cpus {os.cpu_count()}, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    q, qd = Q0 + 0.1, np.array([0.2, -0.1])
    ref = (Q0 + 1.0, np.zeros(2), np.zeros(2))
    ql, qdl, refl = q.tolist(), qd.tolist(), tuple(r.tolist() for r in ref)
    rows = []
    worst = 0.0
    for name, ctl in laws().items():
        st = ctl.init(0.0, q, qd, ref)
        model = ctl.compiled()
        outs = (np.empty(st.size), np.empty(2), np.empty((len(ctl.diag_names), 2)))
        _noop(model, 0.0, q, qd, *ref, st, *outs)
        entry = next(iter(_noop.overloads.values())) if len(_noop.overloads) == 1 else \
            _noop.overloads[tuple(numba.typeof(a) for a in (model, 0.0, q, qd, *ref, st, *outs))]
        noop = entry.entry_point
        a = per_call(lambda: ctl.step(1e-3, q, qd, ref, st), args.calls)
        lst = per_call(lambda: ctl.step(1e-3, ql, qdl, refl, st), args.calls)
        fl = per_call(lambda: noop(model, 1e-3, q, qd, *ref, st, *outs), args.calls)
        em = per_call(lambda: (np.empty(st.size), np.empty(2), np.empty((len(ctl.diag_names), 2))), args.calls)
        worst = max(worst, a, lst)
        rows.append((name, a, lst, fl, em))
    print(f"{'law':<22} {'arrays us':>9} {'lists us':>9} {'entry floor':>11} {'3 empty':>8} {'arrays/target':>13} "
          f"{'lists/target':>12}")
    for name, a, lst, fl, em in rows:
        print(f"{name:<22} {a:9.2f} {lst:9.2f} {fl:11.2f} {em:8.2f} {a / TARGET_US:13.2f} {lst / TARGET_US:12.2f}")
    print(f"worst: {worst:.2f} us per call, target <= {TARGET_US} us: {'PASS' if worst <= TARGET_US else 'MISS'}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
