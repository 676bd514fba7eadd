"""The input checks every component uses (``tvsmc._validation``): text, shapes, finiteness, copies.

Reference route: whether a nested list holds text is decided here by a recursive walk in plain
Python, never by the module's own check.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tvsmc._validation import as_float_array, per_joint, require


def holds_text(value) -> bool:
    if isinstance(value, (str, bytes)):
        return True
    if isinstance(value, (list, tuple)):
        return any(holds_text(v) for v in value)
    return False


numbers = st.one_of(st.floats(-1e6, 1e6), st.integers(-1000, 1000), st.booleans(),
                    st.floats(-1e3, 1e3).map(np.float64))
leaves = st.one_of(numbers, st.text(max_size=3), st.binary(max_size=2))
nested = st.recursive(st.lists(leaves, max_size=4) | st.tuples(leaves, leaves),
                      lambda inner: st.lists(inner, max_size=3) | st.tuples(inner, inner), max_leaves=12)


@given(value=nested)
def test_text_anywhere_in_a_list_is_named_as_text(value):
    if holds_text(value):
        with pytest.raises(ValueError, match=r"^Owner: gains = .* not text$"):
            as_float_array("Owner", "gains", value)
        return
    try:
        expected = np.array(value, dtype=float)
    except (TypeError, ValueError):   # ragged: not an array at all
        with pytest.raises(ValueError, match=r"^Owner: gains = .* must be a real number or array$"):
            as_float_array("Owner", "gains", value)
        return
    out = as_float_array("Owner", "gains", value)
    np.testing.assert_array_equal(out, expected)
    assert out.dtype == np.float64 and out.flags.c_contiguous


@given(value=st.lists(numbers, min_size=1, max_size=6))
def test_flat_numbers_convert_exactly(value):
    out = as_float_array("Owner", "gains", value)
    assert out.tolist() == [float(v) for v in value]


@pytest.mark.parametrize("bad", [[1.0, "2"], (0.5, b"x"), [[1.0], ["a"]], ["1.0"], "3"])
def test_text_is_refused_however_it_is_wrapped(bad):
    with pytest.raises(ValueError, match="Owner: gains = .* not text"):
        as_float_array("Owner", "gains", bad)


@pytest.mark.parametrize("bad", [[1.0, np.nan], np.array([np.inf]), float("-inf")])
def test_non_finite_is_refused(bad):
    with pytest.raises(ValueError, match="Owner: gains = .* must be finite"):
        as_float_array("Owner", "gains", bad)


def test_per_joint_copies_broadcasts_and_checks():
    src = np.array([0.5, 0.25])
    out = per_joint("Friction", "coulomb", src, 2, lambda a: a >= 0, "be >= 0")
    assert out is not src and not np.shares_memory(out, src)   # a frozen object must not follow the caller's array
    src[0] = 9.0
    assert out.tolist() == [0.5, 0.25]
    assert per_joint("Friction", "coulomb", 0.1, 3, lambda a: a >= 0, "be >= 0").tolist() == [0.1] * 3
    with pytest.raises(ValueError, match=r"Friction: coulomb = .* shape \(3,\), got shape \(2,\)"):
        per_joint("Friction", "coulomb", src, 3, lambda a: a >= 0, "be >= 0")
    with pytest.raises(ValueError, match=r"Friction: coulomb = \[-1.*\] is invalid: must be >= 0"):
        per_joint("Friction", "coulomb", [-1.0, 1.0], 2, lambda a: a >= 0, "be >= 0")


@pytest.mark.parametrize("ok, fails", [(True, False), (False, True), (np.array([True, True]), False),
                                       (np.array([True, False]), True), (np.array(False), True), ([True, False], True)])
def test_require_holds_everywhere_or_names_the_field(ok, fails):
    if fails:
        with pytest.raises(ValueError, match=r"^Owner: tf = 3(\.0)? is invalid: must be positive$"):
            require(ok, "Owner", "tf", 3, "be positive")
    else:
        require(ok, "Owner", "tf", 3, "be positive")
