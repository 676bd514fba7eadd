"""The controller role's compiled interface and the compiled step that Python calls.

The stubs ``ctrl_state_size``, ``ctrl_make_data``, ``ctrl_init``, ``ctrl_update`` (their contract:
:mod:`tvsmc.control.base`) dispatch on a law's compiled model; the law's registration writes
their implementations. :func:`_step_into`, :func:`_step_flat` and :func:`_step_checked` are the
compiled step of :meth:`Controller.step` and of :class:`tvsmc.control.stepper.Stepper`. Kept apart
from :mod:`tvsmc.control.base` so that the stepper builds on them without importing the class
that makes steppers (no import circle).
"""

from __future__ import annotations

import math

import numpy as np
from numba._dispatcher import compute_fingerprint as _fingerprint

from .._jit import jit

__all__ = ["ctrl_state_size", "ctrl_make_data", "ctrl_init", "ctrl_update"]

#: numba's type fingerprint of a writable, C-contiguous 1-D float64 array (checked in C, about
#: a third of the time of the equivalent attribute checks in Python)
_FP_VEC = _fingerprint(np.empty(2))
_FP_SIX = _fingerprint((np.empty(2),) * 6)  # the same for a tuple of six such arrays


def _compiled_only(name):
    raise TypeError(f"{name} runs inside compiled code only: it dispatches on the controller's compiled model "
                    "(Controller.compiled()); from Python use Controller.init and Controller.step")


def ctrl_state_size(model, n):
    """Length of the law's state vector (compiled only)."""
    _compiled_only("ctrl_state_size")


def ctrl_make_data(model, n):
    """Scratch arrays of the law (compiled only)."""
    _compiled_only("ctrl_make_data")


def ctrl_init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    """Fill the state at the start (compiled only)."""
    _compiled_only("ctrl_init")


def ctrl_update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    """One control period (compiled only)."""
    _compiled_only("ctrl_update")


@jit
def _init_alloc(model, t0, q, qd, q_d, qd_d, qdd_d):
    n = q.size
    state = np.empty(ctrl_state_size(model, n))
    data = ctrl_make_data(model, n)
    ctrl_init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state)
    return state


@jit(nogil=False)  # about a microsecond of work: releasing the GIL would cost a tenth of it
def _step_into(model, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    """Checked step into the caller's arrays: code 0 ok, 1 a size, 2 not finite, 3 state size.

    The outputs ``u`` (n,), ``new_state`` and ``diag`` (n_diag, n) are allocated by the caller
    (in Python): handing three new arrays back from compiled code costs more than the law.
    """
    n = u.size
    if q.size != n or qd.size != n or q_d.size != n or qd_d.size != n or qdd_d.size != n:
        return 1
    if state.size != ctrl_state_size(model, n) or new_state.size != state.size:
        return 3
    data = ctrl_make_data(model, n)
    return _step_checked(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)


@jit(nogil=False)
def _step_flat(model, t, x, state, new_state, u, diag):
    """:func:`_step_into` with the five inputs in one vector x = (q, qd, q_d, qd_d, qdd_d), shape (5 n,).

    The list path of :meth:`Controller.step`: one conversion of one flat list costs a fifth
    of five; the slices are C-contiguous, so :func:`_step_checked` is the same machine code.
    """
    n = u.size
    if x.size != 5 * n:
        return 1
    if state.size != ctrl_state_size(model, n) or new_state.size != state.size:
        return 3
    data = ctrl_make_data(model, n)
    return _step_checked(model, data, t, x[0:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:4 * n], x[4 * n:5 * n], state,
                         new_state, u, diag)


@jit(_nrt=False)
def _step_checked(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    """Finiteness checks, then the law's update (as in the loop: no reference counting)."""
    n = q.size
    finite = math.isfinite(t)
    for i in range(n):
        finite = finite and math.isfinite(q[i]) and math.isfinite(qd[i]) and math.isfinite(q_d[i]) \
            and math.isfinite(qd_d[i]) and math.isfinite(qdd_d[i])
    for i in range(state.size):
        finite = finite and math.isfinite(state[i])
    if not finite:
        return 2
    ctrl_update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)
    return 0
