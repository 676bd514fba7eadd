"""Tests of the manipulator models in :mod:`tvsmc.plants`.

Reference values and their provenance:

* structural identities of rigid-body dynamics (M symmetric positive definite,
  dM/dt - 2C skew-symmetric for the Christoffel C, energy conservation);
* the model's own linear-in-parameters identity H p = M vd + C v + g (paper eq. (4));
* the numba kernels against the Python methods (two codings of section 5);
* Pinocchio (an independent rigid-body library) on the same arm written as a URDF;
* scipy's ``solve_ivp`` (DOP853) as an independent integrator for energy drift.
"""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tvsmc.plants import Manipulator, TwoLinkArm
from tvsmc.plants.two_link import (
    two_link_accel,
    two_link_inverse_dynamics,
    two_link_mass,
    two_link_regressor,
)

ANGLE = st.floats(-2 * math.pi, 2 * math.pi)
RATE = st.floats(-20.0, 20.0)
ACC = st.floats(-200.0, 200.0)
PAYLOAD = st.floats(0.0, 1.0)
VEC = st.tuples(RATE, RATE).map(np.array)
Q = st.tuples(ANGLE, ANGLE).map(np.array)
QDD = st.tuples(ACC, ACC).map(np.array)


@st.composite
def arms(draw):
    """Random arms: masses 0.01..1 kg, lengths 0.05..0.5 m, inertias 1e-7..1e-2 kg m^2.

    Inertias are kept > 0 so that M(q) is never singular (a link 2 with zero inertia about
    the elbow is rejected by TwoLinkArm, see test_singular_mass_matrix_rejected).
    """
    l1, l2 = draw(st.floats(0.05, 0.5)), draw(st.floats(0.05, 0.5))
    mass, inertia = st.floats(0.01, 1.0), st.floats(1e-7, 1e-2)
    return TwoLinkArm(
        m1=draw(mass), m2=draw(mass), I1=draw(inertia), I2=draw(inertia),
        l1=l1, l2=l2, l1c=draw(st.floats(0.0, 1.0)) * l1, l2c=draw(st.floats(0.0, 1.0)) * l2,
        Im1=draw(inertia), Im2=draw(inertia), IM2=draw(inertia), mb2=draw(mass),
        g=draw(st.floats(0.0, 20.0)), payload=draw(PAYLOAD),
    )


def scale(*terms):
    """Size of a sum of terms, for relative tolerances: sum of absolute values, >= 1e-300."""
    return max(sum(float(np.max(np.abs(t))) for t in terms), 1e-300)


# ------------------------------------------------------------------ structure
def test_is_manipulator_and_defaults_are_paper_values():
    arm = TwoLinkArm()
    assert isinstance(arm, Manipulator) and arm.n == 2
    # Paper section 5 parameter table (spec/paper.md section 5).
    paper = dict(m1=0.064, m2=0.039, I1=1.93e-4, I2=6.63e-5, l1=0.117, l2=0.105, l1c=0.055,
                 l2c=0.037, Im1=6.16e-5, Im2=3.64e-6, IM2=1.8e-4, mb2=0.54, g=9.81, payload=0.2)
    assert dataclasses.asdict(arm) == paper
    assert arm.parameter_names == ("J1", "J2", "mr2", "mr1", "m_p")
    np.testing.assert_array_equal(arm.consts, [0.117, 0.105, 9.81])
    with pytest.raises(dataclasses.FrozenInstanceError):
        arm.m1 = 1.0


@settings(max_examples=300, deadline=None)
@given(arm=arms(), q=Q)
def test_mass_matrix_symmetric_positive_definite(arm, q):
    m = arm.inertia(q)
    assert np.array_equal(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    np.linalg.cholesky(m)


@settings(max_examples=300, deadline=None)
@given(arm=arms(), q=Q, qd=VEC)
def test_mdot_minus_2c_skew_symmetric(arm, q, qd):
    # dM/dt = d/d eps M(q + eps qd) at 0, central difference; error O(eps^2 |qd|^3 h) + O(u/eps).
    eps = 1e-6
    mdot = (arm.inertia(q + eps * qd) - arm.inertia(q - eps * qd)) / (2 * eps)
    n = mdot - 2 * arm.coriolis(q, qd)
    tol = 1e-7 * scale(arm.inertia(q)) * max(1.0, float(np.max(np.abs(qd))))
    np.testing.assert_allclose(n + n.T, 0.0, atol=tol)
    # The Christoffel C also satisfies dM/dt = C + C^T exactly (same identity, other half).
    np.testing.assert_allclose(mdot, arm.coriolis(q, qd) + arm.coriolis(q, qd).T, atol=tol)


@settings(max_examples=300, deadline=None)
@given(arm=arms(), q=Q, qd=VEC, v=VEC, vd=QDD)
def test_regressor_times_p_is_inverse_dynamics(arm, q, qd, v, vd):
    m, c, g = arm.inertia(q), arm.coriolis(q, qd), arm.gravload(q)
    rhs = m @ vd + c @ v + g
    h = arm.regressor(q, qd, v, vd)
    assert h.shape == (2, 5)
    tol = 1e-12 * scale(m @ vd, c @ v, g)
    np.testing.assert_allclose(h @ arm.parameters, rhs, rtol=0, atol=tol)
    # The m_p column is the payload derivative: H(p + dm e_mp) = inverse dynamics at payload + dm.
    heavier = arm.with_payload(arm.payload + 0.1)
    m2, c2, g2 = heavier.inertia(q), heavier.coriolis(q, qd), heavier.gravload(q)
    np.testing.assert_allclose(m2 @ vd + c2 @ v + g2 - rhs, 0.1 * h[:, 4], rtol=0,
                               atol=1e-12 * scale(m2 @ vd, c2 @ v, g2))


# ------------------------------------------------------------------ kernels vs methods
@settings(max_examples=300, deadline=None)
@given(arm=arms(), q=Q, qd=VEC, v=VEC, vd=QDD)
def test_kernels_match_methods(arm, q, qd, v, vd):
    p, consts = arm.parameters, arm.consts
    m, c, g = arm.inertia(q), arm.coriolis(q, qd), arm.gravload(q)
    mk = np.empty((2, 2))
    two_link_mass(q, p, consts, mk)
    np.testing.assert_allclose(mk, m, rtol=0, atol=1e-13 * scale(m))
    out = np.empty(2)
    two_link_inverse_dynamics(q, qd, v, vd, p, consts, out)
    np.testing.assert_allclose(out, m @ vd + c @ v + g, rtol=0,
                               atol=1e-13 * scale(m @ vd, c @ v, g))
    hk = np.empty((2, 5))
    two_link_regressor(q, qd, v, vd, consts, hk)
    h = arm.regressor(q, qd, v, vd)
    np.testing.assert_allclose(hk, h, rtol=0, atol=1e-13 * scale(h))
    two_link_accel(q, qd, vd, p, consts, out)  # vd used as a torque here
    acc = arm.accel(q, qd, vd)
    # Cramer vs LU on a 2x2: relative error bounded by cond(M) u.
    np.testing.assert_allclose(out, acc, rtol=0,
                               atol=1e-13 * np.linalg.cond(m) * scale(acc))


def test_accel_then_inverse_dynamics_round_trip():
    arm = TwoLinkArm()
    rng = np.random.default_rng(1)
    for _ in range(50):
        q, qd, tau = rng.uniform(-3, 3, 2), rng.uniform(-10, 10, 2), rng.uniform(-4, 4, 2)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qd, arm.accel(q, qd, tau)),
                                   tau, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ batching
def test_batching_rule():
    arm = TwoLinkArm(payload=0.27)
    rng = np.random.default_rng(2)
    q, qd, v, vd = (rng.uniform(-3, 3, (7, 2)) for _ in range(4))
    pairs = [
        (arm.inertia(q), lambda b: arm.inertia(q[b])),
        (arm.coriolis(q, qd), lambda b: arm.coriolis(q[b], qd[b])),
        (arm.gravload(q), lambda b: arm.gravload(q[b])),
        (arm.accel(q, qd, v), lambda b: arm.accel(q[b], qd[b], v[b])),
        (arm.regressor(q, qd, v, vd), lambda b: arm.regressor(q[b], qd[b], v[b], vd[b])),
        (arm.energy(q, qd), lambda b: arm.energy(q[b], qd[b])),
        (arm.inverse_dynamics(q, qd, v, vd), lambda b: arm.inverse_dynamics(q[b], qd[b], v[b], vd[b])),
        (arm.forward_kinematics(q), lambda b: arm.forward_kinematics(q[b])),
    ]
    for batched, single in pairs:
        assert len(batched) == 7
        for b in range(7):
            np.testing.assert_allclose(batched[b], single(b), rtol=1e-15, atol=1e-300)
    assert isinstance(arm.energy(q[0], qd[0]), float)


def test_fields_are_normalised_to_float():
    arm = TwoLinkArm(m1=np.float32(0.5), payload=1)
    assert type(arm.m1) is float and type(arm.payload) is float and arm.payload == 1.0


# ------------------------------------------------------------------ kinematics and gravity
def test_forward_kinematics():
    arm = TwoLinkArm()
    # Hanging down (paper section 7 initial state): tip at (0, -(l1 + l2)).
    np.testing.assert_allclose(arm.forward_kinematics([-np.pi / 2, 0.0]), [0, -0.222], atol=1e-15)
    np.testing.assert_allclose(arm.elbow_position([0.0, 1.0]), [0.117, 0.0], atol=1e-15)
    np.testing.assert_allclose(arm.forward_kinematics([0.0, np.pi / 2]), [0.117, 0.105], atol=1e-15)
    assert arm.forward_kinematics(np.zeros((3, 4, 2))).shape == (3, 4, 2)


def test_gravload_is_gradient_of_potential():
    # g(q) = dV/dq with V = energy(q, 0); V itself is written from mass-centre heights.
    arm = TwoLinkArm()
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(20):
        q = rng.uniform(-3, 3, 2)
        grad = [(arm.energy(q + eps * e, [0, 0]) - arm.energy(q - eps * e, [0, 0])) / (2 * eps)
                for e in np.eye(2)]
        np.testing.assert_allclose(grad, arm.gravload(q), rtol=0, atol=1e-8)


# ------------------------------------------------------------------ Pinocchio
def _inertial(mass, xyz, izz):
    mass, xyz, izz = float(mass), float(xyz), float(izz)
    # Ixx, Iyy do not enter planar z-axis dynamics; Pinocchio accepts zeros.
    return (f'<inertial><origin xyz="{xyz!r} 0 0" rpy="0 0 0"/><mass value="{mass!r}"/>'
            f'<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="{izz!r}"/></inertial>')


def _fixed(name, parent, x):
    x = float(x)
    return (f'<joint name="{name}_fix" type="fixed"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="{x!r} 0 0" rpy="0 0 0"/></joint>')


def _revolute(name, parent, child, x):
    x = float(x)
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x!r} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-100" upper="100" effort="100" velocity="100"/></joint>')


def pinocchio_model(arm):
    """The arm of paper section 5 as a URDF; fixed child links are merged by Pinocchio."""
    urdf = f"""<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  {_revolute("joint1", "base", "link1", 0.0)}
  <link name="link1">{_inertial(arm.m1, arm.l1c, arm.I1)}</link>
  {_fixed("rotor1", "link1", 0.0)}
  <link name="rotor1">{_inertial(0.0, 0.0, arm.Im1)}</link>
  {_fixed("stator2", "link1", arm.l1)}
  <link name="stator2">{_inertial(arm.mb2, 0.0, arm.IM2)}</link>
  {_revolute("joint2", "link1", "link2", arm.l1)}
  <link name="link2">{_inertial(arm.m2, arm.l2c, arm.I2)}</link>
  {_fixed("rotor2", "link2", 0.0)}
  <link name="rotor2">{_inertial(0.0, 0.0, arm.Im2)}</link>
  {_fixed("payload", "link2", arm.l2)}
  <link name="payload">{_inertial(arm.payload, 0.0, 0.0)}</link>
</robot>"""
    model = pin.buildModelFromXML(urdf)
    model.gravity.linear = np.array([0.0, -arm.g, 0.0])
    assert model.nq == model.nv == 2
    return model, model.createData()


def _close(ours, ref, scale):
    """Agreement to 1e-10 relative to the physical size ``scale`` of the quantity (and never looser
    than 1e-10 absolute at the paper arm's magnitudes): small arms are held to their own scale."""
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10 * min(scale, 1.0) + 1e-12 * scale + 1e-300)


def _compare_with_pinocchio(arm, q, qd, tau):
    model, data = pinocchio_model(arm)
    m_pin = pin.crba(model, data, q)
    m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T  # crba fills the upper triangle
    m_size = float(np.max(np.abs(m_pin)))
    v = max(float(np.max(np.abs(qd))), 1e-3)
    g_size = arm.g * (arm.m1 + arm.m2 + arm.mb2 + arm.payload) * (arm.l1 + arm.l2)
    _close(arm.inertia(q), m_pin, m_size)
    g_pin = pin.computeGeneralizedGravity(model, data, q)
    _close(arm.gravload(q), g_pin, g_size)
    cqd_pin = pin.nonLinearEffects(model, data, q, qd) - g_pin
    # nonLinearEffects - gravity cancels to about eps * |g|: the scale includes a share of |g|
    _close(arm.coriolis(q, qd) @ qd, cqd_pin, m_size * v * v + 1e-4 * g_size)
    c_pin = pin.computeCoriolisMatrix(model, data, q, qd)
    _close(arm.coriolis(q, qd), c_pin, m_size * v)
    a_pin = pin.aba(model, data, q, qd, tau)
    acc = arm.accel(q, qd, tau)
    np.testing.assert_allclose(acc, a_pin, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(acc))))


@pytest.mark.parametrize("payload", [0.1, 0.2, 0.3])
def test_against_pinocchio_paper_arm(payload):
    arm = TwoLinkArm(payload=payload)
    rng = np.random.default_rng(4)
    for _ in range(100):
        _compare_with_pinocchio(arm, rng.uniform(-np.pi, np.pi, 2), rng.uniform(-20, 20, 2),
                                rng.uniform(-4, 4, 2))


@settings(max_examples=100, deadline=None)
@given(arm=arms(), q=Q, qd=VEC, tau=VEC)
def test_against_pinocchio_random_arms(arm, q, qd, tau):
    _compare_with_pinocchio(arm, q, qd, tau)


# ------------------------------------------------------------------ energy
@pytest.mark.parametrize("payload", [0.1, 0.3])
def test_energy_conserved_unforced(payload):
    arm = TwoLinkArm(payload=payload)

    def rhs(t, x):
        return np.concatenate([x[2:], arm.accel(x[:2], x[2:], np.zeros(2))])

    x0 = np.array([-np.pi / 2 + 0.8, 0.5, 2.0, -3.0])
    sol = solve_ivp(rhs, (0.0, 2.0), x0, method="DOP853", rtol=1e-11, atol=1e-12,
                    dense_output=False, t_eval=np.linspace(0.0, 2.0, 401))
    assert sol.success
    e = arm.energy(sol.y[:2].T, sol.y[2:].T)
    kinetic = e - arm.energy(sol.y[:2].T, np.zeros_like(sol.y[2:].T))
    # Drift relative to the energy that is exchanged between kinetic and potential form.
    drift = np.max(np.abs(e - e[0])) / np.max(kinetic)
    assert drift < 1e-8
    assert np.ptp(kinetic) > 0.1 * np.max(kinetic)  # the motion really exchanges energy


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "field, value, fragment",
    [("m1", -1.0, "TwoLinkArm.m1 = -1.0 is invalid: must be >= 0"),
     ("payload", -0.1, "TwoLinkArm.payload = -0.1"),
     ("I2", -1e-5, "TwoLinkArm.I2"),
     ("l1", 0.0, "TwoLinkArm.l1 = 0.0 is invalid: must be > 0"),
     ("l1c", 0.2, "TwoLinkArm.l1c = 0.2 is invalid: must be in [0, l1]"),
     ("l2c", -0.01, "TwoLinkArm.l2c"),
     ("g", math.inf, "TwoLinkArm.g = inf is invalid: must be finite"),
     ("mb2", math.nan, "TwoLinkArm.mb2 = nan"),
     ("m2", "heavy", "TwoLinkArm.m2")],
)
def test_invalid_fields(field, value, fragment):
    with pytest.raises(ValueError) as excinfo:
        TwoLinkArm(**{field: value})
    assert fragment in str(excinfo.value)


def test_with_payload_validates_and_keeps_original():
    arm = TwoLinkArm()
    heavier = arm.with_payload(0.3)
    assert heavier.payload == 0.3 and arm.payload == 0.2
    np.testing.assert_array_equal(heavier.parameters[:4], arm.parameters[:4])
    with pytest.raises(ValueError, match="payload"):
        arm.with_payload(-1.0)


def test_singular_mass_matrix_rejected():
    with pytest.raises(ValueError, match="singular mass matrix"):
        TwoLinkArm(m2=0.0, I2=0.0, Im2=0.0, payload=0.0)


@pytest.mark.parametrize(
    "call, name",
    [(lambda a: a.inertia([0.0, 0.0, 0.0]), "q"),
     (lambda a: a.gravload([[[0.0, 0.0]]]), "q"),
     (lambda a: a.coriolis([0.0, np.nan], [0.0, 0.0]), "q"),
     (lambda a: a.coriolis([0.0, 0.0], [0.0]), "qd"),
     (lambda a: a.accel([0.0, 0.0], [0.0, 0.0], [np.inf, 0.0]), "tau"),
     (lambda a: a.accel([0.0, 0.0], [0.0, 0.0], [[0.0, 0.0]]), "tau"),
     (lambda a: a.regressor([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, np.nan]), "vd"),
     (lambda a: a.energy([0.0, 0.0], [1.0, 2.0, 3.0]), "qd"),
     (lambda a: a.forward_kinematics([1.0]), "q")],
)
def test_bad_arguments(call, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        call(TwoLinkArm())
