"""Fixed-time SMC (Polyakov 2012; Zuo 2015): the bound T_max holds from any initial error.

Reference values and their provenance:
* the bound (6) against the quadrature int_0^X dx / (alpha x^a + beta x^b) (scipy.integrate.quad),
  the exact time to reach 0 from X of x' = -alpha x^a - beta x^b: it may never exceed the bound;
* the closed loop against solve_ivp of the scalar exact-model error dynamics written here from the
  paper's surface (an independent route): the time at which |e| <= eps agrees within 1 ms;
* the paper's claim: |e| <= eps from T_max on, for initial errors 1e-3 ... 10 rad (four decades).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from tvsmc import FixedTimeSMC
from tvsmc.control.fixed_time import fixed_time_bound

from _timelaws import ARM, Q0, UR5_DELTA, UR5_Q0, first_time_below, run, step, ur5


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@given(alpha=st.floats(0.1, 100), beta=st.floats(0.1, 100), a=st.floats(0.05, 0.95), b=st.floats(1.05, 3.0),
       x0=st.floats(1e-6, 1e6))
def test_bound_is_an_upper_bound_of_the_exact_settling_time(alpha, beta, a, b, x0):
    f = lambda x: 1.0 / (alpha * x ** a + beta * x ** b)  # noqa: E731
    pts = [p for p in (1e-3, 1.0, 1e3) if p < x0]
    t_exact = quad(f, 0.0, x0, points=pts or None, limit=200)[0]
    bound = float(fixed_time_bound(alpha, a, beta, b))
    assert t_exact <= bound * (1 + 1e-9)
    # and the bound is the sum of the two one-term settling times (the split at x = 1)
    assert bound == pytest.approx(quad(lambda x: 1 / (alpha * x ** a), 0, 1)[0]
                                  + quad(lambda x: 1 / (beta * x ** b), 1, np.inf)[0], rel=1e-6)


def _ode_settling(ctl, e0, eps_hit):
    """Exact-model error dynamics of joint 0 (e'' = a - qdd_d), from the surface written here."""
    a1, b1, al1, be1 = ctl.a1[0], ctl.b1[0], ctl.alpha1[0], ctl.beta1[0]
    a2, b2, al2, be2, eps = ctl.a2[0], ctl.b2[0], ctl.alpha2[0], ctl.beta2[0], ctl.eps[0]
    l1, l2 = (2 - a1) * eps ** (a1 - 1), (a1 - 1) * eps ** (a1 - 2)
    sig = lambda x, r: math.copysign(abs(x) ** r, x)  # noqa: E731

    def rhs(t, y):
        e, ed = y
        if abs(e) >= eps:
            phi, dphi = al1 * sig(e, a1), al1 * a1 * abs(e) ** (a1 - 1)
        else:
            phi, dphi = al1 * (l1 * e + l2 * e * abs(e)), al1 * (l1 + 2 * l2 * abs(e))
        phi += be1 * sig(e, b1)
        dphi += be1 * b1 * abs(e) ** (b1 - 1)
        s = ed + phi
        return [ed, -dphi * ed - al2 * sig(s, a2) - be2 * sig(s, b2)]

    def hit(t, y):
        return abs(y[0]) - eps_hit
    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(rhs, (0, 2 * ctl.T_max), [e0, 0.0], events=hit, rtol=1e-10, atol=1e-13, method="LSODA")
    return sol.t_events[0][0]


@pytest.mark.parametrize("e0", [1e-3, 1e-2, 1e-1, 1.0, 10.0])
def test_error_below_eps_by_T_max_over_four_decades(e0):
    ctl = FixedTimeSMC(ARM, eps=1e-4)
    assert ctl.T_max == pytest.approx(0.8)
    res = run(ARM, ctl, step(Q0, e0), T=1.0, Ts=5e-5)
    i = np.searchsorted(res.t, ctl.T_max)
    assert np.abs(res.e[i:]).max() <= ctl.eps[0], e0
    # the loop's time to |e| <= 2 eps is the ODE's (independent route) within 1 ms
    t_loop = first_time_below(res.t, res.e[:, 0], 2e-4)
    assert t_loop == pytest.approx(_ode_settling(ctl, -e0, 2e-4), abs=1e-3)
    assert t_loop < ctl.T_max


def test_bound_is_not_vacuous_for_a_large_error():
    """From 10 rad the arm needs a good part of T_max: the bound is a bound, not a decoration."""
    ctl = FixedTimeSMC.for_settling_time(ARM, 0.5, eps=1e-4)
    res = run(ARM, ctl, step(Q0, 10.0), T=0.6, Ts=5e-5)
    t_s = first_time_below(res.t, res.e, 1e-4)
    assert 0.25 * ctl.T_max < t_s <= ctl.T_max


def test_ur5_within_T_max():
    plant = ur5(1.0)
    ctl = FixedTimeSMC.for_settling_time(plant, 0.8)
    res = run(plant, ctl, step(UR5_Q0, UR5_DELTA), T=1.0, Ts=2e-4, q0=UR5_Q0)
    i = np.searchsorted(res.t, ctl.T_max)
    assert res.e.shape[1] == 6
    assert np.abs(res.e[i:]).max() <= 1e-3


@pytest.mark.parametrize("field,value", [("a1", 1.0), ("a1", 0.0), ("b1", 1.0), ("a2", 1.5), ("b2", 0.9),
                                         ("alpha1", 0.0), ("beta2", -1.0), ("eps", 0.0)])
def test_bad_input_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"FixedTimeSMC: {field} = .* is invalid"):
        FixedTimeSMC(ARM, **{field: value})


def test_for_settling_time_rejects_bad_T():
    with pytest.raises(ValueError, match=r"FixedTimeSMC: T = .* is invalid"):
        FixedTimeSMC.for_settling_time(ARM, 0.0)


@given(e=st.floats(-0.999e-3, 0.999e-3), ed=st.floats(-2.0, 2.0), q2=st.floats(-1.0, 1.0))
@example(e=4.5494031683491465e-19, ed=0.0, q2=0.0)    # found by CI: e far below q's rounding
def test_step_inside_the_continuation_matches_zuos_surface(e, ed, q2):
    """|e| < eps: (2)-(4) written here in NumPy, with the arm's own M, C, g (Python model) for (5)."""
    ctl = FixedTimeSMC(ARM)                              # eps = 1e-3, a1 = 0.5, b1 = 1.5, gains 10
    eps, a1 = 1e-3, 0.5
    l1, l2 = (2 - a1) * eps ** (a1 - 1), (a1 - 1) * eps ** (a1 - 2)
    q = np.array([-math.pi / 2 + 0.3, q2])
    q_d = q - e
    # the error the law is given is q - q_d in floating point, per joint: not e itself when e is far
    # below q's rounding (e.g. 4.5e-19 next to q = -1.27), and sig(s, 1/2) magnifies the difference
    e = q - q_d
    qd = np.array([ed, ed])
    z = np.zeros(2)
    sig = lambda x, r: np.sign(x) * np.abs(x) ** r  # noqa: E731
    phi = 10 * (l1 * e + l2 * e * np.abs(e)) + 10 * sig(e, 1.5)
    dphi = 10 * (l1 + 2 * l2 * np.abs(e)) + 10 * 1.5 * np.abs(e) ** 0.5
    s = ed + phi
    a = -dphi * ed - 10 * sig(s, 0.5) - 10 * sig(s, 1.5)
    want = ARM.inertia(q) @ a + ARM.coriolis(q, qd) @ qd + ARM.gravload(q)
    u, _, diag = ctl.step(0.0, q, qd, (q_d, z, z), ctl.init(0.0, q, qd, (q_d, z, z)))
    np.testing.assert_allclose(diag[0], s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u, want, rtol=1e-9, atol=1e-9)


def test_continuation_is_c1_at_eps():
    """(2)-(3) meet (1) at |e| = eps with the same value and slope (finite differences of s)."""
    ctl = FixedTimeSMC(ARM)
    z = np.zeros(2)
    q_d = np.array([-1.0, 0.5])

    def s_at(e):
        q = q_d + e
        return ctl.step(0.0, q, z, (q_d, z, z), ctl.init(0.0, q, z, (q_d, z, z)))[2][0, 0]
    h = 1e-7
    for x in (1e-3, -1e-3):
        inside, outside = x * (1 - 1e-9), x * (1 + 1e-9)
        assert s_at(inside) == pytest.approx(s_at(outside), rel=1e-6)
        slope_in = (s_at(inside) - s_at(inside - math.copysign(h, x))) / h
        slope_out = (s_at(outside + math.copysign(h, x)) - s_at(outside)) / h
        assert slope_in == pytest.approx(slope_out, rel=1e-3)
