"""Controller.step's input paths (issue 19 item 3): arrays, lists, tuples and odd arrays agree.

``step`` has a fast path for writable float64 C vectors (checked by numba's type fingerprint),
a list path (the five inputs joined into one vector, :func:`tvsmc.control.base._step_flat`)
and the general path (any array-like, converted and checked field by field). The reference
is the general path on converted arrays, whose agreement with the compiled loop is
``tests/test_laws.py::test_python_step_reproduces_the_loop``: every path must give the same
bits, fresh output arrays on every call, and the same named errors.
"""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest

from tvsmc import (ComputedTorque, Controller, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                   SlidingModeController, SuperTwistingSMC, TerminalSMC, TwoLinkArm)

ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])


def _laws():
    return {
        "gsmc": SlidingModeController(ARM, "time_varying", tf=0.8, tn=0.4),
        "smc": ConventionalSMC(ARM, lam=20.0, K=0.12),
        "terminal": TerminalSMC(ARM, eta=10.0),
        "nonsingular_terminal": NonsingularTerminalSMC(ARM, eta=60.0),
        "fast_terminal": FastTerminalSMC(ARM, eta=40.0),
        "super_twisting": SuperTwistingSMC(ARM, c=10.0, k1=15.0, k2=150.0),
        "computed_torque": ComputedTorque.from_bandwidth(ARM, 20.0),
        "pd_gravity": PDGravity.from_bandwidth(ARM, 20.0, Q0 + 1.0),
    }


def _inputs(k):
    """A moving measurement and reference at period k (distinct numbers in every slot)."""
    t = 1e-3 * k
    q = Q0 + np.array([0.3 * math.sin(7 * t), -0.2 * math.cos(5 * t)])
    qd = np.array([0.4 + t, -0.1 - 2 * t])
    ref = (Q0 + np.array([1.0, 1.0 - t]), np.array([0.05, -0.03]), np.array([0.7, 0.2 * t]))
    return t, q, qd, ref


def _as(kind, x):
    if kind == "list":
        return [float(v) for v in x]
    if kind == "tuple":
        return tuple(float(v) for v in x)
    if kind == "ints":  # lists holding Python ints where the value allows (the same numbers)
        return [int(v) if float(v).is_integer() else float(v) for v in x]
    if kind == "longdouble":  # a non-float64 array of the same numbers: the general path
        return np.asarray(x, dtype=np.float64).astype(np.longdouble)
    if kind == "strided":
        return np.repeat(np.asarray(x, dtype=float), 2)[::2]
    if kind == "readonly":
        a = np.array(x, dtype=float)
        a.setflags(write=False)
        return a
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["list", "tuple", "ints", "longdouble", "strided", "readonly"])
@pytest.mark.parametrize("name", list(_laws()))
def test_every_input_path_gives_the_arrays_bits(name, kind):
    ctl_a, ctl_b = _laws()[name], _laws()[name]
    t, q, qd, ref = _inputs(0)
    st_a = ctl_a.init(t, q, qd, ref)
    st_b = ctl_b.init(t, q, qd, ref)
    seen = []
    for k in range(6):
        t, q, qd, ref = _inputs(k)
        u_a, st_a, d_a = ctl_a.step(t, q, qd, ref, st_a)
        u_b, st_b, d_b = ctl_b.step(t, _as(kind, q), _as(kind, qd), tuple(_as(kind, r) for r in ref), st_b)
        np.testing.assert_array_equal(u_b, u_a)
        np.testing.assert_array_equal(st_b, st_a)
        np.testing.assert_array_equal(d_b, d_a)
        assert u_b.shape == (2,) and d_b.shape == (len(ctl_b.diag_names), 2) and st_b.shape == (ctl_b.state_size,)
        seen.append((u_b, st_b, d_b))
    # fresh arrays on every call: a caller may keep them
    ids = [id(a) for trio in seen for a in trio]
    assert len(set(ids)) == len(ids)
    assert not np.array_equal(seen[0][0], seen[-1][0])   # the inputs moved the command


@pytest.mark.parametrize("name", ["gsmc", "smc"])
def test_readonly_inputs_compile_nothing_new(name):
    """Read-only arrays (a memory map, np.broadcast_to) step with the writable arrays' machine code.

    numba types a read-only array apart: passed on as it is, init and step would each compile the
    law again (seconds) for the same numbers. The user's arrays stay as they were.
    """
    from tvsmc.control._interface import _init_alloc, _step_into

    t, q, qd, ref = _inputs(0)
    ctl_a = _laws()[name]
    st_a = ctl_a.step(t, q, qd, ref, ctl_a.init(t, q, qd, ref))[1]
    counts = len(_init_alloc.overloads), len(_step_into.overloads)
    ctl_b = _laws()[name]   # a new controller: it looks up its machine-code entry afresh
    ro = [_as("readonly", x) for x in (q, qd, *ref)]
    st_b = ctl_b.init(t, *ro[:2], tuple(ro[2:]))
    st_b.setflags(write=False)
    u_b, st_b, _ = ctl_b.step(t, *ro[:2], tuple(ro[2:]), st_b)
    assert (len(_init_alloc.overloads), len(_step_into.overloads)) == counts
    np.testing.assert_array_equal(st_b, st_a)
    assert all(not x.flags.writeable for x in ro)
    np.testing.assert_array_equal(ro[0], q)


@pytest.mark.parametrize("name", ["gsmc", "super_twisting"])
def test_list_path_errors_name_the_field(name):
    ctl = _laws()[name]
    t, q, qd, ref = _inputs(1)
    st = ctl.init(t, q, qd, ref)
    lref = tuple(list(r) for r in ref)
    with pytest.raises(ValueError, match=r"q_meas must have shape \(2,\), got shape \(3,\)"):
        ctl.step(t, [1.0, 2.0, 3.0], list(qd), lref, st)
    with pytest.raises(ValueError, match=r"qdd_d must have shape \(2,\), got shape \(1,\)"):
        ctl.step(t, list(q), list(qd), (lref[0], lref[1], [0.0]), st)
    with pytest.raises(ValueError, match=r"qd_meas = \['a', 'b'\] is invalid"):
        ctl.step(t, list(q), ["a", "b"], lref, st)
    with pytest.raises(ValueError, match=r"must be finite"):
        ctl.step(t, [math.nan, 0.0], list(qd), lref, st)
    with pytest.raises(ValueError, match=r"reference must be \(q_d, qd_d, qdd_d\)"):
        ctl.step(t, list(q), list(qd), lref[:2], st)
    with pytest.raises(ValueError, match=r"state must be the float array of shape"):
        ctl.step(t, list(q), list(qd), lref, st[:-1])


@dataclasses.dataclass(frozen=True, eq=False)
class _Unslotted(Controller):
    """A law written as a plain frozen dataclass (a ``__dict__``, no slots of its own) around a
    built-in one: pickled by :meth:`Controller.__getstate__`, where a slots dataclass pickles its
    fields with the dataclass's own."""

    inner: Controller
    note: str = "mine"

    n = property(lambda self: self.inner.n)
    state_size = property(lambda self: self.inner.state_size)
    diag_names = property(lambda self: self.inner.diag_names)

    def compiled(self):
        return self.inner.compiled()

    def to_dict(self):
        return {"note": self.note, **self.inner.to_dict()}


@pytest.mark.parametrize("name", ["gsmc", "unslotted"])
def test_pickled_controller_carries_no_machine_code_entry(name):
    ctl = _laws()["gsmc"] if name == "gsmc" else _Unslotted(_laws()["pd_gravity"])
    t, q, qd, ref = _inputs(2)
    st = ctl.init(t, q, qd, ref)
    ctl.step(t, q, qd, ref, st)
    ctl.step(t, list(q), list(qd), tuple(list(r) for r in ref), st)
    assert hasattr(ctl, "_step_entry") and hasattr(ctl, "_flat_entry")
    clone = pickle.loads(pickle.dumps(ctl))
    assert not hasattr(clone, "_step_entry") and not hasattr(clone, "_flat_entry")
    if name == "unslotted":
        assert clone.note == "mine" and type(clone.inner) is PDGravity     # its __dict__ is pickled
    np.testing.assert_array_equal(clone.step(t, q, qd, ref, st)[0], ctl.step(t, q, qd, ref, st)[0])
