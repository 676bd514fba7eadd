"""Predefined-time SMC (Sanchez-Torres et al. 2018; Jimenez-Rodriguez et al. 2017): e = 0 before Tc.

Reference values and their provenance:
* the exact settling time T (1 - exp(-|x0|^p)) of x' = -Phi_T(x) (the paper's Theorem) against
  solve_ivp of that ODE (Phi written here in NumPy);
* the closed loop's reaching of s against the same closed form applied to s (exact model:
  s' = -Phi_Tc2(s)), with s(0) computed here from e(0) by the paper's surface;
* the paper's claim: |e| <= 1e-6 rad from Tc on, for initial errors over four decades.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tvsmc import PredefinedTimeSMC
from tvsmc.control.predefined_time import predefined_settling_time

from _timelaws import ARM, Q0, UR5_DELTA, UR5_Q0, first_time_below, run, step, ur5


def _phi(x, p, T):
    return np.exp(abs(x) ** p) * math.copysign(abs(x) ** (1 - p), x) / (p * T)


@given(x0=st.floats(1e-3, 5.0), p=st.floats(0.2, 0.9), T=st.floats(0.1, 2.0))
def test_settling_time_closed_form_against_the_ode(x0, p, T):
    hit = lambda t, y: y[0] - 1e-9  # noqa: E731
    hit.terminal = True
    sol = solve_ivp(lambda t, y: [-_phi(y[0], p, T)], (0, 2 * T), [x0], events=hit, rtol=1e-11, atol=1e-14,
                    method="LSODA")
    t_ode = sol.t_events[0][0]
    t_cf = float(predefined_settling_time(x0, p, T))
    assert t_cf < T
    # the ODE stops at x = 1e-9, not 0: the settling time minus the time from 1e-9 to 0,
    # T (1 - exp(-1e-9^p)) (the same closed form from x0 = 1e-9)
    assert t_ode == pytest.approx(t_cf - float(predefined_settling_time(1e-9, p, T)), abs=2e-5 * T)


@pytest.mark.parametrize("e0", [1e-3, 1e-2, 1e-1, 1.0, 3.0])
def test_error_is_zero_before_Tc_and_s_reaches_on_the_closed_form(e0):
    ctl = PredefinedTimeSMC(ARM, Tc=0.8, rho=0.5, p=0.5)
    res = run(ARM, ctl, step(Q0, e0), T=1.0, Ts=5e-5)
    i = np.searchsorted(res.t, 0.8)
    assert np.abs(res.e[i:]).max() <= 1e-6
    # s(0) from the paper's surface (2) at e(0) = -e0, e'(0) = 0; reaching time to |s| = sigma:
    # w = |s|^p obeys exp(-w) = exp(-w0) + t / Tc2, so t(sigma) = Tc2 (exp(-sigma^p) - exp(-|s0|^p))
    p, Tc1, Tc2 = 0.5, 0.4, 0.4
    s0 = abs(_phi(-e0, p, Tc1))
    assert abs(res.s[0, 0]) == pytest.approx(s0, rel=1e-9)
    # while |e| >= e0 / 10 (e overshoots through 0 during the reaching phase, where the factor
    # |e|^(-p) of (5) is stiff and, below e_min, regularised), |s(t)| follows
    # exp(-|s|^p) = exp(-|s0|^p) + t / Tc2
    j = int(np.argmax(np.abs(res.e[:, 0]) < 0.1 * e0))
    w = -np.log(np.minimum(math.exp(-s0 ** p) + res.t[:j] / Tc2, 1.0))
    assert np.abs(np.abs(res.s[:j, 0]) - w ** (1 / p)).max() <= 1e-2 * s0   # the ZOH of a fast start
    assert res.t[j] > 0.4 * Tc2 * (1 - math.exp(-s0 ** p))    # a good part of the reaching phase is covered
    assert first_time_below(res.t, res.e, 1e-6) < 0.8


def test_ur5_before_Tc():
    plant = ur5(1.0)
    ctl = PredefinedTimeSMC(plant, Tc=0.8)
    res = run(plant, ctl, step(UR5_Q0, UR5_DELTA), T=1.0, Ts=2e-4, q0=UR5_Q0)
    assert np.abs(res.e[np.searchsorted(res.t, 0.8):]).max() <= 1e-5


@pytest.mark.parametrize("field,value", [("Tc", 0.0), ("Tc", -1.0), ("p", 1.0), ("p", 0.0), ("rho", 1.0),
                                         ("e_min", 0.0)])
def test_bad_input_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"PredefinedTimeSMC: {field} = .* is invalid"):
        PredefinedTimeSMC(ARM, **{field: value})
