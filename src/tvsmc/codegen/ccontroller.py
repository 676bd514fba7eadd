"""The generated C controller as a :class:`~tvsmc.control.Controller`: C in the simulated loop.

:class:`CController` wraps a shared library built by :func:`tvsmc.codegen.build_shared`. Its
compiled model :class:`CModel` holds the *addresses* of the library's double entry points
(``tvsmc_bridge_init`` / ``tvsmc_bridge_step``) as integers, and its implementations of the
compiled interface of :mod:`tvsmc.control.base` call them through a numba intrinsic that casts
the integer to a function pointer (``inttoptr`` + ``call``). No address is baked into machine
code, so the kernel's disk cache stays valid across processes and libraries, and the C law runs
inside the same compiled loop (:func:`tvsmc.sim.kernel.run_closed_loop`) as the Python laws.

Memory safety: the C writes fixed-size arrays, so every call checks the sizes of the arrays it
passes (n joints, the state length, the diagnostics' shape) and, on a mismatch or a C error
(non-finite input), writes NaN instead of calling or after the call; the loop then stops with
status "non-finite torque".
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic, overload

from .._jit import OVERLOAD_OPTIONS, is_model
from ..control.base import Controller, ctrl_init, ctrl_make_data, ctrl_state_size, ctrl_update

__all__ = ["CController", "CModel"]


class CModel(NamedTuple):
    """Compiled model of :class:`CController`: entry-point addresses and sizes."""

    init_addr: int
    step_addr: int
    n: int
    state_size: int
    n_diag: int


def _c_array(ty) -> bool:
    return isinstance(ty, types.Array) and ty.dtype == types.float64 and ty.layout == "C"


def _call(context, builder, addr, t, arrays, array_types):
    dbl = ir.DoubleType()
    fnty = ir.FunctionType(ir.IntType(32), [dbl] + [dbl.as_pointer()] * len(arrays))
    fn = builder.inttoptr(addr, fnty.as_pointer())
    ptrs = [context.make_array(ty)(context, builder, val).data for ty, val in zip(array_types, arrays, strict=True)]
    return builder.call(fn, [t, *ptrs])


@intrinsic
def _c_init(typingctx, addr, t0, q, qd, q_d, qd_d, qdd_d, state):
    """``int tvsmc_bridge_init(double t0, double *q, ..., double *state)`` at address ``addr``."""
    arrays = (q, qd, q_d, qd_d, qdd_d, state)
    if not (isinstance(addr, types.Integer) and isinstance(t0, types.Float) and all(map(_c_array, arrays))):
        return None
    sig = types.int32(addr, t0, *arrays)

    def codegen(context, builder, signature, args):
        t = context.cast(builder, args[1], signature.args[1], types.float64)
        return _call(context, builder, args[0], t, args[2:], signature.args[2:])

    return sig, codegen


@intrinsic
def _c_step(typingctx, addr, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    """``int tvsmc_bridge_step(double t, double *q, ..., double *u, double *diag)`` at ``addr``."""
    arrays = (q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)
    if not (isinstance(addr, types.Integer) and isinstance(t, types.Float) and all(map(_c_array, arrays))):
        return None
    sig = types.int32(addr, t, *arrays)

    def codegen(context, builder, signature, args):
        tt = context.cast(builder, args[1], signature.args[1], types.float64)
        return _call(context, builder, args[0], tt, args[2:], signature.args[2:])

    return sig, codegen


# ---------------------------------------------------------------------- compiled interface
@overload(ctrl_state_size, jit_options=OVERLOAD_OPTIONS)
def _ol_state_size(model, n):
    if is_model(model, CModel):
        return lambda model, n: model.state_size


@overload(ctrl_make_data, jit_options=OVERLOAD_OPTIONS)
def _ol_make_data(model, n):
    if is_model(model, CModel):
        return lambda model, n: np.empty(0)


@overload(ctrl_init, jit_options=OVERLOAD_OPTIONS)
def _ol_init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    if is_model(model, CModel):
        def impl(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
            n = model.n
            ok = (q.size == n and qd.size == n and q_d.size == n and qd_d.size == n and qdd_d.size == n
                  and state.size == model.state_size)
            if ok:
                ok = _c_init(model.init_addr, t0, q, qd, q_d, qd_d, qdd_d, state) == 0
            if not ok:
                for i in range(state.size):
                    state[i] = np.nan
        return impl


@overload(ctrl_update, jit_options=OVERLOAD_OPTIONS)
def _ol_update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    if is_model(model, CModel):
        def impl(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
            n = model.n
            ok = (q.size == n and qd.size == n and q_d.size == n and qd_d.size == n and qdd_d.size == n
                  and u.size == n and state.size == model.state_size and new_state.size == model.state_size
                  and diag.shape[0] == model.n_diag and diag.shape[1] == n)
            if ok:
                ok = _c_step(model.step_addr, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag) == 0
            if not ok:
                for i in range(u.size):
                    u[i] = np.nan
        return impl


@dataclass(frozen=True, slots=True, eq=False)
class CController(Controller):
    """A controller whose law is generated C, loaded from a shared library.

    Parameters
    ----------
    library : path
        A library built by :func:`tvsmc.codegen.build_shared` (the generated
        ``tvsmc_controller.c`` plus the double bridge).

    Examples
    --------
    Build the C of a designed controller and run it in the simulator (needs a C compiler)::

        ctl_c = build_controller(ctl, "build/")           # tvsmc.codegen.build_controller
        res = tvsmc.simulate(dataclasses.replace(experiment, controller=ctl_c))
    """

    library: str
    _lib: object = field(init=False, repr=False, compare=False)
    _compiled_cache: CModel = field(init=False, repr=False, compare=False)
    _diag_names: tuple = field(init=False, repr=False, compare=False)
    _float32: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        path = Path(self.library)
        if not path.is_file():
            raise ValueError(f"CController: library = {str(path)!r} is invalid: no such file (build it with "
                             "tvsmc.codegen.build_shared)")
        try:
            lib = ctypes.CDLL(os.fspath(path.resolve()))
            for name in ("n", "state_size", "n_diag", "float32"):
                getattr(lib, f"tvsmc_bridge_{name}").restype = ctypes.c_int
            lib.tvsmc_bridge_diag_names.restype = ctypes.c_char_p
            init, step = lib.tvsmc_bridge_init, lib.tvsmc_bridge_step
        except (OSError, AttributeError) as exc:
            raise ValueError(f"CController: library = {str(path)!r} is invalid: not a tvsmc controller library "
                             f"({exc})") from None
        n, size, n_diag = lib.tvsmc_bridge_n(), lib.tvsmc_bridge_state_size(), lib.tvsmc_bridge_n_diag()
        names = tuple(x for x in lib.tvsmc_bridge_diag_names().decode().split(",") if x)
        if len(names) != n_diag:
            raise ValueError(f"CController: library = {str(path)!r} is invalid: {n_diag} diagnostics but names {names}")
        model = CModel(ctypes.cast(init, ctypes.c_void_p).value, ctypes.cast(step, ctypes.c_void_p).value, n, size,
                       n_diag)
        object.__setattr__(self, "library", os.fspath(path))
        object.__setattr__(self, "_lib", lib)  # keeps the library loaded while the controller lives
        object.__setattr__(self, "_compiled_cache", model)
        object.__setattr__(self, "_diag_names", names)
        object.__setattr__(self, "_float32", bool(lib.tvsmc_bridge_float32()))

    @property
    def n(self) -> int:
        return self._compiled_cache.n

    @property
    def state_size(self) -> int:
        return self._compiled_cache.state_size

    @property
    def diag_names(self) -> tuple[str, ...]:
        return self._diag_names

    @property
    def float32(self) -> bool:
        """Whether the C computes in float (``--float32``) rather than double."""
        return self._float32

    def compiled(self) -> CModel:
        return self._compiled_cache

    def __reduce__(self):
        # a ctypes handle does not pickle: a copy in another process loads the library again by path
        return (CController, (self.library,))

    def to_dict(self) -> dict:
        return {"library": self.library, "n": self.n, "state_size": self.state_size, "float32": self.float32}
