"""Metrics against closed-form integrals.

Reference values: IAE of e = exp(-c t) over [0, 1] is (1 - exp(-c)) / c; ITAE of it is
(1 - (1 + c) exp(-c)) / c^2 (integration by parts); REA with e0 = -1, de0 = 0, c = 10 has
|e| = (1 + 10 t) exp(-10 t), whose IAE over [0, 1] is 0.2 - 1.2 exp(-10) (closed form).
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tvsmc import ExponentialForcing, TimeVaryingForcing
from tvsmc.metrics import iae, iae_exact, itae, itae_exact, peak, settling_time, total_variation


def test_sampled_iae_itae_against_closed_form():
    c = 10.0
    t = np.linspace(0, 1.5, 150001)
    e = np.exp(-c * t)
    assert float(iae(t, e)) == pytest.approx((1 - math.exp(-c)) / c, rel=1e-8)
    assert float(itae(t, e)) == pytest.approx((1 - (1 + c) * math.exp(-c)) / c**2, rel=1e-8)
    two = np.stack([e, -2 * e], axis=1)
    np.testing.assert_allclose(iae(t, two), [(1 - math.exp(-c)) / c, 2 * (1 - math.exp(-c)) / c], rtol=1e-8)


def test_exact_iae_rea_and_tvsmc_against_sampled():
    fn = ExponentialForcing(10.0, -1.0, 0.0)
    assert float(iae_exact(fn.error)) == pytest.approx(0.2 - 1.2 * math.exp(-10), rel=1e-11)
    tv = TimeVaryingForcing(10.0, -1.0, 0.0, 0.8, 0.4)
    t = np.linspace(0, 1, 200001)
    assert float(iae_exact(tv.error, 1.0, tv.breakpoints())) == pytest.approx(float(iae(t, tv.error(t))), rel=1e-9)
    assert float(itae_exact(tv.error, 1.0, tv.breakpoints())) == pytest.approx(float(itae(t, tv.error(t))), rel=1e-9)


def test_settling_time_interpolates_crossing():
    t = np.linspace(0, 1, 100001)
    e = np.exp(-10 * t)
    # |e| = 0.05 at t = ln(20) / 10
    assert float(settling_time(t, e)) == pytest.approx(math.log(20) / 10, abs=1e-8)
    assert float(settling_time(t, np.zeros_like(t) + 0.01, band=0.1)) == 0.0
    assert math.isinf(float(settling_time(t, np.ones_like(t), band=0.5)))


def test_peak_and_total_variation():
    x = np.array([[0.0, 1.0], [2.0, -1.0], [-1.0, 3.0]])
    np.testing.assert_array_equal(peak(x), [2.0, 3.0])
    np.testing.assert_array_equal(total_variation(x), [5.0, 6.0])


@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=50))
def test_total_variation_bounds(xs):
    x = np.array(xs)
    tv = float(total_variation(x))
    assert tv >= abs(x[-1] - x[0]) - 1e-9
    assert tv <= 2 * float(peak(x)) * (len(x) - 1) + 1e-9


def test_bad_input():
    with pytest.raises(ValueError, match="strictly increasing"):
        iae(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="T = 2.0"):
        iae(np.linspace(0, 1, 5), np.zeros(5), T=2.0)
    with pytest.raises(ValueError, match="first axis"):
        itae(np.linspace(0, 1, 5), np.zeros(4))
