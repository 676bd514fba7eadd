"""The pre-bound stepper (``Controller.stepper()``, issue 19 item 3) against ``Controller.step``.

``Controller.step`` is the reference: its agreement with the compiled loop is
``tests/test_laws.py::test_python_step_reproduces_the_loop`` and its input paths agree with
each other in ``tests/test_step_paths.py``. The stepper must give the same bits for every
registered law, with arrays and with lists, over a sequence of steps in which the state is
its own ``new_state`` passed back (aliased, as in the loop) or a copy; it must return its own
buffers, the same objects every call; name the same fields in the same errors; and leave
nothing unpicklable on the controller.
"""

from __future__ import annotations

import doctest
import gc
import importlib
import math
import pickle
import weakref
from pathlib import Path

import numpy as np
import pytest

from tvsmc import (ComputedTorque, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                   SlidingModeController, SuperTwistingSMC, TerminalSMC, TwoLinkArm)
from tvsmc._registry import components
from tvsmc.control.stepper import Stepper

PLUGINS = Path(__file__).resolve().parent / "plugins"
ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
_TUNED = {
    "gsmc": lambda: SlidingModeController(ARM, "time_varying", tf=0.8, tn=0.4),
    "smc": lambda: ConventionalSMC(ARM, lam=20.0, K=0.12),
    "terminal": lambda: TerminalSMC(ARM, eta=10.0),
    "nonsingular_terminal": lambda: NonsingularTerminalSMC(ARM, eta=60.0),
    "fast_terminal": lambda: FastTerminalSMC(ARM, eta=40.0),
    "super_twisting": lambda: SuperTwistingSMC(ARM, c=10.0, k1=15.0, k2=150.0),
    "computed_torque": lambda: ComputedTorque.from_bandwidth(ARM, 20.0),
    "pd_gravity": lambda: PDGravity.from_bandwidth(ARM, 20.0, Q0 + 1.0),
}
#: every registered law of the package (the tuned ones above, the others with their defaults)
LAWS = sorted(name for name, cls in components("controller").items() if cls.__module__.startswith("tvsmc."))


def _law(name):
    return _TUNED[name]() if name in _TUNED else components("controller")[name](ARM)


def _inputs(k):
    """A moving measurement and reference at period k (distinct numbers in every slot)."""
    t = 1e-3 * k
    q = Q0 + np.array([0.3 * math.sin(7 * t), -0.2 * math.cos(5 * t)])
    qd = np.array([0.4 + 30 * t, -0.1 - 20 * t])
    ref = (Q0 + np.array([1.0, 1.0 - t]), np.array([0.05, -0.03]), np.array([0.7, 0.2 + 3 * t]))
    return t, q, qd, ref


def _as(kind, x):
    return [float(v) for v in x] if kind == "lists" else x


def test_every_registered_law_is_covered():
    assert len(LAWS) >= 15 and set(_TUNED) <= set(LAWS)


# A law's two cases on one xdist worker: the second loads what the first compiled (on two workers at
# once both compiled it, 2-6 s each)
@pytest.mark.parametrize("kind", ["arrays", "lists"])
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xdist_group(f"stepper_{n}")) for n in LAWS])
def test_stepper_gives_the_bits_of_step(name, kind):
    ctl = _law(name)
    stepper = ctl.stepper()
    t, q, qd, ref = _inputs(0)
    st_ref = ctl.init(t, q, qd, ref)
    st = st_ref.copy()
    commands = []
    for k in range(1, 21):
        t, q, qd, ref = _inputs(k)
        args = (t, _as(kind, q), _as(kind, qd), tuple(_as(kind, r) for r in ref))
        u_ref, st_ref, d_ref = ctl.step(*args, st_ref)
        # the state is the stepper's own new_state (read and written by the step: aliased) on
        # most periods, and a copy of it on every third one
        out = stepper.step(*args, st.copy() if k % 3 == 0 else st)
        u, st, d = out
        np.testing.assert_array_equal(u, u_ref)
        np.testing.assert_array_equal(st, st_ref)
        np.testing.assert_array_equal(d, d_ref)
        # the stepper's own buffers, the same objects on every call
        assert u is stepper.u and st is stepper.new_state and d is stepper.diag
        assert u.shape == (2,) and st.shape == (ctl.state_size,) and d.shape == (len(ctl.diag_names), 2)
        commands.append(u.copy())
    assert not np.array_equal(commands[0], commands[-1])  # the inputs moved the command


@pytest.mark.parametrize("name", ["gsmc", "super_twisting", "pd_gravity"])
def test_stepper_accepts_what_step_accepts(name):
    """Tuples, Python ints, non-float64 and strided arrays, a list state: the bits of step."""
    ctl = _law(name)
    stepper = ctl.stepper()
    t, q, qd, ref = _inputs(3)
    st = ctl.init(t, q, qd, ref)
    u_ref, s_ref, d_ref = ctl.step(t, q, qd, ref, st)
    variants = [
        (tuple(q), tuple(qd), tuple(tuple(r) for r in ref), st),
        (list(q), list(qd), [list(r) for r in ref], st),                      # the reference as a list
        (q.astype(np.longdouble), qd, ref, st),                               # the general path
        (np.repeat(q, 2)[::2], qd, ref, st),                                  # strided
        (list(q), list(qd), tuple(list(r) for r in ref), st.tolist()),        # a list state
        (q, qd, ref, st.astype(np.float32).astype(np.float64)),
        (list(q), list(qd), tuple(list(r) for r in ref), st.astype(np.float32)),  # lists, a float32 state
        (list(q), list(qd), tuple(list(r) for r in ref), (100 * st).astype(np.int64)),  # ... an int64 state
        (q, qd, ref, (100 * st).astype(np.int64)),
    ]
    for i, (a, b, r, s) in enumerate(variants):
        expected = ctl.step(t, a, b, r, s)
        got = stepper.step(t, a, b, r, s)
        for e, g in zip(expected, got):
            np.testing.assert_array_equal(g, e, err_msg=f"variant {i}")
    np.testing.assert_array_equal(stepper.step(t, q, qd, ref, st)[0], u_ref)
    # integers where the value is integral go through the list path with the same numbers
    ints = ([0, 1], [2, -1], ([0, 0], [1, 0], [0, 3]))
    for e, g in zip(ctl.step(1, *ints, st), stepper.step(1, *ints, st)):
        np.testing.assert_array_equal(g, e)


def _bad_calls(t, q, qd, ref, st):
    lref = tuple(list(r) for r in ref)
    return [
        ("q_meas", (t, [1.0, 2.0, 3.0], list(qd), lref, st)),
        ("q_meas", (t, np.zeros(3), qd, ref, st)),
        ("qd_meas", (t, q, np.zeros(1), ref, st)),
        ("qdd_d", (t, list(q), list(qd), (lref[0], lref[1], [0.0]), st)),
        ("qdd_d", (t, q, qd, (ref[0], ref[1], np.zeros(4)), st)),
        ("q_d", (t, q, qd, (np.zeros((2, 2)), ref[1], ref[2]), st)),
        ("qd_meas", (t, list(q), ["a", "b"], lref, st)),
        ("finite", (t, [math.nan, 0.0], list(qd), lref, st)),
        ("finite", (t, q, qd, (ref[0], np.array([math.inf, 0.0]), ref[2]), st)),
        ("finite", (math.nan, q, qd, ref, st)),
        ("reference", (t, list(q), list(qd), lref[:2], st)),
        ("reference", (t, q, qd, ref[0], st)),
        ("state", (t, list(q), list(qd), lref, st[:-1])),
        ("state", (t, q, qd, ref, np.zeros(st.size + 1))),
        ("state", (t, q, qd, ref, np.zeros((2, 3)))),
    ]


@pytest.mark.parametrize("name", ["gsmc", "super_twisting", "computed_torque"])
def test_bad_inputs_give_the_errors_of_step(name):
    ctl = _law(name)
    stepper = ctl.stepper()
    t, q, qd, ref = _inputs(1)
    st = ctl.init(t, q, qd, ref)
    u0, s0, d0 = (a.copy() for a in stepper.step(t, q, qd, ref, st))
    for field, args in _bad_calls(t, q, qd, ref, st):
        if field == "state" and ctl.state_size == 0 and args[-1].size == 0:
            continue
        with pytest.raises(ValueError) as expected:
            ctl.step(*args)
        with pytest.raises(ValueError, match=field) as got:
            stepper.step(*args)
        assert str(got.value) == str(expected.value)
        # a refused step writes nothing: the buffers hold the last good step
        np.testing.assert_array_equal(stepper.u, u0)
        np.testing.assert_array_equal(stepper.new_state, s0)
        np.testing.assert_array_equal(stepper.diag, d0)


def test_a_controller_with_a_stepper_pickles_and_a_stepper_pickles_as_a_new_one():
    ctl = _law("gsmc")
    stepper = ctl.stepper()
    t, q, qd, ref = _inputs(2)
    st = ctl.init(t, q, qd, ref)
    expected = [a.copy() for a in ctl.step(t, q, qd, ref, st)]
    stepper.step(t, q, qd, ref, st)
    clone = pickle.loads(pickle.dumps(ctl))
    assert not hasattr(clone, "_step_entry") and not hasattr(clone, "_flat_entry")
    for e, g in zip(expected, clone.step(t, q, qd, ref, st)):
        np.testing.assert_array_equal(g, e)
    for e, g in zip(expected, clone.stepper().step(t, list(q), list(qd), ref, st)):
        np.testing.assert_array_equal(g, e)
    again = pickle.loads(pickle.dumps(stepper))
    assert isinstance(again, Stepper) and again.u is not stepper.u
    for e, g in zip(expected, again.step(t, q, qd, ref, st)):
        np.testing.assert_array_equal(g, e)


def _copied(m):
    """A deep copy of a compiled model (NamedTuples of arrays and scalars)."""
    if isinstance(m, tuple):
        return type(m)(*(_copied(f) for f in m))
    return m.copy() if isinstance(m, np.ndarray) else m


class _FreshModel:
    """A controller whose compiled model nothing but the stepper's context refers to."""

    def __init__(self, ctl):
        self.n, self.state_size, self.diag_names = ctl.n, ctl.state_size, ctl.diag_names
        self.model = _copied(ctl.compiled())

    def compiled(self):
        model, self.model = self.model, None
        return model


def test_a_dropped_stepper_releases_what_its_context_holds():
    """The stored context holds references to the model's arrays: they live as long as the stepper."""
    ctl = _law("super_twisting")
    t, q, qd, ref = _inputs(1)
    st = ctl.init(t, q, qd, ref)
    fresh = _FreshModel(ctl)
    probe = weakref.ref(fresh.model.plant[0])
    stepper = Stepper(fresh)
    gc.collect()
    assert probe() is not None  # only the stored context refers to it now
    for e, g in zip(ctl.step(t, q, qd, ref, st), stepper.step(t, q, qd, ref, st)):
        np.testing.assert_array_equal(g, e)  # (and the step reads it)
    del stepper
    gc.collect()
    assert probe() is None


def test_a_plugin_laws_stepper_is_keyed_to_the_plugins_file(monkeypatch):
    """The stepper's compiled entries of a law from outside the package carry its file in their
    cache key (:func:`tvsmc._jit.plugin_sources`: an edit to it is a miss, never stale code)."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    import scaled_pd

    from tvsmc._jit import plugin_sources
    from tvsmc.control.stepper import _run, _run_flat

    ctl = scaled_pd.ScaledPD(ARM, Kp=3.0)
    stepper = ctl.stepper()
    t, q, qd, ref = _inputs(1)
    st = ctl.init(t, q, qd, ref)
    lref = tuple(list(r) for r in ref)
    for e, g in zip(ctl.step(t, q, qd, ref, st), stepper.step(t, list(q), list(qd), lref, st)):
        np.testing.assert_array_equal(g, e)
    for disp in (_run, _run_flat):
        sig = next(s for s in disp.overloads if s[0] == stepper._ctx.nbtype)
        assert [Path(p).name for p, _ in plugin_sources(sig)] == ["scaled_pd.py"], disp


def test_docstring_examples():
    mod = importlib.import_module("tvsmc.control.stepper")
    failed, attempted = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert failed == 0 and attempted > 0
