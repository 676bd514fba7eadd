"""The closed loop: controller, hardware models, RK4 plant, results and batches.

Reference routes and values:
* ideal closed loop (model = plant, exact measurements, no friction, limits or DAC) against
  the closed-form ideal error of tvsmc.forcing (the sliding motion s = 0, eq. (2));
* the simulator's RK4 against scipy.integrate.solve_ivp (DOP853, rtol 1e-12) of
  TwoLinkArm.accel, error against sub-step size fitted on a log-log scale (order 4);
* energy of the unforced frictionless arm (TwoLinkArm.energy) conserved by RK4;
* SlidingModeController.step driven with the recorded measurements reproduces the
  simulator's recorded torque commands (one equation, two callers).
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import integrate

from tvsmc import (ExponentialForcing, Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference,
                   TimeVaryingForcing, TrajectoryReference, TwoLinkArm, simulate, simulate_batch)
from tvsmc.sim.integrators import rk4_integrate
from tvsmc.sim import Status
from tvsmc.sim.simulate import PAPER_TS, _SharedSamples

Q0 = np.array([-math.pi / 2, 0.0])
TARGET = Q0 + 1.0  # the paper's step: q_d1 = q1(0) + 1, q_d2 = 1


def step_experiment(forcing="time_varying", payload=0.2, model_payload=0.2, hardware=None, T=1.0, **ctl):
    ctl.setdefault("tf", 0.8)
    ctl.setdefault("tn", 0.4)
    return Experiment(TwoLinkArm(payload=payload), SlidingModeController.paper(TwoLinkArm(payload=model_payload), forcing, **ctl),
                      StepReference(TARGET), hardware if hardware is not None else Hardware.paper(), SimulationConfig(T=T),
                      label=f"{forcing} {payload}")


@pytest.mark.parametrize("forcing,cls", [("exponential", ExponentialForcing), ("time_varying", TimeVaryingForcing)])
def test_ideal_closed_loop_follows_closed_form(forcing, cls):
    res = simulate(step_experiment(forcing, hardware=Hardware.ideal()))
    assert res.ok
    e0 = Q0 - TARGET
    kw = dict(tf=0.8, tn=0.4) if forcing == "time_varying" else {}
    ideal = cls(c=np.full(2, 10.0), e0=e0, de0=np.zeros(2), **kw).error(res.t)
    err = np.max(np.abs(res.e - ideal))
    assert err < 1e-3
    # sigma is not exactly 0: the torque is held over each period (ZOH), so the motion leaves
    # the surface by about Ts * |e''| between samples, and the feedback pulls it back
    assert np.max(np.abs(res.sigma)) < 5e-3


@pytest.mark.parametrize("forcing", ["exponential", "time_varying"])
def test_no_reaching_phase_with_paper_hardware(forcing):
    res = simulate(step_experiment(forcing))
    assert res.ok
    assert np.all(res.sigma[0] == 0.0)
    assert np.max(np.abs(res.sigma)) < 0.5  # stays inside the boundary layer phi = 1


def test_conventional_smc_has_reaching_phase():
    res = simulate(step_experiment("none"))
    np.testing.assert_allclose(np.abs(res.sigma[0]), 10.0, rtol=1e-12)  # s(0) = c e0 = 10 * (-1)


def test_tvsmc_iae_robust_to_payload():
    """IAE with true payload 0.1 or 0.3 kg within 5 % of the matched case (0.2 kg, the model's)."""
    iaes = np.array([simulate(step_experiment(payload=p)).metrics()["iae"] for p in (0.1, 0.2, 0.3)])
    deviation = np.abs(iaes - iaes[1]) / iaes[1]
    assert np.all(deviation < 0.05), deviation


def test_controller_step_reproduces_simulator():
    ex = step_experiment("time_varying", T=0.05)
    res = simulate(ex)
    ctl = ex.controller
    ref = (TARGET, np.zeros(2), np.zeros(2))
    state = ctl.init(0.0, res.q_meas[0], res.qd_meas[0], ref)
    for k in range(res.t.size):
        u, state, diag = ctl.step(res.t[k], res.q_meas[k], res.qd_meas[k], ref, state)
        np.testing.assert_allclose(u, res.u_cmd[k], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(diag[1], res.sigma[k], rtol=1e-13, atol=1e-15)


def test_measurement_and_actuator_models():
    hw = Hardware.paper()
    res = simulate(step_experiment(hardware=hw))
    delta = 2 * math.pi / 8192
    assert np.max(np.abs(res.q_meas - res.q)) <= delta / 2 + 1e-12
    # q_meas on the encoder grid around q(0)
    counts = (res.q_meas - Q0) / delta
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    # DAC: applied torque on the 12-bit grid of each joint's range, within the limits
    lim = hw.torque_limit
    codes = res.u / (lim / 2048)
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)
    assert np.all(np.abs(res.u) <= lim)
    assert np.max(np.abs(res.u - np.clip(res.u_cmd, -lim, lim)) / (lim / 2048)) <= 0.5 + 1e-9
    # tachometer: within 5 % of the true rate when moving fast (> 1 rad/s)
    fast = np.abs(res.qd) > 1.0
    rel = np.abs(res.qd_meas[fast] - res.qd[fast]) / np.abs(res.qd[fast])
    assert fast.sum() > 1000 and np.median(rel) < 0.01 and np.max(rel) < 0.05


def test_velocity_modes_and_limits_are_used():
    ideal_v = simulate(step_experiment(hardware=Hardware.paper(velocity="ideal")))
    np.testing.assert_array_equal(ideal_v.qd_meas, ideal_v.qd)
    diff = simulate(step_experiment(hardware=Hardware.paper(velocity="difference")))
    delta = 2 * math.pi / 8192
    steps = diff.qd_meas * diff.config["simulation"].Ts / delta
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    tight = simulate(step_experiment("exponential", hardware=Hardware.paper(torque_limit=np.array([1.0, 0.3]))))
    assert np.max(np.abs(tight.u[:, 0])) <= 1.0 and np.max(np.abs(tight.u[:, 1])) <= 0.3
    assert np.max(np.abs(tight.u_cmd[:, 0])) > 1.0


def _ref_solution(arm, q0, qd0, u, T):
    def rhs(t, x):
        return np.concatenate([x[2:], arm.accel(x[:2], x[2:], u)])

    sol = integrate.solve_ivp(rhs, (0, T), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-13, atol=1e-14)
    return sol.y[:, -1]


def test_rk4_convergence_order():
    arm = TwoLinkArm(payload=0.2)
    friction = Hardware.ideal().compiled(2)[3]
    q0, qd0, u = np.array([-1.2, 0.4]), np.array([1.0, -2.0]), np.array([0.3, -0.05])
    T = 0.2
    ref = _ref_solution(arm, q0, qd0, u, T)
    hs, errs = [], []
    for steps in (25, 50, 100, 200):
        q, qd = rk4_integrate(arm.compiled(), friction, q0, qd0, u, T / steps, steps)
        hs.append(T / steps)
        errs.append(np.max(np.abs(np.concatenate([q, qd]) - ref)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 3.8 < slope < 4.2, (slope, errs)


def test_rk4_conserves_energy_of_unforced_arm():
    arm = TwoLinkArm(payload=0.3)
    friction = Hardware.ideal().compiled(2)[3]
    q0, qd0 = np.array([0.3, 1.0]), np.array([0.0, 0.0])
    E0 = arm.energy(q0, qd0)
    Ts = 0.08192e-3
    q, qd = rk4_integrate(arm.compiled(), friction, q0, qd0, np.zeros(2), Ts, 12207)
    assert abs(arm.energy(q, qd) - E0) <= 1e-9 * abs(E0)


def test_batch_equals_looped_and_keeps_failures_apart():
    exs = [step_experiment(f, payload=p, T=0.3) for f in ("exponential", "time_varying") for p in (0.1, 0.3)]
    bad = step_experiment("time_varying", T=0.3, K=1e5, hardware=Hardware.ideal())
    batch = simulate_batch([*exs[:2], bad, *exs[2:]], workers=2, T=0.3)
    assert [b.label for b in batch] == [exs[0].label, exs[1].label, bad.label, exs[2].label, exs[3].label]
    assert not batch[2].ok and batch[2].metrics is None and "step" in batch[2].message
    good = [batch[0], batch[1], batch[3], batch[4]]
    for ex, b in zip(exs, good):
        assert b.ok
        ref = simulate(ex).metrics(T=0.3)
        for k in ref:
            np.testing.assert_array_equal(b.metrics[k], ref[k])
    traj = simulate_batch(exs[:1], workers=1, keep="trajectories", record_every=10, T=0.3)[0]
    full = simulate(exs[0])
    np.testing.assert_array_equal(traj.result.q, full.q[::10])
    for k, v in traj.metrics.items():
        np.testing.assert_array_equal(v, full.metrics(T=0.3)[k])


def _wave(amp):
    """A time-varying reference (its samples depend on the period), from plain callables."""
    w = 7.0
    return TrajectoryReference(lambda t: TARGET + amp * np.sin(w * t)[..., None],
                               lambda t: amp * w * np.cos(w * t)[..., None] * np.ones(2),
                               lambda t: -amp * w * w * np.sin(w * t)[..., None] * np.ones(2), n=2)


class _UnhashableStep(StepReference):
    __slots__ = ()
    __hash__ = None


@pytest.mark.parametrize("workers", [1, 2])
def test_batch_members_read_their_own_reference_samples(workers):
    """A batch reuses the samples of an equal reference (same reference, Ts and periods) and only then.

    Each member's trajectory and desired trajectory must equal its own simulate(): a member whose
    reference, period or period count differs from a kept one gets its own samples, and an
    unhashable reference is sampled afresh.
    """
    a, b = _wave(0.3), _wave(-0.2)
    ts2 = 1.003 * PAPER_TS
    cfg1, cfg2 = SimulationConfig(T=0.03), SimulationConfig(T=0.03 * 1.003, Ts=ts2)
    assert cfg1.n_periods == cfg2.n_periods   # a key without Ts would mix these two
    ctl = SlidingModeController.paper(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4)
    arm = TwoLinkArm(payload=0.2)

    def ex(ref, cfg, label):
        return Experiment(arm, ctl, ref, Hardware.paper(), cfg, label=label)

    exs = [ex(a, cfg1, "a"), ex(b, cfg1, "b"), ex(a, cfg2, "a at Ts2"), ex(a, SimulationConfig(T=0.02), "a shorter"),
           ex(_UnhashableStep(tuple(TARGET)), cfg1, "unhashable"), ex(StepReference(tuple(TARGET)), cfg1, "step"),
           ex(a, cfg1, "a again")]
    batch = simulate_batch(exs, workers=workers, keep="trajectories", record_every=1, T=0.02)
    for e, m in zip(exs, batch):
        assert m.ok, (m.label, m.message)
        full = simulate(e)
        np.testing.assert_array_equal(m.result.q_d, full.q_d, err_msg=m.label)
        np.testing.assert_array_equal(m.result.q, full.q, err_msg=m.label)


class _ReadOnlyStep(StepReference):
    """A reference whose samples are read-only arrays (as a cached or memory-mapped table's)."""
    __slots__ = ()

    def evaluate(self, t):
        out = StepReference.evaluate(self, t)
        for a in out:
            a.setflags(write=False)
        return out


def test_read_only_samples_run_the_compiled_loop_there_is():
    """A reference or external torque given as read-only arrays runs the loop compiled for writable ones.

    numba types a read-only array apart, so passing them on would compile the whole loop again
    (seconds) for the same numbers; the run must also be the same, bit for bit.
    """
    from tvsmc.sim.kernel import COMPILED

    def ext(t):
        a = np.outer(np.sin(40.0 * t), [0.01, -0.02])
        a.setflags(write=False)
        return a

    plain = dataclasses.replace(step_experiment(T=0.02), external_torque=lambda t: np.array(ext(t)))
    ref = simulate(plain)
    count = [len(f.overloads) for f in COMPILED.values()]
    ro = dataclasses.replace(plain, reference=_ReadOnlyStep(tuple(TARGET)), external_torque=ext)
    got = simulate(ro)
    assert [len(f.overloads) for f in COMPILED.values()] == count
    np.testing.assert_array_equal(got.q, ref.q)
    np.testing.assert_array_equal(got.u, ref.u)


def test_batch_keeps_a_bounded_number_of_reference_samples():
    """Memory stays flat: however many distinct references a batch runs, it keeps at most `size`."""
    shared = _SharedSamples(size=2)
    arm, ctl = TwoLinkArm(), SlidingModeController.paper(TwoLinkArm(), "time_varying", tf=0.8, tn=0.4)
    cfg = SimulationConfig(T=0.01)
    for k in range(5):
        ex = Experiment(arm, ctl, StepReference(tuple(TARGET + 0.1 * k)), config=cfg)
        q_d, _, _ = shared.get(ex, lambda: np.arange(cfg.n_periods) * cfg.Ts)
        np.testing.assert_array_equal(q_d, np.broadcast_to(TARGET + 0.1 * k, (cfg.n_periods, 2)))
        assert len(shared._kept) == min(k + 1, 2)


def test_divergence_stops_with_status_not_nan():
    res = simulate(step_experiment("time_varying", K=1e5, hardware=Hardware.ideal()))
    assert not res.ok
    assert res.status == Status.STATE_BOUND
    assert "state bound exceeded at step" in res.message and "t = " in res.message
    for arr in (res.q, res.qd, res.u, res.sigma):
        assert np.all(np.isfinite(arr))
    assert res.t.size < 12209


@pytest.mark.parametrize("make,needle", [
    (lambda: SimulationConfig(Ts=0.0), r"^SimulationConfig: Ts = 0\.0 "),
    (lambda: SimulationConfig(Ts=-1e-4), r"^SimulationConfig: Ts = -0\.0001 "),
    (lambda: SimulationConfig(substeps=0), r"^SimulationConfig: substeps = 0 "),
    (lambda: SimulationConfig(T=float("nan")), r"^SimulationConfig: T = nan "),
    (lambda: TwoLinkArm(m1=-0.1), r"^TwoLinkArm\.m1 = -0\.1 "),
    (lambda: TwoLinkArm(payload=-0.1), r"^TwoLinkArm\.payload = -0\.1 "),
    (lambda: Hardware.paper(torque_limit=np.array([0.0, 1.0])), r"^Hardware.paper: torque_limit = "),
    (lambda: Hardware.paper(torque_limit=np.array([-1.0, 1.0])), r"^Hardware.paper: torque_limit = "),
    (lambda: Hardware.paper(velocity="magic"), r"^Hardware.paper: velocity = .magic. "),
    (lambda: SlidingModeController(TwoLinkArm(), K=np.array([np.inf, 1.0])), r"^SlidingModeController: K = "),
    (lambda: SlidingModeController(TwoLinkArm(), c=np.nan), r"^SlidingModeController: c = nan "),
    (lambda: SlidingModeController(TwoLinkArm(), c=-1.0), r"^SlidingModeController: c = "),
    (lambda: SlidingModeController(TwoLinkArm(), tf=0.8, tn=0.9), r"^SlidingModeController: tn = "),
    (lambda: SlidingModeController(TwoLinkArm(), forcing="fast"), r"^SlidingModeController: forcing = 'fast' "),
    (lambda: SlidingModeController(TwoLinkArm(), P={"mass": 1.0}), r"^SlidingModeController: P names "),
    (lambda: SlidingModeController(TwoLinkArm(), phi=-1.0), r"^SlidingModeController: phi = "),
])
def test_bad_input_names_field(make, needle):
    with pytest.raises(ValueError, match=needle):
        make()


def test_non_finite_state_and_mismatch_rejected():
    with pytest.raises(ValueError, match="q0"):
        SimulationConfig(q0=np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="joints"):
        Experiment(TwoLinkArm(), SlidingModeController(TwoLinkArm()), StepReference([0.0, 1.0, 2.0]))
    ctl = SlidingModeController(TwoLinkArm())
    with pytest.raises(ValueError, match="q_meas"):
        ctl.init(0.0, np.array([np.nan, 0.0]), np.zeros(2), (np.zeros(2), np.zeros(2), np.zeros(2)))


@given(st.lists(st.floats(-3, 3), min_size=2, max_size=2), st.lists(st.floats(-3, 3), min_size=2, max_size=2),
       st.lists(st.floats(-5, 5), min_size=2, max_size=2), st.sampled_from(["exponential", "time_varying"]),
       st.floats(0.1, 2.0), st.floats(0.05, 0.95))
def test_sigma_starts_at_zero_for_any_start(q, qd_target, qd, forcing, tf, r):
    ctl = SlidingModeController(TwoLinkArm(), forcing, tf=tf, tn=r * tf)
    ref = (np.array(qd_target), np.array([0.5, -0.2]), np.array([1.0, 2.0]))
    state = ctl.init(0.0, np.array(q), np.array(qd), ref)
    u, state, diag = ctl.step(0.0, np.array(q), np.array(qd), ref, state)
    assert np.all(np.abs(diag[1]) <= 1e-12 * (1 + np.abs(np.array(qd)) + 10 * np.abs(np.array(q) - ref[0])))
    assert np.all(np.isfinite(u))


@pytest.mark.parametrize("forcing", ["exponential", "time_varying"])
def test_the_switch_is_zero_at_sigma_zero_and_phi_zero_is_the_sign(forcing):
    """(6): at sigma = 0 (the first step, by design) sgn(0) = 0 = sat(0), so the sign switch
    (switching = "sign", or phi = 0, which means the sign function) and the boundary layer
    (phi = 1) give the same torque, bit for bit. Where sigma != 0 phi = 0 is the sign switch."""
    arm = TwoLinkArm(payload=0.2)
    kw = dict(K=[0.1, 0.02], D=[0.1, 0.02], P={"m_p": 0.1})
    sat = SlidingModeController(arm, forcing, phi=1.0, **kw)
    phi0 = SlidingModeController(arm, forcing, phi=0.0, **kw)
    sgn = SlidingModeController(arm, forcing, switching="sign", **kw)
    q, qd = np.array([-1.2, 0.3]), np.array([0.4, -0.7])
    ref = (np.array([-0.2, 1.0]), np.array([0.1, 0.2]), np.zeros(2))
    out = {}
    for name, ctl in (("sat", sat), ("phi0", phi0), ("sgn", sgn)):
        u, st, diag = ctl.step(0.0, q, qd, ref, ctl.init(0.0, q, qd, ref))
        assert np.all(diag[1] == 0.0)                      # sigma(0) = 0 exactly
        u2, _, diag2 = ctl.step(0.01, q + 0.001, qd, ref, st)
        assert np.all(np.abs(diag2[1]) > 1e-6)             # then off the surface
        out[name] = u, u2
    assert np.array_equal(out["phi0"][0], out["sat"][0]) and np.array_equal(out["sgn"][0], out["sat"][0])
    assert np.array_equal(out["phi0"][1], out["sgn"][1])
    assert not np.allclose(out["sgn"][1], out["sat"][1])   # the switch differs where |sigma| < phi


def test_model_with_indefinite_mass_matrix_rejected():
    from tvsmc.plants.base import check_mass_matrix as _check_mass_matrix
    from tvsmc.plants.base import Manipulator

    class Broken(Manipulator):
        n = 2
        parameter_names = ("a",)
        parameters = np.ones(1)

        def inertia(self, q):
            return np.array([[1.0, 2.0], [2.0, 1.0]])  # eigenvalues 3 and -1

        def coriolis(self, q, qd):
            return np.zeros((2, 2))

        def gravload(self, q):
            return np.zeros(2)

        def accel(self, q, qd, tau):
            return np.zeros(2)

        def regressor(self, q, qd, v, vd):
            return np.zeros((2, 1))

        def energy(self, q, qd):
            return 0.0

        def with_payload(self, payload):
            return self

        def compiled(self):
            raise AssertionError("not reached: the mass matrix is checked first")

    with pytest.raises(ValueError, match="not positive definite"):
        _check_mass_matrix("SlidingModeController", Broken())


@pytest.mark.parametrize("t0", [0.0, 0.3, 5.0])
def test_controller_started_at_any_clock_time(t0):
    """The forcing runs on t - t0, so sigma(t0) = 0 whatever the hardware clock reads."""
    ctl = SlidingModeController(TwoLinkArm(), "time_varying", tf=0.8, tn=0.4)
    ref = (TARGET, np.zeros(2), np.zeros(2))
    state = ctl.init(t0, Q0, np.zeros(2), ref)
    u, state, diag = ctl.step(t0, Q0, np.zeros(2), ref, state)
    assert np.all(diag[1] == 0.0)
    np.testing.assert_allclose(diag[2], 10.0 * (Q0 - TARGET), rtol=1e-14)  # f(0) = c e0
    ref0 = ctl.init(0.0, Q0, np.zeros(2), ref)
    u0, _, _ = ctl.step(0.0, Q0, np.zeros(2), ref, ref0)
    np.testing.assert_array_equal(u, u0)


def test_controller_step_checks_its_inputs():
    ctl = SlidingModeController(TwoLinkArm())
    ref = (TARGET, np.zeros(2), np.zeros(2))
    state = ctl.init(0.0, Q0, np.zeros(2), ref)
    with pytest.raises(ValueError, match="state"):
        ctl.step(0.0, Q0, np.zeros(2), ref, state[:3])
    with pytest.raises(ValueError, match="q_meas"):
        ctl.step(0.0, Q0[:1], np.zeros(2), ref, state)
    with pytest.raises(ValueError, match="finite"):
        ctl.step(0.0, np.array([np.nan, 0.0]), np.zeros(2), ref, state)
    u, _, _ = ctl.step(0.0, list(Q0), [0.0, 0.0], ref, state)  # lists are converted
    assert u.shape == (2,)


def test_divergence_with_paper_hardware_stops_promptly():
    """With the tachometer on, a run that blows up within one period must still stop with a status."""
    ex = Experiment(TwoLinkArm(), SlidingModeController(TwoLinkArm(), K=1e5), StepReference(TARGET),
                    Hardware.paper(torque_limit=None, dac_bits=None), SimulationConfig(Ts=0.05, T=1.0, state_bound=1e300))
    res = simulate(ex)
    assert not res.ok and res.status in (Status.STATE_BOUND, Status.NONFINITE_STATE) and "step" in res.message
    assert all(np.all(np.isfinite(a)) for a in (res.q, res.qd, res.u, res.sigma))


def test_non_finite_torque_stops_with_status():
    """Finite but enormous bounds make Gamma = D + |H| P overflow: the torque command is not finite."""
    ctl = SlidingModeController(TwoLinkArm(), D=1e308, P={"m_p": 1e308})
    ex = Experiment(TwoLinkArm(), ctl, StepReference([1.0, 1.0]), Hardware.paper(torque_limit=None, dac_bits=None),
                    SimulationConfig(q0=np.zeros(2)))
    res = simulate(ex)
    assert res.status == Status.NONFINITE_TORQUE and res.message == "non-finite torque at step 0 (t = 0 s)"
    assert res.t.size == 0


def test_reference_is_sampled_at_k_times_ts_exactly():
    # the reference's samples are its values at t_k = k Ts (Python floats here), the times the loop records
    ref = TrajectoryReference(lambda t: np.stack([np.sin(3.0 * t), t * t], -1),
                              lambda t: np.stack([3.0 * np.cos(3.0 * t), 2.0 * t], -1),
                              lambda t: np.stack([-9.0 * np.sin(3.0 * t), 2.0 + 0.0 * t], -1), n=2)
    ex = dataclasses.replace(step_experiment(T=0.05), reference=ref)
    res = simulate(ex)
    t_k = np.array([k * ex.config.Ts for k in range(ex.config.n_periods)])
    assert res.ok and res.t.shape == t_k.shape
    assert res.t[-1] >= ex.config.T - 1e-9 * ex.config.Ts > res.t[-2]   # the record reaches T, one period past at most
    np.testing.assert_array_equal(res.t, t_k)
    np.testing.assert_array_equal(res.q_d, np.stack([np.sin(3.0 * t_k), t_k * t_k], -1))
