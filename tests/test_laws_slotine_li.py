"""The Slotine-Li adaptive controller (1987): V non-increasing, the payload estimate converges.

Reference values and their provenance:
* V = s^T M(q) s / 2 + (p_hat - p)^T Gamma^-1 (p_hat - p) / 2 computed here from the recorded
  q, the reference (for s = e' + Lam e) and the recorded estimate, with M(q) of the true plant
  (the Python mass matrix, TwoLinkArm.inertia / RigidTree.inertia): non-increasing to the forward-
  Euler rounding of the loop (the paper: V' = -s^T K s);
* under persistent excitation (two incommensurate sinusoids) the payload estimate converges to
  the true payload (0.5 kg, the model's 0.2 kg at the start): within 1 % at 10 s;
* the estimate is in the state (``estimate``) and in the diagnostics, the same numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from tvsmc import SlotineLiAdaptive, TwoLinkArm

from _timelaws import ARM, Q0, UR5_Q0, run, sinusoid, ur5


def _lyapunov(plant, ctl, res, ref, p_true):
    q_d, qd_d, _ = ref.evaluate(res.t)
    s = (res.qd - qd_d) + ctl.lam * (res.q - q_d)
    kin = np.array([0.5 * si @ plant.inertia(qi) @ si for si, qi in zip(s, res.q)])
    ph = np.stack([res.diagnostics[f"p_hat[{x}]"][:, 0] for x in ctl.adapt], axis=1)
    par = 0.5 * np.sum((ph - p_true) ** 2 / ctl.Gamma, axis=1)
    return kin + par, s


def test_lyapunov_non_increasing_and_payload_converges():
    plant = TwoLinkArm(payload=0.5)
    A, w = np.array([0.5, 0.6]), np.array([2.0, 3.3])
    ref = sinusoid(Q0, A, w)
    ctl = SlotineLiAdaptive(ARM, lam=10.0, K=1.0, Gamma=5.0)
    res = run(plant, ctl, ref, T=10.0, Ts=2e-4, qd0=A * w)
    V, s = _lyapunov(plant, ctl, res, ref, np.array([0.5]))
    np.testing.assert_allclose(res.s, s, atol=1e-12)
    assert V[0] == pytest.approx(0.5 * 0.3 ** 2 / 5.0, rel=1e-9)   # s(0) = 0: only the estimate's error
    assert np.diff(V).max() <= 1e-6 * V[0]
    assert V[-1] < 1e-3 * V[0]
    est = res.diagnostics["p_hat[m_p]"]
    assert np.all(est[:, 0] == est[:, 1])
    assert est[-1, 0] == pytest.approx(0.5, rel=1e-2)
    assert 0.21 < est[res.t.searchsorted(0.2), 0] < 0.3                 # it is learnt (0.253 at 0.2 s), not given


def test_two_parameters_adapted_and_the_state_holds_them():
    plant = TwoLinkArm(payload=0.5)
    wrong = TwoLinkArm(payload=0.2)
    A, w = np.array([0.5, 0.6]), np.array([2.0, 3.3])
    ref = sinusoid(Q0, A, w)
    ctl = SlotineLiAdaptive(wrong, Gamma=[5.0, 0.01], adapt=("m_p", "J1"))
    assert ctl.diag_names == ("s", "p_hat[m_p]", "p_hat[J1]") and ctl.state_size == 5
    res = run(plant, ctl, ref, T=4.0, Ts=2e-4, qd0=A * w)
    i = wrong.parameter_names.index("J1")
    V, _ = _lyapunov(plant, ctl, res, ref, np.array([0.5, plant.parameters[i]]))
    assert np.diff(V).max() <= 1e-6 * V[0]
    # Python step from init carries the estimate in the state
    z = np.zeros(2)
    r0 = ref.evaluate(0.0)
    st = ctl.init(0.0, Q0, A * w, r0)
    assert ctl.estimate(st) == {"m_p": 0.2, "J1": float(wrong.parameters[i])}
    u, st2, diag = ctl.step(0.0, Q0 + 0.1, A * w, r0, st)
    u, st3, diag = ctl.step(1e-3, Q0 + 0.1, A * w, r0, st2)
    assert ctl.estimate(st3)["m_p"] == diag[1, 0] != 0.2
    assert z.size == 2


def test_ur5_payload_estimate():
    plant = ur5(2.0)
    ctl = SlotineLiAdaptive(ur5(1.0), lam=10.0, K=20.0, Gamma=2.0)
    assert ctl.adapt == ("payload.m",)
    A = np.array([0.4, 0.3, 0.4, 0.5, 0.5, 0.5])
    w = np.array([1.1, 1.7, 2.3, 2.9, 3.7, 4.3])
    ref = sinusoid(UR5_Q0, A, w)
    res = run(plant, ctl, ref, T=6.0, Ts=5e-4, q0=UR5_Q0, qd0=A * w)
    V, _ = _lyapunov(plant, ctl, res.decimate(1), ref, np.array([2.0]))
    assert np.diff(V).max() <= 1e-5 * V[0]
    assert res.diagnostics["p_hat[payload.m]"][-1, 0] == pytest.approx(2.0, rel=2e-2)


@pytest.mark.parametrize("kwargs,field", [({"Gamma": 0.0}, "Gamma"), ({"Gamma": -1.0}, "Gamma"),
                                          ({"lam": 0.0}, "lam"), ({"K": 0.0}, "K"),
                                          ({"Gamma": [1.0, 0.0], "adapt": ("m_p", "J1")}, "Gamma")])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"SlotineLiAdaptive: {field} = .* is invalid"):
        SlotineLiAdaptive(ARM, **kwargs)


def test_unknown_adapted_parameter():
    with pytest.raises(ValueError, match=r"SlotineLiAdaptive: adapt names unknown parameter.*payload\.m"):
        SlotineLiAdaptive(ARM, adapt=("payload.m",))
