"""The float build on an emulated Cortex-M4F: QEMU's ``mps2-an386`` board with semihosting.

:func:`build_m4_replay` cross-compiles the generated controller with a bare-metal replay
driver (its own vector table and reset handler, the FPU enabled, a recorded closed-loop run
baked in as a ``static const`` table of float inputs, outputs written through ARM
semihosting as the hex bits of each float: no stdio, no newlib syscalls) and links it for
the board's memory map; :func:`run_m4` runs it under ``qemu-system-arm -M mps2-an386`` and
returns the outputs, and optionally the exact number of instructions of each ``step``:
QEMU's execution log (``-d in_asm,exec,nochain``: each translation block's instructions, and
each run of a block) is counted between two calls of a marker function around each step.

Compiler flags: :data:`M4_FLAGS` (``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16
-mfloat-abi=hard -O2 -ffp-contract=off``): no fused multiply-adds, as on the host, so the two
float builds differ only where libm does (newlib's ``sinf`` / ``cosf`` / ``expf`` /
``logf`` against glibc's).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .build import CompileError, CompilerNotFound, _run
from .templates import STRICT

__all__ = ["M4_FLAGS", "QEMU", "qemu_available", "build_m4_replay", "run_m4", "M4Run"]

QEMU = "qemu-system-arm"
ARM_CC = "arm-none-eabi-gcc"
M4_FLAGS = STRICT + ("-O2", "-ffp-contract=off", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16",
                     "-mfloat-abi=hard", "-Wdouble-promotion", "-ffunction-sections", "-fdata-sections")

_LINKER = """\
/* mps2-an386 (Cortex-M4, QEMU): ZBT SSRAM1 for code at 0, SSRAM2 for data at 0x20000000 */
MEMORY
{
    CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(reset_handler)
SECTIONS
{
    .text : { KEEP(*(.vectors)) *(.text*) *(.rodata*) . = ALIGN(4); } > CODE
    .ARM.exidx : { *(.ARM.exidx*) } > CODE
    _sidata = LOADADDR(.data);
    .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > DATA AT > CODE
    .bss (NOLOAD) : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > DATA
    _estack = ORIGIN(DATA) + LENGTH(DATA);
}
"""

_STARTUP = r"""/* Bare-metal start-up for the replay driver: vector table, reset handler, semihosting. */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void reset_handler(void);
void fault_handler(void);
void semi_write0(const char *s);
void semi_exit(int code);

#define H(f) ((uintptr_t)(f))
__attribute__((section(".vectors"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)&_estack, H(reset_handler), H(fault_handler), H(fault_handler), H(fault_handler), H(fault_handler),
    H(fault_handler), 0, 0, 0, 0, H(fault_handler), H(fault_handler), 0, H(fault_handler), H(fault_handler)};

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semi_write0(const char *s) { (void)semihost(0x04, s); }  /* SYS_WRITE0 */

void semi_exit(int code)
{
    /* SYS_EXIT: ADP_Stopped_ApplicationExit (0x20026) or ADP_Stopped_RunTimeErrorUnknown (0x20023) */
    (void)semihost(0x18, (const void *)(uintptr_t)(code == 0 ? 0x20026 : 0x20023));
    for (;;) {
    }
}

void fault_handler(void)
{
    semi_write0("FAULT\n");
    semi_exit(3);
}

void reset_handler(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0;
    }
    /* CPACR: full access to the FPU (CP10, CP11), then synchronise */
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    semi_exit(main());
}
"""


def _driver(rows: np.ndarray, n: int) -> str:
    from .ctext import CPrecision

    P = CPrecision(True)
    body = ",\n".join("    {" + ", ".join(P.lit(v, f"input[{k}][{j}]") for j, v in enumerate(r)) + "}"
                      for k, r in enumerate(rows))
    return f"""\
/* Replay driver of the float build on the Cortex-M4F: the recorded inputs t, q, qd, q_d, qd_d, qdd_d of
 * {rows.shape[0]} periods; for each period prints the hex bits of u[N], new_state[STATE_SIZE], diag[N_DIAG][N]. */
#include <stdint.h>
#include <string.h>

#include "tvsmc_controller.h"

#define ROWS {rows.shape[0]}
void semi_write0(const char *s);
void tvsmc_mark(int k);

static const tvsmc_real INPUT[ROWS][1 + 5 * TVSMC_N] = {{
{body}
}};

/* a call the instruction count is taken between (its address is found with nm) */
__attribute__((noinline)) void tvsmc_mark(int k)
{{
    __asm__ volatile("" : : "r"(k) : "memory");
}}

static char *hex(char *p, tvsmc_real x)
{{
    static const char digits[] = "0123456789abcdef";
    uint32_t b;
    int i;
    memcpy(&b, &x, sizeof b);
    for (i = 7; i >= 0; --i) {{
        *p++ = digits[(b >> (4 * i)) & 0xFu];
    }}
    *p++ = ' ';
    return p;
}}

int main(void)
{{
    tvsmc_real state[TVSMC_STATE_DIM] = {{0}}, u[TVSMC_N], diag[TVSMC_DIAG_DIM][TVSMC_N];
    char line[9 * (TVSMC_N + TVSMC_STATE_SIZE + TVSMC_N_DIAG * TVSMC_N) + 2];
    int k, i, j;
    const tvsmc_real *r = INPUT[0];
    if (tvsmc_controller_init(r[0], r + 1, r + 1 + TVSMC_N, r + 1 + 2 * TVSMC_N, r + 1 + 3 * TVSMC_N,
                              r + 1 + 4 * TVSMC_N, state) != TVSMC_OK) {{
        return 1;
    }}
    for (k = 0; k < ROWS; ++k) {{
        char *p = line;
        int rc;
        r = INPUT[k];
        tvsmc_mark(k);
        rc = tvsmc_controller_step(r[0], r + 1, r + 1 + TVSMC_N, r + 1 + 2 * TVSMC_N, r + 1 + 3 * TVSMC_N,
                                   r + 1 + 4 * TVSMC_N, state, state, u, diag);
        tvsmc_mark(-1);
        if (rc != TVSMC_OK) {{
            return 2;
        }}
        for (i = 0; i < TVSMC_N; ++i) {{
            p = hex(p, u[i]);
        }}
        for (i = 0; i < TVSMC_STATE_SIZE; ++i) {{
            p = hex(p, state[i]);
        }}
        for (i = 0; i < TVSMC_N_DIAG; ++i) {{
            for (j = 0; j < TVSMC_N; ++j) {{
                p = hex(p, diag[i][j]);
            }}
        }}
        *p++ = '\\n';
        *p = '\\0';
        semi_write0(line);
    }}
    return 0;
}}
"""


def qemu_available() -> bool:
    """Whether ``qemu-system-arm`` and ``arm-none-eabi-gcc`` are installed."""
    return shutil.which(QEMU) is not None and shutil.which(ARM_CC) is not None


def build_m4_replay(src_dir: str | os.PathLike, rows, out_dir: str | os.PathLike, n: int) -> Path:
    """Cross-compile the float controller of ``src_dir`` with a replay of ``rows`` into an ELF for mps2-an386.

    Parameters
    ----------
    src_dir : path
        A float build written by :func:`tvsmc.codegen.write_code` (``generate(..., float32=True)``).
    rows : ndarray, shape (K, 1 + 5 n)
        Recorded inputs t, q, qd, q_d, qd_d, qdd_d of K periods (the first also initialises).
    out_dir : path
    n : int
        Joints.

    Returns
    -------
    Path of the ELF.
    """
    src_dir, out_dir = Path(src_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 1 + 5 * n:
        raise ValueError(f"rows has shape {rows.shape}, expected (K, {1 + 5 * n})")
    (out_dir / "m4_main.c").write_text(_driver(rows, n))
    (out_dir / "m4_startup.c").write_text(_STARTUP)
    (out_dir / "mps2_an386.ld").write_text(_LINKER)
    elf = out_dir / "replay_m4.elf"
    _run([ARM_CC, *M4_FLAGS, f"-I{src_dir}", "-nostartfiles", "-Wl,--gc-sections", "-T", str(out_dir / "mps2_an386.ld"),
          "-o", str(elf), str(out_dir / "m4_startup.c"), str(out_dir / "m4_main.c"), str(src_dir / "tvsmc_controller.c"),
          "-lm", "-lc"])
    return elf


@dataclass(frozen=True, slots=True)
class M4Run:
    """Result of :func:`run_m4`.

    Attributes
    ----------
    out : ndarray, shape (K, N + STATE_SIZE + N_DIAG N), float32
        u, the state after the step and diag, per period, as the target computed them.
    instructions : ndarray of int, shape (K,), or None
        Instructions executed by each ``tvsmc_controller_step`` call (with ``count=True``).
    """

    out: np.ndarray
    instructions: np.ndarray | None


#: QEMU 7.2's log with ``-d in_asm,exec,nochain``: a translation block's guest instructions when it is
#: translated ("IN: <symbol>", one "0x<pc>: ..." line per instruction), then a Trace line each time a
#: block runs ("Trace <cpu>: <host code> [<cs_base>/<pc>/<flags>/<cflags>] <symbol>")
_LOG_EVENT = re.compile(rb"^IN:[^\n]*\n((?:0x[0-9a-f]+:[^\n]*\n)+)|^Trace [^:\n]*: (0x[0-9a-f]+) \[[0-9a-f]+/([0-9a-f]+)/",
                        re.M)


def step_instructions(log: bytes, mark: int) -> np.ndarray:
    """Instructions of each step in a QEMU log written with ``-d in_asm,exec,nochain``.

    With ``nochain`` every run of a translation block is a Trace line, and a block runs whole
    (the replay takes no interrupt and no fault; a semihosting call ends its block). A block's
    size is the number of instruction lines of its translation (``in_asm``), which is logged
    right before the block first runs; the block is known afterwards by its host code address.
    The replay calls ``tvsmc_mark`` (at guest address ``mark``, the entry of a block) before and
    after every ``tvsmc_controller_step``: a step's count is the instructions of the blocks run
    from the first of the pair up to the second (exclusive), the same number as counting the
    lines of a ``-singlestep`` log, where every block is one instruction (checked on every law
    of both arms: docs/codegen.md). This log is 12 times shorter, and QEMU runs 11 times faster
    with it (UR5, 120 steps: 0.4 s against 4.7 s), since QEMU makes a ``write`` system call per
    line of its log: 2.3 million of them for the single-step log.

    Parameters
    ----------
    log : bytes
        The log's contents.
    mark : int
        Guest address of ``tvsmc_mark`` (the Thumb bit cleared).

    Returns
    -------
    ndarray of int64, one count per complete pair of marks.

    Raises
    ------
    ValueError
        If a block runs whose translation is not in the log.
    """
    size: dict[bytes, int] = {}    # host code address -> guest instructions of the block there
    pending = None                 # the size of the block translated last, not yet seen running
    counts, start, done = [], None, 0
    for m in _LOG_EVENT.finditer(log):
        if m.group(1) is not None:
            pending = m.group(1).count(b"\n")
            continue
        host = m.group(2)
        if pending is not None:
            size[host], pending = pending, None
        if host not in size:
            raise ValueError(f"QEMU log: the block at host address {host.decode()} runs before its translation "
                             "is logged (was the log written with -d in_asm,exec,nochain?)")
        if int(m.group(3), 16) == mark:
            if start is None:
                start = done
            else:
                counts.append(done - start)
                start = None
        done += size[host]
    return np.array(counts, dtype=np.int64)


def _symbol(elf: Path, name: str) -> int:
    for line in _run(["arm-none-eabi-nm", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16) & ~1
    raise CompileError(f"{elf}: no symbol {name}")


def run_m4(elf: str | os.PathLike, *, count: bool = False, timeout: float = 300.0) -> M4Run:
    """Run a replay ELF of :func:`build_m4_replay` under ``qemu-system-arm -M mps2-an386``.

    Parameters
    ----------
    elf : path
    count : bool
        Also count the instructions of every step (:func:`step_instructions` on QEMU's
        execution log; slower, keep the replay short).
    timeout : float
        Seconds before QEMU is stopped.
    """
    if shutil.which(QEMU) is None:
        raise CompilerNotFound(f"{QEMU} is not installed (Debian: qemu-system-arm)")
    elf = Path(elf)
    with tempfile.TemporaryDirectory() as tmp:
        log, console = Path(tmp) / "exec.log", Path(tmp) / "console.txt"
        cmd = [QEMU, "-M", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none", "-serial", "none",
               "-chardev", f"file,id=semi,path={console}", "-semihosting-config", "enable=on,target=native,chardev=semi",
               "-kernel", str(elf)]
        if count:
            cmd += ["-d", "in_asm,exec,nochain", "-D", str(log)]
        try:
            proc = subprocess.run(cmd, capture_output=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise CompileError(f"{' '.join(cmd)} did not finish in {timeout:g} s") from None
        if proc.returncode != 0:
            raise CompileError(f"{' '.join(cmd)} failed (exit {proc.returncode}):\n"
                               f"{proc.stderr.decode(errors='replace')}{proc.stdout.decode(errors='replace')[-2000:]}")
        lines = [ln.split() for ln in console.read_text().splitlines() if ln.strip()]
        out = np.array([[int(w, 16) for w in ln] for ln in lines], dtype=np.uint32).view(np.float32)
        counts = None
        if count:
            counts = step_instructions(log.read_bytes(), _symbol(elf, "tvsmc_mark"))
    return M4Run(out, counts)
