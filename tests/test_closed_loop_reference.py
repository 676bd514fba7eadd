"""The compiled closed loop against an independent plain-NumPy closed loop, feature by feature.

Reference route: tests/reference_loop.py, written from paper.md (plant, law (2), (3), (6),
forcing (7), (10), (14)) and from the documented hardware models (module notes of
tvsmc.hardware), one encoder edge at a time, importing no compiled code. Each test picks
settings that make one feature matter (checked through the reference's branch counters) and
compares every recorded field over a short horizon, through the public API only.

Tolerances: the two loops evaluate the same equations in a different order (2 x 2 solve,
regressor grouping, alpha of (14) in the paper's form against the cancellation-free one), so
they agree to round-off (measured over these runs: at most 2.2e-16 rad in q, 1.3e-14 rad/s in
qd_meas, 7e-14 in sigma, 2e-13 N m in u_cmd, the last from alpha of (14) with tf = 0.03 s). The tolerances, 1e-12 rad for angles and 1e-10 for
rates, s, sigma, f and torques, leave room for that and nothing else: any change of a model
(an encoder count, a clock tick of 1e-7 s in an edge time, a DAC code, a friction term, an
integration rule) moves the trajectories by many orders more. Quantised quantities (encoder
angles, DAC torques) agree exactly, barring a value within round-off of a quantisation edge,
which these runs do not have.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tvsmc import (CircleReference, Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference,
                   TwoLinkArm, simulate)

from reference_loop import reference_run

PLANT = TwoLinkArm(payload=0.3)          # true payload 0.3 kg, the controller's model 0.2 kg
MODEL = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
STEP = StepReference(Q0 + np.array([1.0, 1.0]))       # the paper's step
TS = 1e-4                                # a round period so that T / Ts is an integer
MOVING = np.array([-2.0, 1.5])           # an initial rate against the step: the joints reverse

TOL = dict(q=1e-12, q_meas=1e-12, e=1e-12, qd=1e-10, qd_meas=1e-10, u_cmd=1e-10, u=1e-10, s=1e-10, sigma=1e-10,
           f=1e-10)


def tvsmc(**kw):
    kw.setdefault("tf", 0.8)
    kw.setdefault("tn", 0.4)
    return SlidingModeController(MODEL, kw.pop("forcing", "time_varying"), **kw)


def config(T=0.05, **kw):
    return SimulationConfig(T=T, Ts=kw.pop("Ts", TS), **kw)


def bare(**kw):
    """Exact measurements, no limits, no DAC, no friction; ``kw`` switches single features on."""
    base = dict(counts_per_rev=None, velocity="ideal", dac_bits=None, torque_limit=None, coulomb=np.zeros(2),
                viscous=np.zeros(2))
    base.update(kw)
    return Hardware.paper(**base)


def compare(controller, hardware, cfg, reference=STEP, external_torque=None, label="reference"):
    """Run both loops and check every recorded field; returns (compiled result, reference result)."""
    res = simulate(Experiment(PLANT, controller, reference, hardware, cfg, external_torque, label))
    ref = reference_run(PLANT, controller, reference, hardware, cfg, external_torque)
    assert res.status == ref.status, (res.status, res.message, ref.status, ref.failed_step)
    if ref.status != "ok":
        assert f"at step {ref.failed_step} (" in res.message, (res.message, ref.failed_step)
    assert res.t.shape == ref.t.shape, (res.t.shape, ref.t.shape)
    np.testing.assert_allclose(res.t, ref.t, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(res.q_d, ref.q_d)
    for name, tol in TOL.items():
        a, b = getattr(res, name), getattr(ref, name)
        assert a.shape == b.shape, name
        err = float(np.max(np.abs(a - b))) if a.size else 0.0
        assert err <= tol, f"{name}: max |compiled - reference| = {err:.3g} > {tol:g}"
    return res, ref


def differs(a, b, at_least):
    """The two runs' trajectories differ by more than ``at_least`` rad (the feature matters)."""
    n = min(a.q.shape[0], b.q.shape[0])
    return float(np.max(np.abs(a.q[:n] - b.q[:n]))) > at_least


# ----------------------------------------------------------------------------- baseline
def test_paper_hardware_at_the_paper_period():
    """The default Hardware (8192 counts, tachometer at 10 MHz, 12-bit DAC, limits, friction)."""
    compare(tvsmc(), Hardware.paper(), SimulationConfig(T=0.03))


def test_exact_hardware_moving_start():
    compare(tvsmc(), bare(), config(qd0=MOVING))


# ----------------------------------------------------------------------------- encoder
def test_encoder_quantisation():
    hw = bare(counts_per_rev=1024)
    res, ref = compare(tvsmc(), hw, config(qd0=MOVING))
    delta = 2 * math.pi / 1024
    err = np.abs(res.q_meas - res.q)
    assert err.max() <= delta / 2 + 1e-12 and err.max() > 0.4 * delta        # quantisation is visible
    assert differs(res, reference_run(PLANT, tvsmc(), STEP, bare(), config(qd0=MOVING)), 1e-6)


# ----------------------------------------------------------------------------- tachometer
def test_tachometer_coarse_clock():
    """A 100 kHz timer: every edge time is floored to 10 us, the reading moves by whole ticks."""
    hw = Hardware.paper(tach_clock_hz=1e5)
    res, ref = compare(tvsmc(), hw, config(qd0=MOVING))
    assert ref.stats["clock_rounded"] > 50
    exact = reference_run(PLANT, tvsmc(), STEP, replace(hw, sensor=replace(hw.sensor, tach_clock_hz=0.0)), config(qd0=MOVING))
    assert np.max(np.abs(exact.qd_meas - res.qd_meas)) > 1e-3


def test_tachometer_exact_clock():
    compare(tvsmc(), Hardware.paper(tach_clock_hz=0.0), config(qd0=MOVING))


def test_tachometer_reversal_and_since_edge_bound():
    res, ref = compare(tvsmc(), Hardware.paper(), config(qd0=MOVING))
    assert ref.stats["reversals"] >= 2 and ref.stats["since_bound"] > 20
    # after a reversal the reading is 0 until the next edge in the new direction
    assert np.any((res.qd_meas == 0.0) & (np.abs(res.qd) > 0.05))


def test_tachometer_timeout():
    res, ref = compare(tvsmc(), Hardware.paper(tach_timeout=3e-4), config(qd0=np.array([-0.3, 0.2])))
    assert ref.stats["timeouts"] > 50


def test_tachometer_many_edges_per_substep():
    """2^18 counts per revolution: several edges per sub-step, the last two give the interval."""
    res, ref = compare(tvsmc(), Hardware.paper(counts_per_rev=2 ** 18, tach_clock_hz=1e6), config(qd0=MOVING, substeps=3))
    assert ref.stats["multi_edge_substeps"] > 100


def test_differenced_velocity():
    res, ref = compare(tvsmc(), Hardware.paper(velocity="difference", counts_per_rev=4096), config(qd0=MOVING))
    assert np.all(res.qd_meas[0] == 0.0) and np.any(res.qd_meas[1:] != 0.0)


def test_ideal_velocity_with_encoder():
    res, _ = compare(tvsmc(), Hardware.paper(velocity="ideal"), config(qd0=MOVING))
    np.testing.assert_array_equal(res.qd_meas, res.qd)


# ----------------------------------------------------------------------------- actuator
def test_dac_codes_and_saturation():
    """A 4-bit DAC over +-(0.5, 0.05) N m, codes -8..7; conventional SMC (a reaching phase) drives
    joint 1 into +limit (no code: the top code 7 is the last) and joint 2 into -limit (code -8)."""
    hw = Hardware.paper(dac_bits=4, torque_limit=np.array([0.5, 0.05]))
    res, ref = compare(tvsmc(forcing="none"), hw, config(), reference=StepReference(Q0 + np.array([1.0, -1.0])))
    codes = res.u / (hw.torque_limit / 8)
    np.testing.assert_allclose(codes, np.round(codes), rtol=0, atol=1e-9)
    assert ref.stats["top_code"] > 100 and ref.stats["bottom_code"] > 100
    assert np.round(codes[:, 0]).max() == 7 and np.round(codes[:, 1]).min() == -8


def test_torque_limits_without_dac():
    hw = bare(torque_limit=np.array([0.5, 0.1]))
    res, ref = compare(tvsmc(), hw, config(qd0=MOVING), reference=StepReference(Q0 + np.array([1.0, -1.0])))
    assert ref.stats["clipped"] > 100
    assert np.abs(res.u[:, 0]).max() == 0.5 and np.abs(res.u[:, 1]).max() == 0.1


@pytest.mark.parametrize("periods", [1, 2, 3])
def test_computation_delay(periods):
    """The command computed at t_k is applied from t_{k+d}; 0 N m until the first arrives."""
    res, _ = compare(tvsmc(), Hardware.paper(delay_periods=periods), config(qd0=MOVING))
    assert np.all(res.u[:periods] == 0.0) and np.all(res.u[periods] != 0.0)
    assert differs(res, reference_run(PLANT, tvsmc(), STEP, Hardware.paper(), config(qd0=MOVING)), 1e-9)


# ----------------------------------------------------------------------------- disturbances
def test_coulomb_and_viscous_friction():
    """Large friction with a wide smoothing velocity, so tanh(qd / v_s) is not just sgn."""
    hw = bare(coulomb=np.array([0.3, 0.1]), viscous=np.array([0.3, 0.05]), friction_velocity=0.5)
    res, _ = compare(tvsmc(), hw, config(qd0=MOVING))
    assert differs(res, reference_run(PLANT, tvsmc(), STEP, bare(), config(qd0=MOVING)), 1e-5)


def test_viscous_friction_alone():
    hw = bare(viscous=np.array([0.5, 0.1]))
    res, _ = compare(tvsmc(), hw, config(qd0=MOVING))
    assert differs(res, reference_run(PLANT, tvsmc(), STEP, bare(), config(qd0=MOVING)), 1e-5)


def _ext(t):
    return np.stack([0.3 * np.sin(2 * np.pi * 40 * t), -0.1 * np.cos(2 * np.pi * 25 * t)], -1)


def test_external_torque_held_over_each_period():
    res, _ = compare(tvsmc(), Hardware.paper(), config(), external_torque=_ext)
    assert differs(res, reference_run(PLANT, tvsmc(), STEP, Hardware.paper(), config()), 1e-5)


def test_external_torque_with_substeps():
    compare(tvsmc(), bare(), config(substeps=4, Ts=4e-4, T=0.08), external_torque=_ext)


# ----------------------------------------------------------------------------- integration
def test_substeps_with_tachometer():
    compare(tvsmc(), Hardware.paper(), config(qd0=MOVING, substeps=3))


def test_substeps_long_period():
    """A 1 ms period in 5 sub-steps: the sub-step size and the RK4 weights matter at 1e-12."""
    res, _ = compare(tvsmc(), bare(), config(qd0=MOVING, substeps=5, Ts=1e-3, T=0.1))
    coarse = reference_run(PLANT, tvsmc(), STEP, bare(), config(qd0=MOVING, substeps=1, Ts=1e-3, T=0.1))
    assert differs(res, coarse, 1e-11)


# ----------------------------------------------------------------------------- control law
def test_sign_switching():
    compare(tvsmc(switching="sign"), Hardware.paper(), config(qd0=MOVING))


def test_phi_zero_on_one_joint():
    """phi = 0 means sgn(sigma) on that joint only; the other keeps its boundary layer."""
    compare(tvsmc(forcing="exponential", phi=np.array([0.0, 1.0])), Hardware.paper(), config(qd0=MOVING))


def test_thin_boundary_layer_and_gamma():
    """A thin layer (phi = 0.01) and a wide bound P: sat(sigma / phi) and Gamma both matter."""
    compare(tvsmc(phi=0.01, P={"m_p": 0.3, "mr1": 0.05}), Hardware.paper(), config(qd0=MOVING))


def test_integral_of_s_conventional_smc():
    """f = 0: s starts at c e0 (a reaching phase), so the integral of s is large at once."""
    res, _ = compare(tvsmc(forcing="none"), bare(), config(qd0=MOVING))
    assert np.abs(res.sigma - res.s).max() > 1e-2


@pytest.mark.parametrize("forcing,tf,tn", [("exponential", 0.8, 0.4), ("time_varying", 0.04, 0.015),
                                           ("time_varying", 0.03, 0.02)])
def test_forcing_functions_over_their_pieces(forcing, tf, tn):
    """Short tf and tn put both pieces of (10) and the zero after tf inside the run."""
    res, _ = compare(tvsmc(forcing=forcing, tf=tf, tn=tn), Hardware.paper(), config(T=0.06, qd0=MOVING))
    if forcing == "time_varying":
        assert np.all(res.f[res.t > tf] == 0.0) and np.any(res.f[res.t <= tf] != 0.0)


def test_moving_reference():
    """A circle from t = 0: qd_d and qdd_d are non-zero, and so is the start's de0."""
    circle = CircleReference(PLANT.l1, PLANT.l2, t_blend=0.0)
    q_start = circle.evaluate(0.0)[0]
    compare(tvsmc(), Hardware.paper(), config(q0=q_start + np.array([0.05, -0.05]), qd0=np.array([0.5, -0.5])),
            reference=circle)


# ----------------------------------------------------------------------------- record and stops
def test_decimation():
    res, ref = compare(tvsmc(), Hardware.paper(), config(qd0=MOVING, record_every=7, substeps=2))
    assert res.t.size == 72                                  # ceil(501 / 7)
    np.testing.assert_allclose(res.t[1] - res.t[0], 7 * TS, rtol=1e-12)


def test_state_bound_on_angle():
    """|q1| passes 1.575 rad first (the arm starts at -pi/2 moving down)."""
    res, ref = compare(tvsmc(), Hardware.paper(), config(qd0=np.array([-1.0, 0.0]), state_bound=1.575, substeps=2))
    assert ref.status == "state bound exceeded" and 10 < ref.failed_step < 450


def test_state_bound_on_rate():
    """|qd| passes the bound while every |q| stays well below it."""
    ctl = tvsmc(forcing="none")
    res, ref = compare(ctl, bare(), config(q0=np.array([0.1, 0.1]), state_bound=2.0),
                       reference=StepReference([1.0, 1.0]))
    assert ref.status == "state bound exceeded" and 10 < ref.failed_step < 450
    assert np.abs(ref.q).max() < 1.5


# ---------------------------------------------------------------- issue 15: estimators, implicit switch
def _paper_with(sensor):
    return Hardware.paper(sensor=sensor)


@pytest.mark.parametrize("order", [2, 3])
def test_levant_differentiator_sensor(order):
    from tvsmc.hardware import LevantDifferentiator

    res, ref = compare(tvsmc(), _paper_with(LevantDifferentiator(order=order, L=[5e4, 8e4])), config(T=0.03))
    assert np.abs(res.qd_meas).max() > 0.5


def test_filtering_differentiator_sensor():
    from tvsmc.hardware import FilteringDifferentiator

    compare(tvsmc(), _paper_with(FilteringDifferentiator(order=2, filtering_order=2, L=5e4)), config(T=0.03))


@pytest.mark.parametrize("delay", [0, 1])
def test_observer_sensor(delay):
    from tvsmc.hardware import VelocityObserver
    from tvsmc.hardware.delay import PeriodDelay

    hw = Hardware.paper(sensor=VelocityObserver(MODEL, eps=[0.004, 0.006]), delay=PeriodDelay(delay))
    res, _ = compare(tvsmc(), hw, config(T=0.03))
    assert np.abs(res.qd_meas).max() > 0.5


@pytest.mark.parametrize("forcing", ["time_varying", "exponential", "none"])
def test_implicit_switch(forcing):
    res, _ = compare(tvsmc(forcing=forcing, discretisation="implicit", D=[0.1, 0.02], P={"m_p": 0.1}),
                     bare(counts_per_rev=8192, velocity="tachometer"), config(T=0.03))
