"""Forward and inverse TVSMC design.

Reference values: peak |e''| of each design against a brute-force grid of 2,000,001 points
of e'' (closed form) and against e'' = -c e' + f' from the ODE solution's derivative;
minimality of the inverse designs by evaluating the design just below the returned value.
"""

import numpy as np
import pytest

from tvsmc import TimeVaryingForcing
from tvsmc.design import design, min_switching_time, min_terminal_time, peak_error_accel


@pytest.mark.parametrize("tn", [0.2, 0.4, 0.6])
def test_forward_design_figures(tn):
    d = design(10, -1, 0, 0.8, tn)
    fn = TimeVaryingForcing(10.0, -1.0, 0.0, 0.8, tn)
    t = np.linspace(0, 0.8, 2_000_001)
    brute = np.max(np.abs(fn.error_accel(t)))
    assert d.peak_error_accel == pytest.approx(brute, rel=1e-9)
    assert d.peak_error_accel >= brute * (1 - 1e-12)
    assert d.peak_f == pytest.approx(np.max(np.abs(fn.value(t))), rel=1e-9)
    assert d.alpha == pytest.approx(float(fn.alpha), rel=1e-15)


def test_smaller_tn_faster_and_more_demanding():
    ds = [design(10, -1, 0, 0.8, tn) for tn in (0.2, 0.4, 0.6)]
    assert ds[0].iae < ds[1].iae < ds[2].iae
    assert ds[0].itae < ds[1].itae < ds[2].itae
    assert ds[0].peak_error_accel > ds[1].peak_error_accel > ds[2].peak_error_accel


@pytest.mark.parametrize("bound", [10.0, 30.0, 200.0])
def test_min_terminal_time_meets_bound_and_is_minimal(bound):
    d = min_terminal_time(10, -1, 0, bound)
    assert d.tn == pytest.approx(d.tf / 2, rel=1e-15)
    assert d.peak_error_accel <= bound
    below = peak_error_accel(TimeVaryingForcing(10.0, -1.0, 0.0, d.tf - 1e-6, (d.tf - 1e-6) / 2))
    assert below > bound


@pytest.mark.parametrize("bound", [30.0, 40.0, 79.0])
def test_min_switching_time_meets_bound_and_is_minimal(bound):
    d = min_switching_time(10, -1, 0, 0.8, bound)
    assert d.peak_error_accel <= bound
    assert peak_error_accel(TimeVaryingForcing(10.0, -1.0, 0.0, 0.8, d.tn - 1e-6)) > bound


def test_inverse_design_no_solution_message():
    with pytest.raises(ValueError, match="no switching time"):
        min_switching_time(10, -1, 0, 0.8, 1.0)
    # de0 != 0: e''(0) = -c de0 + f'(0) stays large however slow the design
    with pytest.raises(ValueError, match="no terminal time"):
        min_terminal_time(10, -1, 5.0, 1.0, tf_max=20.0)


def test_design_bad_input():
    with pytest.raises(ValueError, match="tn"):
        design(10, -1, 0, 0.8, 0.8)
    with pytest.raises(ValueError, match="max_error_accel"):
        min_terminal_time(10, -1, 0, -1.0)
