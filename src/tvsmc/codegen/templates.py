"""The files around the controller: an example driver, a Makefile and the host bridge.

* ``example_main.c`` shows the calls (init once, step every period) and doubles as a replay
  driver: given a file of recorded inputs it steps the controller through them and prints every
  output, which is how the sanitizer test runs the C over a whole closed-loop run;
* ``Makefile``: the example, a shared library and an object for a Cortex-M4F;
* ``tvsmc_bridge.c`` (host builds only, not written by ``tvsmc codegen``): double-precision
  entry points for :class:`tvsmc.codegen.CController`, converting to and from ``tvsmc_real``.
"""

from __future__ import annotations

from .ctext import CPrecision

__all__ = ["example_main_c", "makefile", "bridge_c", "HOST_FLAGS", "ARM_FLAGS"]

#: Warnings every build of the generated controller passes (the code is C99 without extensions).
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
#: Host flags: IEEE semantics kept (no contraction into fused multiply-adds), like the compiled Python.
HOST_FLAGS = STRICT + ("-O2", "-ffp-contract=off")
#: Cortex-M4F: single-precision FPU, hard-float ABI; -Wdouble-promotion catches stray double maths.
ARM_FLAGS = STRICT + ("-O2", "-ffp-contract=off", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard",
                      "-Wdouble-promotion")


def example_main_c(head: str, n: int, state_size: int, diag_names: tuple, P: CPrecision) -> str:
    """``example_main.c``: a demonstration of the calls, and a replay driver."""
    zero = P.lit(0.0)
    # the demo prints sigma (GSMC) or the first diagnostic, if the law has one
    row = diag_names.index("sigma") if "sigma" in diag_names else 0
    demo_diag = ("" if not diag_names else
                 f'            printf("  {diag_names[row]}%d = %+.3e", i + 1, (double)diag[{row}][i]);\n')
    return f"""\
{head}
/* example_main.c: how to call the generated controller, and a replay driver.
 *
 *   ./example_main          steps the controller 10 periods (Ts = 0.08192 ms) with the arm held
 *                           0.1 rad below a fixed reference and prints t, u and sigma;
 *   ./example_main FILE     replays FILE: each line holds t, q[N], qd[N], q_d[N], qd_d[N], qdd_d[N]
 *                           ({1 + 5 * n} numbers); the first line initialises the controller. For every
 *                           line it prints u[N], new_state[{state_size}] and diag[{len(diag_names)}][N]
 *                           ({diag_names}) with 17 significant digits.
 * Exit status 0, or 1 on a malformed file or a controller error. */
#include <stdio.h>
#include <stdlib.h>

#include "tvsmc_controller.h"

static int replay(const char *path)
{{
    FILE *fh = fopen(path, "r");
    tvsmc_real in[5][TVSMC_N], state[TVSMC_STATE_DIM] = {{0}}, u[TVSMC_N], diag[TVSMC_DIAG_DIM][TVSMC_N];
    long line = 0;
    int i, j;
    if (fh == NULL) {{
        fprintf(stderr, "example_main: cannot open %s\\n", path);
        return 1;
    }}
    for (;;) {{
        double t, x;
        int rc;
        if (fscanf(fh, "%lf", &t) != 1) {{
            break;
        }}
        for (i = 0; i < 5; ++i) {{
            for (j = 0; j < TVSMC_N; ++j) {{
                if (fscanf(fh, "%lf", &x) != 1) {{
                    fprintf(stderr, "example_main: %s: line %ld is short\\n", path, line + 1);
                    fclose(fh);
                    return 1;
                }}
                in[i][j] = (tvsmc_real)x;
            }}
        }}
        if (line == 0 && tvsmc_controller_init((tvsmc_real)t, in[0], in[1], in[2], in[3], in[4], state) != TVSMC_OK) {{
            fprintf(stderr, "example_main: init failed at line 1\\n");
            fclose(fh);
            return 1;
        }}
        rc = tvsmc_controller_step((tvsmc_real)t, in[0], in[1], in[2], in[3], in[4], state, state, u, diag);
        if (rc != TVSMC_OK) {{
            fprintf(stderr, "example_main: step failed at line %ld (code %d)\\n", line + 1, rc);
            fclose(fh);
            return 1;
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("%.17g ", (double)u[i]);
        }}
        for (i = 0; i < TVSMC_STATE_SIZE; ++i) {{
            printf("%.17g ", (double)state[i]);
        }}
        for (i = 0; i < TVSMC_N_DIAG; ++i) {{
            for (j = 0; j < TVSMC_N; ++j) {{
                printf("%.17g ", (double)diag[i][j]);
            }}
        }}
        printf("\\n");
        ++line;
    }}
    fclose(fh);
    return line > 0 ? 0 : 1;
}}

static int demo(void)
{{
    const tvsmc_real Ts = {P.lit(0.08192e-3)};  /* the paper's control period [s] */
    tvsmc_real q[TVSMC_N], qd[TVSMC_N], q_d[TVSMC_N], qd_d[TVSMC_N], qdd_d[TVSMC_N];
    tvsmc_real state[TVSMC_STATE_DIM] = {{0}}, u[TVSMC_N], diag[TVSMC_DIAG_DIM][TVSMC_N];
    int i, k;
    for (i = 0; i < TVSMC_N; ++i) {{
        q_d[i] = {P.lit(0.5)};
        qd_d[i] = {zero};
        qdd_d[i] = {zero};
        q[i] = q_d[i] - {P.lit(0.1)};
        qd[i] = {zero};
    }}
    if (tvsmc_controller_init({zero}, q, qd, q_d, qd_d, qdd_d, state) != TVSMC_OK) {{
        return 1;
    }}
    for (k = 0; k < 10; ++k) {{
        /* on the robot: read q and qd, evaluate the reference at t, step, send u to the amplifiers */
        const tvsmc_real t = (tvsmc_real)k * Ts;
        if (tvsmc_controller_step(t, q, qd, q_d, qd_d, qdd_d, state, state, u, diag) != TVSMC_OK) {{
            return 1;
        }}
        printf("t = %.6f s", (double)t);
        for (i = 0; i < TVSMC_N; ++i) {{
            printf("  u%d = %+.6f N m", i + 1, (double)u[i]);
{demo_diag}        }}
        printf("\\n");
    }}
    return 0;
}}

int main(int argc, char **argv)
{{
    if (argc > 2) {{
        fprintf(stderr, "usage: %s [FILE]\\n", argv[0]);
        return 1;
    }}
    return argc == 2 ? replay(argv[1]) : demo();
}}
"""


def makefile(P: CPrecision) -> str:
    """``Makefile``: ``make`` (example), ``make lib`` (shared library), ``make arm`` (Cortex-M4F object)."""
    host = " ".join(HOST_FLAGS)
    arm = " ".join(ARM_FLAGS)
    note = "" if P.float32 else ("\n# (this is a double build: on a Cortex-M4F double maths runs in software; "
                                 "generate with --float32)")
    return f"""\
# Generated by tvsmc codegen.
#   make        the example driver (host), ./example_main
#   make lib    libtvsmc_controller.so (host)
#   make arm    tvsmc_controller_m4.o for a Cortex-M4F, and its size{note}
CC ?= cc
CFLAGS ?= {host}
ARM_CC ?= arm-none-eabi-gcc
ARM_CFLAGS ?= {arm}

all: example_main

example_main: example_main.c tvsmc_controller.c tvsmc_controller.h
\t$(CC) $(CFLAGS) -o $@ example_main.c tvsmc_controller.c -lm

lib: libtvsmc_controller.so

libtvsmc_controller.so: tvsmc_controller.c tvsmc_controller.h
\t$(CC) $(CFLAGS) -fPIC -shared -o $@ tvsmc_controller.c -lm

arm: tvsmc_controller_m4.o
\tarm-none-eabi-size tvsmc_controller_m4.o

tvsmc_controller_m4.o: tvsmc_controller.c tvsmc_controller.h
\t$(ARM_CC) $(ARM_CFLAGS) -c -o $@ tvsmc_controller.c

clean:
\trm -f example_main libtvsmc_controller.so tvsmc_controller_m4.o

.PHONY: all lib arm clean
"""


def bridge_c() -> str:
    """``tvsmc_bridge.c``: double entry points of the controller for the host (ctypes / numba).

    ``tvsmc_bridge_init`` and ``tvsmc_bridge_step`` have the signatures of
    ``tvsmc_controller_init`` / ``_step`` with every ``tvsmc_real`` replaced by ``double`` and
    ``diag`` flattened to ``double[TVSMC_N_DIAG * TVSMC_N]``; in a double build the conversions
    are exact copies.
    """
    return """\
/* tvsmc_bridge.c: double-precision entry points of the generated controller (host builds only). */
#include "tvsmc_controller.h"

int tvsmc_bridge_n(void);
int tvsmc_bridge_state_size(void);
int tvsmc_bridge_n_diag(void);
int tvsmc_bridge_float32(void);
const char *tvsmc_bridge_diag_names(void);
int tvsmc_bridge_init(double t0, const double *q, const double *qd, const double *q_d, const double *qd_d,
                      const double *qdd_d, double *state);
int tvsmc_bridge_step(double t, const double *q, const double *qd, const double *q_d, const double *qd_d,
                      const double *qdd_d, const double *state, double *new_state, double *u, double *diag);

int tvsmc_bridge_n(void) { return TVSMC_N; }
int tvsmc_bridge_state_size(void) { return TVSMC_STATE_SIZE; }
int tvsmc_bridge_n_diag(void) { return TVSMC_N_DIAG; }
int tvsmc_bridge_float32(void) { return TVSMC_FLOAT32; }
const char *tvsmc_bridge_diag_names(void) { return TVSMC_DIAG_NAMES; }

static void load(tvsmc_real in[5][TVSMC_N], const double *q, const double *qd, const double *q_d,
                 const double *qd_d, const double *qdd_d)
{
    int i;
    for (i = 0; i < TVSMC_N; ++i) {
        in[0][i] = (tvsmc_real)q[i];
        in[1][i] = (tvsmc_real)qd[i];
        in[2][i] = (tvsmc_real)q_d[i];
        in[3][i] = (tvsmc_real)qd_d[i];
        in[4][i] = (tvsmc_real)qdd_d[i];
    }
}

int tvsmc_bridge_init(double t0, const double *q, const double *qd, const double *q_d, const double *qd_d,
                      const double *qdd_d, double *state)
{
    tvsmc_real in[5][TVSMC_N], st[TVSMC_STATE_DIM];
    int i, rc;
    load(in, q, qd, q_d, qd_d, qdd_d);
    rc = tvsmc_controller_init((tvsmc_real)t0, in[0], in[1], in[2], in[3], in[4], st);
    if (rc == TVSMC_OK) {
        for (i = 0; i < TVSMC_STATE_SIZE; ++i) {
            state[i] = (double)st[i];
        }
    }
    return rc;
}

int tvsmc_bridge_step(double t, const double *q, const double *qd, const double *q_d, const double *qd_d,
                      const double *qdd_d, const double *state, double *new_state, double *u, double *diag)
{
    tvsmc_real in[5][TVSMC_N], st[TVSMC_STATE_DIM] = {0}, out[TVSMC_N], dg[TVSMC_DIAG_DIM][TVSMC_N];
    int i, j, rc;
    load(in, q, qd, q_d, qd_d, qdd_d);
    for (i = 0; i < TVSMC_STATE_SIZE; ++i) {
        st[i] = (tvsmc_real)state[i];
    }
    rc = tvsmc_controller_step((tvsmc_real)t, in[0], in[1], in[2], in[3], in[4], st, st, out, dg);
    if (rc == TVSMC_OK) {
        for (i = 0; i < TVSMC_STATE_SIZE; ++i) {
            new_state[i] = (double)st[i];
        }
        for (i = 0; i < TVSMC_N; ++i) {
            u[i] = (double)out[i];
            for (j = 0; j < TVSMC_N_DIAG; ++j) {
                diag[j * TVSMC_N + i] = (double)dg[j][i];
            }
        }
    }
    return rc;
}
"""
