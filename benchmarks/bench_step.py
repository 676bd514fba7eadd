"""``Controller.step`` and ``Controller.stepper().step`` from Python (issue 19 item 3): per-call time, every law.

For each law of the two-link arm (every registered law of the package; the eight of
``tests/test_laws.py`` with their tuned gains, the others with their defaults), after warm-up, the
median over batches of 500 calls, the variants interleaved batch by batch in one process (so the
ratios see the same load), of

* ``step``: ``ctl.step(t, q, qd, (q_d, qd_d, qdd_d), state)``, fresh outputs on every call;
* ``stepper``: ``stepper.step(...)`` with the same arguments, ``stepper = ctl.stepper()``, which
  writes into its own preallocated outputs (the state passed is its own ``new_state``, the
  real-time pattern);

each with float64 NumPy vectors (``arrays``) and with Python lists of floats (``lists``), and the
ratio stepper/step. Floors, measured the same way: a compiled no-op called with ``step``'s
arguments (``step floor``: numba's unboxing of the model and the ten arrays), three ``np.empty``
(``step``'s fresh outputs), and the stepper's own floors: a no-op compiled entry with its
arguments (the context handle, t and six arrays: ``stepper floor``), and for lists the packing
of the five lists into its buffer plus a no-op with (handle, t, state) (``list floor``). Target:
<= 2 us per call for every law and both input kinds (met by the stepper; ``step`` itself keeps
allocating). The paper's control period is 81.92 us.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_step.py [--calls 100000] [--ablate] [--ur5]

``--ablate`` also times, for the GSMC law, the alternatives the stepper was chosen from: its
bare compiled entry, the same through numba's dispatcher, with reference counting, with the
law's scratch allocated per call, with the model, scratch and outputs as arguments instead of
a context, the arrays copied into the 5 n buffer in Python, and three ways to convert lists.
``--ur5`` adds the UR5 of ``bench_tree.py`` (n = 6; not a target row: there the law's own
arithmetic, RNEA and regressor, is most of the call).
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


@numba.njit(nogil=False, _nrt=False)
def _noop_ctx(ctx, t, q, qd, q_d, qd_d, qdd_d, state):
    return 0


@numba.njit(nogil=False, _nrt=False)
def _noop_ctx_flat(ctx, t, state):
    return 0


def _entry(disp, *args):
    disp(*args)
    return disp.overloads[tuple(numba.typeof(a) for a in args)].entry_point


def per_call(fns, calls: int, batch: int = 500) -> list[float]:
    """Median time per call [us] of each function, their batches interleaved."""
    for fn in fns:
        for _ in range(2000):
            fn()
    ts = [[] for _ in fns]
    for _ in range(max(1, calls // batch)):
        for fn, out in zip(fns, ts):
            t0 = time.perf_counter()
            for _ in range(batch):
                fn()
            out.append((time.perf_counter() - t0) / batch)
    return [statistics.median(x) * 1e6 for x in ts]


def ablation(calls: int) -> None:
    """The alternatives the stepper was chosen from, for the GSMC law: bare compiled entries and input copies."""
    from tvsmc.control.base import _step_checked, ctrl_make_data
    from tvsmc.control.stepper import _context_open

    @numba.njit(nogil=False)
    def run_nrt(ctx, t, q, qd, q_d, qd_d, qdd_d, state):  # the stepper's entry with reference counting
        model, data, x, u, new_state, diag = _context_open(ctx)
        return _step_checked(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)

    @numba.njit(nogil=False)
    def run_alloc(ctx, t, q, qd, q_d, qd_d, qdd_d, state):  # ... and the law's scratch allocated per call
        model, data, x, u, new_state, diag = _context_open(ctx)
        return _step_checked(model, ctrl_make_data(model, u.size), t, q, qd, q_d, qd_d, qdd_d, state, new_state, u,
                             diag)

    @numba.njit(nogil=False, _nrt=False)
    def run_args(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):  # no context: all as arguments
        return _step_checked(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)

    @numba.njit
    def make_data(model, n):
        return ctrl_make_data(model, n)

    name, ctl = next(iter(laws().items()))
    q, qd = Q0 + 0.1, np.array([0.2, -0.1])
    ref = (Q0 + 1.0, np.zeros(2), np.zeros(2))
    ql, qdl, refl = q.tolist(), qd.tolist(), tuple(r.tolist() for r in ref)
    stepper = ctl.stepper()
    st = stepper.new_state
    st[:] = ctl.init(0.0, q, qd, ref)
    ctx, run, flat, x, pack = stepper._ctx, stepper._run, stepper._flat, stepper._x, stepper._pack
    model, data = ctl.compiled(), make_data(ctl.compiled(), 2)
    u, diag = stepper.u, stepper.diag
    nrt = _entry(run_nrt, ctx, 1e-3, q, qd, *ref, st)
    alloc = _entry(run_alloc, ctx, 1e-3, q, qd, *ref, st)
    args = _entry(run_args, model, data, 1e-3, q, qd, *ref, st, st, u, diag)
    q_d, qd_d, qdd_d = ref

    def copy_in():
        x[0:2] = q
        x[2:4] = qd
        x[4:6] = q_d
        x[6:8] = qd_d
        x[8:10] = qdd_d
        return flat(ctx, 1e-3, st)

    variants = {
        "stepper.step (arrays)": lambda: stepper.step(1e-3, q, qd, ref, st),
        "its entry alone (handle, t, 6 arrays; no refcounts)": lambda: run(ctx, 1e-3, q, qd, q_d, qd_d, qdd_d, st),
        "the same through numba's dispatcher": lambda: stepper_dispatch(ctx, 1e-3, q, qd, q_d, qd_d, qdd_d, st),
        "the entry with reference counting": lambda: nrt(ctx, 1e-3, q, qd, q_d, qd_d, qdd_d, st),
        "... and the scratch allocated per call": lambda: alloc(ctx, 1e-3, q, qd, q_d, qd_d, qdd_d, st),
        "no context: model, scratch, outputs as arguments": lambda: args(model, data, 1e-3, q, qd, q_d, qd_d, qdd_d, st,
                                                                          st, u, diag),
        "arrays copied into the 5n buffer, then (handle, t, state)": copy_in,
        "stepper.step (lists)": lambda: stepper.step(1e-3, ql, qdl, refl, st),
        "lists: struct.pack_into the buffer": lambda: pack(x, 0, *ql, *qdl, *refl[0], *refl[1], *refl[2]),
        "lists: x[:] = the joined list": lambda: x.__setitem__(slice(None), [*ql, *qdl, *refl[0], *refl[1], *refl[2]]),
        "lists: np.array of the joined list": lambda: np.array([*ql, *qdl, *refl[0], *refl[1], *refl[2]], np.float64),
        "the type fingerprint of the six arrays": lambda: _fingerprint((q, qd, q_d, qd_d, qdd_d, st)),
    }
    from tvsmc.control.stepper import _run as stepper_dispatch
    from numba._dispatcher import compute_fingerprint as _fingerprint

    times = per_call(list(variants.values()), calls)
    print(f"\nablation, {name} (us per call, interleaved):")
    for label, t in zip(variants, times):
        print(f"  {label:<60} {t:6.2f}")


def ur5(calls: int) -> None:
    """ctl.step and the stepper for the UR5 of ``bench_tree.py`` (n = 6, GSMC with the payload regressor)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import bench_tree

    ctl = bench_tree.experiment().controller
    n = ctl.n
    q, qd = bench_tree.Q0 + 0.1, np.full(n, 0.2)
    ref = (bench_tree.Q0 + 0.3, np.zeros(n), np.zeros(n))
    ql, qdl, refl = q.tolist(), qd.tolist(), tuple(r.tolist() for r in ref)
    st = ctl.init(0.0, q, qd, ref)
    stepper = ctl.stepper()
    own = stepper.new_state
    own[:] = st
    ctx = stepper._ctx
    noop_ctx = _entry(_noop_ctx, ctx, 0.0, q, qd, *ref, st)
    a, sa, lst, sl, entry, fl = per_call([
        lambda: ctl.step(1e-3, q, qd, ref, st),
        lambda: stepper.step(1e-3, q, qd, ref, own),
        lambda: ctl.step(1e-3, ql, qdl, refl, st),
        lambda: stepper.step(1e-3, ql, qdl, refl, own),
        lambda: stepper._run(ctx, 1e-3, q, qd, *ref, own),
        lambda: noop_ctx(ctx, 1e-3, q, qd, *ref, own),
    ], calls)
    print(f"\nUR5 (n = 6), GSMC with the payload regressor [us per call]: step arrays {a:.2f}, stepper {sa:.2f} "
          f"(ratio {sa / a:.2f}); step lists {lst:.2f}, stepper {sl:.2f} (ratio {sl / lst:.2f}); the stepper's "
          f"compiled entry alone {entry:.2f} (the law itself: {entry - fl:.2f} over a no-op's {fl:.2f})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--ablate", action="store_true", help="also time the alternatives (GSMC)")
    ap.add_argument("--ur5", action="store_true", help="also the UR5 of bench_tree.py (needs tvsmc[urdf])")
    args = ap.parse_args(argv)
    print(f"Controller.step / stepper benchmark: python {sys.version.split()[0]}, numba {numba.__version__}, "
          f"cpus {os.cpu_count()}, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    q, qd = Q0 + 0.1, np.array([0.2, -0.1])
    ref = (Q0 + 1.0, np.zeros(2), np.zeros(2))
    ql, qdl, refl = q.tolist(), qd.tolist(), tuple(r.tolist() for r in ref)
    rows = []
    for name, ctl in laws().items():
        st = ctl.init(0.0, q, qd, ref)
        stepper = ctl.stepper()
        own = stepper.new_state
        own[:] = st
        model = ctl.compiled()
        outs = (np.empty(st.size), np.empty(2), np.empty((len(ctl.diag_names), 2)))
        noop = _entry(_noop, model, 0.0, q, qd, *ref, st, *outs)
        ctx = stepper._ctx
        noop_ctx = _entry(_noop_ctx, ctx, 0.0, q, qd, *ref, st)
        noop_flat = _entry(_noop_ctx_flat, ctx, 0.0, st)
        pack, x = stepper._pack, stepper._x
        n_diag = len(ctl.diag_names)

        def list_floor():
            pack(x, 0, *ql, *qdl, *refl[0], *refl[1], *refl[2])
            return noop_flat(ctx, 1e-3, own)

        times = per_call([
            lambda: ctl.step(1e-3, q, qd, ref, st),
            lambda: stepper.step(1e-3, q, qd, ref, own),
            lambda: ctl.step(1e-3, ql, qdl, refl, st),
            lambda: stepper.step(1e-3, ql, qdl, refl, own),
            lambda: noop(model, 1e-3, q, qd, *ref, st, *outs),
            lambda: (np.empty(st.size), np.empty(2), np.empty((n_diag, 2))),
            lambda: noop_ctx(ctx, 1e-3, q, qd, *ref, own),
            list_floor,
        ], args.calls)
        rows.append((name, *times))
    print(f"{'law':<24} {'step arrays':>11} {'stepper':>8} {'ratio':>6} {'step lists':>10} {'stepper':>8} {'ratio':>6} "
          f"{'step floor':>10} {'3 empty':>8} {'stepper floor':>13} {'list floor':>10}   [us per call]")
    for name, a, sa, lst, sl, fl, em, sfl, lfl in rows:
        print(f"{name:<24} {a:11.2f} {sa:8.2f} {sa / a:6.2f} {lst:10.2f} {sl:8.2f} {sl / lst:6.2f} {fl:10.2f} {em:8.2f} "
              f"{sfl:13.2f} {lfl:10.2f}")
    worst_step = max(max(r[1], r[3]) for r in rows)
    worst = max(max(r[2], r[4]) for r in rows)
    print(f"worst Controller.step: {worst_step:.2f} us per call (fresh outputs on every call)")
    print(f"worst stepper.step: {worst:.2f} us per call, target <= {TARGET_US} us: "
          f"{'PASS' if worst <= TARGET_US else 'MISS'}")
    if args.ablate:
        ablation(args.calls)
    if args.ur5:
        ur5(args.calls)
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
