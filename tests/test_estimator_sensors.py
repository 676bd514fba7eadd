"""The velocity estimators as sensors fed by the quantised encoder angle (their compiled measure).

Driven here by a compiled harness that calls each sensor's ``make_data`` and ``measure`` once
per period with the true angle of a known motion (closed forms) or of the arm's motion
(solve_ivp of the NumPy TwoLinkArm), and the torque applied over the period that just ended.

* differentiators: with the 8192-count encoder at the paper's 12.2 kHz the velocity error
  after the transient is far below the differenced encoder's (delta / Ts = 9.4 rad/s quantum);
  its growth with the encoder step delta (quantisation error <= delta / 2 = eps) follows the
  eps^(2/3) order of the second-order differentiator's velocity (fitted slope 2/3 +- 0.15: the
  quantisation error is a deterministic sawtooth, not the worst-case noise of the bound);
* observer: the sensor's estimate equals the observer driven from Python with the NumPy
  model (the wiring: phi at t_(k-1) from the applied torque, the samples y_(k-1) and y_k).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tvsmc import TwoLinkArm
from tvsmc.hardware.differentiator import LevantSensorModel, effective_gains, levant_make_data, levant_measure
from tvsmc.hardware.filtering_differentiator import (FilteringSensorModel, filtering_gains, filtering_make_data,
                                                     filtering_measure)
from tvsmc.hardware.observer import N_COEF, ObserverSensorModel, hgo_coefficients, hgo_step, observer_make_data, \
    observer_measure

TS = 8.192e-5


def _driver(make, measure):
    make_j, measure_j = numba.njit(make), numba.njit(measure)

    @numba.njit
    def drive(model, qs, qds, us, Ts):
        data = make_j(model, qs[0])
        n = qs.shape[1]
        out = np.empty_like(qs)
        outq = np.empty_like(qs)
        qm = np.empty(n)
        qdm = np.empty(n)
        for k in range(qs.shape[0]):
            measure_j(model, data, k, k * Ts, Ts, qs[k], qds[k], us[k], qm, qdm)
            out[k] = qdm
            outq[k] = qm
        return outq, out

    return drive


def _motion(T=3.0, Ts=TS):
    t = np.arange(0.0, T, Ts)
    q = np.stack([-np.pi / 2 + 0.5 * np.sin(2 * t) + 0.3 * np.sin(5 * t), 0.4 * np.cos(3 * t) - 0.4], 1)
    qd = np.stack([np.cos(2 * t) + 1.5 * np.cos(5 * t), -1.2 * np.sin(3 * t)], 1)
    jerk_bound = np.array([0.5 * 8 + 0.3 * 125, 0.4 * 27])
    return t, q, qd, 4.0 * jerk_bound


@pytest.mark.parametrize("kind", ["levant", "filtering"])
def test_differentiator_sensors_on_the_encoder(kind):
    t, q, qd, L = _motion()
    late = t > 1.0
    if kind == "levant":
        drive = _driver(levant_make_data, levant_measure)
        model = lambda delta: LevantSensorModel(delta, effective_gains(2, L))
    else:
        drive = _driver(filtering_make_data, filtering_measure)
        model = lambda delta: FilteringSensorModel(delta, 1, filtering_gains(2, 1, L))
    zeros = np.zeros_like(q)
    cprs = np.array([2 ** 11, 2 ** 13, 2 ** 15, 2 ** 17])
    errs = []
    for cpr in cprs:
        delta = 2 * math.pi / cpr
        qm, est = drive(model(delta), q, qd, zeros, TS)
        # the angle reported is the encoder's: zeroed at q(0), within delta / 2
        assert np.all(np.abs(qm - q) <= delta / 2 * (1 + 1e-9))
        errs.append(np.abs(est - qd)[late].max())
        if cpr == 2 ** 13:
            assert errs[-1] < 0.01 * delta / TS          # 100x better than the differenced encoder's quantum
    slope = np.polyfit(np.log(2 * math.pi / cprs), np.log(errs), 1)[0]
    assert slope == pytest.approx(2 / 3, abs=0.15)


def test_observer_sensor_matches_the_observer_driven_from_python():
    arm = TwoLinkArm(payload=0.2)
    Ts, eps, T = 1e-3, 0.01, 0.5
    t = np.arange(0.0, T, Ts)
    us = np.stack([0.3 * np.sin(2 * t), 0.05 * np.cos(3 * t)], 1)       # torque held over [t_k, t_k+1)
    x = np.r_[-np.pi / 2, 0.0, 0.0, 0.0]
    qs = [x[:2]]
    qds = [x[2:]]
    for k in range(t.size - 1):
        x = solve_ivp(lambda _, s: np.r_[s[2:], arm.accel(s[:2], s[2:], us[k])], (0, Ts), x, rtol=1e-11,
                      atol=1e-12).y[:, -1]
        qs.append(x[:2])
        qds.append(x[2:])
    qs, qds = np.array(qs), np.array(qds)
    applied = np.vstack([np.zeros(2), us[:-1]])       # measure at k gets the torque of period k-1 (zeros at 0)
    delta = 2 * math.pi / 8192
    drive = _driver(observer_make_data, observer_measure)
    qm, est = drive(ObserverSensorModel(delta, np.full(2, eps), arm.compiled()), qs, qds, applied, Ts)
    # the Python route: NumPy model acceleration, the encoder's angle (zeroed at q(0), mid-cell)
    y = qs[0] + np.floor((qs - qs[0]) / delta + 0.5) * delta
    np.testing.assert_allclose(qm, y, atol=1e-15)
    coef = np.empty(N_COEF)
    hgo_coefficients(eps, Ts, coef)
    q_hat, qd_hat = y[0].copy(), np.zeros(2)
    ref = [qd_hat.copy()]
    for k in range(1, t.size):
        phi = arm.accel(q_hat, qd_hat, us[k - 1])
        for i in range(2):
            q_hat[i], qd_hat[i] = hgo_step(coef, q_hat[i], qd_hat[i], y[k - 1, i], y[k, i], phi[i])
        ref.append(qd_hat.copy())
    np.testing.assert_allclose(est, np.array(ref), rtol=1e-9, atol=1e-10)
    assert np.abs(est - qds)[t > 0.2].max() < 0.05                 # and it tracks the true rate
