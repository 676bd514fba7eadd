"""n-DOF rigid-body tree with a fixed base: the plant of (1) for an arm read from a URDF.

:class:`RigidTree` holds the tables of the tree (parents, joint types and axes, fixed
placements, inertial parameters of each body, gravity, a payload at a named frame, torque
and velocity limits); :func:`tvsmc.plants.urdf.from_urdf` builds one from a URDF. The
dynamics are the compiled kernels of :mod:`tvsmc.plants._tree_dynamics` (modified RNEA with
the Christoffel-consistent C, CRBA, forward dynamics by CRBA + Cholesky, the Slotine-Li
regressor); the NumPy methods call the same kernels.

Parameter vector (m = 10 n + 10): the 10 standard inertial parameters of each body,
``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` about the origin of its
joint frame (c the centre of mass, I the inertia about the frame origin, Pinocchio's
``Inertia.toDynamicParameters`` order), then the payload's 10 about the payload frame. The
payload is a rigid body fixed in that frame: mass ``payload``, centre ``payload_com`` and
inertia ``payload_inertia`` about its centre (both in the payload frame). ``H @ p`` covers
every parameter, so ``gamma_i = D_i + sum_j |H_ij| P_j`` of (6) may bound any subset.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._validation import as_float_array, fmt
from . import _tree_dynamics as td
from .base import Manipulator, as_joint_array

__all__ = ["RigidTree", "RigidTreeModel", "KERNELS", "JOINT_TYPES", "PARAMETER_SUFFIXES"]

#: Joint kinds of a tree; "continuous" is a revolute joint without position limits.
JOINT_TYPES = ("revolute", "continuous", "prismatic")
#: Names of the 10 inertial parameters of a body, in the order of p.
PARAMETER_SUFFIXES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


class RigidTreeModel(NamedTuple):
    """Compiled model of :class:`RigidTree` (arrays read by :mod:`tvsmc.plants._tree_dynamics`)."""

    p: np.ndarray           # (10 n + 10,) parameter vector
    parent: np.ndarray      # (n,) int64, -1 for the base
    jtype: np.ndarray       # (n,) int64: 0 revolute, 1 prismatic
    axis: np.ndarray        # (n, 3) unit joint axes, joint frame
    E: np.ndarray           # (n, 3, 3) fixed placement rotations (joint frame at q = 0 in the parent)
    r: np.ndarray           # (n, 3) fixed placement translations
    inertia: np.ndarray     # (n, 10) parameters of each body with the payload merged in
    gravity: np.ndarray     # (3,) gravitational acceleration in the base frame [m/s^2]
    payload_body: int       # body carrying the payload
    payload_T: np.ndarray   # (10, 10) payload parameters, payload frame -> body frame


def _payload_parameters(mass: float, com: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """[m, m c, I about the frame origin] of a body with inertia ``inertia`` about its centre ``com``."""
    io = inertia + mass * (float(com @ com) * np.eye(3) - np.outer(com, com))
    return np.array([mass, *(mass * com), io[0, 0], io[0, 1], io[1, 1], io[0, 2], io[1, 2], io[2, 2]])


def _consistency_error(pi: np.ndarray) -> str | None:
    """Why the parameters ``pi`` are not those of a physical body, or None.

    A body is physical when m >= 0 and its pseudo-inertia ``[[tr(I)/2 1 - I, h], [h^T, m]]``
    is positive semi-definite (Wensing, Kim, Slotine 2017, RA-L 3(1) 60-67).
    """
    m, h = pi[0], pi[1:4]
    I = np.array([[pi[4], pi[5], pi[7]], [pi[5], pi[6], pi[8]], [pi[7], pi[8], pi[9]]])
    if m < 0:
        return f"mass {float(m)!r} < 0"
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    lo = np.linalg.eigvalsh(J).min()
    if lo < -1e-12 * max(1.0, np.abs(J).max()):
        return f"pseudo-inertia not positive semi-definite (smallest eigenvalue {lo:.6g})"
    return None


@dataclass(frozen=True, slots=True, eq=False)
class RigidTree(Manipulator):
    r"""Rigid-body tree with a fixed base and one-degree-of-freedom joints.

    Usually built by :func:`tvsmc.plants.urdf.from_urdf`. Body i is moved by joint i;
    bodies are in topological order (``parent[i] < i``).

    Parameters
    ----------
    joint_names, body_names : tuple of str, length n
        Joint i and the (merged) body it moves; the body names prefix ``parameter_names``.
    parent : tuple of int, length n
        Parent body of body i, -1 for the base.
    joint_types : tuple of str, length n
        ``"revolute"``, ``"continuous"`` (a revolute joint without position limits) or
        ``"prismatic"``.
    axes : ndarray, shape (n, 3)
        Joint axes in the joint frames, unit vectors.
    placement_R, placement_p : ndarray, shape (n, 3, 3) and (n, 3)
        Joint frame i at q_i = 0 in the frame of its parent (rotation, origin) [m].
    body_parameters : ndarray, shape (n, 10)
        Inertial parameters of each body about its joint frame origin, order
        :data:`PARAMETER_SUFFIXES` [kg, kg m, kg m^2]; each physically consistent.
    gravity : ndarray, shape (3,)
        Gravitational acceleration in the base frame [m/s^2] (default (0, 0, -9.81)).
    payload_body : int
        Body carrying the payload (default -1: the last body).
    payload_frame : str
        Name of the payload frame (for the record).
    payload_R, payload_p : ndarray, shape (3, 3) and (3,)
        Payload frame in the payload body's frame.
    payload : float
        Payload mass [kg], >= 0.
    payload_com : ndarray, shape (3,)
        Payload centre of mass in the payload frame [m].
    payload_inertia : ndarray, shape (3, 3)
        Payload inertia about its centre, payload-frame axes [kg m^2], symmetric positive
        semi-definite (default 0: a point mass).
    torque_limit, velocity_limit : ndarray, shape (n,)
        Joint torque [N m] (force [N]) and rate [rad/s] ([m/s]) limits, > 0 (inf: none).
        Attributes only: apply them through :class:`tvsmc.Hardware` (``torque_limit``).
    source : str
        Where the tree came from (a URDF path), for the record.

    Notes
    -----
    Dynamics (1) by the modified recursive Newton-Euler algorithm (Niemeyer and Slotine
    1991) with the skew-symmetric body term of Echeandia and Wensing (2021), so ``C`` is
    the Christoffel matrix; the mass matrix by the composite-rigid-body algorithm and the
    forward dynamics by CRBA + RNEA bias + Cholesky (Featherstone 2008, ch. 5-6); the
    regressor of (4) is the same recursion, linear in each body's parameters.
    """

    joint_names: tuple
    body_names: tuple
    parent: tuple
    joint_types: tuple
    axes: np.ndarray
    placement_R: np.ndarray
    placement_p: np.ndarray
    body_parameters: np.ndarray
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    payload_body: int = -1
    payload_frame: str = ""
    payload_R: np.ndarray = field(default_factory=lambda: np.eye(3))
    payload_p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload: float = 0.0
    payload_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload_inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    torque_limit: np.ndarray | None = None
    velocity_limit: np.ndarray | None = None
    source: str = ""
    _compiled_cache: RigidTreeModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "RigidTree"
        n = len(self.joint_names)
        if n < 1:
            raise ValueError(f"{o}: joint_names = {self.joint_names!r} is invalid: the tree needs at least one joint")
        for name in ("joint_names", "body_names", "parent", "joint_types"):
            val = tuple(getattr(self, name))
            if len(val) != n:
                raise ValueError(f"{o}: {name} has {len(val)} entries, expected {n} (one per joint)")
            object.__setattr__(self, name, val)
        for i, par in enumerate(self.parent):
            if isinstance(par, bool) or not isinstance(par, (int, np.integer)) or not -1 <= par < i:
                raise ValueError(f"{o}: parent[{i}] = {par!r} is invalid: must be an integer in [-1, {i - 1}] "
                                 "(bodies in topological order, -1 = base)")
        object.__setattr__(self, "parent", tuple(int(par) for par in self.parent))
        for i, jt in enumerate(self.joint_types):
            if jt not in JOINT_TYPES:
                raise ValueError(f"{o}: joint_types[{i}] = {jt!r} is invalid: must be one of {list(JOINT_TYPES)}")
        axes = as_float_array(o, "axes", self.axes, shape=(n, 3))
        norms = np.linalg.norm(axes, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-9)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{o}: axes[{i}] = {fmt(axes[i])} is invalid: must be a unit vector")
        R = as_float_array(o, "placement_R", self.placement_R, shape=(n, 3, 3))
        for i in range(n):
            _check_rotation(o, f"placement_R[{i}]", R[i])
        P = as_float_array(o, "placement_p", self.placement_p, shape=(n, 3))
        pi = as_float_array(o, "body_parameters", self.body_parameters, shape=(n, 10))
        for i in range(n):
            why = _consistency_error(pi[i])
            if why:
                shown = np.array2string(pi[i], separator=", ", precision=6, max_line_width=10**6)
                raise ValueError(f"{o}: body_parameters[{i}] ({self.body_names[i]}) = {shown} is invalid: "
                                 f"not a physical body: {why}")
        g = as_float_array(o, "gravity", self.gravity, shape=(3,))
        b = self.payload_body
        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or not -n <= b < n:
            raise ValueError(f"{o}: payload_body = {b!r} is invalid: must be a body index in [-{n}, {n - 1}]")
        b = int(b) % n
        pR = as_float_array(o, "payload_R", self.payload_R, shape=(3, 3))
        _check_rotation(o, "payload_R", pR)
        pp = as_float_array(o, "payload_p", self.payload_p, shape=(3,))
        mass = float(as_float_array(o, "payload", self.payload))
        if mass < 0:
            raise ValueError(f"{o}: payload = {mass!r} is invalid: must be >= 0 [kg]")
        com = as_float_array(o, "payload_com", self.payload_com, shape=(3,))
        ic = as_float_array(o, "payload_inertia", self.payload_inertia, shape=(3, 3))
        if not np.allclose(ic, ic.T, rtol=0, atol=1e-15) or np.linalg.eigvalsh(0.5 * (ic + ic.T)).min() < -1e-15:
            raise ValueError(f"{o}: payload_inertia = {fmt(ic)} is invalid: must be symmetric positive semi-definite "
                             "[kg m^2]")
        limits = {}
        for name in ("torque_limit", "velocity_limit"):
            val = getattr(self, name)
            arr = np.full(n, np.inf) if val is None else np.asarray(val, dtype=float)
            if arr.shape != (n,) or np.any(np.isnan(arr)) or np.any(arr <= 0):
                raise ValueError(f"{o}: {name} = {fmt(arr)} is invalid: must have shape ({n},) with entries > 0 "
                                 "(inf: no limit)")
            limits[name] = arr
        for name, val in (("axes", axes / norms[:, None]), ("placement_R", R), ("placement_p", P),
                          ("body_parameters", pi), ("gravity", g), ("payload_body", b), ("payload_R", pR),
                          ("payload_p", pp), ("payload", mass), ("payload_com", com),
                          ("payload_inertia", 0.5 * (ic + ic.T)), *limits.items()):
            object.__setattr__(self, name, val)
        T = td.parameter_transform(pR, pp)
        merged = pi.copy()
        merged[b] += T @ self.payload_parameters
        jtype = np.array([td.PRISMATIC if jt == "prismatic" else td.REVOLUTE for jt in self.joint_types])
        model = RigidTreeModel(self.parameters, np.array(self.parent, dtype=np.int64), jtype.astype(np.int64),
                               np.ascontiguousarray(self.axes), np.ascontiguousarray(R), np.ascontiguousarray(P),
                               merged, g, b, T)
        object.__setattr__(self, "_compiled_cache", model)

    # ------------------------------------------------------------------ parameters
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """``"<body>.<suffix>"`` for each body, then ``"payload.<suffix>"`` (:data:`PARAMETER_SUFFIXES`)."""
        return tuple(f"{body}.{s}" for body in (*self.body_names, "payload") for s in PARAMETER_SUFFIXES)

    @property
    def payload_parameters(self) -> np.ndarray:
        """The payload's 10 parameters about the payload frame, shape (10,)."""
        return _payload_parameters(self.payload, self.payload_com, self.payload_inertia)

    @property
    def parameters(self) -> np.ndarray:
        """p, shape (10 n + 10,): the bodies' parameters, then the payload's (module notes)."""
        return np.concatenate([self.body_parameters.ravel(), self.payload_parameters])

    def with_payload(self, payload: float, com=None, inertia=None) -> "RigidTree":
        """The same tree with payload mass ``payload`` [kg] (and optionally another centre/inertia)."""
        return dataclasses.replace(self, payload=payload,
                                   payload_com=self.payload_com if com is None else com,
                                   payload_inertia=self.payload_inertia if inertia is None else inertia)

    def compiled(self) -> RigidTreeModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}

    __eq__ = params_eq
    __hash__ = params_hash

    # ------------------------------------------------------------------ dynamics
    def _args(self, *pairs):
        q = as_joint_array(pairs[0][1], pairs[0][0], self.n)
        out = [q]
        for name, val in pairs[1:]:
            a = as_joint_array(val, name, self.n)
            if a.shape != q.shape:
                raise ValueError(f"{name} must have the shape of q, {q.shape}, got {a.shape}")
            out.append(a)
        batched = q.ndim == 2
        return batched, [np.ascontiguousarray(np.atleast_2d(a)) for a in out]

    def inertia(self, q) -> np.ndarray:
        batched, (Q,) = self._args(("q", q))
        M = _batch_mass(self._compiled_cache, Q)
        return M if batched else M[0]

    def coriolis(self, q, qd) -> np.ndarray:
        batched, (Q, QD) = self._args(("q", q), ("qd", qd))
        C = _batch_coriolis(self._compiled_cache, Q, QD)
        return C if batched else C[0]

    def gravload(self, q) -> np.ndarray:
        batched, (Q,) = self._args(("q", q))
        g = _batch_rnea(self._compiled_cache, Q, Q, Q, Q, False, False, True)
        return g if batched else g[0]

    def inverse_dynamics(self, q, qd, v, vd) -> np.ndarray:
        batched, (Q, QD, V, VD) = self._args(("q", q), ("qd", qd), ("v", v), ("vd", vd))
        tau = _batch_rnea(self._compiled_cache, Q, QD, V, VD, True, True, True)
        return tau if batched else tau[0]

    def accel(self, q, qd, tau) -> np.ndarray:
        batched, (Q, QD, TAU) = self._args(("q", q), ("qd", qd), ("tau", tau))
        qdd = _batch_accel(self._compiled_cache, Q, QD, TAU)
        return qdd if batched else qdd[0]

    def regressor(self, q, qd, v, vd) -> np.ndarray:
        batched, (Q, QD, V, VD) = self._args(("q", q), ("qd", qd), ("v", v), ("vd", vd))
        H = _batch_regressor(self._compiled_cache, Q, QD, V, VD)
        return H if batched else H[0]

    def energy(self, q, qd):
        batched, (Q, QD) = self._args(("q", q), ("qd", qd))
        e = _batch_energy(self._compiled_cache, Q, QD)
        return e if batched else float(e[0])

    def frame_placements(self, q):
        """Joint frames in the base frame at q.

        Parameters
        ----------
        q : array_like, shape (n,)

        Returns
        -------
        R : ndarray, shape (n, 3, 3)
        p : ndarray, shape (n, 3) [m]
        """
        _, (Q,) = self._args(("q", q))
        if Q.shape[0] != 1:
            raise ValueError(f"q must have shape ({self.n},), got {np.shape(q)}")
        Rw, pw = np.empty((self.n, 3, 3)), np.empty((self.n, 3))
        td.tree_world_placements(self._compiled_cache, Q[0], td.tree_work(self.n), Rw, pw)
        return Rw, pw


for _name in ("inertia", "coriolis", "gravload", "accel", "regressor", "energy", "inverse_dynamics"):
    getattr(RigidTree, _name).__doc__ = getattr(Manipulator, _name).__doc__


def _check_rotation(owner: str, name: str, R: np.ndarray) -> None:
    if not np.allclose(R @ R.T, np.eye(3), rtol=0, atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError(f"{owner}: {name} = {fmt(R)} is invalid: must be a rotation matrix (orthonormal, det +1)")


# ---------------------------------------------------------------------- batched NumPy face
@jit
def _batch_mass(model, Q):
    B, n = Q.shape
    W = td.tree_work(n)
    out = np.empty((B, n, n))
    for b in range(B):
        td.tree_crba(model, W, Q[b], out[b])
    return out


@jit
def _batch_rnea(model, Q, QD, V, VD, use_vel, use_acc, use_grav):
    B, n = Q.shape
    W = td.tree_work(n)
    out = np.empty((B, n))
    for b in range(B):
        td.tree_rnea(model, W, Q[b], QD[b], V[b], VD[b], use_vel, use_acc, use_grav, out[b])
    return out


@jit
def _batch_coriolis(model, Q, QD):
    """C(q, qd) column by column: ``C e_k`` is the modified RNEA at v = e_k, vd = 0, no gravity."""
    B, n = Q.shape
    W = td.tree_work(n)
    out = np.empty((B, n, n))
    e = np.zeros(n)
    col = np.empty(n)
    for b in range(B):
        for k in range(n):
            e[:] = 0.0
            e[k] = 1.0
            td.tree_rnea(model, W, Q[b], QD[b], e, e, True, False, False, col)
            out[b, :, k] = col
    return out


@jit
def _batch_accel(model, Q, QD, TAU):
    B, n = Q.shape
    W = td.tree_work(n)
    out = np.empty((B, n))
    for b in range(B):
        td.tree_accel(model, W, Q[b], QD[b], TAU[b], out[b])
    return out


@jit
def _batch_regressor(model, Q, QD, V, VD):
    B, n = Q.shape
    W = td.tree_work(n)
    out = np.empty((B, n, model.p.size))
    for b in range(B):
        td.tree_regressor(model, W, Q[b], QD[b], V[b], VD[b], out[b])
    return out


@jit
def _batch_energy(model, Q, QD):
    """``qd^T M qd / 2 - sum_i m_i g . c_i`` (c_i the centre of body i in the base frame)."""
    B, n = Q.shape
    W = td.tree_work(n)
    M = np.empty((n, n))
    Rw = np.empty((n, 3, 3))
    pw = np.empty((n, 3))
    out = np.empty(B)
    g = model.gravity
    pi = model.inertia
    for b in range(B):
        td.tree_crba(model, W, Q[b], M)
        kin = 0.0
        for i in range(n):
            for j in range(n):
                kin += 0.5 * QD[b, i] * M[i, j] * QD[b, j]
        td.tree_world_placements(model, Q[b], W, Rw, pw)
        pot = 0.0
        for i in range(n):
            for r in range(3):
                mc = pi[i, 0] * pw[i, r] + Rw[i, r, 0] * pi[i, 1] + Rw[i, r, 1] * pi[i, 2] + Rw[i, r, 2] * pi[i, 3]
                pot -= g[r] * mc
        out[b] = kin + pot
    return out


# ---------------------------------------------------------------------- compiled interface
def _make_data(model):
    return td.tree_work(model.parent.size)


def _accel(model, data, q, qd, tau, out):
    td.tree_accel(model, data, q, qd, tau, out)


def _mass(model, data, q, M):
    td.tree_crba(model, data, q, M)


def _gravity(model, data, q, out):
    td.tree_rnea(model, data, q, q, q, q, False, False, True, out)


def _inverse_dynamics(model, data, q, qd, v, vd, out):
    td.tree_rnea(model, data, q, qd, v, vd, True, True, True, out)


def _regressor(model, data, q, qd, v, vd, H):
    td.tree_regressor(model, data, q, qd, v, vd, H)


def _regressor_terms(model, data, q, qd, v, vd, cols, work, est, HB):
    td.tree_regressor_terms(model, data, q, qd, v, vd, cols, work, est, HB)  # work: (n, >= 10), as Y


#: The compiled interface of the tree (registered as the plant ``urdf`` by :mod:`tvsmc.plants.urdf`,
#: which also reads its scenario keys).
KERNELS = {"make_data": _make_data, "accel": _accel, "mass": _mass, "gravity": _gravity,
           "inverse_dynamics": _inverse_dynamics, "regressor": _regressor, "regressor_terms": _regressor_terms}
