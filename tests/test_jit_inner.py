"""``tvsmc._jit.jit(inner=True)``: kernels only compiled code calls carry no Python wrapper, and a
call from Python still works (a twin with its wrapper, cached in files of its own).

The wrapper is looked up in the machine code (``get_pointer_to_function`` of numba's own wrapper
names); the results are compared with the arm's NumPy route (``TwoLinkArm.accel``, a solve of
M(q) q'' = tau - C(q, q') q' - g(q) written from the arm's fields), not with the kernel's source.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba
import numpy as np

from tvsmc.plants.two_link import TwoLinkArm, two_link_accel

Q, QD, TAU = [0.3, -0.7], [1.1, 0.4], [0.2, -0.05]

# compiled code calls the kernel (it compiles the inner version), then Python calls it directly
_BOTH = """
import json, sys
import numba, numpy as np
from tvsmc.plants.two_link import TwoLinkArm, two_link_accel

m = TwoLinkArm().compiled()
q, qd, tau = (np.array(x) for x in json.loads(sys.argv[1]))

@numba.njit
def caller(q, qd, tau, p, consts, out):
    two_link_accel(q, qd, tau, p, consts, out)

out = np.zeros(2)
if sys.argv[2] == "compiled":
    caller(q, qd, tau, m.p, m.consts, out)
else:
    two_link_accel(q, qd, tau, m.p, m.consts, out)
print(json.dumps(out.tolist()))
"""


def _wrappers(cres) -> tuple[int, int]:
    """Addresses of the Python (CPython) and C (cfunc) wrappers in a compile result; 0 = none."""
    lib, fd = cres.library, cres.fndesc
    return lib.get_pointer_to_function(fd.llvm_cpython_wrapper_name), lib.get_pointer_to_function(fd.llvm_cfunc_wrapper_name)


def _expected() -> np.ndarray:
    return TwoLinkArm().accel(np.array(Q), np.array(QD), np.array(TAU))


def test_compiled_callers_get_the_kernel_without_wrappers():
    m = TwoLinkArm().compiled()

    @numba.njit
    def caller(q, qd, tau, p, consts, out):
        two_link_accel(q, qd, tau, p, consts, out)

    out = np.zeros(2)
    caller(np.array(Q), np.array(QD), np.array(TAU), m.p, m.consts, out)
    np.testing.assert_allclose(out, _expected(), rtol=1e-12)
    inner = [two_link_accel.overloads[sig] for sig in two_link_accel.signatures]
    assert inner and all(_wrappers(c) == (0, 0) for c in inner)


def test_a_call_from_python_goes_to_a_twin_with_its_wrapper():
    m = TwoLinkArm().compiled()
    out = np.zeros(2)
    two_link_accel(np.array(Q), np.array(QD), np.array(TAU), m.p, m.consts, out)
    np.testing.assert_allclose(out, _expected(), rtol=1e-12)
    twin = two_link_accel._twin
    cpython, _ = _wrappers(twin.overloads[twin.signatures[0]])
    assert cpython != 0


def test_a_python_call_never_loads_the_inner_machine_code_from_the_cache(tmp_path):
    """A process compiles the kernel for compiled code, the next calls it from Python with the same
    cache: the inner entry (no wrapper) must not serve that call, which would crash."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    args = json.dumps([Q, QD, TAU])
    runs = [subprocess.run([sys.executable, "-c", _BOTH, args, how], env=env, capture_output=True, text=True,
                           timeout=600) for how in ("compiled", "python", "python")]
    for p in runs:
        assert p.returncode == 0, p.stderr[-2000:]
        np.testing.assert_allclose(json.loads(p.stdout), _expected(), rtol=1e-12)
    names = [f for _, _, fs in os.walk(tmp_path / "cache") for f in fs if "two_link_accel" in f]
    assert any("-py." in f for f in names) and any("-py." not in f for f in names), names
