"""Adaptive super-twisting SMC (Shtessel, Taleb and Plestan 2012).

Reference values and their provenance:
* the Lyapunov function V0 = zeta^T P zeta of the paper's P = [[lam + 4 eps^2, -2 eps], [-2 eps, 1]],
  zeta = (sig(s)^(1/2), v), computed here from the recorded s and v: non-increasing (exact model,
  no perturbation) while the recorded gains keep A^T P + P A negative definite -- a condition
  checked here with numpy's eigvalsh on the recorded alpha, not assumed;
* the adaptation law (3) re-implemented here on the recorded signals (an identity check);
* under a payload error (a perturbation of unknown size): |s| is driven into a band of a few mu and
  the gain settles at a bounded level, where a fixed small gain does not keep s there.
"""

from __future__ import annotations

import numpy as np
import pytest

from tvsmc import (AdaptiveSuperTwistingSMC, Experiment, Hardware, SimulationConfig, SuperTwistingSMC, TwoLinkArm,
                   simulate)

from _timelaws import ARM, Q0, UR5_DELTA, UR5_Q0, run, sinusoid, step, ur5


def _P(lam, eps):
    return np.array([[lam + 4 * eps ** 2, -2 * eps], [-2 * eps, 1.0]])


def _lmi_holds(lam, eps, alpha):
    P = _P(lam, eps)
    A = np.array([[-alpha / 2, 0.5], [-2 * eps * alpha, 0.0]])
    return np.linalg.eigvalsh(P).min() > 0 and np.linalg.eigvalsh(A.T @ P + P @ A).max() < 0


def test_lyapunov_function_non_increasing_in_the_exact_model():
    eps, lam = 1.0, 6.0
    ctl = AdaptiveSuperTwistingSMC(ARM, alpha0=5.0, omega1=10.0, gamma1=2.0, eps=eps, mu=1e-3)
    res = run(ARM, ctl, step(Q0, 0.5), T=1.0, Ts=1e-4)
    s, v, alpha = (res.diagnostics[k] for k in ("s", "v", "alpha"))
    np.testing.assert_allclose(res.diagnostics["beta"], 2 * eps * alpha, rtol=1e-12)   # (4), beta0 = 0
    for j in range(2):
        assert all(_lmi_holds(lam, eps, a) for a in np.linspace(alpha[:, j].min(), alpha[:, j].max(), 60))
        z = np.stack([np.sign(s[:, j]) * np.sqrt(np.abs(s[:, j])), v[:, j]], axis=1)
        V = np.einsum("ki,ij,kj->k", z, _P(lam, eps), z)
        assert V[0] == pytest.approx(0.5 * 10.0 * (lam + 4 * eps ** 2), rel=1e-9)       # s(0) = c e(0), v(0) = 0
        assert np.diff(V).max() <= 1e-6 * V[0]        # non-increasing (to the sampling's chatter at s ~ 0)
        assert V[-1] <= 1e-6 * V[0]


def test_adaptation_follows_the_papers_law_and_holds_s_in_a_band_under_a_payload_error():
    plant = TwoLinkArm(payload=0.5)                   # the model (ARM) assumes 0.2 kg
    A, w = np.array([0.5, 0.6]), np.array([2.0, 3.3])
    mu = 0.01
    ctl = AdaptiveSuperTwistingSMC(ARM, mu=mu, omega1=1000.0)
    res = run(plant, ctl, sinusoid(Q0, A, w), T=6.0, Ts=1e-4, qd0=A * w)
    s, alpha = res.diagnostics["s"], res.diagnostics["alpha"]
    # (3) on the recorded signals: alpha_k - alpha_(k-1) = dt rate sgn(|s_(k-1)| - mu) where alpha > alpha_m
    rate = ctl.omega1 * np.sqrt(ctl.gamma1 / 2)
    dt = np.diff(res.t)[:, None]
    above = alpha[:-1] > ctl.alpha_m
    want = alpha[:-1] + dt * np.where(above, rate * np.sign(np.abs(s[:-1]) - mu), ctl.eta_a)
    want = np.maximum(want, 0.5 * ctl.alpha_m)
    np.testing.assert_allclose(alpha[1:], want, atol=1e-9)
    late = res.t > 2.0
    assert np.abs(s[late]).max() <= 5 * mu                       # measured 2.0 mu and 3.3 mu
    assert np.sqrt(np.mean(s[late] ** 2)) <= 1.5 * mu
    assert np.all(alpha < 400)                                     # bounded gains (measured max 286)
    # a fixed gain at the adaptive law's start (alpha0, beta = 2 eps alpha0) loses the arm
    fixed = SuperTwistingSMC(ARM, c=ctl.c, k1=ctl.alpha0, k2=2 * ctl.eps * ctl.alpha0)
    res_f = simulate(Experiment(plant, fixed, sinusoid(Q0, A, w), Hardware.ideal(2),
                                SimulationConfig(T=6.0, Ts=1e-4, q0=Q0, qd0=A * w)))
    assert res_f.runaway or not res_f.ok or np.abs(res_f.s[res_f.t > 2.0]).max() > 10 * mu


def test_ur5():
    plant = ur5(2.0)
    ctl = AdaptiveSuperTwistingSMC(ur5(1.0))
    res = run(plant, ctl, step(UR5_Q0, UR5_DELTA), T=1.5, Ts=2e-4, q0=UR5_Q0)
    assert np.abs(res.e[res.t > 1.0]).max() <= 5e-3


@pytest.mark.parametrize("field,value", [("omega1", 0.0), ("gamma1", -1.0), ("eta_a", 0.0), ("alpha0", 0.0),
                                         ("alpha_m", 0.0), ("eps", 0.0), ("mu", 0.0), ("beta0", -1.0), ("c", 0.0)])
def test_bad_input_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"AdaptiveSuperTwistingSMC: {field} = .* is invalid"):
        AdaptiveSuperTwistingSMC(ARM, **{field: value})
