"""Implicit discretisation of GSMC (TVSMC, REA-GSMC), conventional SMC and super-twisting in the loop.

Nominal case: the controller's model is the plant (TwoLinkArm(payload=0.2) both), ideal
hardware (Hardware.ideal). The papers' claims (Acary and Brogliato 2010; Huber, Acary and
Brogliato 2016; Brogliato, Polyakov and Efimov 2020), measured here against the explicit law
in the same loop:

* the explicit sign law chatters: |sigma| after the transient is O(Ts) (fitted slope 1 +- 0.15)
  and the switch flips sign every few samples (torque jumps of 2 gamma >= 2 D);
* the implicit law reaches the band |sigma| <= 2000 Ts^2 (the sampled plant's residual over the
  nominal discrete model: the Euler prediction is exact only to second order, so sigma = 0
  holds to O(Ts^2), not to round-off, while the arm moves) in finitely many samples and holds it
  without switching: fitted slope 2 +- 0.15, and after it has reached the band no torque step
  is larger than D (a flip of the switch costs 2 gamma >= 2 D);
* super-twisting (whose explicit residual is already O(Ts^2), Levant 1993): the implicit form
  ends at rest with s at round-off, the explicit one keeps an O(Ts^2) residual;
* Controller.init/step from Python reproduce the loop's torques.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvsmc import (ConventionalSMC, Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference,
                   SuperTwistingSMC, TwoLinkArm, simulate)

ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
STEP = StepReference(tuple(Q0 + 1.0))
D = np.array([0.1, 0.02])
TSS = (1e-3, 5e-4)


def _law(kind, disc):
    common = dict(K=[0.1, 0.02], D=D, P={"m_p": 0.1}, switching="sign", discretisation=disc)
    if kind == "tvsmc":
        return SlidingModeController(ARM, "time_varying", **common)
    if kind == "rea_gsmc":
        return SlidingModeController(ARM, "exponential", **common)
    if kind == "smc":
        return ConventionalSMC(ARM, lam=10.0, **common)
    return SuperTwistingSMC(ARM, c=10.0, k1=15.0, k2=150.0, discretisation=disc)


def _run(kind, disc, Ts, T=1.0):
    res = simulate(Experiment(ARM, _law(kind, disc), STEP, Hardware.ideal(2), SimulationConfig(T=T, Ts=Ts, q0=Q0)))
    assert res.ok
    sig = res.sigma if kind in ("tvsmc", "rea_gsmc") else res.s
    return res, sig


@pytest.mark.parametrize("kind", ["tvsmc", "rea_gsmc", "smc"])
def test_implicit_holds_sigma_without_switching_explicit_chatters_of_order_Ts(kind):
    amp = {"explicit": [], "implicit": []}
    for Ts in TSS:
        ex, sig_ex = _run(kind, "explicit", Ts)
        im, sig_im = _run(kind, "implicit", Ts)
        late = ex.t > 0.5
        amp["explicit"].append(np.abs(sig_ex[late]).max())
        amp["implicit"].append(np.abs(sig_im[late]).max())
        # explicit: the switch flips (torque jumps of about 2 gamma >= 2 D) all along
        jumps_ex = np.abs(np.diff(ex.u_cmd[late], axis=0))
        assert np.all(jumps_ex.max(axis=0) > 1.5 * D)
        # implicit: the first sample in the band |sigma| <= 2000 Ts^2 (2e-3 at 1 kHz; measured
        # max |sigma| / Ts^2: about 1000 for GSMC), then never out of it and no flip
        band = 2000.0 * Ts ** 2
        inside = np.all(np.abs(sig_im) <= band, axis=1)
        k_in = int(np.argmax(inside))
        assert inside[k_in] and np.all(inside[k_in:]), kind
        # finitely many samples: GSMC has no reaching phase (k_in = 0); SMC's ends before 0.6 s
        assert (k_in == 0) if kind != "smc" else (0 < ex.t[k_in] < 0.6)
        jumps_im = np.abs(np.diff(im.u_cmd[k_in + 1:], axis=0))
        assert np.all(jumps_im.max(axis=0) < D)
    sl_ex = np.polyfit(np.log(TSS), np.log(amp["explicit"]), 1)[0]
    sl_im = np.polyfit(np.log(TSS), np.log(amp["implicit"]), 1)[0]
    assert sl_ex == pytest.approx(1.0, abs=0.15)
    assert sl_im == pytest.approx(2.0, abs=0.15)
    assert np.all(np.array(amp["implicit"]) < 1e-2 * np.array(amp["explicit"]))


def test_implicit_super_twisting_ends_at_round_off():
    res_ex = {}
    for Ts in TSS:
        ex, s_ex = _run("st", "explicit", Ts, T=3.0)
        im, s_im = _run("st", "implicit", Ts, T=3.0)
        late = ex.t > 2.5
        res_ex[Ts] = np.abs(s_ex[late]).max()
        assert np.abs(s_im[late]).max() < 1e-10
        assert res_ex[Ts] > 1e4 * np.abs(s_im[late]).max()
    slope = np.polyfit(np.log(TSS), np.log([res_ex[Ts] for Ts in TSS]), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.15)     # Levant (1993): the explicit residual is O(Ts^2)


@pytest.mark.parametrize("kind", ["tvsmc", "smc", "st"])
def test_python_step_reproduces_the_implicit_loop(kind):
    ctl = _law(kind, "implicit")
    res = simulate(Experiment(TwoLinkArm(payload=0.3), ctl, STEP, config=SimulationConfig(T=0.02, q0=Q0)))
    assert res.ok
    z = np.zeros(2)
    state = ctl.init(0.0, res.q_meas[0], res.qd_meas[0], (res.q_d[0], z, z))
    for k in range(res.t.size):
        u, state, diag = ctl.step(res.t[k], res.q_meas[k], res.qd_meas[k], (res.q_d[k], z, z), state)
        np.testing.assert_allclose(u, res.u_cmd[k], rtol=1e-12, atol=1e-12)
        for j, dn in enumerate(ctl.diag_names):
            np.testing.assert_allclose(diag[j], res.diagnostics[dn][k], rtol=1e-12, atol=1e-12)
    assert np.any(np.abs(res.u_cmd[-1] - res.u_cmd[0]) > 1e-6)


def test_discretisation_is_validated_by_name():
    for make in (lambda: SlidingModeController(ARM, discretisation="backward"),
                 lambda: ConventionalSMC(ARM, discretisation="backward"),
                 lambda: SuperTwistingSMC(ARM, discretisation="backward")):
        with pytest.raises(ValueError, match="discretisation = 'backward' is invalid: must be one of 'explicit', 'implicit'"):
            make()


def test_state_size_of_implicit_smc_matches_the_compiled_one():
    ctl = _law("smc", "implicit")
    z = np.zeros(2)
    assert ctl.state_size == 1 and ctl.init(0.0, Q0, z, (Q0, z, z)).shape == (1,)
    assert _law("smc", "explicit").init(0.0, Q0, z, (Q0, z, z)).shape == (0,)


def test_codegen_writes_the_implicit_switch_not_the_explicit_one():
    """codegen emits the implicit form (tvsmc.codegen.c_implicit; loop equality in tests/test_codegen_sensors.py)."""
    from tvsmc.codegen.generate import generate

    for kind in ("tvsmc", "smc"):
        text = generate(_law(kind, "implicit")).files["tvsmc_controller.c"]
        assert "implicit_switch_i(M_IMP" in text and "USE_SIGN" not in text
    assert "implicit_super_twisting(s, state[1 + i], dt" in generate(_law("st", "implicit")).files["tvsmc_controller.c"]
