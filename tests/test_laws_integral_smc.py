"""Integral SMC (Utkin and Shi 1996): no reaching phase, the nominal closed loop from t = 0.

Reference values and their provenance:
* the nominal closed loop e'' + Kd e' + Kp e = 0 in closed form (critically damped, Kp = 100,
  Kd = 20: e = (e0 + (e0' + 10 e0) t) exp(-10 t)); under a payload error the law's error stays on
  it within 0.5 % of e0 from t = 0 (the paper's invariance), while the same nominal law without
  the discontinuous part leaves it by > 10 % of e0;
* s(0) = 0 exactly, and |s| stays within the boundary layer phi throughout.
"""

from __future__ import annotations

import numpy as np
import pytest

from tvsmc import IntegralSMC, TwoLinkArm

from _timelaws import ARM, Q0, UR5_DELTA, UR5_Q0, run, step, ur5


def _nominal(t, e0):
    return (e0 + 10.0 * e0 * t[:, None]) * np.exp(-10.0 * t[:, None])


def test_nominal_motion_from_t0_despite_a_payload_error():
    plant = TwoLinkArm(payload=0.5)                   # the model (ARM) assumes 0.2 kg
    e0 = np.array([-0.5, -0.5])
    ctl = IntegralSMC(ARM, Kp=100.0, Kd=20.0, eta=5.0, phi=0.05, P={"m_p": 0.4})
    res = run(plant, ctl, step(Q0, 0.5), T=1.0, Ts=1e-4)
    assert np.all(res.s[0] == 0.0)
    assert np.abs(res.s).max() <= ctl.phi[0]
    assert np.abs(res.e - _nominal(res.t, e0)).max() <= 5e-3 * 0.5
    bare = IntegralSMC(ARM, Kp=100.0, Kd=20.0, eta=0.0, P={})
    res_b = run(plant, bare, step(Q0, 0.5), T=1.0, Ts=1e-4)
    assert np.abs(res_b.e - _nominal(res_b.t, e0)).max() > 0.1 * 0.5


def test_ur5_nominal_motion():
    plant = ur5(2.0)
    e0 = -UR5_DELTA
    ctl = IntegralSMC(ur5(1.0), eta=5.0, phi=0.05, P={"payload.m": 1.5})
    res = run(plant, ctl, step(UR5_Q0, UR5_DELTA), T=1.0, Ts=2e-4, q0=UR5_Q0)
    assert np.abs(res.e - _nominal(res.t, e0)).max() <= 5e-3 * 0.5


@pytest.mark.parametrize("field,value", [("Kp", 0.0), ("Kd", -1.0), ("eta", -1.0), ("phi", -0.1), ("D", -1.0)])
def test_bad_input_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"IntegralSMC: {field} = .* is invalid"):
        IntegralSMC(ARM, **{field: value})


def test_bad_P_names_the_parameter():
    with pytest.raises(ValueError, match=r"IntegralSMC: P names unknown parameter"):
        IntegralSMC(ARM, P={"payload.m": 1.0})
