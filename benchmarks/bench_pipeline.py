"""Figures of the generated on-target pipeline (tvsmc codegen --pipeline): size, host step, M4 instructions.

Part (e) of bench_codegen.py (also runnable alone). For each sensor x law x arm case (the
chattering study's two-link cases, the filtering differentiator, the implicit TVSMC; the UR5's
TVSMC with the difference velocity, the differentiator and the observer):

* M4F .text of the float pipeline (``tvsmc_pipeline.o`` + ``tvsmc_controller.o``, -O2);
* host double ``tvsmc_step`` (counts in, DAC codes out): CPU ns per step, median of REPEATS runs
  of N steps over the counts of a recorded closed-loop run (the pipeline re-initialised at each
  wrap of the 1024 recorded periods);
* the float pipeline on QEMU's Cortex-M4 (mps2-an386): instructions per ``tvsmc_step`` (exact,
  QEMU's execution log; median and max over consecutive periods), cycles estimated at
  CPI_ESTIMATE against a 1 kHz loop at 168 MHz.

    PYTHONPATH=src python benchmarks/bench_pipeline.py [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import tvsmc
from tvsmc.codegen import compile_c, write_code
from tvsmc.codegen.pipeline import build_m4_pipeline_replay, generate_pipeline, pipeline_arm_size, pipeline_rows

CPI_ESTIMATE = 2.0
M4_HZ = 168e6
LOOP_HZ = 1e3

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "tvsmc_pipeline.h"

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

/* bench_pipeline ROWS_FILE N REPEATS: median CPU ns per tvsmc_step (pipeline_main's file format). */
int main(int argc, char **argv)
{
    FILE *fh;
    static tvsmc_pipeline p;
    static int32_t counts[ROWS][TVSMC_N];
    static tvsmc_real ref[ROWS][3][TVSMC_N];
    tvsmc_real q0[TVSMC_N];
    int32_t code[TVSMC_N];
    long n_rows = 0, N, R, k, r;
    double cpu[64];
    long sink = 0;
    int i, j;
    if (argc != 4) return 2;
    N = atol(argv[2]);
    R = atol(argv[3]);
    if (R > 64) R = 64;
    fh = fopen(argv[1], "r");
    if (!fh) return 2;
    for (i = 0; i < TVSMC_N; ++i) {
        double v;
        if (fscanf(fh, "%lf", &v) != 1) return 2;
        q0[i] = (tvsmc_real)v;
    }
    while (n_rows < ROWS) {
        long c;
        double v;
        for (i = 0; i < TVSMC_N; ++i) {
            if (fscanf(fh, "%ld", &c) != 1) goto done;
            counts[n_rows][i] = (int32_t)c;
        }
        for (j = 0; j < 3; ++j)
            for (i = 0; i < TVSMC_N; ++i) {
                if (fscanf(fh, "%lf", &v) != 1) goto done;
                ref[n_rows][j][i] = (tvsmc_real)v;
            }
        ++n_rows;
    }
done:
    fclose(fh);
    if (n_rows == 0) return 2;
    for (r = 0; r < R; ++r) {
        struct timespec ca, cb;
        long m = 0;
        tvsmc_pipeline_init(&p, q0);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ca);
        for (k = 0; k < N; ++k) {
            if (tvsmc_step(&p, counts[m], ref[m][0], ref[m][1], ref[m][2], code) != TVSMC_OK) return 3;
            sink += code[0];
            if (++m == n_rows) {
                m = 0;
                tvsmc_pipeline_init(&p, q0);
            }
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cb);
        cpu[r] = ((double)(cb.tv_sec - ca.tv_sec) * 1e9 + (double)(cb.tv_nsec - ca.tv_nsec)) / (double)N;
    }
    sort(cpu, R);
    printf("%.3f %ld\n", cpu[R / 2], sink);
    return 0;
}
"""


def _cases():
    """(arm, label, experiment) of the benchmark, built as tests/test_codegen_sensors.py builds them."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import test_codegen_sensors as t   # noqa: E402 (the test module's builders: one definition of the cases)

    out = [("two-link", f"TVSMC + {k}", t._two_link_experiment(k))
           for k in ("difference", "differentiator", "filtering", "observer")]
    out.append(("two-link", "TVSMC implicit + differentiator", t._two_link_experiment("implicit-tvsmc")))
    try:
        for k in ("difference", "differentiator", "observer"):
            out.append(("UR5", f"TVSMC + {k}", t._ur5_experiment(k)))
        out.append(("UR5", "TVSMC implicit + difference", t._ur5_experiment("implicit-tvsmc")))
    except BaseException as exc:   # pytest.skip (the urdf extra is missing) is a BaseException
        print(f"    UR5: skipped ({exc})")
    return out


def bench_pipelines(work: Path, N: int, repeats: int, m4_rows: int) -> list:
    """Rows (arm, label, M4 .text total, pipeline .text, host ns, (instr median, max) or None)."""
    from tvsmc.codegen.m4 import qemu_available, run_m4
    cases = _cases()
    from test_codegen_sensors import counts_of   # noqa: E402 (path set by _cases)

    rows = []
    for i, (arm, label, ex) in enumerate(cases):
        ex = dataclasses.replace(ex, config=dataclasses.replace(ex.config, T=min(ex.config.T, 0.1)))
        res = tvsmc.simulate(ex)
        counts = counts_of(ex, res)
        q_d, qd_d, qdd_d = ex.reference.sample(res.t)
        d = work / f"pipe_{i}"
        write_code(generate_pipeline(ex.controller, ex.hardware, ex.config.Ts, float32=True), d / "f32", force=True)
        size = pipeline_arm_size(d / "f32", d / "obj")
        write_code(generate_pipeline(ex.controller, ex.hardware, ex.config.Ts), d / "f64", force=True)
        (d / "rows.txt").write_text(pipeline_rows(ex.config.q0, counts[:1024], q_d[:1024], qd_d[:1024], qdd_d[:1024]))
        (d / "f64" / "bench_pipeline.c").write_text(HARNESS)
        exe = compile_c([d / "f64" / "bench_pipeline.c", d / "f64" / "tvsmc_pipeline.c", d / "f64" / "tvsmc_controller.c"],
                        d / "bench_pipeline", flags=("-Wno-error", f"-I{d / 'f64'}"))
        ns = float(subprocess.run([str(exe), str(d / "rows.txt"), str(N), str(repeats)], capture_output=True, text=True,
                                  check=True).stdout.split()[0])
        ins = None
        if qemu_available():
            k = m4_rows
            elf = build_m4_pipeline_replay(d / "f32", ex.config.q0, counts[:k], q_d[:k], qd_d[:k], qdd_d[:k], d / "m4")
            run = run_m4(elf, count=True)
            ins = (float(np.median(run.instructions)), int(run.instructions.max()))
        rows.append((arm, label, size["total"], size["pipeline"], ns, ins))
    return rows


def pipeline_table(work: Path, N: int, repeats: int, quick: bool) -> None:
    """Print part (e)."""
    print(f"\n(e) on-target pipeline (counts in, DAC codes out; tvsmc codegen --pipeline): M4F float .text (pipeline + "
          f"law objects, and the pipeline's own), host double tvsmc_step (CPU, median of {repeats} x {N:,}), QEMU "
          f"Cortex-M4 instructions per tvsmc_step (median / max over consecutive periods), estimated cycles at CPI "
          f"{CPI_ESTIMATE:g} and their share of a {LOOP_HZ:g} Hz period at {M4_HZ / 1e6:g} MHz")
    print(f"    {'arm':8s} {'case':32s} {'.text':>6s} {'(pipe)':>6s} {'host ns':>8s} {'instr med':>10s} {'max':>7s} "
          f"{'cycles':>8s} {'share':>6s}")
    for arm, label, text, ptext, ns, ins in bench_pipelines(work, N, repeats, 40 if quick else 120):
        if ins is None:
            ins, cyc, share = (float("nan"), 0), float("nan"), float("nan")
        else:
            cyc = CPI_ESTIMATE * ins[1]
            share = cyc / (M4_HZ / LOOP_HZ)
        print(f"    {arm:8s} {label:32s} {text:6d} {ptext:6d} {ns:8.1f} {ins[0]:10.0f} {ins[1]:7d} {cyc:8.0f} "
              f"{100 * share:5.1f}%")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    N, repeats = (20_000, 5) if args.quick else (200_000, 11)
    print(f"tvsmc {tvsmc.__version__}, load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory(prefix="tvsmc_bench_pipeline_") as tmp:
        pipeline_table(Path(tmp), N, repeats, args.quick)
    print(f"\nload average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
