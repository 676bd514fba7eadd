"""Two-link direct-drive arm in the vertical plane (Lu, Chiu, Chen 2010, section 5).

Two routes to the same dynamics live here on purpose:

* the methods of :class:`TwoLinkArm`, written from the physical fields with the
  spec's formulas (readable, batched, input-checked);
* the module-level numba kernels ``two_link_*``, written from the parameter
  vector p and ``consts = [l1, l2, g]`` (no allocation; used in the simulator's
  inner loop and by the controller with an estimate p_hat).

The tests compare the two routes with each other and with Pinocchio.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from typing import NamedTuple

import numpy as np
from .._jit import jit
from .._registry import param, register
from .base import Manipulator, as_joint_array

__all__ = [
    "TwoLinkArm",
    "TwoLinkModel",
    "two_link_accel",
    "two_link_fk",
    "two_link_inverse_dynamics",
    "two_link_mass",
    "two_link_regressor",
]

_MASSES = ("m1", "m2", "mb2", "payload")
_INERTIAS = ("I1", "I2", "Im1", "Im2", "IM2")


@dataclass(frozen=True, slots=True)
class TwoLinkArm(Manipulator):
    r"""Planar two-link arm with a point payload at the tip, gravity along -y.

    Joint 1 is at the origin; q1 is measured from the +x axis, q2 relative to
    link 1. Defaults are the experimental arm of Lu, Chiu, Chen, "Time-varying
    sliding-mode control for finite-time convergence", Electrical Engineering 92
    (2010) 257-268, section 5 (SI units).

    Parameters
    ----------
    m1, m2 : float
        Link masses [kg], >= 0.
    I1, I2 : float
        Link inertias about their mass centres [kg m^2], >= 0.
    l1, l2 : float
        Link lengths [m], > 0.
    l1c, l2c : float
        Joint-to-mass-centre distances [m], in ``[0, l1]`` and ``[0, l2]``.
    Im1, Im2 : float
        Rotor inertias of motors 1 and 2 [kg m^2], >= 0.
    IM2 : float
        Stator inertia of motor 2 (at the elbow, fixed to link 1) [kg m^2], >= 0.
    mb2 : float
        Stator mass of motor 2 [kg], >= 0.
    g : float
        Gravitational acceleration [m/s^2], finite.
    payload : float
        Point mass m_p at the tip of link 2 [kg], >= 0 (paper: 0.1 to 0.3).

    Notes
    -----
    With m_p the payload and h = (m2 l2c + m_p l2) l1 (paper section 5):

    .. math::

        M_{11} &= m_1 l_{1c}^2 + I_1 + I_{m1} + (m_2 + m_{b2} + m_p) l_1^2
                  + m_2 l_{2c}^2 + I_2 + I_{m2} + I_{M2} + m_p l_2^2 + 2 h \cos q_2 \\
        M_{12} &= M_{21} = m_2 l_{2c}^2 + I_2 + I_{m2} + m_p l_2^2 + h \cos q_2 \\
        M_{22} &= m_2 l_{2c}^2 + I_2 + I_{m2} + m_p l_2^2 \\
        C &= \begin{bmatrix} -h \dot q_2 \sin q_2 & -h (\dot q_1 + \dot q_2) \sin q_2 \\
                             h \dot q_1 \sin q_2 & 0 \end{bmatrix}
             \quad \text{(Christoffel form)} \\
        g_2 &= g (m_2 l_{2c} + m_p l_2) \cos(q_1 + q_2) \\
        g_1 &= g (m_1 l_{1c} + m_2 l_1 + m_{b2} l_1 + m_p l_1) \cos q_1 + g_2

    The parameter vector p (m = 5) is linear in the payload:
    ``J1 = m1 l1c^2 + I1 + Im1 + (m2 + mb2) l1^2 + IM2``,
    ``J2 = m2 l2c^2 + I2 + Im2``, ``mr2 = m2 l2c``,
    ``mr1 = m1 l1c + (m2 + mb2) l1``, ``m_p = payload``. The ``m_p`` column of
    the regressor is ``l1^2 H[:, J1] + l2^2 H[:, J2] + l2 H[:, mr2] + l1 H[:, mr1]``
    (the columns are linearly dependent by design; the controller uses the
    ``m_p`` column for its switching gain, paper eq. (6)).

    Examples
    --------
    >>> arm = TwoLinkArm()
    >>> arm.parameter_names
    ('J1', 'J2', 'mr2', 'mr1', 'm_p')
    >>> arm.inertia([0.0, 0.0]).shape
    (2, 2)
    >>> arm.with_payload(0.3).payload
    0.3
    """

    m1: float = param(0.064, unit="kg", doc="mass of link 1", lo=0)
    m2: float = param(0.039, unit="kg", doc="mass of link 2", lo=0)
    I1: float = param(1.93e-4, unit="kg m^2", doc="inertia of link 1 about its mass centre", lo=0)
    I2: float = param(6.63e-5, unit="kg m^2", doc="inertia of link 2 about its mass centre", lo=0)
    l1: float = param(0.117, unit="m", doc="length of link 1", lo=0, lo_open=True)
    l2: float = param(0.105, unit="m", doc="length of link 2", lo=0, lo_open=True)
    l1c: float = param(0.055, unit="m", doc="joint 1 to mass centre of link 1", lo=0)
    l2c: float = param(0.037, unit="m", doc="joint 2 to mass centre of link 2", lo=0)
    Im1: float = param(6.16e-5, unit="kg m^2", doc="rotor inertia of motor 1", lo=0)
    Im2: float = param(3.64e-6, unit="kg m^2", doc="rotor inertia of motor 2", lo=0)
    IM2: float = param(1.8e-4, unit="kg m^2", doc="stator inertia of motor 2", lo=0)
    mb2: float = param(0.54, unit="kg", doc="stator mass of motor 2 (at the elbow)", lo=0)
    g: float = param(9.81, unit="m/s^2", doc="gravitational acceleration (along -y)")
    payload: float = param(0.2, unit="kg", doc="true point payload m_p at the tip (the plant's; the model's is controller.model_payload)", lo=0)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float, np.integer, np.floating)) or isinstance(
                value, bool
            ):
                raise ValueError(
                    f"TwoLinkArm.{f.name} = {value!r} is invalid: must be a real number"
                )
            if not math.isfinite(value):
                raise ValueError(f"TwoLinkArm.{f.name} = {value!r} is invalid: must be finite")
            object.__setattr__(self, f.name, float(value))  # normalise ints / numpy scalars
        for name in _MASSES + _INERTIAS + ("l1", "l2"):
            value, positive = getattr(self, name), name in ("l1", "l2")
            if value < 0 or (positive and value == 0):
                rule = "> 0" if positive else ">= 0"
                raise ValueError(f"TwoLinkArm.{name} = {value!r} is invalid: must be {rule}")
        for name, length in (("l1c", "l1"), ("l2c", "l2")):
            value, bound = getattr(self, name), getattr(self, length)
            if not 0 <= value <= bound:
                raise ValueError(
                    f"TwoLinkArm.{name} = {value!r} is invalid: must be in "
                    f"[0, {length}] = [0, {bound!r}]"
                )
        # M(q) > 0 for all q  <=>  M22 > 0 and det M = th1 th2 - h^2 cos^2 q2 > 0 (worst at q2 = 0).
        # Cauchy-Schwarz gives th1 th2 >= h^2, so only degenerate arms (e.g. a link 2 with no
        # inertia about the elbow) fail this.
        j1, j2, mr2, _, mp = self.parameters
        th1, th2 = j1 + mp * self.l1**2, j2 + mp * self.l2**2
        h = (mr2 + mp * self.l2) * self.l1
        if not (th2 > 0 and th1 * th2 > h * h):
            raise ValueError(
                "TwoLinkArm fields give a singular mass matrix: need "
                f"M22 = {float(th2)!r} > 0 and det M at q2 = 0, {float(th1 * th2 - h * h)!r}, > 0"
            )

    # ------------------------------------------------------------------ parameters
    @property
    def n(self) -> int:
        """Number of joints, 2."""
        return 2

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """``('J1', 'J2', 'mr2', 'mr1', 'm_p')``."""
        return ("J1", "J2", "mr2", "mr1", "m_p")

    @property
    def parameters(self) -> np.ndarray:
        """Parameter vector p, shape (5,): ``[J1, J2, mr2, mr1, m_p]`` (see Notes)."""
        return np.array(
            [
                self.m1 * self.l1c**2 + self.I1 + self.Im1 + (self.m2 + self.mb2) * self.l1**2
                + self.IM2,
                self.m2 * self.l2c**2 + self.I2 + self.Im2,
                self.m2 * self.l2c,
                self.m1 * self.l1c + (self.m2 + self.mb2) * self.l1,
                self.payload,
            ]
        )

    @property
    def consts(self) -> np.ndarray:
        """Known constants of the kernels, shape (3,): ``[l1, l2, g]``."""
        return np.array([self.l1, self.l2, self.g])

    def with_payload(self, payload: float) -> "TwoLinkArm":
        """Return the same arm with tip payload ``payload`` [kg] (validated)."""
        return dataclasses.replace(self, payload=payload)

    def compiled(self) -> "TwoLinkModel":
        """The compiled model: p and ``consts = (l1, l2, g)`` for the ``two_link_*`` kernels."""
        return TwoLinkModel(self.parameters, self.consts)

    def to_dict(self) -> dict:
        """The fields as plain floats (``TwoLinkArm(**d)`` rebuilds the arm)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    # ------------------------------------------------------------------ dynamics
    def _h(self) -> float:
        return (self.m2 * self.l2c + self.payload * self.l2) * self.l1

    def inertia(self, q) -> np.ndarray:
        q = as_joint_array(q, "q", 2)
        mp, c2 = self.payload, np.cos(q[..., 1])
        h = self._h()
        m22 = self.m2 * self.l2c**2 + self.I2 + self.Im2 + mp * self.l2**2
        m11 = (
            self.m1 * self.l1c**2 + self.I1 + self.Im1 + (self.m2 + self.mb2 + mp) * self.l1**2
            + m22 + self.IM2 + 2.0 * h * c2
        )
        m12 = m22 + h * c2
        m22 = np.broadcast_to(m22, c2.shape)
        return np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)

    def coriolis(self, q, qd) -> np.ndarray:
        q = as_joint_array(q, "q", 2)
        qd = _same_shape(as_joint_array(qd, "qd", 2), q, "qd")
        hs = self._h() * np.sin(q[..., 1])
        qd1, qd2 = qd[..., 0], qd[..., 1]
        row1 = np.stack([-hs * qd2, -hs * (qd1 + qd2)], -1)
        row2 = np.stack([hs * qd1, np.zeros_like(qd1)], -1)
        return np.stack([row1, row2], -2)

    def gravload(self, q) -> np.ndarray:
        q = as_joint_array(q, "q", 2)
        mp = self.payload
        g2 = self.g * (self.m2 * self.l2c + mp * self.l2) * np.cos(q[..., 0] + q[..., 1])
        g1 = (
            self.g * (self.m1 * self.l1c + self.m2 * self.l1 + self.mb2 * self.l1 + mp * self.l1)
            * np.cos(q[..., 0]) + g2
        )
        return np.stack([g1, g2], -1)

    def accel(self, q, qd, tau) -> np.ndarray:
        q = as_joint_array(q, "q", 2)
        qd = _same_shape(as_joint_array(qd, "qd", 2), q, "qd")
        tau = _same_shape(as_joint_array(tau, "tau", 2), q, "tau")
        rhs = tau - np.einsum("...ij,...j->...i", self.coriolis(q, qd), qd) - self.gravload(q)
        return np.linalg.solve(self.inertia(q), rhs[..., None])[..., 0]

    def regressor(self, q, qd, v, vd) -> np.ndarray:
        q = as_joint_array(q, "q", 2)
        qd = _same_shape(as_joint_array(qd, "qd", 2), q, "qd")
        v = _same_shape(as_joint_array(v, "v", 2), q, "v")
        vd = _same_shape(as_joint_array(vd, "vd", 2), q, "vd")
        l1, l2, g = self.l1, self.l2, self.g
        c1, c2, s2 = np.cos(q[..., 0]), np.cos(q[..., 1]), np.sin(q[..., 1])
        c12 = np.cos(q[..., 0] + q[..., 1])
        zero = np.zeros_like(c1)
        # Coefficients of J1, J2, mr2, mr1 in M vd + C v + g (rows: joint 1, joint 2).
        col_j1 = np.stack([vd[..., 0], zero], -1)
        col_j2 = np.stack([vd[..., 0] + vd[..., 1]] * 2, -1)
        col_mr2 = np.stack(
            [
                l1 * (c2 * (2.0 * vd[..., 0] + vd[..., 1])
                      - s2 * (qd[..., 1] * v[..., 0] + (qd[..., 0] + qd[..., 1]) * v[..., 1]))
                + g * c12,
                l1 * (c2 * vd[..., 0] + s2 * qd[..., 0] * v[..., 0]) + g * c12,
            ],
            -1,
        )
        col_mr1 = np.stack([g * c1, zero], -1)
        col_mp = l1**2 * col_j1 + l2**2 * col_j2 + l2 * col_mr2 + l1 * col_mr1
        return np.stack([col_j1, col_j2, col_mr2, col_mr1, col_mp], -1)

    def energy(self, q, qd):
        q = as_joint_array(q, "q", 2)
        qd = _same_shape(as_joint_array(qd, "qd", 2), q, "qd")
        kinetic = 0.5 * np.einsum("...i,...ij,...j->...", qd, self.inertia(q), qd)
        s1, s12 = np.sin(q[..., 0]), np.sin(q[..., 0] + q[..., 1])
        # Heights of link-1 centre, motor-2 stator, link-2 centre, payload.
        potential = self.g * (
            self.m1 * self.l1c * s1 + self.mb2 * self.l1 * s1
            + self.m2 * (self.l1 * s1 + self.l2c * s12)
            + self.payload * (self.l1 * s1 + self.l2 * s12)
        )
        e = kinetic + potential
        return float(e) if e.ndim == 0 else e

    # ------------------------------------------------------------------ kinematics
    def elbow_position(self, q) -> np.ndarray:
        """Elbow (joint 2) position in the plane.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].

        Returns
        -------
        ndarray, shape (..., 2)
            ``(l1 cos q1, l1 sin q1)`` [m], joint 1 at the origin.
        """
        q = _planar_angles(q)
        return self.l1 * np.stack([np.cos(q[..., 0]), np.sin(q[..., 0])], -1)

    def forward_kinematics(self, q) -> np.ndarray:
        """Tip position in the plane (x along the horizontal, y up, gravity along -y).

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].

        Returns
        -------
        ndarray, shape (..., 2)
            ``(l1 cos q1 + l2 cos(q1 + q2), l1 sin q1 + l2 sin(q1 + q2))`` [m].

        Examples
        --------
        >>> TwoLinkArm().forward_kinematics([-np.pi / 2, 0.0]).round(3)
        array([ 0.   , -0.222])
        """
        return two_link_fk(_planar_angles(q), self.l1, self.l2)


def two_link_fk(q, l1: float, l2: float) -> np.ndarray:
    """Tip position of the two-link arm of paper.md section 5.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles in rad: q1 from the +x axis, q2 relative to link 1.
    l1, l2 : float
        Link lengths in m.

    Returns
    -------
    p : ndarray, shape (..., 2)
        ``(l1 cos q1 + l2 cos(q1 + q2), l1 sin q1 + l2 sin(q1 + q2))`` in m.
    """
    q = np.asarray(q, dtype=float)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    return np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)], axis=-1)



# The dynamics methods document themselves through the base class's docstrings.
for _name in ('inertia', 'coriolis', 'gravload', 'accel', 'regressor', 'energy'):
    getattr(TwoLinkArm, _name).__doc__ = getattr(Manipulator, _name).__doc__


def _same_shape(a: np.ndarray, ref: np.ndarray, name: str) -> np.ndarray:
    if a.shape != ref.shape:
        raise ValueError(f"{name} must have the shape of q, {ref.shape}, got {a.shape}")
    return a


def _planar_angles(q) -> np.ndarray:
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 2:
        raise ValueError(f"q must have shape (..., 2), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"q must be finite, got {a!r}")
    return a


# ---------------------------------------------------------------------- kernels
@jit(inner=True)
def _thetas_from(p, l1, l2):
    """Payload-inclusive ``(theta1, theta2, theta3, theta4)`` from p = [J1, J2, mr2, mr1, m_p]."""
    mp = p[4]
    return p[0] + mp * l1 * l1, p[1] + mp * l2 * l2, p[2] + mp * l2, p[3] + mp * l1


@jit(inner=True)
def two_link_mass(q, p, consts, M):
    """Write the mass matrix M(q) into ``M``, shape (2, 2).

    Parameters
    ----------
    q : ndarray, shape (2,)
    p : ndarray, shape (5,)
        ``[J1, J2, mr2, mr1, m_p]`` (true or estimated).
    consts : ndarray, shape (3,)
        ``[l1, l2, g]``.
    M : ndarray, shape (2, 2)
        Output.
    """
    l1 = consts[0]
    th1, th2, th3, _ = _thetas_from(p, l1, consts[1])
    hc = th3 * l1 * math.cos(q[1])
    M[0, 0] = th1 + th2 + 2.0 * hc
    M[0, 1] = th2 + hc
    M[1, 0] = th2 + hc
    M[1, 1] = th2


@jit(inner=True)
def _bias(q, qd, v, th3, th4, l1, g):
    """``C(q, qd) v + g(q)`` as two scalars."""
    h = th3 * l1
    s2 = math.sin(q[1])
    g2 = g * th3 * math.cos(q[0] + q[1])
    b1 = -h * s2 * (qd[1] * v[0] + (qd[0] + qd[1]) * v[1]) + g * th4 * math.cos(q[0]) + g2
    b2 = h * s2 * qd[0] * v[0] + g2
    return b1, b2


@jit
def two_link_inverse_dynamics(q, qd, v, vd, p, consts, out):
    """Write ``M(q) vd + C(q, qd) v + g(q)`` into ``out``, shape (2,).

    Parameters
    ----------
    q, qd, v, vd : ndarray, shape (2,)
    p : ndarray, shape (5,)
    consts : ndarray, shape (3,)
        ``[l1, l2, g]``.
    out : ndarray, shape (2,)
        Output torques [N m].
    """
    l1, g = consts[0], consts[2]
    th1, th2, th3, th4 = _thetas_from(p, l1, consts[1])
    hc = th3 * l1 * math.cos(q[1])
    b1, b2 = _bias(q, qd, v, th3, th4, l1, g)
    out[0] = (th1 + th2 + 2.0 * hc) * vd[0] + (th2 + hc) * vd[1] + b1
    out[1] = (th2 + hc) * vd[0] + th2 * vd[1] + b2


@jit(inner=True)
def two_link_accel(q, qd, tau, p, consts, out):
    """Write the forward dynamics ``q'' = M^-1 (tau - C qd - g)`` into ``out``, shape (2,).

    Parameters
    ----------
    q, qd, tau : ndarray, shape (2,)
    p : ndarray, shape (5,)
    consts : ndarray, shape (3,)
        ``[l1, l2, g]``.
    out : ndarray, shape (2,)
        Output accelerations [rad/s^2]. The 2x2 system is solved by Cramer's rule.
    """
    l1, g = consts[0], consts[2]
    th1, th2, th3, th4 = _thetas_from(p, l1, consts[1])
    hc = th3 * l1 * math.cos(q[1])
    m11, m12, m22 = th1 + th2 + 2.0 * hc, th2 + hc, th2
    b1, b2 = _bias(q, qd, qd, th3, th4, l1, g)
    r1, r2 = tau[0] - b1, tau[1] - b2
    det = m11 * m22 - m12 * m12
    out[0] = (m22 * r1 - m12 * r2) / det
    out[1] = (m11 * r2 - m12 * r1) / det


@jit(inner=True)
def two_link_regressor(q, qd, v, vd, consts, H):
    """Write the regressor H(q, qd, v, vd) into ``H``, shape (2, 5), columns as p.

    Parameters
    ----------
    q, qd, v, vd : ndarray, shape (2,)
    consts : ndarray, shape (3,)
        ``[l1, l2, g]``.
    H : ndarray, shape (2, 5)
        Output; ``H @ p == M vd + C v + g``.
    """
    l1, l2, g = consts[0], consts[1], consts[2]
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    c12 = math.cos(q[0] + q[1])
    H[0, 0] = vd[0]
    H[1, 0] = 0.0
    H[0, 1] = vd[0] + vd[1]
    H[1, 1] = vd[0] + vd[1]
    H[0, 2] = l1 * (2.0 * c2 * vd[0] + c2 * vd[1] - s2 * (qd[1] * v[0] + (qd[0] + qd[1]) * v[1]))
    H[0, 2] += g * c12
    H[1, 2] = l1 * (c2 * vd[0] + s2 * qd[0] * v[0]) + g * c12
    H[0, 3] = g * math.cos(q[0])
    H[1, 3] = 0.0
    for i in range(2):
        H[i, 4] = l1 * l1 * H[i, 0] + l2 * l2 * H[i, 1] + l2 * H[i, 2] + l1 * H[i, 3]


# ---------------------------------------------------------------------- compiled interface
class TwoLinkModel(NamedTuple):
    """Compiled model of :class:`TwoLinkArm`: p = [J1, J2, mr2, mr1, m_p], consts = [l1, l2, g]."""

    p: np.ndarray
    consts: np.ndarray


def _make_data(model):
    return np.empty(0)


def _accel(model, data, q, qd, tau, out):
    two_link_accel(q, qd, tau, model.p, model.consts, out)


def _mass(model, data, q, M):
    two_link_mass(q, model.p, model.consts, M)


def _gravity(model, data, q, out):
    l1, g = model.consts[0], model.consts[2]
    _, _, th3, th4 = _thetas_from(model.p, l1, model.consts[1])
    g2 = g * th3 * math.cos(q[0] + q[1])
    out[0] = g * th4 * math.cos(q[0]) + g2
    out[1] = g2


def _inverse_dynamics(model, data, q, qd, v, vd, out):
    two_link_inverse_dynamics(q, qd, v, vd, model.p, model.consts, out)


def _regressor(model, data, q, qd, v, vd, H):
    two_link_regressor(q, qd, v, vd, model.consts, H)


register("plant", "two_link", model=TwoLinkModel, make_data=_make_data, accel=_accel, mass=_mass, gravity=_gravity,
         inverse_dynamics=_inverse_dynamics, regressor=_regressor)(TwoLinkArm)
