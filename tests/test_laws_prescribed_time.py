"""Prescribed-time control (Song, Wang, Holloway and Krstic 2017): e reaches 0 at T.

Reference values and their provenance:
* the closed loop against solve_ivp of the scalar exact-model dynamics written here from the
  law's gains lam = k / (T - t), rho = k2 / (T - t) (independent route), up to the saturation
  instant T (1 - 1 / mu_max): within 2e-4 of the initial error (the zero-order hold);
* the closed form (5) of the module against the same ODE (also the degenerate k2 = k - 1);
* the paper's claim: |e| <= 1e-5 |e0| at T, whatever e0.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tvsmc import PrescribedTimeControl
from tvsmc.control.prescribed_time import prescribed_error

from _timelaws import ARM, Q0, UR5_DELTA, UR5_Q0, run, step, ur5


def _ode(e0, T, k, k2, t_end):
    def rhs(t, y):
        e, ed = y
        lam, dlam, rho = k / (T - t), k / (T - t) ** 2, k2 / (T - t)
        return [ed, -lam * ed - dlam * e - rho * (ed + lam * e)]
    return solve_ivp(rhs, (0, t_end), [e0, 0.0], dense_output=True, rtol=1e-11, atol=1e-14)


@pytest.mark.parametrize("k,k2", [(3.0, 3.0), (2.0, 1.0), (3.0, 2.0)])
def test_closed_form_against_the_ode(k, k2):
    T = 0.8
    sol = _ode(-1.0, T, k, k2, 0.99 * T)
    tau = np.linspace(0, 0.99 * T, 200)
    assert np.abs(prescribed_error(tau, -1.0, -k / T, T, k, k2) - sol.sol(tau)[0]).max() < 1e-7


@pytest.mark.parametrize("e0", [1e-2, 1.0, 3.0])
def test_error_reaches_zero_at_T(e0):
    ctl = PrescribedTimeControl(ARM, T=0.8, k=3.0, k2=3.0)
    res = run(ARM, ctl, step(Q0, e0), T=1.0, Ts=5e-5)
    j = np.searchsorted(res.t, ctl.t_saturate)
    sol = _ode(-e0, 0.8, 3.0, 3.0, ctl.t_saturate)
    assert np.abs(res.e[:j, 0] - sol.sol(res.t[:j])[0]).max() <= 2e-4 * e0
    assert np.abs(res.e[:j, 1] - sol.sol(res.t[:j])[0]).max() <= 2e-4 * e0
    i = np.searchsorted(res.t, 0.8)
    assert np.abs(res.e[i:]).max() <= 1e-5 * e0
    # not before: at 0.9 T the error is still about (0.1)^3 of e0 (the prescribed profile)
    h = np.searchsorted(res.t, 0.72)
    assert np.abs(res.e[h, 0]) > 1e-4 * e0
    # the gain is held from T (1 - 1 / mu_max) on: mu recorded in the diagnostics
    assert res.diagnostics["mu"][:, 0].max() == pytest.approx(ctl.mu_max)
    assert np.all(np.isfinite(res.u)) and np.abs(res.u).max() < 50 * max(e0, 1.0)


def test_ur5_reaches_at_T():
    plant = ur5(1.0)
    ctl = PrescribedTimeControl(plant, T=0.8)
    res = run(plant, ctl, step(UR5_Q0, UR5_DELTA), T=1.0, Ts=2e-4, q0=UR5_Q0)
    assert np.abs(res.e[np.searchsorted(res.t, 0.8):]).max() <= 1e-5


@pytest.mark.parametrize("field,value", [("T", 0.0), ("T", -0.5), ("k", 1.5), ("k2", 0.5), ("mu_max", 1.0)])
def test_bad_input_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"PrescribedTimeControl: {field} = .* is invalid"):
        PrescribedTimeControl(ARM, **{field: value})
