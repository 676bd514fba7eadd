"""Each law's compiled torque against the law's equations written again in NumPy (an independent route).

The reference implementations below use only the arm's NumPy methods (inertia, coriolis, gravload,
regressor, written from the physical fields; tested against Pinocchio in test_plants.py) and the
equations as printed in each law's source (cited in the law's module), not the compiled kernels.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tvsmc import (ComputedTorque, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                   SuperTwistingSMC, TerminalSMC, TwoLinkArm)

ARM = TwoLinkArm(payload=0.2)
P_MP = np.array([0.0, 0.0, 0.0, 0.0, 0.1])       # bounds in the order J1, J2, mr2, mr1, m_p


def sig(x, a):
    return np.sign(x) * np.abs(x) ** a


def sat(s, phi):
    return np.clip(s / phi, -1.0, 1.0)


def model_torque(q, qd, a):
    return ARM.inertia(q) @ a + ARM.coriolis(q, qd) @ qd + ARM.gravload(q)


def gamma(q, qd, v, vd, D):
    return D + np.abs(ARM.regressor(q, qd, v, vd)) @ P_MP


def ref_smc(q, qd, q_d, qd_d, qdd_d, lam=7.0, K=np.array([0.1, 0.02]), D=np.array([0.1, 0.02]), eta=0.05, phi=0.5):
    e, ed = q - q_d, qd - qd_d
    s = ed + lam * e
    v, vd = qd_d - lam * e, qdd_d - lam * ed
    tau = ARM.inertia(q) @ vd + ARM.coriolis(q, qd) @ v + ARM.gravload(q)     # Slotine-Li: Y a_hat
    return tau - K * s - (gamma(q, qd, v, vd, D) + eta) * sat(s, phi)


def _terminal_tail(q, qd, a, s, phi, D):
    return model_torque(q, qd, a) - gamma(q, qd, qd, a, D) * sat(s, phi)


def ref_tsmc(q, qd, q_d, qd_d, qdd_d, beta=4.0, p=7, q_=5, K=3.0, eta=6.0, phi=0.3, e_min=1e-3, D=0.05):
    e, ed = q - q_d, qd - qd_d
    r = q_ / p
    s = ed + beta * sig(e, r)
    a = qdd_d - beta * r * np.maximum(np.abs(e), e_min) ** (r - 1) * ed - K * s - eta * sat(s, phi)
    return _terminal_tail(q, qd, a, s, phi, D)


def ref_ntsmc(q, qd, q_d, qd_d, qdd_d, beta=8.0, p=7, q_=5, K=2.0, eta=30.0, phi=0.02, D=0.05):
    e, ed = q - q_d, qd - qd_d
    s = e + sig(ed, p / q_) / beta
    a = qdd_d - beta * (q_ / p) * sig(ed, 2 - p / q_) - K * s - eta * sat(s, phi)
    return _terminal_tail(q, qd, a, s, phi, D)


def ref_ftsmc(q, qd, q_d, qd_d, qdd_d, k1=2.0, k2=0.2, l1=2.5, l2=1.4, K=1.0, eta=25.0, phi=0.02, D=0.05):
    e, ed = q - q_d, qd - qd_d
    s = e + k1 * sig(e, l1) + k2 * sig(ed, l2)
    a = qdd_d - (1 + k1 * l1 * np.abs(e) ** (l1 - 1)) * sig(ed, 2 - l2) / (k2 * l2) - K * s - eta * sat(s, phi)
    return _terminal_tail(q, qd, a, s, phi, D)


def ref_ct(q, qd, q_d, qd_d, qdd_d, Kp=np.array([90.0, 60.0]), Kd=np.array([19.0, 15.0])):
    return model_torque(q, qd, qdd_d - Kd * (qd - qd_d) - Kp * (q - q_d))


def ref_pdg(q, qd, q_d, qd_d, qdd_d, Kp=np.array([2.0, 0.7]), Kd=np.array([0.3, 0.05])):
    return -Kp * (q - q_d) - Kd * (qd - qd_d) + ARM.gravload(q)


LAWS = [
    (ConventionalSMC(ARM, lam=7.0, K=[0.1, 0.02], D=[0.1, 0.02], P={"m_p": 0.1}, eta=0.05, phi=0.5), ref_smc),
    (TerminalSMC(ARM, beta=4.0, p=7, q=5, K=3.0, eta=6.0, phi=0.3, D=0.05, P={"m_p": 0.1}), ref_tsmc),
    (NonsingularTerminalSMC(ARM, beta=8.0, p=7, q=5, K=2.0, eta=30.0, phi=0.02, D=0.05, P={"m_p": 0.1}), ref_ntsmc),
    (FastTerminalSMC(ARM, k1=2.0, k2=0.2, lam1=2.5, lam2=1.4, K=1.0, eta=25.0, phi=0.02, D=0.05, P={"m_p": 0.1}), ref_ftsmc),
    (ComputedTorque(ARM, Kp=[90.0, 60.0], Kd=[19.0, 15.0]), ref_ct),
    (PDGravity(ARM, Kp=[2.0, 0.7], Kd=[0.3, 0.05]), ref_pdg),
]

vec = st.lists(st.floats(-2.0, 2.0), min_size=2, max_size=2).map(np.array)


@settings(max_examples=40)
@given(vec, vec, vec, vec, vec)
def test_torque_equals_the_published_equations(q, qd, dq, qd_d, qdd_d):
    q_d = q - 0.5 * dq
    for ctl, ref in LAWS:
        st0 = ctl.init(0.0, q, qd, (q_d, qd_d, qdd_d))
        u, _, _ = ctl.step(0.0, q, qd, (q_d, qd_d, qdd_d), st0)
        np.testing.assert_allclose(u, ref(q, qd, q_d, qd_d, qdd_d), rtol=1e-9, atol=1e-9,
                                   err_msg=type(ctl).__name__)


def test_super_twisting_two_steps_by_hand():
    """Step 1 at t = 0 (z = 0), step 2 at t = h: z = -h k2 sgn(s_1), w = -k1 sqrt|s| sgn(s) + z."""
    c, k1, k2, h = 6.0, 9.0, 50.0, 1e-3
    ctl = SuperTwistingSMC(ARM, c=c, k1=k1, k2=k2)
    q, qd = np.array([0.3, -0.2]), np.array([0.5, 0.4])
    q_d, z0 = np.array([0.1, 0.1]), np.zeros(2)
    state = ctl.init(0.0, q, qd, (q_d, z0, z0))
    u1, state, d1 = ctl.step(0.0, q, qd, (q_d, z0, z0), state)
    s1 = qd + c * (q - q_d)
    np.testing.assert_allclose(u1, model_torque(q, qd, -c * qd - k1 * np.sqrt(np.abs(s1)) * np.sign(s1)), rtol=1e-12)
    q2, qd2 = q + h * qd, qd + 0.1
    u2, state, d2 = ctl.step(h, q2, qd2, (q_d, z0, z0), state)
    s2 = qd2 + c * (q2 - q_d)
    z = -h * k2 * np.sign(s1)
    np.testing.assert_allclose(d2[1], z, rtol=1e-12)
    np.testing.assert_allclose(u2, model_torque(q2, qd2, -c * qd2 - k1 * np.sqrt(np.abs(s2)) * np.sign(s2) + z),
                               rtol=1e-12)
    assert math.isclose(d2[0, 0], s2[0], rel_tol=1e-12)


def test_super_twisting_integral_uses_the_previous_surface():
    """z_k = z_{k-1} - h k2 sgn(s_{k-1}) (explicit Euler): s changes sign between the two steps,
    so using the current s instead would flip z. Reference values by hand, as in the test above."""
    c, k1, k2, h = 6.0, 9.0, 50.0, 1e-3
    ctl = SuperTwistingSMC(ARM, c=c, k1=k1, k2=k2)
    q, qd = np.array([0.3, -0.2]), np.array([0.5, 0.4])
    q_d, z0 = np.array([0.1, 0.1]), np.zeros(2)
    state = ctl.init(0.0, q, qd, (q_d, z0, z0))
    _, state, _ = ctl.step(0.0, q, qd, (q_d, z0, z0), state)
    s1 = qd + c * (q - q_d)                                    # (1.7, -1.4)
    q2 = q + h * qd
    qd2 = -c * (q2 - q_d) + np.array([-0.3, 0.3])               # s2 = (-0.3, 0.3): both signs flip
    u2, state, d2 = ctl.step(h, q2, qd2, (q_d, z0, z0), state)
    s2 = qd2 + c * (q2 - q_d)
    assert np.all(np.sign(s2) == -np.sign(s1))
    z = -h * k2 * np.sign(s1)
    np.testing.assert_allclose(d2[1], z, rtol=1e-12)
    np.testing.assert_allclose(u2, model_torque(q2, qd2, -c * qd2 - k1 * np.sqrt(np.abs(s2)) * np.sign(s2) + z),
                               rtol=1e-12)
