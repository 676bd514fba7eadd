"""Tests of tvsmc.trajectories.

Provenance of the reference values: forward kinematics of the arm (paper.md section 5) must
reproduce the circle (closed form, paper.md section 7 exp. 6); the analytic rates are checked
against an independent route, central finite differences of q_d (step h = 1e-5 s, truncation
error O(h^2 |q'''|) ~ 1e-10, rounding O(eps |q| / h) ~ 1e-11; tolerance 1e-7 relative to
1 + the largest rate for the paper's arm, 1e-6 for the random circles of the Hypothesis test).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvsmc.trajectories import (
    CircleReference,
    StepReference,
    TrajectoryReference,
    _two_link_ik,
    quintic_coefficients,
    two_link_fk,
)

L1, L2 = 0.117, 0.105  # paper.md section 5
H = 1e-5  # finite-difference step, s
FD_RTOL = 1e-7


def circle_xy(ref: CircleReference, t):
    t = np.asarray(t, dtype=float)
    th = ref.omega * t
    return np.stack([ref.center[0] + ref.radius * np.cos(th), ref.center[1] + ref.radius * np.sin(th)], -1)


def fd_errors(ref, t):
    """Largest |analytic - central FD| for qd_d and qdd_d, relative to the largest rate."""
    q, qd, qdd = ref.evaluate(t)
    qp, qdp, _ = ref.evaluate(t + H)
    qm, qdm, _ = ref.evaluate(t - H)
    e1 = np.max(np.abs((qp - qm) / (2 * H) - qd)) / (1 + np.max(np.abs(qd)))
    e2 = np.max(np.abs((qdp - qdm) / (2 * H) - qdd)) / (1 + np.max(np.abs(qdd)))
    return e1, e2


# ---------------------------------------------------------------- CircleReference: kinematics


@pytest.mark.parametrize("elbow", ["down", "up"])
@pytest.mark.parametrize("t_blend", [0.0, 1.0])
def test_fk_of_ik_reproduces_circle(elbow, t_blend):
    ref = CircleReference(L1, L2, elbow=elbow, t_blend=t_blend)
    t = np.linspace(t_blend, t_blend + 3 * 2 * np.pi / ref.omega, 5001)
    err = np.max(np.abs(two_link_fk(ref.evaluate(t)[0], L1, L2) - circle_xy(ref, t)))
    assert err < 1e-12
    assert np.max(ref.contour_error(ref.desired_tip(t))) < 1e-12


def test_fk_agrees_with_rotation_chain():
    """two_link_fk against an independent route: the tip as a chain of planar rotations,
    p = R(q1) [l1, 0] + R(q1) R(q2) [l2, 0] (joint 1 at the origin, q2 relative to link 1);
    and TwoLinkArm.forward_kinematics with the arm's own link lengths against the same chain."""
    from tvsmc.plants import TwoLinkArm

    def rot(a):
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    q = np.random.default_rng(1).uniform(-np.pi, np.pi, (50, 2))
    chain = np.array([rot(a) @ [L1, 0.0] + rot(a) @ rot(b) @ [L2, 0.0] for a, b in q])
    np.testing.assert_allclose(two_link_fk(q, L1, L2), chain, atol=1e-15)
    arm = TwoLinkArm(l1=0.2, l2=0.15)
    chain = np.array([rot(a) @ [0.2, 0.0] + rot(a) @ rot(b) @ [0.15, 0.0] for a, b in q])
    np.testing.assert_allclose(arm.forward_kinematics(q), chain, atol=1e-15)


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_rates_match_finite_differences(elbow):
    ref = CircleReference(L1, L2, elbow=elbow, t_blend=1.0)
    t = np.linspace(0.0, 10.0, 2001)
    # q''' jumps at t = 0 and t = t_blend (q is C2, not C3), which spoils the O(h^2) estimate of
    # qdd there; the junction has its own test below
    t = t[(np.abs(t - ref.t_blend) > 2 * H) & (t > 2 * H)]
    e1, e2 = fd_errors(ref, t)
    assert e1 < FD_RTOL and e2 < FD_RTOL


def test_cartesian_rates_match_circle():
    """d/dt fk(q_d) = xd and d2/dt2 fk(q_d) = xdd of the circle (through J qd = xd)."""
    ref = CircleReference(L1, L2, t_blend=0.0)
    t = np.linspace(0.1, 5.0, 101)
    w, r = ref.omega, ref.radius
    xd = r * w * np.stack([-np.sin(w * t), np.cos(w * t)], -1)
    xdd = -r * w**2 * np.stack([np.cos(w * t), np.sin(w * t)], -1)
    fk = lambda s: two_link_fk(ref.evaluate(s)[0], L1, L2)  # noqa: E731
    assert np.max(np.abs((fk(t + H) - fk(t - H)) / (2 * H) - xd)) < 1e-9
    assert np.max(np.abs((fk(t + H) - 2 * fk(t) + fk(t - H)) / H**2 - xdd)) < 1e-5


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_blend_junction_is_c2(elbow):
    ref = CircleReference(L1, L2, elbow=elbow, t_blend=1.0)
    tb, d = ref.t_blend, 1e-12
    left, at, right = ref.evaluate(tb - d), ref.evaluate(tb), ref.evaluate(tb + d)
    for k in range(3):
        assert np.max(np.abs(left[k] - at[k])) < 1e-9
        assert np.max(np.abs(right[k] - at[k])) < 1e-9
    # one-sided second-order differences: the blend side and the circle side each agree with
    # the analytic qd_d, qdd_d at t_blend
    h = 1e-5
    q_l = [ref.evaluate(tb - j * h) for j in range(3)]
    q_r = [ref.evaluate(tb + j * h) for j in range(3)]
    for k in (0, 1):
        d_left = (3 * q_l[0][k] - 4 * q_l[1][k] + q_l[2][k]) / (2 * h)
        d_right = (-3 * q_r[0][k] + 4 * q_r[1][k] - q_r[2][k]) / (2 * h)
        assert np.max(np.abs(d_left - at[k + 1])) < 1e-7 * (1 + np.max(np.abs(at[k + 1])))
        assert np.max(np.abs(d_right - at[k + 1])) < 1e-7 * (1 + np.max(np.abs(at[k + 1])))


def test_blend_starts_at_rest_at_q_start_and_holds_before():
    ref = CircleReference(L1, L2, t_blend=1.0)
    for t in (-1.0, 0.0):
        q, qd, qdd = ref.evaluate(t)
        np.testing.assert_allclose(q, [-np.pi / 2, 0.0], atol=1e-15)
        np.testing.assert_array_equal(qd, 0.0)
        np.testing.assert_array_equal(qdd, 0.0)
    np.testing.assert_allclose(ref.desired_tip(0.0), [0.0, -(L1 + L2)], atol=1e-15)


def test_no_blend_starts_on_circle():
    ref = CircleReference(L1, L2, t_blend=0.0)
    np.testing.assert_allclose(ref.desired_tip(0.0), [0.15, -0.1], atol=1e-15)


def test_elbow_up_and_down_are_mirrored():
    down = CircleReference(L1, L2, elbow="down", t_blend=0.0)
    up = CircleReference(L1, L2, elbow="up", t_blend=0.0)
    t = np.linspace(0.0, 10.0, 501)
    (qd_, vd, ad), (qu, vu, au) = down.evaluate(t), up.evaluate(t)
    np.testing.assert_allclose(qu[:, 1], -qd_[:, 1], atol=1e-13)
    assert np.all(qd_[:, 1] > 0) and np.all(qu[:, 1] < 0)
    # q1 is mirrored about the base-to-tip direction phi: q1_up + q1_down = 2 phi (mod 2 pi)
    xy = circle_xy(down, t)
    phi = np.arctan2(xy[:, 1], xy[:, 0])
    wrapped = np.angle(np.exp(1j * (qu[:, 0] + qd_[:, 0] - 2 * phi)))
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-12)
    np.testing.assert_allclose(vu[:, 1], -vd[:, 1], atol=1e-12)
    np.testing.assert_allclose(au[:, 1], -ad[:, 1], atol=1e-12)


def test_q1_continuous_across_branch_cut_and_when_circle_encloses_base():
    # centre at (-0.1, 0): the circle crosses the -x axis (atan2 branch cut); second circle
    # encloses joint 1, so q1 winds by 2 pi per revolution
    for center, radius in (((-0.1, 0.0), 0.05), ((0.01, 0.0), 0.05)):
        ref = CircleReference(L1, L2, center=center, radius=radius)
        t = np.linspace(0.0, 3 * 2 * np.pi / ref.omega, 20001)
        q, qd, _ = ref.sample(t)
        assert np.max(np.abs(np.diff(q, axis=0))) <= 1.01 * np.max(np.abs(qd)) * (t[1] - t[0])
    winding = q[-1, 0] - q[np.searchsorted(t, ref.t_blend), 0]
    assert winding > 2 * np.pi * 2.5  # about three turns


def test_q1_branch_nearest_q_start():
    ref = CircleReference(L1, L2, center=(-0.1, 0.0), q_start=(-np.pi / 2 + 4 * np.pi, 0.0), t_blend=1.0)
    q_tb = ref.evaluate(ref.t_blend)[0]
    assert abs(q_tb[0] - ref.q_start[0]) <= np.pi
    assert np.max(np.abs(two_link_fk(q_tb, L1, L2) - circle_xy(ref, ref.t_blend))) < 1e-12


@settings(max_examples=60, deadline=None)
@given(
    l1=st.floats(0.05, 0.3), l2=st.floats(0.05, 0.3),
    a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0), angle=st.floats(-np.pi, np.pi),
    enclose=st.booleans(), omega=st.floats(-3.0, 3.0).filter(lambda w: abs(w) > 0.1),
    elbow=st.sampled_from(["down", "up"]), t_blend=st.sampled_from([0.0, 0.5, 1.0]),
)
def test_random_circles_inside_workspace(l1, l2, a, b, angle, enclose, omega, elbow, t_blend):
    # nearest and farthest distances d_min < d_max of the circle from joint 1, kept 10 mm inside
    # the workspace [|l1 - l2|, l1 + l2] (so sin q2 stays away from 0); radius >= 0.5 mm
    lo, hi = abs(l1 - l2) + 0.01, l1 + l2 - 0.01
    d_min = lo + a * (hi - lo - 1e-3)
    d_max = d_min + 1e-3 + b * (hi - d_min - 1e-3)
    half_sum, half_diff = (d_max + d_min) / 2, (d_max - d_min) / 2
    rho, radius = (half_diff, half_sum) if enclose else (half_sum, half_diff)
    center = (rho * np.cos(angle), rho * np.sin(angle))
    ref = CircleReference(l1, l2, center=center, radius=radius, omega=omega, elbow=elbow,
                          t_blend=t_blend)
    t = np.linspace(t_blend, t_blend + 2 * np.pi / abs(omega), 400)
    q, qd, qdd = ref.evaluate(t)
    assert np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
    assert np.max(np.abs(two_link_fk(q, l1, l2) - circle_xy(ref, t))) < 1e-12
    assert np.max(ref.contour_error(ref.desired_tip(t))) < 1e-12
    e1, e2 = fd_errors(ref, t[2:] if t_blend > 0 else t)
    assert e1 < 1e-6 and e2 < 1e-6


# ---------------------------------------------------------------- CircleReference: validation


def test_workspace_error_names_far_point():
    with pytest.raises(ValueError, match=r"circle point \(0\.25, 0\) at distance 0\.25 m is outside "
                                         r"the workspace \[0\.012, 0\.222\] m of the arm"):
        CircleReference(L1, L2, center=(0.2, 0.0), radius=0.05)


def test_workspace_error_names_near_point():
    with pytest.raises(ValueError, match=r"circle point \(0\.005, 0\) at distance 0\.005 m"):
        CircleReference(L1, L2, center=(0.03, 0.0), radius=0.025)
    # circle enclosing joint 1: the nearest point lies on the far side of joint 1
    with pytest.raises(ValueError, match=r"circle point \(-0\.005, 0\) at distance 0\.005 m"):
        CircleReference(L1, L2, center=(0.045, 0.0), radius=0.05)


def test_workspace_margin_excludes_touching_circle():
    # farthest point 0.5 mm short of l1 + l2 (nearly stretched arm): inside the 1 mm margin
    with pytest.raises(ValueError, match=r"at distance 0\.2215 m .* workspace_margin = 0\.001 m"):
        CircleReference(L1, L2, center=(0.1715, 0.0), radius=0.05)
    CircleReference(L1, L2, center=(0.1715, 0.0), radius=0.05, workspace_margin=1e-4)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(radius=0.0), r"radius = 0\.0 is invalid: must be > 0"),
        (dict(radius=-0.01), r"radius = -0\.01 is invalid"),
        (dict(omega=float("nan")), r"omega = nan is invalid: must be finite"),
        (dict(omega=float("inf")), r"omega = inf is invalid: must be finite"),
        (dict(elbow="left"), r"elbow = 'left' is invalid: must be one of 'down', 'up'"),
        (dict(t_blend=-1.0), r"t_blend = -1\.0 is invalid: must be >= 0"),
        (dict(center=(0.1,)), r"center has shape \(1,\), expected \(2,\)"),
        (dict(l1=0.0), r"l1 = 0\.0 is invalid: must be > 0"),
    ],
)
def test_invalid_arguments(kwargs, pattern):
    args = dict(l1=L1, l2=L2) | kwargs
    with pytest.raises(ValueError, match=pattern):
        CircleReference(**args)


def test_ik_handles_stretched_arm_and_refuses_unreachable():
    p = np.array([0.0, -(L1 + L2)])
    z = np.zeros(2)
    with np.errstate(divide="ignore", invalid="ignore"):  # J is singular there; only q is used
        q, _, _ = _two_link_ik(np.arctan2(p[1], p[0]), p, z, z, L1, L2, 1.0)
    np.testing.assert_allclose(q, [-np.pi / 2, 0.0], atol=1e-7)
    far = np.array([0.0, -(L1 + L2) * (1 + 1e-9)])
    with pytest.raises(ValueError, match=r"out of reach: cos\(q2\)"):
        _two_link_ik(-np.pi / 2, far, z, z, L1, L2, 1.0)


def test_contour_error_and_frozen():
    ref = CircleReference(L1, L2, t_blend=1.0)
    np.testing.assert_allclose(ref.contour_error([[0.1, -0.1], [0.2, -0.1], [0.15, -0.1]]),
                               [0.05, 0.05, 0.0], atol=1e-15)
    assert ref.contour_error((0.1, -0.1)).shape == ()
    with pytest.raises(ValueError, match=r"tip_xy"):
        ref.contour_error(np.zeros((3, 3)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        ref.radius = 0.1
    assert ref == CircleReference(L1, L2, t_blend=1.0) and hash(ref) == hash(CircleReference(L1, L2, t_blend=1.0))
    assert ref != CircleReference(L1, L2)   # the default is t_blend = 0


# ---------------------------------------------------------------- shapes, batching, sampling


@pytest.mark.parametrize(
    "ref",
    [
        StepReference((-np.pi / 2 + 1.0, 1.0)),
        StepReference((0.3,)),
        CircleReference(L1, L2),
        TrajectoryReference(lambda t: np.stack([np.sin(t), t**2], -1),
                            lambda t: np.stack([np.cos(t), 2 * t], -1),
                            lambda t: np.stack([-np.sin(t), 2 + 0 * t], -1), n=2),
    ],
)
def test_shapes_batching_and_sample(ref):
    n = ref.n
    for t in (0.3, np.float64(0.3)):
        assert [a.shape for a in ref.evaluate(t)] == [(n,)] * 3
    T = np.linspace(0.0, 3.0, 12).reshape(3, 4)
    out = ref.evaluate(T)
    assert [a.shape for a in out] == [(3, 4, n)] * 3
    for k in range(3):  # batching rule: evaluate(T)[k][b] == evaluate(T[b])[k]
        for b in np.ndindex(T.shape):
            np.testing.assert_array_equal(out[k][b], ref.evaluate(T[b])[k])
    grid = np.linspace(0.0, 2.0, 17)
    sampled = ref.sample(grid)
    for a, b in zip(sampled, ref.evaluate(grid)):
        assert a.shape == (17, n) and a.dtype == np.float64 and a.flags.c_contiguous
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="t_grid"):
        ref.sample(T)


def test_step_reference_values_and_validation():
    ref = StepReference(np.array([-np.pi / 2 + 1.0, 1.0]))
    assert ref.q_d == (-np.pi / 2 + 1.0, 1.0) and ref.n == 2
    q, qd, qdd = ref.evaluate(np.array([0.0, 1.0, 5.0]))
    assert q.shape == (3, 2) and all(tuple(row) == ref.q_d for row in q.tolist())
    assert not qd.any() and not qdd.any()
    # three arrays of their own, writable: a caller (or the loop's result) may keep and change one
    for a, b in ((q, qd), (q, qdd), (qd, qdd)):
        assert not np.shares_memory(a, b)
    assert all(a.flags.writeable and a.flags.c_contiguous for a in (q, qd, qdd))
    q[0, 0] = 7.0
    assert ref.evaluate(0.0)[0].tolist() == list(ref.q_d)
    for bad in ([], [[1.0, 2.0]], [np.nan]):
        with pytest.raises(ValueError, match="StepReference: q_d"):
            StepReference(bad)


def test_trajectory_reference_checks_shapes_and_callables():
    ref = TrajectoryReference(lambda t: t, lambda t: t, lambda t: t, n=1)
    with pytest.raises(ValueError, match=r"q_d\(t\) returned shape \(\) .* expected \(1,\)"):
        ref.evaluate(0.0)
    with pytest.raises(ValueError, match="qd_d = .* must be callable"):
        TrajectoryReference(lambda t: t, 3.0, lambda t: t, n=1)
    with pytest.raises(ValueError, match="n = 0"):
        TrajectoryReference(lambda t: t, lambda t: t, lambda t: t, n=0)


def test_quintic_coefficients_boundary_conditions():
    q0, q1, v1, a1, T = np.array([0.2, -1.0]), np.array([1.0, 0.5]), np.array([0.3, -2.0]), np.array([-1.0, 4.0]), 0.7
    a = quintic_coefficients(q0, q1, v1, a1, T)
    pos = sum(a[k] * T**k for k in range(6))
    vel = sum(k * a[k] * T ** (k - 1) for k in range(1, 6))
    acc = sum(k * (k - 1) * a[k] * T ** (k - 2) for k in range(2, 6))
    np.testing.assert_allclose(np.stack([pos, vel, acc]), np.stack([q1, v1, a1]), rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(a[:3], np.stack([q0, 0 * q0, 0 * q0]))
