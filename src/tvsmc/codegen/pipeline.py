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

__all__ = ["PIPELINE_FILES", "MAX_APPLIED_DELAY", "generate_pipeline", "pipeline_rows", "pipeline_arm_size"]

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
