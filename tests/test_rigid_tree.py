"""Rigid-body trees from URDF (tvsmc.plants.rigid_tree, tvsmc.plants.urdf).

References and their provenance:

* Pinocchio 3/4 (an independent C++ implementation: CRBA, RNEA, ABA, nonLinearEffects,
  computeGeneralizedGravity, computeCoriolisMatrix, computeJointTorqueRegressor, energies) on
  the same URDF: UR5 and Panda from ``example-robot-data``, and our two-link URDF;
* the Christoffel symbols of finite differences of M (central differences, h = 1e-6) and
  dM/dt along qd (central differences): structure, independent of Pinocchio;
* :class:`tvsmc.TwoLinkArm`, the spec's closed-form section-5 formulas, for the two-link URDF.
"""

from __future__ import annotations

import importlib.metadata
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvsmc import Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm, simulate
from tvsmc._jit import jit
from tvsmc.plants import RigidTree, from_urdf
from tvsmc.plants.base import plant_accel, plant_gravity, plant_inverse_dynamics, plant_make_data, plant_mass, \
    plant_regressor, plant_regressor_terms
from tvsmc.plants.urdf import TWO_LINK_URDF

REL = 1e-10  # agreement with Pinocchio, relative to the largest entry of the reference


def _robot_path(rel: str) -> str:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - test extra not installed
        pytest.skip("example-robot-data (test extra) is not installed")
    # example-robot-data >= 5 is a cmeel wheel: the robots live under cmeel.prefix/share
    path = dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{rel}")
    if not path.exists():  # pragma: no cover
        pytest.skip(f"example-robot-data has no {rel}")
    return str(path)


UR5 = "ur_description/urdf/ur5_robot.urdf"
PANDA = "panda_description/urdf/panda.urdf"
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(np.asarray(b)).max(), 1e-300))


def _pin_q(tree: RigidTree, q):
    """Pinocchio's configuration of q: (cos, sin) for continuous joints."""
    out = []
    for jt, qi in zip(tree.joint_types, q):
        out.extend([math.cos(qi), math.sin(qi)] if jt == "continuous" else [qi])
    return np.array(out)


def _full_sym(M):
    return np.triu(M) + np.triu(M, 1).T


# every kind of revolute axis the placements treat apart: +-x, +-y, +-z and two unaligned ones
_AXES = ("1 0 0", "0 -1 0", "0 0 1", "-1 0 0", "0 1 0", "0 0 -1", "0.36 0.48 0.8", "0 0.6 -0.8")


def _axes_urdf(path) -> str:
    """A chain of len(_AXES) revolute joints, one per axis kind, with rotated, offset origins and
    full (off-diagonal) link inertias, so that every term of a placement is exercised."""
    rng = np.random.default_rng(7)
    parts = ['<?xml version="1.0"?>', '<robot name="axes">', '  <link name="l0"/>']
    for i, axis in enumerate(_AXES, start=1):
        rpy = " ".join(f"{x:.3f}" for x in rng.uniform(-1.5, 1.5, 3))
        xyz = " ".join(f"{x:.3f}" for x in rng.uniform(-0.2, 0.2, 3))
        com = " ".join(f"{x:.3f}" for x in rng.uniform(-0.1, 0.1, 3))
        parts.append(f'  <link name="l{i}"><inertial><origin xyz="{com}" rpy="0.3 -0.2 0.1"/><mass value="{1 + 0.2 * i}"/>'
                     f'<inertia ixx="0.02" ixy="0.002" ixz="-0.001" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial></link>')
        parts.append(f'  <joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                     '<limit lower="-3" upper="3" effort="50" velocity="3"/></joint>')
    parts.append("</robot>")
    path.write_text("\n".join(parts))
    return str(path)


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """(name, tree, pinocchio model) for UR5, the Panda arm (fingers locked), the full Panda
    (prismatic fingers, one unaligned), the two-link URDF (continuous joints) and a chain with
    every kind of revolute axis (_AXES)."""
    out = []
    ur5 = _robot_path(UR5)
    out.append(("ur5", from_urdf(ur5), pin.buildModelFromUrdf(ur5)))
    panda = _robot_path(PANDA)
    full = pin.buildModelFromUrdf(panda)
    ids = [full.getJointId(name) for name in FINGERS]
    reduced = pin.buildReducedModel(full, ids, pin.neutral(full))
    out.append(("panda-arm", from_urdf(panda, lock_joints=FINGERS), reduced))
    out.append(("panda-full", from_urdf(panda), full))
    out.append(("two-link", from_urdf(TWO_LINK_URDF, payload_frame="tip"), pin.buildModelFromUrdf(str(TWO_LINK_URDF))))
    axes = _axes_urdf(tmp_path_factory.mktemp("axes") / "axes.urdf")
    out.append(("axes", from_urdf(axes), pin.buildModelFromUrdf(axes)))
    return out


def _states(n, count=6, seed=0):
    rng = np.random.default_rng(seed)
    return [tuple(rng.uniform(-2.0, 2.0, n) for _ in range(5)) for _ in range(count)]


# ---------------------------------------------------------------------- against Pinocchio
def test_tables_read_from_urdf(robots):
    byname = {name: tree for name, tree, _ in robots}
    assert byname["ur5"].n == 6 and byname["panda-arm"].n == 7 and byname["panda-full"].n == 9
    assert byname["panda-full"].joint_types[7:] == ("prismatic", "prismatic")
    # effort / velocity limits of the URDFs' <limit> elements (ur5_robot.urdf, panda.urdf, two_link.urdf)
    np.testing.assert_array_equal(byname["ur5"].torque_limit, [150, 150, 150, 28, 28, 28])
    np.testing.assert_array_equal(byname["ur5"].velocity_limit, [3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
    np.testing.assert_array_equal(byname["panda-arm"].torque_limit, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(byname["two-link"].torque_limit, [3.82, 0.955])
    assert byname["two-link"].joint_types == ("continuous", "continuous")


def test_dynamics_match_pinocchio(robots):
    worst = {}
    for name, tree, model in robots:
        data = model.createData()
        for q, qd, v, vd, tau in _states(tree.n):
        # Pinocchio's references at the same state
            pq = _pin_q(tree, q)
            M_pin = _full_sym(pin.crba(model, data, pq))
            refs = {
                "M": (tree.inertia(q), M_pin),
                "g": (tree.gravload(q), pin.computeGeneralizedGravity(model, data, pq)),
                "nle": (tree.inverse_dynamics(q, qd, qd, np.zeros(tree.n)), pin.nonLinearEffects(model, data, pq, qd)),
                "rnea": (tree.inverse_dynamics(q, qd, qd, vd), pin.rnea(model, data, pq, qd, vd)),
                "aba": (tree.accel(q, qd, tau), pin.aba(model, data, pq, qd, tau)),
                "C": (tree.coriolis(q, qd), pin.computeCoriolisMatrix(model, data, pq, qd)),
                "H(v=qd)": (tree.regressor(q, qd, qd, vd)[:, :10 * tree.n],
                            pin.computeJointTorqueRegressor(model, data, pq, qd, vd)),
            }
            for key, (ours, ref) in refs.items():
                err = _rel(ours, ref)
                worst[name, key] = max(worst.get((name, key), 0.0), err)
    bad = {k: v for k, v in worst.items() if not v < REL}
    assert not bad, bad


def test_energy_matches_pinocchio(robots):
    for name, tree, model in robots:
        data = model.createData()
        for q, qd, *_ in _states(tree.n, 3):
            pq = _pin_q(tree, q)
            e_pin = pin.computeKineticEnergy(model, data, pq, qd) + pin.computePotentialEnergy(model, data, pq)
            assert abs(tree.energy(q, qd) - e_pin) <= REL * max(1.0, abs(e_pin)), name


def test_parameters_are_pinocchio_dynamic_parameters(robots):
    name, tree, model = robots[0]
    ref = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    np.testing.assert_array_equal(tree.parameters[:-10], ref)
    assert tree.parameter_names[:2] == ("shoulder_link.m", "shoulder_link.mc_x")
    assert tree.parameter_names[-10:][0] == "payload.m" and len(tree.parameter_names) == 10 * tree.n + 10


@pytest.fixture(scope="module")
def ur5_payload():
    """UR5 with a 2.5 kg rigid payload at tool0, and Pinocchio's model with the same payload
    added to the wrist body by Pinocchio's own frame transform (SE3.act on an Inertia)."""
    path = _robot_path(UR5)
    com = np.array([0.01, -0.02, 0.05])
    Ic = np.array([[0.02, 0.001, 0.0], [0.001, 0.03, -0.002], [0.0, -0.002, 0.01]])
    tree = from_urdf(path, payload_frame="tool0", payload=2.5, payload_com=com, payload_inertia=Ic)
    model = pin.buildModelFromUrdf(path)
    frame = model.frames[model.getFrameId("tool0")]
    model.inertias[frame.parentJoint] += frame.placement.act(pin.Inertia(2.5, com, Ic))
    return tree, model


def test_payload_matches_pinocchio(ur5_payload):
    tree, model = ur5_payload
    data = model.createData()
    bare = tree.with_payload(0.0, inertia=np.zeros((3, 3)))  # no payload at all
    pl = tree.parameter_names.index("payload.m")
    for q, qd, v, vd, tau in _states(6, 4, seed=3):
        assert _rel(tree.inertia(q), _full_sym(pin.crba(model, data, q))) < REL
        assert _rel(tree.accel(q, qd, tau), pin.aba(model, data, q, qd, tau)) < REL
        H = tree.regressor(q, qd, qd, vd)
        ref = pin.rnea(model, data, q, qd, vd)
        assert _rel(H @ tree.parameters, ref) < REL
        # the payload's columns alone give its share of the torque
        share = ref - bare.inverse_dynamics(q, qd, qd, vd)
        assert _rel(H[:, pl:] @ tree.parameters[pl:], share) < 1e-9


# ---------------------------------------------------------------------- identities (independent of Pinocchio)
def _christoffel_fd(tree, q, qd, h=1e-6):
    n = tree.n
    dM = np.empty((n, n, n))  # dM[k] = dM/dq_k
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        dM[k] = (tree.inertia(q + e) - tree.inertia(q - e)) / (2 * h)
    C = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[k] for k in range(n))
    return C


def test_coriolis_is_christoffel_and_skew(robots):
    for name, tree, _ in robots[:2]:
        for q, qd, *_ in _states(tree.n, 2, seed=5):
            C = tree.coriolis(q, qd)
            assert _rel(C, _christoffel_fd(tree, q, qd)) < 1e-7, name
            h = 1e-6
            Mdot = (tree.inertia(q + h * qd) - tree.inertia(q - h * qd)) / (2 * h)
            N = Mdot - 2 * C
            assert np.abs(N + N.T).max() < 1e-7 * np.abs(Mdot).max(), name


_angle = st.floats(-3.0, 3.0, allow_nan=False)
_rate = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=25, deadline=None)
@given(st.lists(_angle, min_size=6, max_size=6), st.lists(_rate, min_size=18, max_size=18))
def test_regressor_identity_v_not_qd(ur5_payload, q, rates):
    """H(q, qd, v, vd) p = M vd + C(q, qd) v + g, and C(q, x) y = C(q, y) x (Christoffel)."""
    tree, _ = ur5_payload
    q = np.array(q)
    qd, v, vd = (np.array(rates[k:k + 6]) for k in (0, 6, 12))
    rhs = tree.inertia(q) @ vd + tree.coriolis(q, qd) @ v + tree.gravload(q)
    lhs = tree.regressor(q, qd, v, vd) @ tree.parameters
    assert np.abs(lhs - rhs).max() <= 1e-11 * max(1.0, np.abs(rhs).max())
    np.testing.assert_allclose(tree.coriolis(q, qd) @ v, tree.coriolis(q, v) @ qd, rtol=0,
                               atol=1e-12 * max(1.0, np.abs(tree.coriolis(q, qd) @ v).max()))
    M = tree.inertia(q)
    assert np.array_equal(M, M.T) and np.linalg.eigvalsh(M).min() > 0


def test_batched_equals_looped(ur5_payload):
    tree, _ = ur5_payload
    rng = np.random.default_rng(7)
    Q, QD, V, VD = (rng.uniform(-2, 2, (4, 6)) for _ in range(4))
    for b in range(4):
        np.testing.assert_array_equal(tree.inertia(Q)[b], tree.inertia(Q[b]))
        np.testing.assert_array_equal(tree.coriolis(Q, QD)[b], tree.coriolis(Q[b], QD[b]))
        np.testing.assert_array_equal(tree.accel(Q, QD, V)[b], tree.accel(Q[b], QD[b], V[b]))
        np.testing.assert_array_equal(tree.regressor(Q, QD, V, VD)[b], tree.regressor(Q[b], QD[b], V[b], VD[b]))
        assert tree.energy(Q, QD)[b] == tree.energy(Q[b], QD[b])
    with pytest.raises(ValueError, match="^qd must have the shape of q"):
        tree.coriolis(Q, QD[0])
    with pytest.raises(ValueError, match="^q must have shape"):
        tree.inertia(np.zeros(5))


@jit
def _compiled_all(model, q, qd, v, vd, tau):
    n = q.size
    data = plant_make_data(model)
    M = np.empty((n, n))
    a, g, t = np.empty(n), np.empty(n), np.empty(n)
    H = np.empty((n, model.p.size))
    plant_mass(model, data, q, M)
    plant_accel(model, data, q, qd, tau, a)
    plant_gravity(model, data, q, g)
    plant_inverse_dynamics(model, data, q, qd, v, vd, t)
    plant_regressor(model, data, q, qd, v, vd, H)
    return M, a, g, t, H


def test_compiled_interface_matches_pinocchio(ur5_payload):
    tree, model = ur5_payload
    data = model.createData()
    q, qd, v, vd, tau = _states(6, 1, seed=11)[0]
    M, a, g, t, H = _compiled_all(tree.compiled(), q, qd, v, vd, tau)
    assert _rel(M, _full_sym(pin.crba(model, data, q))) < REL
    assert _rel(a, pin.aba(model, data, q, qd, tau)) < REL
    assert _rel(g, pin.computeGeneralizedGravity(model, data, q)) < REL
    ref = _full_sym(pin.crba(model, data, q)) @ vd + pin.computeCoriolisMatrix(model, data, q, qd) @ v + \
        pin.computeGeneralizedGravity(model, data, q)
    assert _rel(t, ref) < REL
    assert _rel(H @ tree.parameters, ref) < REL


@jit
def _compiled_terms(model, q, qd, v, vd, cols):
    n = q.size
    data = plant_make_data(model)
    work = np.empty((n, model.p.size))
    est, HB = np.empty(n), np.empty((n, cols.size))
    plant_regressor_terms(model, data, q, qd, v, vd, cols, work, est, HB)
    return est, HB


def test_regressor_terms_match_pinocchio(ur5_payload, robots):
    """The tree's ``regressor_terms`` (H p_hat by the RNEA, only the asked-for columns of H):
    H p_hat against Pinocchio's M vd + C(q, qd) v + g (v != qd); body columns against Pinocchio's
    joint-torque regressor (v = qd); the payload's columns through its share of Pinocchio's RNEA."""
    tree, model = ur5_payload
    data = model.createData()
    n, pl = tree.n, tree.parameter_names.index("payload.m")
    bare = tree.with_payload(0.0, inertia=np.zeros((3, 3)))
    # body columns of several bodies, out of order and repeated, a payload column between them
    cols = np.array([pl, 3, 10 * 5 + 7, 10 * 5 + 0, pl + 4, 12, 3, pl + 9], dtype=np.int64)
    for q, qd, v, vd, _ in _states(6, 3, seed=23):
        est, _ = _compiled_terms(tree.compiled(), q, qd, v, vd, cols)
        ref = _full_sym(pin.crba(model, data, q)) @ vd + pin.computeCoriolisMatrix(model, data, q, qd) @ v + \
            pin.computeGeneralizedGravity(model, data, q)
        assert _rel(est, ref) < REL
        est, HB = _compiled_terms(tree.compiled(), q, qd, qd, vd, cols)
        H_pin = pin.computeJointTorqueRegressor(model, data, q, qd, vd)   # kinematics only: (n, 10 n)
        body = [b for b, c in enumerate(cols) if c < 10 * n]
        assert _rel(HB[:, body], H_pin[:, cols[body]]) < REL
        share = pin.rnea(model, data, q, qd, vd) - bare.inverse_dynamics(q, qd, qd, vd)
        payload = [b for b, c in enumerate(cols) if c >= 10 * n]
        # the payload's parameters are only m, m c, I: the share is the sum over all ten columns
        all_pl = np.arange(pl, pl + 10, dtype=np.int64)
        _, HP = _compiled_terms(tree.compiled(), q, qd, qd, vd, all_pl)
        assert _rel(HP @ tree.parameters[pl:], share) < 1e-9
        for b in payload:   # the same column, asked for alone or among others
            assert np.array_equal(HB[:, b], HP[:, cols[b] - pl])
    for name, tr, pm in robots:  # no columns: H p_hat alone, on every arm (branches, prismatic joints)
        pd = pm.createData()
        for q, qd, v, vd, _ in _states(tr.n, 2, seed=29):
            pq = _pin_q(tr, q)
            est, HB = _compiled_terms(tr.compiled(), q, qd, v, vd, np.zeros(0, dtype=np.int64))
            ref = _full_sym(pin.crba(pm, pd, pq)) @ vd + pin.computeCoriolisMatrix(pm, pd, pq, qd) @ v + \
                pin.computeGeneralizedGravity(pm, pd, pq)
            assert HB.shape == (tr.n, 0) and _rel(est, ref) < REL, name


# ---------------------------------------------------------------------- the paper's arm as a tree
def test_two_link_urdf_equals_two_link_arm():
    tree = from_urdf(TWO_LINK_URDF, payload_frame="tip", payload=0.2)
    arm = TwoLinkArm(payload=0.2)
    rng = np.random.default_rng(2)
    Q, QD, V, VD, TAU = (rng.uniform(-3, 3, (40, 2)) for _ in range(5))
    pairs = {
        "M": (tree.inertia(Q), arm.inertia(Q)),
        "C": (tree.coriolis(Q, QD), arm.coriolis(Q, QD)),
        "g": (tree.gravload(Q), arm.gravload(Q)),
        "accel": (tree.accel(Q, QD, TAU), arm.accel(Q, QD, TAU)),
        "Hp": (tree.regressor(Q, QD, V, VD) @ tree.parameters, arm.regressor(Q, QD, V, VD) @ arm.parameters),
        "energy": (tree.energy(Q, QD), arm.energy(Q, QD)),
        # the payload-mass column: what gamma of (6) sums for P = {"payload.m": ...} / {"m_p": ...}
        "H[m_p]": (tree.regressor(Q, QD, V, VD)[..., tree.parameter_names.index("payload.m")],
                   arm.regressor(Q, QD, V, VD)[..., arm.parameter_names.index("m_p")]),
    }
    for key, (ours, ref) in pairs.items():
        assert _rel(ours, ref) < 1e-12, key


def test_two_link_closed_loop_equals_two_link_arm():
    """TVSMC step, paper hardware (encoders, tachometer, DAC, limits, friction), true payload 0.3,
    model 0.2: the tree as plant and as the controller's model gives the TwoLinkArm run."""
    tree = from_urdf(TWO_LINK_URDF, payload_frame="tip", payload=0.3)
    ref = StepReference([-np.pi / 2 + 1.0, 1.0])
    kw = dict(forcing="time_varying", c=10.0, tf=0.8, tn=0.4, K=[0.10, 0.02], D=[0.10, 0.02], phi=1.0)
    cfg = SimulationConfig(T=1.0)
    r_arm = simulate(Experiment(TwoLinkArm(payload=0.3),
                                SlidingModeController(TwoLinkArm(payload=0.2), P={"m_p": 0.1}, **kw), ref, config=cfg))
    r_tree = simulate(Experiment(tree, SlidingModeController(tree.with_payload(0.2), P={"payload.m": 0.1}, **kw), ref,
                                 config=cfg))
    assert r_arm.status == "ok" and r_tree.status == "ok"
    assert np.abs(r_tree.q - r_arm.q).max() <= 1e-12
    assert np.abs(r_tree.u - r_arm.u).max() <= 1e-12 * np.abs(r_arm.u).max()
    assert np.abs(r_arm.e[-1]).max() < 5e-3  # and the run itself converged (a few encoder counts)


def test_ur5_closed_loop_converges_with_underestimated_payload():
    """UR5 carrying 3 kg at tool0, the controller's model 2 kg (P = 1.5 kg), ideal hardware,
    TVSMC step of 0.3 rad on every joint, tf = 0.4 s: bounded, sigma(0) = 0, converged."""
    plant = from_urdf(_robot_path(UR5), payload_frame="tool0", payload=3.0, payload_com=(0.0, 0.0, 0.05))
    q0 = np.array([0.0, -1.2, 1.4, -1.6, -1.57, 0.0])
    ctl = SlidingModeController(plant.with_payload(2.0), "time_varying", c=10.0, tf=0.4, tn=0.2, K=20.0, D=1.0,
                                P={"payload.m": 1.5}, phi=0.05)
    res = simulate(Experiment(plant, ctl, StepReference(q0 + 0.3), hardware=Hardware.ideal(6),
                              config=SimulationConfig(T=0.6, q0=q0, qd0=np.zeros(6))))
    assert res.status == "ok"
    sigma = res.diagnostics["sigma"]
    assert np.abs(sigma[0]).max() < 1e-12
    assert np.abs(res.e).max() <= 0.3 + 1e-9          # no overshoot beyond the initial error
    assert np.abs(res.e[-1]).max() < 2e-3             # converged by tf + 0.2 s
    assert np.abs(res.u).max(axis=0)[0] < plant.torque_limit[0]


# ---------------------------------------------------------------------- bad input
_GOOD_LINK = """<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>
  <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"""


def _urdf(tmp_path, joint_type="revolute", mass="1.0", ixx="0.01", extra=""):
    text = f"""<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  {_GOOD_LINK.format(name="l1", mass=mass, ixx=ixx)}
  <joint name="j1" type="{joint_type}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  {extra}
</robot>"""
    path = tmp_path / "r.urdf"
    path.write_text(text)
    return path


def test_good_small_urdf(tmp_path):
    tree = from_urdf(_urdf(tmp_path))
    assert tree.n == 1 and tree.torque_limit[0] == 10 and tree.velocity_limit[0] == 2


@pytest.mark.parametrize("kwargs, match", [
    (dict(joint_type="floating"), r"<joint name='j1'> type = 'floating' is invalid \(a floating base"),
    (dict(joint_type="planar"), r"<joint name='j1'> type = 'planar' is invalid"),
    (dict(mass="-1.0"), r"<link name='l1'> <mass> value = -1.0 is invalid"),
    (dict(mass="0"), r"<link name='l1'> <mass> value = 0.0 is invalid"),
    (dict(ixx="-0.01"), r"<link name='l1'> <inertia> ixx=-0.01 .* is invalid: must be positive definite"),
    (dict(mass="heavy"), r"<link name='l1'> <mass> value = 'heavy' is invalid"),
])
def test_bad_urdf_elements(tmp_path, kwargs, match):
    path = _urdf(tmp_path, **kwargs)
    with pytest.raises(ValueError, match=rf"^from_urdf: {path}: {match}"):
        from_urdf(path)


def test_missing_and_malformed_files(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(ValueError, match=rf"^from_urdf: {missing}: path is invalid: no such file"):
        from_urdf(missing)
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='r'><link name='a'></robot>")
    with pytest.raises(ValueError, match=rf"^from_urdf: {bad}: malformed XML: mismatched tag: line 1"):
        from_urdf(bad)
    other = tmp_path / "other.urdf"
    other.write_text("<sdf/>")
    with pytest.raises(ValueError, match=rf"^from_urdf: {other}: root element <sdf> is invalid"):
        from_urdf(other)


def test_unknown_payload_frame_and_locked_joint(tmp_path):
    path = _urdf(tmp_path)
    with pytest.raises(ValueError, match=rf"^from_urdf: {path}: payload_frame = 'tool' is invalid: no such frame"):
        from_urdf(path, payload_frame="tool")
    with pytest.raises(ValueError, match=rf"^from_urdf: {path}: payload_frame = 'base' is invalid: it is fixed"):
        from_urdf(path, payload_frame="base")
    with pytest.raises(ValueError, match=rf"^from_urdf: {path}: lock_joints names joint 'j9'"):
        from_urdf(path, lock_joints=["j9"])
    with pytest.raises(ValueError, match="^RigidTree: payload = -1.0 is invalid"):
        from_urdf(path, payload=-1.0)


def test_tree_validation():
    tree = from_urdf(TWO_LINK_URDF, payload_frame="tip")
    fields = tree.to_dict()
    bad = dict(fields, body_parameters=fields["body_parameters"] * np.array([-1.0] + [1.0] * 9))
    with pytest.raises(ValueError, match=r"^RigidTree: body_parameters\[0\] \(link1\) = .* is invalid: "
                                         r"not a physical body: mass -0\.604"):
        RigidTree(**bad)
    thin = fields["body_parameters"].copy()
    thin[1, 9] = 0.0  # I_zz of link 2 about its origin zero while it has mass off the axis
    with pytest.raises(ValueError, match=r"^RigidTree: body_parameters\[1\] \(link2\) .* pseudo-inertia"):
        RigidTree(**dict(fields, body_parameters=thin))
    with pytest.raises(ValueError, match=r"^RigidTree: parent\[1\] = 1 is invalid"):
        RigidTree(**dict(fields, parent=(-1, 1)))
    with pytest.raises(ValueError, match=r"^RigidTree: axes\[0\] = .* must be a unit vector"):
        RigidTree(**dict(fields, axes=np.array([[0, 0, 2.0], [0, 0, 1.0]])))
    with pytest.raises(ValueError, match=r"^RigidTree: payload_inertia = .* symmetric positive semi-definite"):
        tree.with_payload(0.1, inertia=-np.eye(3))
    # value semantics: equal content, equal objects; another payload, another object
    assert RigidTree(**fields) == tree and hash(RigidTree(**fields)) == hash(tree)
    assert tree.with_payload(0.3) != tree and tree.with_payload(0.3).payload == 0.3 and tree.payload == 0.0


# ---------------------------------------------------------------------- kinematics, energy, docs
def test_frame_placements_match_pinocchio(robots):
    name, tree, model = robots[1]  # Panda arm
    data = model.createData()
    q = _states(tree.n, 1, seed=13)[0][0]
    pin.forwardKinematics(model, data, q)
    R, p = tree.frame_placements(q)
    for j in range(tree.n):
        np.testing.assert_allclose(R[j], data.oMi[j + 1].rotation, rtol=0, atol=1e-14)
        np.testing.assert_allclose(p[j], data.oMi[j + 1].translation, rtol=0, atol=1e-14)


def test_unforced_motion_conserves_energy(ur5_payload):
    """Contract item 9, through the compiled forward dynamics and the package's RK4."""
    from tvsmc.hardware.friction import FrictionModel
    from tvsmc.sim.integrators import rk4_integrate

    tree, _ = ur5_payload
    q0, qd0 = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.1]), np.array([0.5, -0.3, 0.2, 1.0, -0.7, 0.4])
    no_friction = Hardware.ideal(6).compiled(6)[3]
    assert isinstance(no_friction, FrictionModel)
    q, qd = rk4_integrate(tree.compiled(), no_friction, q0, qd0, np.zeros(6), 1e-3, 300)
    assert np.abs(q - q0).max() > 0.1  # it moved
    e0 = tree.energy(q0, qd0)
    assert abs(tree.energy(q, qd) - e0) < 1e-8 * max(1.0, abs(e0))


def test_default_payload_frame_is_the_last_joint():
    tree = from_urdf(_robot_path(UR5), payload=1.0)
    assert tree.payload_body == tree.n - 1 and tree.payload_frame == "wrist_3_joint"
    np.testing.assert_array_equal(tree.payload_p, np.zeros(3))


def test_docstring_examples_of_urdf():
    import doctest

    import tvsmc.plants.urdf as mod

    failed, attempted = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert failed == 0 and attempted > 0


def test_unaligned_axes_and_a_branch_match_pinocchio(tmp_path):
    """Revolute, continuous and prismatic joints about unaligned axes, two branches off body 1."""
    def link(name, m, x):
        return (f'<link name="{name}"><inertial><origin xyz="{x} 0.02 -0.01" rpy="0.1 0.2 0.3"/><mass value="{m}"/>'
                f'<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.025"/></inertial></link>')

    def joint(name, kind, parent, child, axis, xyz, rpy):
        lim = '<limit lower="-1" upper="1" effort="5" velocity="3"/>' if kind != "continuous" else \
            '<limit effort="5" velocity="3"/>'
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{lim}</joint>')

    text = "".join([
        '<?xml version="1.0"?><robot name="branchy"><link name="base"/>',
        link("a", 1.2, 0.1), link("b", 0.8, 0.2), link("c", 0.5, 0.05), link("d", 0.7, 0.15),
        joint("ja", "revolute", "base", "a", "0 0.6 0.8", "0 0 0.1", "0.3 0 0"),
        joint("jb", "continuous", "a", "b", "0.48 0.6 0.64", "0.3 0 0", "0 0.5 0"),
        joint("jc", "prismatic", "a", "c", "0.6 0 0.8", "0 0.2 0", "0 0 0.7"),
        joint("jd", "revolute", "c", "d", "1 0 0", "0.1 0.1 0", "0.2 0.1 0"),
        "</robot>"])
    path = tmp_path / "branchy.urdf"
    path.write_text(text)
    tree = from_urdf(path)
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert tree.parent == (-1, 0, 0, 2) and tree.joint_types == ("revolute", "continuous", "prismatic", "revolute")
    assert [j.shortname() for j in model.joints[1:]] == ["JointModelRevoluteUnaligned",
                                                           "JointModelRevoluteUnboundedUnaligned",
                                                           "JointModelPrismaticUnaligned", "JointModelRX"]
    for q, qd, v, vd, tau in _states(4, 4, seed=17):
        pq = _pin_q(tree, q)
        assert _rel(tree.inertia(q), _full_sym(pin.crba(model, data, pq))) < REL
        assert _rel(tree.accel(q, qd, tau), pin.aba(model, data, pq, qd, tau)) < REL
        assert _rel(tree.coriolis(q, qd), pin.computeCoriolisMatrix(model, data, pq, qd)) < REL
        H_pin = pin.computeJointTorqueRegressor(model, data, pq, qd, vd)
        assert _rel(tree.regressor(q, qd, qd, vd)[:, :40], H_pin) < REL
        H = tree.regressor(q, qd, v, vd)
        assert _rel(H @ tree.parameters, tree.inertia(q) @ vd + tree.coriolis(q, qd) @ v + tree.gravload(q)) < 1e-12


def test_articulated_body_algorithm_matches_pinocchio(robots):
    """tree_aba (the measured alternative to CRBA + Cholesky) on a chain and a branched tree."""
    from tvsmc.plants import _tree_aba as aba

    for name, tree, model in robots[:3]:
        data = model.createData()
        W, out = aba.tree_aba_work(tree.n), np.empty(tree.n)
        for q, qd, _, _, tau in _states(tree.n, 3, seed=19):
            aba.tree_aba(tree.compiled(), W, q, qd, tau, out)
            assert _rel(out, pin.aba(model, data, q, qd, tau)) < REL, name
