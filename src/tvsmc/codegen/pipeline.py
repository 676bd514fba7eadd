"""The whole on-target pipeline as one ``tvsmc_step``: encoder counts in, DAC codes out.

:func:`generate_pipeline` writes, next to the controller of :func:`tvsmc.codegen.generate`,

* ``tvsmc_pipeline.h`` / ``tvsmc_pipeline.c``: the sensor's on-target part
  (:mod:`tvsmc.codegen.c_sensors`), the law (``tvsmc_controller_step``) and the DAC chained as
  the simulator's loop chains them (:mod:`tvsmc.sim.kernel`, steps 1-3): measure, control
  (``init`` at k = 0), saturate and quantise;
* ``pipeline_main.c``: a replay driver (``./pipeline_main FILE``);
* a Makefile with a ``pipeline`` target.

The computation delay of the hardware (``[hardware] delay_periods = d``) is physical on the
target: the code computed at t_k is what the board writes, and the board's timing makes it act
from t_(k+d). The pipeline keeps the last d + 1 applied torques only for a sensor that reads
the applied torque (the observer: over [t_(k-1), t_k] the arm felt the code computed at
t_(k-1-d), 0 before the first).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .c_sensors import dac_c, sensor_c
from .ctext import CPrecision
from .generate import CCode, generate
from .templates import ARM_FLAGS

__all__ = ["PIPELINE_FILES", "MAX_APPLIED_DELAY", "generate_pipeline", "pipeline_rows", "pipeline_arm_size",
           "build_m4_pipeline_replay", "M4_OUTPUTS"]

#: The files :func:`generate_pipeline` adds to the controller's.
PIPELINE_FILES = ("tvsmc_pipeline.h", "tvsmc_pipeline.c", "pipeline_main.c")
#: Longest computation delay [periods] for which the pipeline keeps the applied torques (observer).
MAX_APPLIED_DELAY = 64


def _head(code: CCode, what: str) -> str:
    return code.files["tvsmc_controller.h"].split("#ifndef", 1)[0].rstrip() + f"\n/* {what} */"


def generate_pipeline(controller, hardware, Ts: float, *, float32: bool = False, source: str = "") -> CCode:
    """The controller's C plus the on-target pipeline of ``hardware`` at the control period ``Ts``.

    Parameters
    ----------
    controller : Controller
        Any law :func:`tvsmc.codegen.generate` supports.
    hardware : tvsmc.hardware.Hardware
        Its sensor must have on-target C (:func:`tvsmc.codegen.c_sensors.sensor_c`) and its
        actuator be a DAC; its delay sets how far back the applied torque lies.
    Ts : float
        Control period [s] (> 0), baked in (the estimators' discretisation depends on it).
    float32 : bool
    source : str

    Returns
    -------
    CCode
        Files :data:`tvsmc.codegen.FILES` and :data:`PIPELINE_FILES`.

    Raises
    ------
    ValueError
        A sensor or actuator without on-target C (named), a delay longer than
        :data:`MAX_APPLIED_DELAY` with a sensor that reads the torque, a bad Ts.
    """
    Ts = float(Ts)
    if not (np.isfinite(Ts) and Ts > 0):
        raise ValueError(f"Ts = {Ts!r} is invalid: must be a finite period > 0 [s]")
    code = generate(controller, float32=float32, source=source)
    n = code.n
    P = CPrecision(bool(float32))
    sc = sensor_c(hardware.sensor, n, Ts, P)
    dc = dac_c(hardware.actuator, n, P)
    d = int(getattr(hardware.delay, "periods", 0))
    if sc.uses_torque and d > MAX_APPLIED_DELAY:
        raise ValueError(f"hardware.delay periods = {d} is invalid for the pipeline with sensor {sc.name!r}: it keeps "
                         f"at most {MAX_APPLIED_DELAY} periods of applied torque")
    ring = d + 1 if sc.uses_torque else 1
    head = _head(code, f"On-target pipeline: {sc.description}; {code.description}; {dc.description}.")
    header = f"""\
{head}
#ifndef TVSMC_PIPELINE_H
#define TVSMC_PIPELINE_H

#include <stdint.h>

#include "tvsmc_controller.h"

#define TVSMC_TS {P.lit(Ts, 'Ts')}  /* control period [s], baked into the estimator */
#define TVSMC_SENSOR_DIM {max(sc.state_size, 1)}  /* sensor state: {sc.state_layout} */
#define TVSMC_DELAY_PERIODS {d}  /* computation delay of the hardware [periods] */
#define TVSMC_APPLIED_DIM {ring}  /* applied torques kept ({'the sensor reads the torque applied over the last period' if sc.uses_torque else 'the sensor does not read the torque: telemetry only'}) */
#define TVSMC_DAC_BITS {dc.bits}

/* One instance of the pipeline (reentrant: several instances, each its own struct). */
typedef struct {{
    long k;                                     /* period index: t = k TVSMC_TS */
    int slot;                                   /* ring position of applied[] */
    tvsmc_real sensor[TVSMC_SENSOR_DIM];        /* the sensor's state */
    tvsmc_real law[TVSMC_STATE_DIM];            /* the law's state */
    tvsmc_real applied[TVSMC_APPLIED_DIM][TVSMC_N];  /* torques of the last codes [N m] */
    /* telemetry of the last step */
    tvsmc_real qm[TVSMC_N], qdm[TVSMC_N];       /* measured angle [rad] and rate [rad/s] */
    tvsmc_real u_cmd[TVSMC_N];                  /* the law's command [N m] */
    tvsmc_real u_dac[TVSMC_N];                  /* the torque of the DAC code [N m] */
    tvsmc_real diag[TVSMC_DIAG_DIM][TVSMC_N];   /* the law's diagnostics (TVSMC_DIAG_NAMES) */
}} tvsmc_pipeline;

/* Start: q0 [rad] is the joint angle at encoder count 0 (the encoders are zeroed at the start). */
void tvsmc_pipeline_init(tvsmc_pipeline *p, const tvsmc_real q0[TVSMC_N]);

/* One control period: raw encoder counts in, DAC codes out (-2^(bits-1) .. 2^(bits-1) - 1), with the
 * reference q_d, q_d', q_d'' at t = k Ts. Returns TVSMC_OK, or TVSMC_ERR_NONFINITE (no code written:
 * re-initialise). */
int tvsmc_step(tvsmc_pipeline *p, const int32_t counts[TVSMC_N], const tvsmc_real q_d[TVSMC_N],
               const tvsmc_real qd_d[TVSMC_N], const tvsmc_real qdd_d[TVSMC_N], int32_t dac_out[TVSMC_N]);

#endif /* TVSMC_PIPELINE_H */
"""
    zero = P.lit(0.0)
    source_c = f"""\
{head}
#include <math.h>

#include "tvsmc_pipeline.h"

/* ---- sensor: {sc.description} ---- */
{sc.constants}
{sc.helpers}
static void sensor_init(const tvsmc_real q0[TVSMC_N], tvsmc_real s[TVSMC_SENSOR_DIM])
{{
{sc.init_body}}}

static void sensor_measure(long k, const int32_t counts[TVSMC_N], const tvsmc_real u[TVSMC_N],
                           tvsmc_real s[TVSMC_SENSOR_DIM], tvsmc_real qm[TVSMC_N], tvsmc_real qdm[TVSMC_N])
{{
{sc.measure_body}}}

/* ---- actuator: {dc.description} ---- */
{dc.code}
void tvsmc_pipeline_init(tvsmc_pipeline *p, const tvsmc_real q0[TVSMC_N])
{{
    int i, j;
    p->k = 0;
    p->slot = 0;
    for (j = 0; j < TVSMC_SENSOR_DIM; ++j) {{
        p->sensor[j] = {zero};
    }}
    for (j = 0; j < TVSMC_STATE_DIM; ++j) {{
        p->law[j] = {zero};
    }}
    for (i = 0; i < TVSMC_N; ++i) {{
        for (j = 0; j < TVSMC_APPLIED_DIM; ++j) {{
            p->applied[j][i] = {zero};  /* nothing applied before the start */
        }}
        p->u_dac[i] = {zero};
    }}
    sensor_init(q0, p->sensor);
}}

int tvsmc_step(tvsmc_pipeline *p, const int32_t counts[TVSMC_N], const tvsmc_real q_d[TVSMC_N],
               const tvsmc_real qd_d[TVSMC_N], const tvsmc_real qdd_d[TVSMC_N], int32_t dac_out[TVSMC_N])
{{
    const tvsmc_real t = (tvsmc_real)p->k * TVSMC_TS;
    int i, rc;
    /* 1. sense; applied[slot] holds the torque of the code computed TVSMC_DELAY_PERIODS + 1 periods ago */
    sensor_measure(p->k, counts, p->applied[p->slot], p->sensor, p->qm, p->qdm);
    /* 2. control */
    if (p->k == 0) {{
        rc = tvsmc_controller_init({zero}, p->qm, p->qdm, q_d, qd_d, qdd_d, p->law);
        if (rc != TVSMC_OK) {{
            return rc;
        }}
    }}
    rc = tvsmc_controller_step(t, p->qm, p->qdm, q_d, qd_d, qdd_d, p->law, p->law, p->u_cmd, p->diag);
    if (rc != TVSMC_OK) {{
        return rc;
    }}
    for (i = 0; i < TVSMC_N; ++i) {{
        if (!isfinite(p->u_cmd[i])) {{
            return TVSMC_ERR_NONFINITE;
        }}
    }}
    /* 3. saturate and quantise */
    dac_apply(p->u_cmd, dac_out, p->u_dac);
    for (i = 0; i < TVSMC_N; ++i) {{
        p->applied[p->slot][i] = p->u_dac[i];
    }}
    p->slot = p->slot + 1 == TVSMC_APPLIED_DIM ? 0 : p->slot + 1;
    p->k += 1;
    return TVSMC_OK;
}}
"""
    files = dict(code.files)
    files["tvsmc_pipeline.h"] = header
    files["tvsmc_pipeline.c"] = source_c
    files["pipeline_main.c"] = _pipeline_main(head)
    files["Makefile"] = _makefile(code.files["Makefile"])
    return CCode(files, n, code.state_size, code.diag_names, code.float32,
                 f"{code.description}; pipeline: {sc.description}, {dc.description}")


def _pipeline_main(head: str) -> str:
    return f"""\
{head}
/* pipeline_main.c: replay driver of the pipeline.
 *   ./pipeline_main FILE   the first line of FILE holds q0[N] (the angles at count 0); every further line
 *                          counts[N] (integers), q_d[N], qd_d[N], qdd_d[N]. For every period it prints
 *                          qm[N] qdm[N] u_cmd[N] code[N] u_dac[N] diag[N_DIAG][N] with 17 significant digits.
 * Exit status 0, or 1 on a malformed file or a pipeline error. */
#include <stdio.h>

#include "tvsmc_pipeline.h"

static int read_reals(FILE *fh, tvsmc_real *x, int count)
{{
    int i;
    for (i = 0; i < count; ++i) {{
        double v;
        if (fscanf(fh, "%lf", &v) != 1) {{
            return 0;
        }}
        x[i] = (tvsmc_real)v;
    }}
    return 1;
}}

int main(int argc, char **argv)
{{
    static tvsmc_pipeline p;
    tvsmc_real q0[TVSMC_N], ref[3][TVSMC_N];
    int32_t counts[TVSMC_N], code[TVSMC_N];
    long line = 0;
    int i, j;
    FILE *fh;
    if (argc != 2) {{
        fprintf(stderr, "usage: %s FILE\\n", argv[0]);
        return 1;
    }}
    fh = fopen(argv[1], "r");
    if (fh == NULL || !read_reals(fh, q0, TVSMC_N)) {{
        fprintf(stderr, "pipeline_main: cannot read q0 from %s\\n", argv[1]);
        if (fh != NULL) {{
            fclose(fh);
        }}
        return 1;
    }}
    tvsmc_pipeline_init(&p, q0);
    for (;;) {{
        long c;
        int rc;
        if (fscanf(fh, "%ld", &c) != 1) {{
            break;
        }}
        counts[0] = (int32_t)c;
        for (i = 1; i < TVSMC_N; ++i) {{
            if (fscanf(fh, "%ld", &c) != 1) {{
                fprintf(stderr, "pipeline_main: line %ld is short\\n", line + 2);
                fclose(fh);
                return 1;
            }}
            counts[i] = (int32_t)c;
        }}
        if (!read_reals(fh, ref[0], 3 * TVSMC_N)) {{
            fprintf(stderr, "pipeline_main: line %ld is short\\n", line + 2);
            fclose(fh);
            return 1;
        }}
        rc = tvsmc_step(&p, counts, ref[0], ref[1], ref[2], code);
        if (rc != TVSMC_OK) {{
            fprintf(stderr, "pipeline_main: step failed at line %ld (code %d)\\n", line + 2, rc);
            fclose(fh);
            return 1;
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("%.17g ", (double)p.qm[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("%.17g ", (double)p.qdm[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("%.17g ", (double)p.u_cmd[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("%ld ", (long)code[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("%.17g ", (double)p.u_dac[i]);
        }}
        for (i = 0; i < TVSMC_N_DIAG; ++i) {{
            for (j = 0; j < TVSMC_N; ++j) {{
                printf("%.17g ", (double)p.diag[i][j]);
            }}
        }}
        printf("\\n");
        ++line;
    }}
    fclose(fh);
    return line > 0 ? 0 : 1;
}}
"""


def _makefile(base: str) -> str:
    arm = " ".join(ARM_FLAGS)
    extra = f"""
# the on-target pipeline (tvsmc codegen --pipeline): sensor, law and DAC in one tvsmc_step
pipeline: pipeline_main

pipeline_main: pipeline_main.c tvsmc_pipeline.c tvsmc_pipeline.h tvsmc_controller.c tvsmc_controller.h
\t$(CC) $(CFLAGS) -o $@ pipeline_main.c tvsmc_pipeline.c tvsmc_controller.c -lm

arm-pipeline: tvsmc_pipeline_m4.o tvsmc_controller_m4.o
\tarm-none-eabi-size tvsmc_pipeline_m4.o tvsmc_controller_m4.o

tvsmc_pipeline_m4.o: tvsmc_pipeline.c tvsmc_pipeline.h tvsmc_controller.h
\t$(ARM_CC) {arm} -c -o $@ tvsmc_pipeline.c

.PHONY: pipeline arm-pipeline
"""
    return base.replace("\trm -f example_main ", "\trm -f pipeline_main tvsmc_pipeline_m4.o example_main ") + extra


def pipeline_rows(q0, counts, q_d, qd_d, qdd_d) -> str:
    """The text of a replay file for ``pipeline_main`` (q0 (n,), counts (K, n) int, the reference (K, n) each)."""
    lines = [" ".join(repr(float(v)) for v in np.asarray(q0, dtype=float))]
    counts = np.asarray(counts)
    for k in range(counts.shape[0]):
        lines.append(" ".join([*(str(int(c)) for c in counts[k]),
                               *(repr(float(v)) for a in (q_d, qd_d, qdd_d) for v in a[k])]))
    return "\n".join(lines) + "\n"


def pipeline_arm_size(src_dir, out_dir) -> dict:
    """``.text`` [bytes] of the pipeline and the controller objects compiled for the Cortex-M4F (-O2).

    Returns ``{"pipeline": B, "controller": B, "total": B, "undefined": (symbols)}``.
    """
    from .build import _run

    src_dir, out_dir = Path(src_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sizes, undefined = {}, set()
    for name in ("tvsmc_pipeline", "tvsmc_controller"):
        obj = out_dir / f"{name}_m4.o"
        _run(["arm-none-eabi-gcc", *ARM_FLAGS, f"-I{src_dir}", "-c", "-o", str(obj), str(src_dir / f"{name}.c")])
        sizes[name.split("_")[1]] = int(_run(["arm-none-eabi-size", str(obj)]).splitlines()[1].split()[0])
        undefined |= {ln.split()[-1] for ln in _run(["arm-none-eabi-nm", "-u", str(obj)]).splitlines() if ln}
    undefined -= {"tvsmc_controller_init", "tvsmc_controller_step"}
    return {**sizes, "total": sizes["pipeline"] + sizes["controller"], "undefined": tuple(sorted(undefined))}


#: Outputs per period of the M4 replay, in order, each (N,): float bits, except ``code`` (int32 bits).
M4_OUTPUTS = ("qm", "qdm", "u_cmd", "code", "u_dac")


def _m4_driver(q0, counts, ref) -> str:
    P = CPrecision(True)
    rows = counts.shape[0]
    cbody = ",\n".join("    {" + ", ".join(str(int(c)) for c in r) + "}" for r in counts)
    rbody = ",\n".join("    {" + ", ".join(P.lit(v, f"ref[{k}][{j}]") for j, v in enumerate(r)) + "}"
                        for k, r in enumerate(ref))
    q0s = ", ".join(P.lit(v, "q0") for v in q0)
    return f"""\
/* Replay driver of the float pipeline on the Cortex-M4F: {rows} periods of recorded encoder counts and the
 * reference; prints per period the hex bits of qm[N], qdm[N], u_cmd[N], code[N] (int32), u_dac[N]. */
#include <stdint.h>
#include <string.h>

#include "tvsmc_pipeline.h"

#define ROWS {rows}
void semi_write0(const char *s);
void tvsmc_mark(int k);

static const tvsmc_real Q0[TVSMC_N] = {{{q0s}}};
static const int32_t COUNTS[ROWS][TVSMC_N] = {{
{cbody}
}};
static const tvsmc_real REF[ROWS][3 * TVSMC_N] = {{
{rbody}
}};

__attribute__((noinline)) void tvsmc_mark(int k)
{{
    __asm__ volatile("" : : "r"(k) : "memory");
}}

static char *hex(char *p, uint32_t b)
{{
    static const char digits[] = "0123456789abcdef";
    int i;
    for (i = 7; i >= 0; --i) {{
        *p++ = digits[(b >> (4 * i)) & 0xFu];
    }}
    *p++ = ' ';
    return p;
}}

static char *hexf(char *p, tvsmc_real x)
{{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return hex(p, b);
}}

int main(void)
{{
    static tvsmc_pipeline pipe;
    int32_t code[TVSMC_N];
    char line[9 * 5 * TVSMC_N + 2];
    int k, i;
    tvsmc_pipeline_init(&pipe, Q0);
    for (k = 0; k < ROWS; ++k) {{
        char *p = line;
        int rc;
        const tvsmc_real *r = REF[k];
        tvsmc_mark(k);
        rc = tvsmc_step(&pipe, COUNTS[k], r, r + TVSMC_N, r + 2 * TVSMC_N, code);
        tvsmc_mark(-1);
        if (rc != TVSMC_OK) {{
            return 2;
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            p = hexf(p, pipe.qm[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            p = hexf(p, pipe.qdm[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            p = hexf(p, pipe.u_cmd[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            p = hex(p, (uint32_t)code[i]);
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            p = hexf(p, pipe.u_dac[i]);
        }}
        *p++ = '\\n';
        *p = '\\0';
        semi_write0(line);
    }}
    return 0;
}}
"""


def build_m4_pipeline_replay(src_dir, q0, counts, q_d, qd_d, qdd_d, out_dir) -> Path:
    """Cross-compile the float pipeline of ``src_dir`` with a replay of the counts into an ELF for mps2-an386.

    Parameters
    ----------
    src_dir : path
        A float build of :func:`generate_pipeline` written by :func:`tvsmc.codegen.write_code`.
    q0 : ndarray, shape (n,)
    counts : ndarray of int, shape (K, n)
    q_d, qd_d, qdd_d : ndarray, shape (K, n)
    out_dir : path

    Returns
    -------
    Path of the ELF; run it with :func:`tvsmc.codegen.m4.run_m4` (``tvsmc_mark`` brackets each ``tvsmc_step``).
    """
    from .build import _run
    from .m4 import _LINKER, _STARTUP, ARM_CC, M4_FLAGS

    src_dir, out_dir = Path(src_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    counts = np.asarray(counts)
    ref = np.concatenate([np.asarray(a, dtype=float) for a in (q_d, qd_d, qdd_d)], axis=1)
    (out_dir / "m4_pipeline_main.c").write_text(_m4_driver(np.asarray(q0, dtype=float), counts, ref))
    (out_dir / "m4_startup.c").write_text(_STARTUP)
    (out_dir / "mps2_an386.ld").write_text(_LINKER)
    elf = out_dir / "pipeline_m4.elf"
    _run([ARM_CC, *M4_FLAGS, f"-I{src_dir}", "-nostartfiles", "-Wl,--gc-sections", "-T", str(out_dir / "mps2_an386.ld"),
          "-o", str(elf), str(out_dir / "m4_startup.c"), str(out_dir / "m4_pipeline_main.c"),
          str(src_dir / "tvsmc_pipeline.c"), str(src_dir / "tvsmc_controller.c"), "-lm", "-lc"])
    return elf
