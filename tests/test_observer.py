"""The high-gain velocity observer (tvsmc.hardware.observer) against its published properties.

Khalil and Praly (2014): with an exact model the estimation error decays like exp(-t/eps)
(double pole -1/eps here); a measurement noise of size mu leaves O(mu / eps) in the velocity
estimate. Checked here against independent routes: the discretisation against the matrix
exponential of the continuous observer over one period (same held inputs) and scipy's Radau; the
arm's true motion from solve_ivp of TwoLinkArm.accel (NumPy route); fitted log-log slopes with
stated tolerances.
The observer's update is driven from Python here (phi from the NumPy arm); in the loop the
sensor computes phi with the compiled plant.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from tvsmc import TwoLinkArm
from tvsmc.hardware.observer import N_COEF, hgo_coefficients, hgo_step


def _exact_over_one_period(eps, T, q_hat, qd_hat, y_prev, y, phi):
    """The continuous observer over one period with the held inputs, by the matrix exponential of
    the augmented linear system (Van Loan 1978): w = (q_hat, qd_hat, 1, t), w' = M w, with the
    first-order hold y(t) = y_prev + (y - y_prev) t / T. scipy's expm (Pade), not the closed form
    of the code."""
    a = 1.0 / eps
    dy = (y - y_prev) / T
    M = np.array([[-2.0 * a, 1.0, 2.0 * a * y_prev, 2.0 * a * dy],
                  [-a * a, 0.0, phi + a * a * y_prev, a * a * dy],
                  [0.0, 0.0, 0.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0]])
    return (expm(M * T) @ np.array([q_hat, qd_hat, 1.0, 0.0]))[:2]


def _check_one_period(eps, T, x, ref):
    coef = np.empty(N_COEF)
    hgo_coefficients(eps, T, coef)
    got = np.array(hgo_step(coef, *x))
    scale = 1.0 + np.abs(ref).max() + np.abs(x).max() * (1.0 + T / eps)
    np.testing.assert_allclose(got, ref, rtol=1e-7, atol=1e-8 * scale)


@given(eps=st.floats(1e-4, 0.1), T=st.floats(1e-5, 0.05), x=st.lists(st.floats(-5, 5), min_size=5, max_size=5))
def test_discretisation_is_the_exact_solution_over_one_period(eps, T, x):
    """Against the matrix exponential of the augmented system, for any eps, T and inputs."""
    _check_one_period(eps, T, x, _exact_over_one_period(eps, T, *x))


@pytest.mark.parametrize("eps,T,x", [(1e-3, 1 / 12200, (0.1, -0.4, 0.2, 0.25, 3.0)),
                                     (0.02, 0.01, (-1.0, 2.0, 0.5, -0.5, -4.0)),
                                     (1e-4, 1e-3, (4.0, 0.0, -3.0, 1.0, 0.7))])
def test_discretisation_matches_an_ode_solver(eps, T, x):
    """A third route for a few cases: scipy's Radau on the continuous observer (the expm route of
    the property test is checked against it too, so both references agree)."""
    q_hat, qd_hat, y_prev, y, phi = x
    a = 1.0 / eps

    def rhs(t, s):
        yt = y_prev + (y - y_prev) * t / T          # first-order hold of the samples
        return [s[1] + 2.0 * a * (yt - s[0]), phi + a * a * (yt - s[0])]

    ref = solve_ivp(rhs, (0.0, T), [q_hat, qd_hat], method="Radau", rtol=1e-11, atol=1e-12).y[:, -1]
    _check_one_period(eps, T, x, ref)
    np.testing.assert_allclose(_exact_over_one_period(eps, T, *x), ref, rtol=1e-7, atol=1e-8 * (1 + np.abs(ref).max()))


ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-np.pi / 2, 0.0])
T_END = 1.5


def _torque(t):
    return np.array([0.3 * np.sin(2.0 * t), 0.05 * np.cos(3.0 * t)])


@pytest.fixture(scope="module")
def motion():
    """The arm's open-loop motion under a smooth torque (solve_ivp of TwoLinkArm.accel)."""
    return solve_ivp(lambda t, x: np.r_[x[2:], ARM.accel(x[:2], x[2:], _torque(t))], (0.0, T_END),
                     np.r_[Q0, 0.0, 1.0], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True).sol


def _observe(motion, Ts, eps, noise=None):
    """Velocity estimates at t_k and the true velocities, shape (K, 2) each."""
    t = np.arange(0.0, T_END, Ts)
    X = motion(t)
    y = X[:2].T.copy()
    if noise is not None:
        y += noise(t)
    coef = np.empty(N_COEF)
    hgo_coefficients(eps, Ts, coef)
    q_hat, qd_hat = y[0].copy(), np.zeros(2)           # the joint-2 velocity starts 1 rad/s off
    est = np.empty((t.size, 2))
    est[0] = qd_hat
    for k in range(1, t.size):
        phi = ARM.accel(q_hat, qd_hat, _torque(t[k - 1]))   # exact model; torque at the period's start
        for i in range(2):
            q_hat[i], qd_hat[i] = hgo_step(coef, q_hat[i], qd_hat[i], y[k - 1, i], y[k, i], phi[i])
        est[k] = qd_hat
    return t, est, X[2:].T


def test_exact_model_error_decays_and_is_first_order_in_Ts(motion):
    # exact model, exact samples: after the exp(-t/eps) transient what is left is the
    # discretisation's, first order in Ts (phi is held over the period: O(Ts) model error)
    eps = 0.01
    errs = []
    for Ts in (4e-3, 2e-3, 1e-3, 5e-4):
        t, est, qd = _observe(motion, Ts, eps)
        errs.append(np.abs(est - qd)[t > 0.5].max())
        assert abs(est[0, 1] - qd[0, 1]) == pytest.approx(1.0)       # the initial error
        if Ts <= 1e-3:
            assert np.abs(est - qd)[t > 20 * eps].max() < 0.03        # 1 rad/s gone after 20 eps
    slope = np.polyfit(np.log([4e-3, 2e-3, 1e-3, 5e-4]), np.log(errs), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.1)


def _held(mu, hold, seed=3):
    nu = np.random.default_rng(seed).uniform(-1.0, 1.0, (int(T_END / hold) + 2, 2))
    return lambda t: mu * nu[(t / hold).astype(int)]


def test_noise_error_is_of_order_mu_over_eps(motion):
    # Khalil and Praly (2014): the velocity error caused by a noise of size mu is O(mu / eps);
    # the noise is held over eps (the observer's own time scale, where the bound is reached)
    Ts = 1e-3

    def noise_error(mu, eps):
        t, clean, _ = _observe(motion, Ts, eps)
        _, noisy, _ = _observe(motion, Ts, eps, _held(mu, eps))
        return np.abs(noisy - clean)[t > 0.5].max()

    mus = np.array([1e-6, 1e-5, 1e-4])
    assert np.polyfit(np.log(mus), np.log([noise_error(mu, 0.02) for mu in mus]), 1)[0] == pytest.approx(1.0, abs=0.05)
    epss = np.array([0.01, 0.02, 0.04])
    assert np.polyfit(np.log(epss), np.log([noise_error(1e-4, e) for e in epss]), 1)[0] == pytest.approx(-1.0, abs=0.15)
