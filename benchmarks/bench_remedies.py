"""Cost of the issue-15 remedies on the paper's 1 s run (issue 15, item 6).

The paper's step experiment (TVSMC, tf = 0.8, payload 0.2 kg, 12.2 kHz, Hardware.paper: about
12,209 control periods), timed with ``simulate`` after a warm-up run (compile excluded), the
median of ``--repeats`` runs, all in one process:

* baseline: the paper's loop (tachometer velocity, explicit switch);
* the same loop with the velocity from Levant's differentiator (order 2), the filtering
  differentiator (order 2, nf 1), the high-gain observer; and with the implicit switch.

Target: each remedy costs at most 1.3x the baseline (ratio printed; PASS/FAIL). Timings are
wall-clock on a shared machine: the load average is printed, and the ratios (measured in one
process, interleaved) are what to read.

    PYTHONPATH=src python benchmarks/bench_remedies.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from tvsmc import Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm, simulate
from tvsmc.hardware import FilteringDifferentiator, LevantDifferentiator, VelocityObserver

TARGET_RATIO = 1.3


def _experiments():
    arm = TwoLinkArm(payload=0.2)
    model = TwoLinkArm(payload=0.2)
    q0 = np.array([-math.pi / 2, 0.0])
    cfg = SimulationConfig(T=1.0, q0=q0)
    ref = StepReference(tuple(q0 + 1.0))

    def law(**kw):
        return SlidingModeController(model, "time_varying", K=[0.1, 0.02], D=[0.1, 0.02], P={"m_p": 0.1}, tf=0.8, **kw)

    def hw(sensor=None):
        return Hardware.paper() if sensor is None else Hardware.paper(sensor=sensor)

    return {
        "tachometer, explicit (baseline)": Experiment(arm, law(), ref, hw(), cfg),
        "differentiator (order 2)": Experiment(arm, law(), ref, hw(LevantDifferentiator(L=1e5)), cfg),
        "filtering differentiator (2, nf 1)": Experiment(arm, law(), ref, hw(FilteringDifferentiator(L=1e5)), cfg),
        "observer": Experiment(arm, law(), ref, hw(VelocityObserver(model, eps=0.005)), cfg),
        "implicit switch": Experiment(arm, law(discretisation="implicit"), ref, hw(), cfg),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args(argv)
    exps = _experiments()
    print(f"bench_remedies: load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; "
          f"{args.repeats} repeats, interleaved")
    for ex in exps.values():        # warm-up: compile (or load from the cache)
        assert simulate(ex).ok
    times = {k: [] for k in exps}
    for _ in range(args.repeats):
        for k, ex in exps.items():
            t0 = time.perf_counter()
            simulate(ex)
            times[k].append(time.perf_counter() - t0)
    base = statistics.median(times["tachometer, explicit (baseline)"])
    ok = True
    print(f"{'case':38s} {'median ms':>10s} {'ratio':>7s}  target <= {TARGET_RATIO}x")
    for k, ts in times.items():
        med = statistics.median(ts)
        r = med / base
        verdict = "" if k.endswith("(baseline)") else ("PASS" if r <= TARGET_RATIO else "FAIL")
        ok &= verdict != "FAIL"
        print(f"{k:38s} {1e3 * med:10.2f} {r:7.2f}  {verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
