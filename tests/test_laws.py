"""The control laws of issue 7 in the one loop: closed-loop properties, Python step == loop, bad input.

Reference values and their provenance:
* computed torque, ideal loop: the error of e'' + Kd e' + Kp e = 0 started on the trajectory is 0;
  what remains is the zero-order hold of the torque, first order in Ts (measured as a slope);
* NTSMC: the reaching time of s = 0 from scipy.integrate.solve_ivp of the scalar ideal dynamics
  e'' = -beta (q/p) sig(e')^(2 - p/q) - eta sgn(s) (an independent route), the published bounds
  of Feng, Yu and Man 2002 (tvsmc.control.nonsingular_terminal);
* super-twisting vs a linear law on the same s: s' + k s = rho leaves s ~ rho / k (closed form).
"""

from __future__ import annotations

import doctest
import importlib
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tvsmc import (ComputedTorque, ConventionalSMC, Experiment, FastTerminalSMC, Hardware, NonsingularTerminalSMC,
                   PDGravity, SimulationConfig, SlidingModeController, StepReference, SuperTwistingSMC, TerminalSMC,
                   TrajectoryReference, TwoLinkArm, simulate)
from tvsmc.compare import reaching_time
from tvsmc.control.nonsingular_terminal import ntsmc_reaching_bound, ntsmc_sliding_time

IDEAL = Hardware.paper(counts_per_rev=None, velocity="ideal", dac_bits=None, torque_limit=None, coulomb=0.0, viscous=0.0)
ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
STEP = StepReference(tuple(Q0 + 1.0))


def _laws(model):
    return {
        "gsmc": SlidingModeController(model, "time_varying", tf=0.8, tn=0.4),
        "smc": ConventionalSMC(model, lam=20.0, K=0.12),
        "terminal": TerminalSMC(model, eta=10.0),
        "nonsingular_terminal": NonsingularTerminalSMC(model, eta=60.0),
        "fast_terminal": FastTerminalSMC(model, eta=40.0),
        "super_twisting": SuperTwistingSMC(model, c=10.0, k1=15.0, k2=150.0),
        "computed_torque": ComputedTorque.from_bandwidth(model, 20.0),
        "pd_gravity": PDGravity.from_bandwidth(model, 20.0, Q0 + 1.0),
    }


def test_computed_torque_tracks_to_integration_accuracy():
    """Model = plant, exact sensors, no limits: the error is the ZOH's, O(Ts), and tiny."""
    w, A = np.array([2.0, 3.0]), np.array([0.3, 0.4])
    ref = TrajectoryReference(lambda t: Q0 + A * np.sin(np.outer(t, w)), lambda t: A * w * np.cos(np.outer(t, w)),
                              lambda t: -A * w ** 2 * np.sin(np.outer(t, w)), 2)
    errs = []
    Tss = (1e-3, 5e-4, 2.5e-4)
    for Ts in Tss:
        cfg = SimulationConfig(T=1.0, Ts=Ts, q0=Q0, qd0=A * w)
        res = simulate(Experiment(ARM, ComputedTorque.from_bandwidth(ARM, 20.0), ref, IDEAL, cfg))
        assert res.ok
        errs.append(np.abs(res.e).max())
    slope = np.polyfit(np.log(Tss), np.log(errs), 1)[0]
    assert 0.9 < slope < 1.1, (errs, slope)         # first order: the zero-order hold, nothing else
    assert errs[-1] < 1e-4                          # 0.25 ms: below 0.1 mrad on a 0.4 rad motion


def _ntsmc_reach_ode(e0, beta, p, q, eta):
    """Reaching time of s = e + sig(e')^(p/q) / beta = 0 from rest, exact scalar dynamics (solve_ivp)."""
    r = p / q
    sg = math.copysign(1.0, e0)

    def rhs(t, y):
        e, ed = y
        return [ed, -beta / r * math.copysign(abs(ed) ** (2 - r), ed) - eta * sg]

    def hit(t, y):
        return y[0] + math.copysign(abs(y[1]) ** r, y[1]) / beta
    hit.terminal = True
    sol = solve_ivp(rhs, (0, 5), [e0, 0.0], events=hit, rtol=1e-10, atol=1e-12, max_step=1e-3)
    return sol.t_events[0][0], sol.y_events[0][0][0]


def test_nonsingular_terminal_finite_time_bounds():
    """s reaches 0 within the reaching bound (and when the ODE says); then e reaches 0 within t_s."""
    p, q, beta, eta = 5, 3, 10.0, 20.0
    ctl = NonsingularTerminalSMC(ARM, beta=beta, p=p, q=q, K=0.0, eta=eta, phi=0.0, D=0.0, P={}, switching="sign")
    delta = np.array([0.5, -0.3])
    res = simulate(Experiment(ARM, ctl, StepReference(tuple(Q0 + delta)), IDEAL, SimulationConfig(T=1.0, Ts=1e-4, q0=Q0)))
    assert res.ok
    np.testing.assert_allclose(res.s[0], -delta, rtol=0, atol=1e-12)     # s(0) = e(0): a reaching phase
    for j in range(2):
        k = int(np.flatnonzero(np.abs(res.s[:, j]) <= 1e-3)[0])
        t_r = res.t[k]
        t_ode, e_ode = _ntsmc_reach_ode(-delta[j], beta, p, q, eta)
        assert abs(t_r - t_ode) < 2e-3                                        # the loop follows the ideal dynamics
        assert abs(res.e[k, j] - e_ode) < 2e-3
        assert t_r <= ntsmc_reaching_bound(-delta[j], beta, p, q, eta)      # Feng et al.'s reaching inequality
        assert np.all(np.abs(res.s[k:, j]) < 2e-3)                           # and it stays on the surface
        t_zero = t_r + ntsmc_sliding_time(res.e[k, j], beta, p, q)          # published sliding-phase time
        after = res.t >= t_zero + 5e-3
        assert np.all(np.abs(res.e[after, j]) < 1e-4)
        before = res.t <= 0.8 * t_zero
        assert np.all(np.abs(res.e[before, j]) > 1e-3)                       # and not much earlier: the bound is tight


def test_super_twisting_rejects_what_a_linear_law_cannot():
    """A bounded, slowly varying torque disturbance: ST drives s to 0, the linear law keeps s ~ rho / k."""
    def dist(t):
        return np.column_stack([0.2 + 0.1 * np.sin(3 * t), 0.05 + 0.02 * np.sin(3 * t)])

    c, k = 10.0, 20.0
    cfg = SimulationConfig(T=1.0, Ts=1e-4, q0=Q0)
    ref = StepReference(tuple(Q0 + 0.5))
    st = simulate(Experiment(ARM, SuperTwistingSMC(ARM, c=c, k1=30.0, k2=400.0), ref, IDEAL, cfg, dist))
    # the linear law on the same s: CT with Kp = c k, Kd = c + k gives s' + k s = rho
    lin = simulate(Experiment(ARM, ComputedTorque(ARM, Kp=c * k, Kd=c + k), ref, IDEAL, cfg, dist))
    late = st.t >= 0.5
    s_st = np.abs(st.s[late]).max(axis=0)
    s_lin = lin.qd + c * lin.e                                     # qd_d = 0 for a step
    # closed form of the linear law: s' = -k s + rho, rho = M^-1 d along the run (ZOH per period)
    rho = np.array([np.linalg.solve(ARM.inertia(q), d) for q, d in zip(lin.q, dist(lin.t))])
    s_pred = np.empty_like(s_lin)
    s_pred[0] = s_lin[0]
    a = math.exp(-k * cfg.Ts)
    for i in range(1, s_pred.shape[0]):
        s_pred[i] = a * s_pred[i - 1] + (1 - a) / k * rho[i - 1]
    assert np.all(s_st < 1e-3), s_st
    np.testing.assert_allclose(s_lin[late], s_pred[late], rtol=0, atol=0.02 * np.abs(s_pred[late]).max())
    assert np.all(np.abs(s_lin[late]).min(axis=0) > 100 * s_st), (np.abs(s_lin[late]).min(axis=0), s_st)


def test_reaching_phase_smc_yes_gsmc_no():
    cfg = SimulationConfig(T=0.6, q0=Q0)
    smc = simulate(Experiment(TwoLinkArm(payload=0.3), ConventionalSMC(ARM, lam=20.0, K=0.12, D=[0.10, 0.02], P={"m_p": 0.1}), STEP, config=cfg))
    gsmc = simulate(Experiment(TwoLinkArm(payload=0.3), SlidingModeController.paper(ARM, "time_varying"), STEP, config=cfg))
    np.testing.assert_allclose(smc.s[0], 20.0 * (Q0 - (Q0 + 1.0)), rtol=1e-3)   # s(0) = lam e(0), encoder-rounded
    tr = reaching_time(smc.t, smc.s)
    assert np.all((tr > 0.05) & np.isfinite(tr))
    assert np.all(np.abs(gsmc.s[0]) < 1e-9) and np.all(np.abs(gsmc.sigma[0]) < 1e-9)
    assert np.all(reaching_time(gsmc.t, gsmc.s) == 0.0)


@pytest.mark.parametrize("name", list(_laws(ARM)))
def test_python_step_reproduces_the_loop(name):
    """Replaying the loop's measurements through Controller.step gives the loop's torques and diagnostics."""
    ctl = _laws(ARM)[name]
    res = simulate(Experiment(TwoLinkArm(payload=0.3), ctl, STEP, config=SimulationConfig(T=0.02, q0=Q0)))
    assert res.ok
    z = np.zeros(2)
    state = ctl.init(0.0, res.q_meas[0], res.qd_meas[0], (res.q_d[0], z, z))
    for k in range(res.t.size):
        u, state, diag = ctl.step(res.t[k], res.q_meas[k], res.qd_meas[k], (res.q_d[k], z, z), state)
        np.testing.assert_allclose(u, res.u_cmd[k], rtol=1e-12, atol=1e-12)
        for j, dn in enumerate(ctl.diag_names):
            np.testing.assert_allclose(diag[j], res.diagnostics[dn][k], rtol=1e-12, atol=1e-12)
    assert np.any(np.abs(res.u_cmd[-1] - res.u_cmd[0]) > 1e-6)    # the replay covered a moving command


@pytest.mark.parametrize("name", list(_laws(ARM)))
def test_laws_finite_at_zero_error(name):
    """At e = 0 (and e' = 0, and e = 0 with e' != 0: TSMC's singular point) every command is finite."""
    ctl = _laws(ARM)[name]
    z = np.zeros(2)
    q = Q0 + 1.0
    for qd in (z, np.array([0.3, -0.2]), np.array([1e-300, -1e-300])):
        st = ctl.init(0.0, q, qd, (q, z, z))
        u, st, diag = ctl.step(0.0, q, qd, (q, z, z), st)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(diag)) and np.all(np.isfinite(st))


def test_terminal_singularity_is_bounded_by_e_min():
    """TSMC near e = 0 with e' != 0: the factor is evaluated at e_min, so |u| stays bounded as e -> 0."""
    ctl = TerminalSMC(ARM, beta=5.0, K=0.0, eta=1.0, e_min=1e-3, D=0.0, P={})
    z = np.zeros(2)
    qd = np.array([0.5, 0.5])
    us = []
    for e in (1e-3, 1e-6, 1e-12, 0.0):
        q = Q0 + e
        u, _, _ = ctl.step(0.0, q, qd, (Q0, z, z), ctl.init(0.0, q, qd, (Q0, z, z)))
        us.append(u)
    np.testing.assert_allclose(us[1], us[0], rtol=0.05)           # below e_min the factor no longer grows
    assert np.all(np.isfinite(us[-1]))


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, field", [
    ({"p": 4, "q": 3}, "p"), ({"p": 5, "q": 2}, "q"), ({"p": 7, "q": 3}, "p/q"), ({"p": 3, "q": 3}, "p/q"),
    ({"p": 5.0, "q": 3}, "p"), ({"beta": 0.0}, "beta"), ({"eta": -1.0}, "eta"), ({"K": -1.0}, "K"),
])
def test_ntsmc_bad_parameters(kwargs, field):
    with pytest.raises(ValueError, match=rf"^NonsingularTerminalSMC: {re.escape(field)}\b"):
        NonsingularTerminalSMC(ARM, **kwargs)


@pytest.mark.parametrize("cls, kwargs, field", [
    (TerminalSMC, {"p": 3, "q": 5}, "p/q"), (TerminalSMC, {"q": 2}, "q"), (TerminalSMC, {"e_min": 0.0}, "e_min"),
    (ConventionalSMC, {"lam": 0.0}, "lam"), (ConventionalSMC, {"eta": 0.0}, "eta"), (ConventionalSMC, {"K": -1}, "K"),
    (FastTerminalSMC, {"lam2": 2.0}, "lam2"), (FastTerminalSMC, {"lam1": 1.5}, "lam1"), (FastTerminalSMC, {"k2": 0}, "k2"),
    (SuperTwistingSMC, {"k1": 0.0}, "k1"), (SuperTwistingSMC, {"c": -1.0}, "c"),
    (ComputedTorque, {"Kp": 0.0}, "Kp"), (ComputedTorque, {"Kd": [1.0, 0.0]}, "Kd"),
    (PDGravity, {"Kd": -1.0}, "Kd"), (ConventionalSMC, {"P": {"nope": 1.0}}, "P"),
])
def test_bad_gains_name_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=rf"^{cls.__name__}: {re.escape(field)}\b"):
        cls(ARM, **kwargs)


@pytest.mark.parametrize("cls", [ConventionalSMC, TerminalSMC, NonsingularTerminalSMC, FastTerminalSMC,
                                 SuperTwistingSMC, ComputedTorque, PDGravity])
def test_law_without_model(cls):
    with pytest.raises(ValueError, match=rf"^{cls.__name__}: model is required"):
        cls(None)
    with pytest.raises(ValueError, match=rf"^{cls.__name__}: model = "):
        cls("arm")





@pytest.mark.parametrize("name", ["tvsmc.control.smc", "tvsmc.control.nonsingular_terminal", "tvsmc.control._fracpow",
                                  "tvsmc.control.super_twisting", "tvsmc.control.computed_torque"])
def test_docstring_examples(name):
    failed, attempted = doctest.testmod(importlib.import_module(name),
                                        optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert failed == 0 and attempted > 0
