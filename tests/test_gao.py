"""Gao's discrete reaching law (tvsmc.control.gao) against the paper's quasi-sliding band.

Gao, Wang and Homaifa (1995): under s(k+1) - s(k) = -q T s(k) - eps T sgn(s(k)), s reaches in
finitely many steps the band |s| <= Delta = eps T / (1 - q T) and stays in it; its steady
zigzag is the 2-cycle |s| = eps T / (2 - q T). Checked in the loop (exact model, ideal
hardware: the reaching law holds up to the zero-order hold's O(T^2)), the formulas written
here from the paper, and by iterating the scalar reaching law in NumPy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvsmc import Experiment, Hardware, SimulationConfig, StepReference, TwoLinkArm, simulate
from tvsmc.control.gao import GaoReachingLaw, gao_band

ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
STEP = StepReference(tuple(Q0 + 1.0))


def test_band_formula_and_the_scalar_reaching_law():
    q, eps, T = 20.0, 5.0, 2e-3
    delta = eps * T / (1 - q * T)
    assert gao_band(q, eps, T) == pytest.approx(delta, rel=1e-15)
    s = 3.0
    out = []
    for _ in range(2000):
        s = s - q * T * s - eps * T * math.copysign(1.0, s)
        out.append(s)
    out = np.abs(out)
    k_in = int(np.argmax(out <= delta))
    assert k_in < 2000 and np.all(out[k_in:] <= delta * (1 + 1e-12))
    np.testing.assert_allclose(out[-100:], eps * T / (2 - q * T), rtol=1e-9)
    with pytest.raises(ValueError, match="T = 0.1 is invalid: must satisfy q T < 1"):
        gao_band(q, eps, 0.1)


@pytest.mark.parametrize("Ts", [1e-3, 2e-3])
def test_quasi_sliding_band_in_the_loop(Ts):
    q, eps = 20.0, 5.0
    ctl = GaoReachingLaw(ARM, lam=10.0, q=q, eps=eps)
    res = simulate(Experiment(ARM, ctl, STEP, Hardware.ideal(2), SimulationConfig(T=1.5, Ts=Ts, q0=Q0)))
    assert res.ok
    s = np.abs(res.s)
    delta = eps * Ts / (1 - q * Ts)
    cycle = eps * Ts / (2 - q * Ts)
    tol = delta + 50 * Ts ** 2          # the band, plus the zero-order hold's O(T^2)
    for i in range(2):
        # finitely many steps: the last sample outside the band is early (in the loop the first
        # entry may overshoot once by the hold's error while s' is still large)
        outside = np.flatnonzero(s[:, i] > tol)
        assert outside.size > 0 and res.t[outside[-1]] < 0.8, (i, res.t[outside[-1]])
        late = s[res.t > 1.2, i]
        assert late.max() <= tol and late.max() >= 0.8 * cycle  # the band is reached, not beaten
        assert late.min() >= 0.8 * cycle                       # the 2-cycle zigzag: |s| never settles at 0


def test_python_step_reproduces_the_loop():
    ctl = GaoReachingLaw(ARM)
    res = simulate(Experiment(TwoLinkArm(payload=0.3), ctl, STEP, config=SimulationConfig(T=0.02, q0=Q0)))
    z = np.zeros(2)
    state = ctl.init(0.0, res.q_meas[0], res.qd_meas[0], (res.q_d[0], z, z))
    for k in range(res.t.size):
        u, state, diag = ctl.step(res.t[k], res.q_meas[k], res.qd_meas[k], (res.q_d[k], z, z), state)
        np.testing.assert_allclose(u, res.u_cmd[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(diag[0], res.s[k], rtol=1e-12, atol=1e-12)


def test_bad_gains_name_the_field():
    for name in ("lam", "q", "eps"):
        with pytest.raises(ValueError, match=f"GaoReachingLaw: {name} = "):
            GaoReachingLaw(ARM, **{name: 0.0})
    with pytest.raises(ValueError, match="GaoReachingLaw: model is required"):
        GaoReachingLaw(None)
