"""A pre-bound control step for real-time loops from Python (:meth:`Controller.stepper`).

:meth:`Controller.step` allocates its three outputs and the law's scratch on every call, and
numba unboxes the law's compiled model (a tuple of arrays) and ten arrays per call. A
:class:`Stepper` does that work once: its context (the model, the law's scratch
``ctrl_make_data(model, n)``, a (5 n,) input buffer for the list path, and the outputs ``u``,
``new_state``, ``diag``) lives in compiled memory, and each call passes only a handle to it
(an address, unboxed in a few nanoseconds), the time, the inputs and the state. The compiled
step is the same :func:`tvsmc.control._interface._step_checked` that :meth:`Controller.step`
calls: the same machine code and the same bits.

The entries run without reference counting (``_nrt=False``): numba then unboxes an array
argument without allocating a record for it, which halves the cost of passing the arrays; the
law's scratch persists from call to call, as in the compiled loop (``ctrl_update`` writes it
before reading it: the bits are those of a fresh scratch, tested for every law). Lists are
packed into the context's buffer by one ``struct.pack_into``; anything else (other
array-likes, and every call that fails) takes :meth:`Controller.step`'s general path, its
conversions and its errors. ``benchmarks/bench_step.py --ablate`` times these choices.

The context is a compiled value of type :class:`StepperContextType` stored in a buffer that
holds references to every array in it; a finalizer releases them when the stepper goes away.
"""

from __future__ import annotations

import struct
import weakref

import numpy as np
from numba.core import cgutils, types
from numba.extending import NativeValue, box, intrinsic, models, register_model, typeof_impl, unbox

from .._jit import jit
from ._interface import _FP_SIX, _FP_VEC, _fingerprint, _step_checked, ctrl_make_data

__all__ = ["Stepper", "StepperContextType"]


class StepperContextType(types.Type):
    """numba type of a stepper's context: a pointer to a stored tuple (model, data, x, u, new_state, diag)."""

    def __init__(self, fields):
        self.fields = fields
        self.types = (fields,)  # what tvsmc._jit walks to find a plug-in law's source file
        super().__init__(name=f"StepperContext({fields})")


register_model(StepperContextType)(models.OpaqueModel)


class _Context:
    """Python handle of a stored context: its address and its numba type (what the entry unboxes)."""

    __slots__ = ("addr", "nbtype", "buf")

    def __init__(self, addr, nbtype):
        self.addr = addr
        self.nbtype = nbtype
        self.buf = None  # the memory at addr (kept alive by the handle)


@typeof_impl.register(_Context)
def _typeof_context(val, c):
    return val.nbtype


@unbox(StepperContextType)
def _unbox_context(typ, obj, c):
    addr = c.pyapi.object_getattr_string(obj, "addr")
    out = cgutils.alloca_once_value(c.builder, cgutils.get_null_value(c.pyapi.voidptr))
    with c.builder.if_then(cgutils.is_not_null(c.builder, addr), likely=True):
        c.builder.store(c.pyapi.long_as_voidptr(addr), out)
        c.pyapi.decref(addr)
    return NativeValue(c.builder.load(out), is_error=cgutils.is_not_null(c.builder, c.pyapi.err_occurred()))


@box(StepperContextType)
def _box_context(typ, val, c):
    addr = c.pyapi.long_from_ssize_t(c.builder.ptrtoint(val, c.pyapi.py_ssize_t))
    nbtype = c.pyapi.unserialize(c.pyapi.serialize_object(typ))
    cls = c.pyapi.unserialize(c.pyapi.serialize_object(_Context))
    out = c.pyapi.call_function_objargs(cls, (addr, nbtype))
    for obj in (addr, nbtype, cls):
        c.pyapi.decref(obj)
    return out


def _fields_ptr(context, builder, fields, ptr):
    return builder.bitcast(ptr, context.get_data_type(fields).as_pointer())


@intrinsic
def _context_nbytes(typingctx, fields):
    """Bytes needed to store a value of the type of ``fields``."""
    def codegen(context, builder, sig, args):
        return context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(sig.args[0])))

    return types.intp(fields), codegen


@intrinsic
def _context_new(typingctx, addr, fields):
    """Store ``fields`` at the address ``addr`` (taking a reference to each array) and return the context."""
    if not isinstance(addr, types.Integer) or not isinstance(fields, types.BaseTuple):
        return None
    ctx = StepperContextType(fields)

    def codegen(context, builder, sig, args):
        ptr = builder.inttoptr(args[0], context.get_data_type(fields).as_pointer())
        context.nrt.incref(builder, fields, args[1])
        context.pack_value(builder, fields, args[1], ptr)
        return builder.bitcast(ptr, context.get_value_type(ctx))

    return ctx(addr, fields), codegen


@intrinsic
def _context_open(typingctx, ctx):
    """The stored tuple (model, data, x, u, new_state, diag) of a context.

    A new reference in a function with reference counting; without (``_nrt=False``, the
    steps), the arrays are borrowed from the context, which holds them.
    """
    if not isinstance(ctx, StepperContextType):
        return None

    def codegen(context, builder, sig, args):
        val = context.unpack_value(builder, ctx.fields, _fields_ptr(context, builder, ctx.fields, args[0]))
        if context.enable_nrt:
            context.nrt.incref(builder, ctx.fields, val)
        return val

    return ctx.fields(ctx), codegen


@intrinsic
def _context_release(typingctx, ctx):
    """Drop the references the context holds (once, when its stepper goes away)."""
    if not isinstance(ctx, StepperContextType):
        return None

    def codegen(context, builder, sig, args):
        val = context.unpack_value(builder, ctx.fields, _fields_ptr(context, builder, ctx.fields, args[0]))
        context.nrt.decref(builder, ctx.fields, val)
        return context.get_dummy_value()

    return types.void(ctx), codegen


@jit(nogil=False)
def _make_context(model, n, size, n_diag):
    """A new context for ``model``: (buffer, context, x, u, new_state, diag); the arrays are shared with the context."""
    data = ctrl_make_data(model, n)
    x = np.empty(5 * n)
    u = np.empty(n)
    new_state = np.empty(size)
    diag = np.empty((n_diag, n))
    fields = (model, data, x, u, new_state, diag)
    buf = np.empty(_context_nbytes(fields) // 8 + 1, np.int64)
    ctx = _context_new(buf.ctypes.data, fields)
    return buf, ctx, x, u, new_state, diag


@jit(nogil=False)
def _free_context(ctx):
    _context_release(ctx)


@jit(nogil=False, _nrt=False)
def _run(ctx, t, q, qd, q_d, qd_d, qdd_d, state):
    """One checked step into the context's outputs: code 0 ok, 1 a size, 2 not finite, 3 state size.

    Without reference counting (``_nrt=False``): numba then unboxes the arrays without
    allocating a record per array, and the context's arrays are borrowed.
    """
    model, data, x, u, new_state, diag = _context_open(ctx)
    n = u.size
    if q.size != n or qd.size != n or q_d.size != n or qd_d.size != n or qdd_d.size != n:
        return 1
    if state.size != new_state.size:
        return 3
    return _step_checked(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)


@jit(nogil=False, _nrt=False)
def _run_flat(ctx, t, state):
    """:func:`_run` with the five inputs in the context's buffer x = (q, qd, q_d, qd_d, qdd_d), shape (5 n,)."""
    model, data, x, u, new_state, diag = _context_open(ctx)
    n = u.size
    if state.size != new_state.size:
        return 3
    return _step_checked(model, data, t, x[0:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:4 * n], x[4 * n:5 * n],
                         state, new_state, u, diag)


_SEQ = (list, tuple)
_ND = np.ndarray


class Stepper:
    """:meth:`Controller.step` pre-bound to one controller, with preallocated outputs.

    Made by :meth:`Controller.stepper`. :meth:`step` takes exactly what
    :meth:`Controller.step` takes (NumPy arrays, lists or tuples, any array-like), checks it
    the same way (the same ``ValueError`` naming the field) and computes the same bits, but
    returns the stepper's **own** arrays ``(u, new_state, diag)``: the same three objects on
    every call, overwritten by the next call. Nothing is allocated per call, which is the
    real-time pattern: read or copy the outputs before the next step, and pass ``new_state``
    back as ``state`` (it may be the very array the step writes into). The law's scratch
    arrays also persist from call to call, as in the compiled loop.

    Parameters
    ----------
    controller : Controller
        The law; its compiled model is taken once, at construction.

    Attributes
    ----------
    controller : Controller
    u : ndarray, shape (n,)
        Torque command of the last step [N m].
    new_state : ndarray, shape (state_size,)
        State after the last step.
    diag : ndarray, shape (len(diag_names), n)
        Diagnostics of the last step.

    Notes
    -----
    Only ``new_state`` may be passed back into :meth:`step` (as ``state``); passing ``u`` or
    ``diag`` (or views of them) as an input reads values that the step overwrites. One stepper
    serves one loop: two threads stepping the same stepper share its buffers (make one stepper
    per thread). A stepper pickles (and copies) as a new stepper of the same controller, with
    new buffers. A refused step (a ``ValueError``) writes nothing.

    Examples
    --------
    >>> import numpy as np
    >>> from tvsmc import SuperTwistingSMC, TwoLinkArm
    >>> ctl = SuperTwistingSMC(TwoLinkArm(), c=10.0, k1=15.0, k2=150.0)
    >>> q, qd = np.array([0.1, -0.2]), np.zeros(2)
    >>> ref = (np.zeros(2), np.zeros(2), np.zeros(2))
    >>> state = ctl.init(0.0, q, qd, ref)
    >>> stepper = ctl.stepper()
    >>> u, state, diag = stepper.step(1e-3, q, qd, ref, state)
    >>> u2, state2, diag2 = stepper.step(2e-3, [0.1, -0.2], [0.0, 0.0], ref, state)  # lists too
    >>> u2 is u and state2 is state and diag2 is diag  # the same buffers, overwritten
    True
    >>> fresh = ctl.step(2e-3, q, qd, ref, ctl.step(1e-3, q, qd, ref, ctl.init(0.0, q, qd, ref))[1])
    >>> bool(np.array_equal(u2, fresh[0]))  # the bits of Controller.step
    True
    """

    __slots__ = ("_controller", "_ns", "_ctx", "_run", "_flat", "_x", "_out", "_n", "_pack", "_finalizer",
                 "__weakref__")

    def __init__(self, controller):
        n, size, n_diag = controller.n, controller.state_size, len(controller.diag_names)
        buf, ctx, x, u, new_state, diag = _make_context(controller.compiled(), n, size, n_diag)
        ctx.buf = buf
        vec = types.float64[::1]
        self._controller, self._ns = controller, new_state
        self._ctx, self._x, self._n = ctx, x, n
        self._out = (u, new_state, diag)
        # the machine-code entries for the context's type: no dispatch per call
        self._run = _run.compile((ctx.nbtype, types.float64, vec, vec, vec, vec, vec, vec))
        self._flat = _run_flat.compile((ctx.nbtype, types.float64, vec))
        self._pack = struct.Struct(f"@{5 * n}d").pack_into
        self._finalizer = weakref.finalize(self, _free_context, ctx)
        self._finalizer.atexit = False  # at exit the process's memory goes anyway

    @property
    def controller(self):
        """The law this stepper runs."""
        return self._controller

    @property
    def u(self):
        """The torque command buffer, shape (n,): the first output of :meth:`step`."""
        return self._out[0]

    @property
    def new_state(self):
        """The state buffer, shape (state_size,): the second output of :meth:`step`."""
        return self._out[1]

    @property
    def diag(self):
        """The diagnostics buffer, shape (len(diag_names), n): the third output of :meth:`step`."""
        return self._out[2]

    def __reduce__(self):
        return type(self), (self.controller,)

    def __repr__(self):
        return f"Stepper({self.controller!r})"

    def step(self, t, q_meas, qd_meas, reference, state):
        """One control period into the stepper's buffers (:meth:`Controller.step`'s inputs and checks).

        Parameters
        ----------
        t : float
            Time [s] (on the clock of :meth:`Controller.init`'s t0).
        q_meas, qd_meas : array_like, shape (n,)
        reference : tuple of array_like, shape (n,)
            (q_d, qd_d, qdd_d) at t.
        state : ndarray, shape (state_size,)
            What :meth:`Controller.init` returned, or this stepper's ``new_state``.

        Returns
        -------
        u : ndarray, shape (n,)
            Torque command [N m]: :attr:`u`, overwritten by the next call.
        new_state : ndarray, shape (state_size,)
            :attr:`new_state`, overwritten by the next call.
        diag : ndarray, shape (len(diag_names), n)
            :attr:`diag`, overwritten by the next call.

        Raises
        ------
        ValueError
            As :meth:`Controller.step`: an input of the wrong shape or not real numbers, a
            value not finite, or a state of the wrong size (naming the field).
        """
        if type(q_meas) in _SEQ:
            # lists: the five inputs packed into the context's buffer x in one call (struct, in C)
            try:
                q_d, qd_d, qdd_d = reference
            except (TypeError, ValueError):
                q_d = None
            n = self._n
            if (type(qd_meas) in _SEQ and type(q_d) in _SEQ and type(qd_d) in _SEQ and type(qdd_d) in _SEQ
                    and len(q_meas) == n and len(qd_meas) == n and len(q_d) == n and len(qd_d) == n
                    and (state is self._ns or type(state) is _ND and _fingerprint(state) == _FP_VEC)):
                try:
                    self._pack(self._x, 0, *q_meas, *qd_meas, *q_d, *qd_d, *qdd_d)  # (qdd_d's length: the count)
                except (struct.error, TypeError, ValueError, OverflowError):
                    pass  # not plain numbers: the general path converts (or names what is wrong)
                else:
                    if self._flat(self._ctx, float(t), state) == 0:
                        return self._out
            return self._general(t, q_meas, qd_meas, reference, state)
        try:
            q_d, qd_d, qdd_d = reference
            fast = _fingerprint((q_meas, qd_meas, q_d, qd_d, qdd_d, state)) == _FP_SIX
        except (TypeError, ValueError, NotImplementedError):  # not a triple, or a value numba has no type for
            fast = False
        if fast and self._run(self._ctx, float(t), q_meas, qd_meas, q_d, qd_d, qdd_d, state) == 0:
            return self._out
        return self._general(t, q_meas, qd_meas, reference, state)

    def _general(self, t, q_meas, qd_meas, reference, state):
        """Any other input (and every failing call): :meth:`Controller.step`'s conversions and errors."""
        ctl = self._controller
        q, qd, q_d, qd_d, qdd_d, st = ctl._step_args(q_meas, qd_meas, reference, state)
        t = float(t)
        code = self._run(self._ctx, t, q, qd, q_d, qd_d, qdd_d, st)
        if code == 0:
            return self._out
        ctl._step_error(code, t, q, qd, q_d, qd_d, qdd_d, st)
