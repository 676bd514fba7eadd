"""The velocity estimators as registered sensor components: TOML selection, the loop's wiring.

* ``[hardware.sensor] type = "differentiator" | "filtering_differentiator" | "observer"``
  builds the component with the file's keys; the observer integrates the controller's model;
* in the loop, each estimator's reading equals the estimator driven from Python on the loop's
  own record: the differentiators on the recorded encoder angles, the observer on the encoder
  angles and the recorded applied torque (the sensor role's ``u``: the torque of the period
  that just ended, zeros at k = 0) with the NumPy model's acceleration.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvsmc import Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm, simulate
from tvsmc.experiment_config import load_scenario
from tvsmc.hardware import FilteringDifferentiator, LevantDifferentiator, VelocityObserver
from tvsmc.hardware.differentiator import effective_gains, hd_run
from tvsmc.hardware.filtering_differentiator import fd_run, filtering_gains
from tvsmc.hardware.observer import N_COEF, hgo_coefficients, hgo_step

Q0 = np.array([-math.pi / 2, 0.0])
BASE = """name = "x"
[simulation]
T = 0.05
q0 = [-1.5707963267948966, 0.0]
[metrics]
T = 0.05
[controller]
model_payload = 0.25
[[cases]]
label = "a"
"""


def test_toml_selects_the_estimators():
    sc = load_scenario(BASE + 'hardware = { sensor = { type = "differentiator", order = 3, L = [1e4, 2e4] } }\n')
    s = sc.cases[0].experiment.hardware.sensor
    assert isinstance(s, LevantDifferentiator) and s.order == 3 and s.L.tolist() == [1e4, 2e4]
    sc = load_scenario(BASE + 'hardware = { sensor = { type = "filtering_differentiator", filtering_order = 2 } }\n')
    s = sc.cases[0].experiment.hardware.sensor
    assert isinstance(s, FilteringDifferentiator) and (s.order, s.filtering_order) == (2, 2)
    sc = load_scenario(BASE + 'hardware = { sensor = { type = "observer", eps = 0.01, counts_per_rev = 4096 } }\n')
    s = sc.cases[0].experiment.hardware.sensor
    assert isinstance(s, VelocityObserver) and float(s.eps) == 0.01 and s.counts_per_rev == 4096
    assert s.model.payload == 0.25                 # the controller's model, not the true plant


def _run(sensor, T=0.05, Ts=1e-3):
    arm = TwoLinkArm(payload=0.2)
    ctl = SlidingModeController(arm, "time_varying", K=[0.1, 0.02], D=[0.1, 0.02], P={"m_p": 0.1})
    res = simulate(Experiment(arm, ctl, StepReference(tuple(Q0 + 1.0)), Hardware.ideal(2, sensor=sensor),
                              SimulationConfig(T=T, Ts=Ts, q0=Q0)))
    assert res.ok
    return res


@pytest.mark.parametrize("kind", ["levant", "filtering"])
def test_differentiator_in_the_loop_is_the_differentiator_on_the_recorded_angles(kind):
    L = np.array([3e4, 3e4])
    Ts = 1e-3
    if kind == "levant":
        res = _run(LevantDifferentiator(order=2, L=L), Ts=Ts)
    else:
        res = _run(FilteringDifferentiator(order=2, filtering_order=1, L=L), Ts=Ts)
    delta = 2 * math.pi / 8192
    assert np.all(np.abs(res.q_meas - res.q) <= delta / 2 * (1 + 1e-9))
    for i in range(2):
        y = res.q_meas[:, i]
        if kind == "levant":
            out = np.empty((y.size, 3))
            x0 = np.array([y[0], 0.0, 0.0])
            hd_run(y, Ts, effective_gains(2, L[i:i + 1])[0], x0, out)
            ref = out[:, 1]
        else:
            out = np.empty((y.size, 4))
            x0 = np.array([0.0, y[0], 0.0, 0.0])
            fd_run(y, 1, Ts, filtering_gains(2, 1, L[i:i + 1])[0], x0, out)
            ref = out[:, 2]
        np.testing.assert_allclose(res.qd_meas[:, i], ref, rtol=1e-12, atol=1e-12)
    assert np.abs(res.qd_meas).max() > 0.5          # the motion was covered


def test_observer_in_the_loop_gets_the_applied_torque():
    Ts, eps = 1e-3, 0.01
    res = _run(VelocityObserver(TwoLinkArm(payload=0.2), eps=eps), Ts=Ts)
    model = TwoLinkArm(payload=0.2)
    y = res.q_meas
    coef = np.empty(N_COEF)
    hgo_coefficients(eps, Ts, coef)
    q_hat, qd_hat = y[0].copy(), np.zeros(2)
    ref = [qd_hat.copy()]
    for k in range(1, res.t.size):
        phi = model.accel(q_hat, qd_hat, res.u[k - 1])        # the torque applied over period k - 1
        for i in range(2):
            q_hat[i], qd_hat[i] = hgo_step(coef, q_hat[i], qd_hat[i], y[k - 1, i], y[k, i], phi[i])
        ref.append(qd_hat.copy())
    np.testing.assert_allclose(res.qd_meas, np.array(ref), rtol=1e-9, atol=1e-10)
    assert np.abs(np.diff(res.u, axis=0)).max() > 1e-3     # u changes from period to period: its timing matters


def test_bad_estimator_settings_name_the_field():
    with pytest.raises(ValueError, match=r"LevantDifferentiator: order = 6 is invalid"):
        LevantDifferentiator(order=6)
    with pytest.raises(ValueError, match=r"LevantDifferentiator: L = \[ 1., -1.\] is invalid: must be > 0"):
        LevantDifferentiator(L=[1.0, -1.0])
    with pytest.raises(ValueError, match="LevantDifferentiator: counts_per_rev = 0 is invalid"):
        LevantDifferentiator(counts_per_rev=0)
    with pytest.raises(ValueError, match="FilteringDifferentiator: filtering_order = 0 is invalid"):
        FilteringDifferentiator(filtering_order=0)
    with pytest.raises(ValueError, match="VelocityObserver: model = None is invalid"):
        VelocityObserver(None)
    with pytest.raises(ValueError, match=r"L has shape \(3,\), expected a scalar or \(2,\)"):
        Hardware.ideal(sensor=LevantDifferentiator(L=[1.0, 2.0, 3.0])).compiled(2)
