"""Figures of the generated C controller (tvsmc codegen): step time, code size, float vs double.

(a) Step time, double, two-link, the paper's TVSMC design (step scenario, case TVSMC): a C
    harness (built -O2 with the host compiler) times N calls of ``tvsmc_controller_step`` on
    the inputs of a recorded closed-loop run, against the numba law (``ctrl_update`` on the
    GSMC model) in a compiled loop over the same inputs, and the C law called from a compiled
    loop through the CController intrinsic (the simulator's path: bridge + function pointer).
    Target: one C step <= 0.2 us.
(b) Code size for a Cortex-M4F (float build, ``arm-none-eabi-gcc -O2 -mcpu=cortex-m4
    -mfpu=fpv4-sp-d16 -mfloat-abi=hard``): .text of the object and of ``step``. Target <= 8 KB.
(c) Closed loop, step and circle scenarios, forcing none / REA / TVSMC: the C law (double and
    float) in the loop against the numba loop: max |dq| [rad] and max |dIAE| per joint [rad s].
(d) Every law x {two-link, UR5} (the cases of the built-in compare / compare_ur5 scenarios, and
    Gao's reaching law with its defaults on the CT case's experiment):
    M4F .text of the float object, host step time of the double build (C harness), and the
    float build on QEMU's Cortex-M4 (mps2-an386): instructions per step (exact, QEMU's
    execution log) and the estimated cycles at CPI_ESTIMATE cycles per instruction against a
    1 kHz loop at 168 MHz. Targets: two-link <= 8 KB any law, UR5 GSMC <= 32 KB, UR5 GSMC
    host step <= 2 us, UR5 estimated cycles <= 50 % of 168,000.
(e) The on-target pipeline (tvsmc codegen --pipeline: encoder counts -> sensor estimator -> law ->
    DAC codes in one tvsmc_step) per sensor x arm: benchmarks/bench_pipeline.py.

    PYTHONPATH=src python benchmarks/bench_codegen.py            # about 30 s
    PYTHONPATH=src python benchmarks/bench_codegen.py --quick    # fewer repeats
    PYTHONPATH=src python benchmarks/bench_codegen.py --quick --laws-only --labels FxTSMC,Gao   # part (d), two laws
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import tempfile
import time
from importlib import resources
from pathlib import Path

import numpy as np

import tvsmc
from tvsmc import metrics
from tvsmc._jit import jit
from tvsmc.codegen import arm_object_size, build_controller, compile_c, generate, write_code
from tvsmc.control.base import ctrl_make_data, ctrl_update
from tvsmc.experiment_config import load_scenario

TARGET_STEP_US = 0.2
TARGET_TEXT = 8192
TARGET_TEXT_UR5 = 32768
TARGET_STEP_UR5_US = 2.0
#: cycles per instruction assumed for the estimate: the Cortex-M4 issues most integer and FPU
#: instructions in 1 cycle, loads/stores in 2, taken branches 2-4, VDIV/VSQRT 14; 2.0 is a
#: conservative average (no flash wait states counted beyond it).
CPI_ESTIMATE = 2.0
M4_HZ = 168e6
LOOP_HZ = 1e3
LABELS = ("TVSMC", "REA-GSMC", "SMC", "TSMC", "NTSMC", "NFTSMC", "STA", "CT", "PD+g",
          # this round's laws (issue 16): the compare cases, and Gao's reaching law (its defaults, on CT's experiment)
          "FxTSMC", "PdTSMC", "PTC", "ASTA", "ISMC", "SL-A", "Gao")

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "tvsmc_controller.h"

#define ROWS 1024

static void sort(double *x, long n)
{
    long i, j;
    for (i = 1; i < n; ++i) {
        double v = x[i];
        for (j = i - 1; j >= 0 && x[j] > v; --j) x[j + 1] = x[j];
        x[j + 1] = v;
    }
}

/* bench_main ROWS_FILE N REPEATS: median ns per tvsmc_controller_step over REPEATS runs of N steps,
   cycling over the rows (t q qd q_d qd_d qdd_d) of ROWS_FILE. */
int main(int argc, char **argv)
{
    FILE *fh;
    static double rows[ROWS][1 + 5 * TVSMC_N];
    static tvsmc_real in[ROWS][5][TVSMC_N], t_in[ROWS];
    tvsmc_real state[TVSMC_STATE_DIM] = {0}, u[TVSMC_N], diag[TVSMC_DIAG_DIM][TVSMC_N];
    long n_rows = 0, N, R, k, r;
    double best = 1e30, times[64], cpu[64], sink = 0.0;
    int i, j;
    if (argc != 4) return 2;
    N = atol(argv[2]);
    R = atol(argv[3]);
    if (R > 64) R = 64;
    fh = fopen(argv[1], "r");
    if (!fh) return 2;
    while (n_rows < ROWS) {
        for (j = 0; j < 1 + 5 * TVSMC_N; ++j)
            if (fscanf(fh, "%lf", &rows[n_rows][j]) != 1) goto done;
        ++n_rows;
    }
done:
    fclose(fh);
    if (n_rows == 0) return 2;
    for (k = 0; k < n_rows; ++k) {
        t_in[k] = (tvsmc_real)rows[k][0];
        for (i = 0; i < 5; ++i)
            for (j = 0; j < TVSMC_N; ++j) in[k][i][j] = (tvsmc_real)rows[k][1 + i * TVSMC_N + j];
    }
    tvsmc_controller_init(t_in[0], in[0][0], in[0][1], in[0][2], in[0][3], in[0][4], state);
    for (r = 0; r < R; ++r) {
        struct timespec a, b, ca, cb;
        long m = 0;
        clock_gettime(CLOCK_MONOTONIC, &a);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ca);
        for (k = 0; k < N; ++k) {
            tvsmc_controller_step(t_in[m], in[m][0], in[m][1], in[m][2], in[m][3], in[m][4], state, state, u, diag);
            sink += u[0];
            if (++m == n_rows) m = 0;
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cb);
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[r] = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)N;
        cpu[r] = ((double)(cb.tv_sec - ca.tv_sec) * 1e9 + (double)(cb.tv_nsec - ca.tv_nsec)) / (double)N;
        if (times[r] < best) best = times[r];
    }
    sort(times, R);
    sort(cpu, R);
    printf("%.3f %.3f %.3f %.17g\n", times[R / 2], best, cpu[R / 2], sink);
    return 0;
}
"""


@jit(_nrt=False)
def numba_loop(model, data, u, diag, t, rows_q, rows_qd, rows_qdes, rows_qd_d, rows_qdd_d, state, N):
    """N calls of the law's compiled ctrl_update, cycling over the rows (state in place; compiled like
    the simulator's loop, without reference counting, arrays allocated by the caller)."""
    sink = 0.0
    m = rows_q.shape[0]
    i = 0
    for _ in range(N):
        ctrl_update(model, data, t[i], rows_q[i], rows_qd[i], rows_qdes[i], rows_qd_d[i], rows_qdd_d[i], state, state,
                    u, diag)
        sink += u[0]
        i += 1
        if i == m:
            i = 0
    return sink


@jit
def make_data(model, n):
    return ctrl_make_data(model, n)


def scenario(name: str):
    return load_scenario(str(resources.files("tvsmc.scenarios") / f"{name}.toml"))


def experiment(name: str, forcing: str):
    base = scenario(name).case("TVSMC").experiment
    ctl = dataclasses.replace(base.controller, forcing=forcing)
    return dataclasses.replace(base, controller=ctl, config=dataclasses.replace(base.config, record_every=1))


def bench_step(work: Path, N: int, repeats: int) -> dict:
    ex = experiment("step", "time_varying")
    res = tvsmc.simulate(ex)
    q_d, qd_d, qdd_d = ex.reference.sample(res.t)
    rows = [np.ascontiguousarray(a[:1024]) for a in (res.t, res.q_meas, res.qd_meas, q_d, qd_d, qdd_d)]
    np.savetxt(work / "rows.txt", np.column_stack(rows), fmt="%.17g")
    src = work / "double"
    write_code(generate(ex.controller), src, force=True)
    (src / "bench_main.c").write_text(HARNESS)
    exe = compile_c([src / "bench_main.c", src / "tvsmc_controller.c"], src / "bench_main", flags=("-Wno-error",))
    out = subprocess.run([str(exe), str(work / "rows.txt"), str(N), str(repeats)], capture_output=True, text=True,
                         check=True).stdout.split()
    c_med, c_best, c_cpu = float(out[0]), float(out[1]), float(out[2])

    def compiled_loop(model):
        state = ex.controller.init(0.0, rows[1][0], rows[2][0], (rows[3][0], rows[4][0], rows[5][0]))
        work = (model, make_data(model, 2), np.empty(2), np.empty((3, 2)))
        numba_loop(*work, *rows, state, 1000)  # compile / warm up
        ts, cpu = [], []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            numba_loop(*work, *rows, state, N)
            cpu.append((time.process_time() - c0) / N * 1e9)
            ts.append((time.perf_counter() - t0) / N * 1e9)
        return statistics.median(ts), min(ts), statistics.median(cpu)

    nb = compiled_loop(ex.controller.compiled())
    cc = build_controller(ex.controller, work / "bridge")
    cl = compiled_loop(cc.compiled())
    # the whole simulated period (sensor, law, DAC, RK4 of the arm): simulate() with either law
    sim = {}
    for label, e in (("numba", ex), ("c", dataclasses.replace(ex, controller=cc))):
        tvsmc.simulate(e)
        cpu = []
        for _ in range(repeats):
            c0 = time.process_time()
            tvsmc.simulate(e)
            cpu.append((time.process_time() - c0) / res.t.size * 1e9)
        sim[label] = statistics.median(cpu)
    return dict(c=c_med, c_best=c_best, c_cpu=c_cpu, numba=nb[0], numba_best=nb[1], numba_cpu=nb[2], c_loop=cl[0],
                c_loop_best=cl[1], c_loop_cpu=cl[2], sim_numba=sim["numba"], sim_c=sim["c"])


def bench_size(work: Path) -> dict:
    out = {}
    for forcing in ("time_varying", "exponential", "none"):
        ctl = experiment("step", forcing).controller
        d = work / f"arm_{forcing}"
        write_code(generate(ctl, float32=True), d, force=True)
        out[forcing] = arm_object_size(d, d / "m4.o")
    return out


def bench_loop(work: Path) -> list:
    rows = []
    for name in ("step", "circle"):
        for forcing in ("none", "exponential", "time_varying"):
            ex = experiment(name, forcing)
            py = tvsmc.simulate(ex)
            iae_py = metrics.iae(py.t, py.e)
            row = [name, forcing]
            for f32 in (False, True):
                cc = build_controller(ex.controller, work / f"loop_{name}_{forcing}_{int(f32)}", float32=f32)
                r = tvsmc.simulate(dataclasses.replace(ex, controller=cc))
                assert r.ok, r.message
                row += [np.abs(r.q - py.q).max(), np.abs(metrics.iae(r.t, r.e) - iae_py).max(),
                        np.abs(r.u_cmd - py.u_cmd).max()]
            rows.append(row)
    return rows


def law_case(scn, label: str):
    """The experiment of case ``label`` of a compare scenario; ``"Gao"``: GaoReachingLaw (defaults) on CT's."""
    if label == "Gao":
        from tvsmc.control.gao import GaoReachingLaw

        ex = scn.case("CT").experiment
        return dataclasses.replace(ex, controller=GaoReachingLaw(ex.controller.model))
    return scn.case(label).experiment


def bench_laws(work: Path, N: int, repeats: int, m4_rows: int, labels=LABELS) -> list:
    """(arm, label, M4 .text, host ns per step (CPU, median), instructions per step (median, max) or None)."""
    from tvsmc.codegen.m4 import build_m4_replay, qemu_available, run_m4

    out = []
    for arm, name in (("two-link", "compare"), ("UR5", "compare_ur5")):
        try:
            scn = scenario(name)
        except (ValueError, ImportError) as exc:  # the urdf extra is missing
            print(f"    {arm}: skipped ({exc})")
            continue
        for label in labels:
            ex = law_case(scn, label)
            ex = dataclasses.replace(ex, config=dataclasses.replace(ex.config, record_every=1, T=0.2))
            d = work / f"laws_{arm}_{LABELS.index(label)}"
            write_code(generate(ex.controller, float32=True), d / "f32", force=True)
            size = arm_object_size(d / "f32", d / "m4.o")
            cf = build_controller(ex.controller, d / "f32", float32=True)
            res = tvsmc.simulate(dataclasses.replace(ex, controller=cf))
            q_d, qd_d, qdd_d = ex.reference.sample(res.t)
            rows = np.column_stack([res.t, res.q_meas, res.qd_meas, q_d, qd_d, qdd_d])
            write_code(generate(ex.controller), d / "f64", force=True)
            np.savetxt(d / "rows.txt", rows[:1024], fmt="%.17g")
            (d / "f64" / "bench_main.c").write_text(HARNESS)
            exe = compile_c([d / "f64" / "bench_main.c", d / "f64" / "tvsmc_controller.c"], d / "bench_main",
                            flags=("-Wno-error",))
            t = subprocess.run([str(exe), str(d / "rows.txt"), str(N), str(repeats)], capture_output=True, text=True,
                               check=True).stdout.split()
            ins = None
            if qemu_available():
                sel = rows[:: max(1, rows.shape[0] // m4_rows)][:m4_rows].astype(np.float32).astype(float)
                run = run_m4(build_m4_replay(d / "f32", sel, d / "m4", ex.controller.n), count=True)
                ins = (float(np.median(run.instructions)), int(run.instructions.max()))
            out.append((arm, label, size.text, float(t[2]), ins))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--laws-only", action="store_true", help="part (d) only")
    ap.add_argument("--labels", default=",".join(LABELS), help="part (d): the laws, comma-separated (default: all)")
    args = ap.parse_args()
    labels = tuple(x for x in args.labels.split(",") if x)
    unknown = sorted(set(labels) - set(LABELS))
    if unknown:
        ap.error(f"--labels: unknown law(s) {unknown}; allowed: {', '.join(LABELS)}")
    N, repeats = (200_000, 5) if args.quick else (2_000_000, 11)
    print(f"tvsmc {tvsmc.__version__}, load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory(prefix="tvsmc_bench_codegen_") as tmp:
        work = Path(tmp)
        if not args.laws_only:
            parts_abc(work, N, repeats)
        laws_table(work, N, repeats, args.quick, labels)
    print(f"\nload average {os.getloadavg()[0]:.2f}")
    from bench_pipeline import pipeline_table   # part (e), benchmarks/bench_pipeline.py

    with tempfile.TemporaryDirectory(prefix="tvsmc_bench_pipeline_") as tmp:
        pipeline_table(Path(tmp), N // 10, repeats, args.quick)


def parts_abc(work: Path, N: int, repeats: int) -> None:
    """Parts (a) to (c): the two-link GSMC step time, sizes and closed loop."""
    s = bench_step(work, N, repeats)
    print(f"\n(a) step time, double, two-link TVSMC, {N:,} steps x {repeats}: CPU time of the process per step "
          "(median), wall clock (median [best])")
    ok = "PASS" if s["c_cpu"] <= TARGET_STEP_US * 1e3 else "FAIL"
    print(f"    C harness, tvsmc_controller_step        {s['c_cpu']:7.1f} ns   wall {s['c']:7.1f} "
          f"[{s['c_best']:.1f}]"
          f"   target <= {TARGET_STEP_US * 1e3:.0f} ns: {ok}")
    print(f"    numba ctrl_update in a compiled loop     {s['numba_cpu']:7.1f} ns   wall {s['numba']:7.1f} "
          f"[{s['numba_best']:.1f}]   numba / C = {s['numba_cpu'] / s['c_cpu']:.1f}")
    print(f"    C via CController in a compiled loop     {s['c_loop_cpu']:7.1f} ns   wall {s['c_loop']:7.1f} "
          f"[{s['c_loop_best']:.1f}]   (bridge + function pointer, the simulator's path)")
    print(f"    simulate(), CPU per period (sensor, law, DAC, RK4): numba law {s['sim_numba']:.0f} ns, C law "
          f"{s['sim_c']:.0f} ns")
    print("\n(b) Cortex-M4F, float build, -O2 (bytes):")
    for forcing, sz in bench_size(work).items():
        print(f"    {forcing:13s} object .text {sz.text:5d}   step {sz.step:5d}   init "
              f"{sz.symbols.get('tvsmc_controller_init', 0):4d}   libm: {', '.join(sz.undefined)}   target "
              f"<= {TARGET_TEXT}: {'PASS' if sz.text <= TARGET_TEXT else 'FAIL'}")
    print("\n(c) closed loop, C law vs numba law (max over joints and time; IAE over the first second):")
    print(f"    {'scenario':8s} {'forcing':13s} {'double |dq|':>12s} {'|dIAE|':>9s} {'|du|':>9s}   "
          f"{'float |dq|':>11s} {'|dIAE|':>9s} {'|du|':>9s}")
    for r in bench_loop(work):
        print(f"    {r[0]:8s} {r[1]:13s} {r[2]:12.2e} {r[3]:9.2e} {r[4]:9.2e}   "
              f"{r[5]:11.2e} {r[6]:9.2e} {r[7]:9.2e}")


def laws_table(work: Path, N: int, repeats: int, quick: bool, labels=LABELS) -> None:
    """Part (d)."""
    print(f"\n(d) every law x arm: M4F float .text, host double step (CPU, median of {repeats} x {N // 10:,}), "
          f"QEMU Cortex-M4 instructions per step (median / max over the replay), estimated cycles at "
          f"CPI {CPI_ESTIMATE:g} and their share of a {LOOP_HZ:g} Hz period at {M4_HZ / 1e6:g} MHz")
    print(f"    {'arm':8s} {'law':9s} {'.text':>6s} {'host ns':>8s} {'instr med':>10s} {'max':>7s} "
          f"{'cycles':>8s} {'share':>6s}  verdict")
    for arm, label, text, ns, ins in bench_laws(work, N // 10, repeats, 25 if quick else 60, labels):
        checks = [text <= (TARGET_TEXT if arm == "two-link" else TARGET_TEXT_UR5)]
        if arm == "UR5" and label == "TVSMC":
            checks.append(ns <= TARGET_STEP_UR5_US * 1e3)
        if ins is None:
            cyc = share = float("nan")
            ins = (float("nan"), 0)
        else:
            cyc = CPI_ESTIMATE * ins[1]
            share = cyc / (M4_HZ / LOOP_HZ)
            if arm == "UR5":
                checks.append(share <= 0.5)
        print(f"    {arm:8s} {label:9s} {text:6d} {ns:8.1f} {ins[0]:10.0f} {ins[1]:7d} {cyc:8.0f} "
              f"{100 * share:5.1f}%  {'PASS' if all(checks) else 'FAIL'}")


if __name__ == "__main__":
    main()
