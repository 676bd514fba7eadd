"""Speed of the issue-16 laws and of the built-in comparison that now includes them.

(a) each new law's 1 s two-link run: ``simulate(ex)`` of the paper's step (12,209 control
    periods, the paper's hardware, payload 0.3 kg, model 0.2 kg) [ms], target <= 12 ms, with the
    ratio to TVSMC (the paper's GSMC) measured in the same process;
(b) ``reproduce compare`` as the built-in now is (15 laws) against the same comparison
    restricted to its 9 previous laws (the cases and [compare.tune] entries of the issue-16 laws
    removed from the same file), both run in this process after the laws are compiled; target:
    the whole comparison <= 2x its previous time.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_timelaws.py [--repeat 15] [--skip-compare] [--json]

Wall-clock timings on a shared machine (the load average is printed); medians and minima.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
import tomllib

import numpy as np

from tvsmc import (AdaptiveSuperTwistingSMC, Experiment, FixedTimeSMC, IntegralSMC, PredefinedTimeSMC,
                   PrescribedTimeControl, SlidingModeController, SlotineLiAdaptive, StepReference, TwoLinkArm,
                   simulate)

TARGET_RUN_MS = 12.0
NEW = ("FxTSMC", "PdTSMC", "PTC", "ASTA", "ISMC", "SL-A")


def laws(model):
    return {
        "TVSMC (baseline)": SlidingModeController(model, "time_varying"),
        "FxTSMC": FixedTimeSMC(model),
        "PdTSMC": PredefinedTimeSMC(model),
        "PTC": PrescribedTimeControl(model),
        "ASTA": AdaptiveSuperTwistingSMC(model),
        "ISMC": IntegralSMC(model, P={"m_p": 0.1}),
        "SL-A": SlotineLiAdaptive(model),
    }


def timed(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def _old_comparison_text(text: str) -> str:
    """The built-in comparison without the issue-16 laws (their cases and tune entries)."""
    lines, out, skip = text.splitlines(), [], False
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.strip() == "[[cases]]" and i + 1 < len(lines) and any(f'label = "{x}"' in lines[i + 1] for x in NEW):
            i += 3
            continue
        if any(ln.startswith(f"{x} =") or ln.startswith(f'"{x}" =') for x in NEW):
            i += 1
            continue
        out.append(ln)
        i += 1
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--skip-compare", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    model, plant = TwoLinkArm(payload=0.2), TwoLinkArm(payload=0.3)
    ref = StepReference((-math.pi / 2 + 1.0, 1.0))
    rows = []
    base = None
    for name, ctl in laws(model).items():
        ex = Experiment(plant, ctl, ref)
        simulate(ex)                                    # compile / load from the cache
        med, mn = timed(lambda: simulate(ex), args.repeat)
        if base is None:
            base = med
        rows.append({"law": name, "run_ms_median": 1e3 * med, "run_ms_min": 1e3 * mn, "ratio_to_tvsmc": med / base,
                     "target_ms": TARGET_RUN_MS, "within_target": 1e3 * med <= TARGET_RUN_MS})
    out = {"load_average": os.getloadavg(), "runs": rows}
    if not args.skip_compare:
        from tvsmc import scenarios
        from tvsmc.compare import load_comparison, run_comparison

        new_text = scenarios.text("compare")
        old_text = _old_comparison_text(new_text)
        n_old = len(tomllib.loads(old_text)["cases"])
        n_new = len(tomllib.loads(new_text)["cases"])
        times = {}
        for label, text in (("previous (9 laws)", old_text), ("now (15 laws)", new_text)):
            scn, cfg = load_comparison(text, "compare.toml")
            run_comparison(scn, cfg)                     # compiles every law once, fills the cache
            t0 = time.perf_counter()
            run_comparison(scn, cfg)
            times[label] = time.perf_counter() - t0
        out["compare"] = {"cases_previous": n_old, "cases_now": n_new, "seconds": times,
                          "ratio": times["now (15 laws)"] / times["previous (9 laws)"], "target_ratio": 2.0}
    if args.json:
        print(json.dumps(out))
        return
    print(f"load average {out['load_average']}")
    print(f"{'law':20s} {'median ms':>10s} {'min ms':>8s} {'x TVSMC':>8s}  target {TARGET_RUN_MS:g} ms")
    for r in rows:
        print(f"{r['law']:20s} {r['run_ms_median']:10.2f} {r['run_ms_min']:8.2f} {r['ratio_to_tvsmc']:8.2f}  "
              f"{'ok' if r['within_target'] else 'OVER'}")
    if "compare" in out:
        c = out["compare"]
        for k, v in c["seconds"].items():
            print(f"reproduce compare, {k}: {v:.1f} s")
        print(f"ratio now / previous: {c['ratio']:.2f} (target <= 2)")


if __name__ == "__main__":
    main()
