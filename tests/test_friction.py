"""The friction model's tanh (tvsmc.hardware.friction.fast_tanh) against an independent tanh.

The reference is NumPy's ``np.tanh`` (the C library's tanh: a different algorithm, through
expm1 at every argument, within 1 ulp of the true value). ``fast_tanh`` promises 2 ulp of the
true value, so the two may differ by 3 ulp of the result. The friction term in the loop is
checked against the NumPy reference loop (``math.tanh``) in tests/test_closed_loop_reference.py.
"""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tvsmc.hardware.friction import fast_tanh

finite = st.floats(allow_nan=False, allow_infinity=False)


def ulps(a: float, b: float) -> float:
    return abs(a - b) / math.ulp(max(abs(a), abs(b), 5e-324))


@settings(max_examples=2000, deadline=None)
@given(st.one_of(finite, st.floats(-25.0, 25.0), st.floats(-0.5, 0.5), st.floats(-1e-6, 1e-6)))
@example(0.35)
@example(math.nextafter(0.35, 1.0))
@example(19.1)
@example(math.nextafter(19.1, 99.0))
@example(12.0)
@example(18.0)
@example(0.1)
@example(1e-300)
@example(5e-324)
def test_fast_tanh_is_within_3_ulp_of_the_c_library_tanh(x):
    assert ulps(fast_tanh(x), float(np.tanh(x))) <= 3.0


@given(finite)
def test_fast_tanh_is_odd_bitwise_and_bounded(x):
    y = fast_tanh(x)
    assert fast_tanh(-x) == -y
    assert -1.0 <= y <= 1.0
    assert math.copysign(1.0, y) == math.copysign(1.0, x)   # signed zeros kept too


@pytest.mark.parametrize("x", [19.2, 20.0, 50.0, 1e300, math.inf])
def test_fast_tanh_is_exactly_one_where_tanh_rounds_to_one(x):
    assert fast_tanh(x) == 1.0 == np.tanh(x)
    assert fast_tanh(-x) == -1.0


def test_fast_tanh_keeps_nan_and_signed_zeros():
    assert math.isnan(fast_tanh(math.nan))
    assert math.copysign(1.0, fast_tanh(-0.0)) == -1.0 and fast_tanh(0.0) == 0.0


joint = st.tuples(st.sampled_from([0.0, 1e-9, 0.05, 0.3, 2.0]), st.sampled_from([0.0, 1e-6, 0.1, 1.5]),
                  st.floats(-50.0, 50.0), st.floats(-100.0, 100.0))


@settings(max_examples=300, deadline=None)
@given(st.lists(joint, min_size=1, max_size=6), st.sampled_from([1e-3, 0.01, 0.5]))
def test_friction_torque_is_the_formula_with_or_without_coulomb(joints, vs):
    """tau += -(Fc tanh(qd / v_s) + Fv qd) per joint (module notes): the same bits as that expression in Python with
    the compiled tanh, also for joints whose Coulomb level is zero (their tanh is skipped: it adds a zero)."""
    from tvsmc.hardware.friction import _add_friction

    fc, fv, qd, tau0 = (np.array(c, dtype=float) for c in zip(*joints))
    tau = tau0.copy()
    _add_friction(fc, fv, vs, qd, tau)
    want = [t + -(c * fast_tanh(v / vs) + b * v) for c, b, v, t in zip(fc, fv, qd, tau0)]
    assert [float(x) for x in tau] == want, (tau, want)
