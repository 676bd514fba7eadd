"""Compiled rigid-body-tree dynamics: placements, modified RNEA, CRBA, forward dynamics, regressor.

Spatial vectors are 6-tuples in the body frame, angular part first (Featherstone 2008,
*Rigid Body Dynamics Algorithms*, ch. 2): a motion ``V = [w; v]`` (v the velocity of the
frame's origin), a force ``F = [n; f]`` (n the moment about the origin). Body ``i`` is moved
by joint ``i``; ``parent[i] < i`` (-1: the fixed base). The placement of frame i in its
parent's frame is ``(R_i, p_i) = placement_i * joint_i(q_i)`` (Pinocchio's ``liMi``):

* motion, parent to child: ``w_i = R^T w``, ``v_i = R^T (v + w x p)``;
* force, child to parent: ``f = R f_i``, ``n = R n_i + p x f``.

Inertial parameters of a body, about its frame origin, in this order (Pinocchio's
``Inertia.toDynamicParameters``): ``pi = [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz,
I_yz, I_zz]``; the spatial inertia applied to ``W = [w; u]`` is
``I W = [I_O w + (m c) x u; m u + w x (m c)]``.

**Modified RNEA** (Niemeyer and Slotine 1991; the skew-symmetric body term of Echeandia and
Wensing 2021, J. Comput. Nonlinear Dynam. 16(9) 091004, written in body coordinates):
with ``V = J qd``, ``Vr = J v`` and ``Ar = J vd + Jdot(qd) v - a_g``,

    f_i = I Ar + B(V) Vr,    B(V) W = (V x* (I W) + I (V x W) + W x* (I V)) / 2,

``B(V)`` is skew-symmetric and ``B(V) V = V x* I V``, so
``tau = sum_i J_i^T f_i = M vd + C(q, qd) v + g`` with ``M' - 2 C`` skew and ``C(q, qd) v``
symmetric in (qd, v): C is the Christoffel matrix. ``v = qd`` gives the classical RNEA.
The Slotine-Li regressor is the same recursion with ``f_i = Y_i pi_i``.

Work array ``W`` of shape ``(n, 46 + 7 n)`` (:func:`tree_work`, allocated by the caller): one
row per body holding R (9), p (3), V, Vr, Ar, f (6 each), the composite inertia (10), the
ancestor axes in the body's frame (6 n) and a row of M / its Cholesky factor (n). The kernels
that take W are compiled without reference counting (``_nrt=False``) and allocate nothing.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["tree_work", "tree_placements", "tree_rnea", "tree_crba", "tree_accel",
           "tree_regressor", "tree_regressor_terms", "tree_world_placements", "parameter_transform", "REVOLUTE", "PRISMATIC"]

REVOLUTE = 0
_FM = {"contract", "reassoc"}  # fused multiply-add and reassociation only: NaN and inf keep their meaning
PRISMATIC = 1

_R, _P, _V, _VR, _AR, _F, _IC, _J = 0, 9, 12, 18, 24, 30, 36, 46  # column offsets of a row of W


@jit(fastmath=_FM)
def tree_work(n):
    """The work array of the kernels, shape (n, 46 + 7 n)."""
    return np.empty((n, _J + 7 * n))


# ---------------------------------------------------------------------- spatial helpers
# The small helpers below are plain compiled functions, not inlined in numba's IR: LLVM inlines
# them anyway (same run time), and numba no longer types a copy of each at every call site, which
# halves the compile time of tree_accel and tree_regressor (numba's compile events). The
# recursions that call them (_forward_pass, ...) are inlined by LLVM too (forceinline), where
# numba's IR inlining copied each into every caller: a first UR5 simulate compiles 7 % less
# (33.4-34.5 against 35.6-37.1 s), the loop runs as fast (87.3-88.6 against 87.8-91.5 ms).
@jit(inner=True, fastmath=_FM)
def _motion_to_child(W, i, w0, w1, w2, v0, v1, v2):
    """Motion [w; v] of the parent's frame, expressed in frame i."""
    px, py, pz = W[i, _P], W[i, _P + 1], W[i, _P + 2]
    u0 = v0 + w1 * pz - w2 * py
    u1 = v1 + w2 * px - w0 * pz
    u2 = v2 + w0 * py - w1 * px
    r00, r01, r02 = W[i, 0], W[i, 1], W[i, 2]
    r10, r11, r12 = W[i, 3], W[i, 4], W[i, 5]
    r20, r21, r22 = W[i, 6], W[i, 7], W[i, 8]
    return (r00 * w0 + r10 * w1 + r20 * w2, r01 * w0 + r11 * w1 + r21 * w2, r02 * w0 + r12 * w1 + r22 * w2,
            r00 * u0 + r10 * u1 + r20 * u2, r01 * u0 + r11 * u1 + r21 * u2, r02 * u0 + r12 * u1 + r22 * u2)


@jit(inner=True, fastmath=_FM)
def _force_to_parent(W, i, n0, n1, n2, f0, f1, f2):
    """Force [n; f] in frame i, expressed in its parent's frame."""
    r00, r01, r02 = W[i, 0], W[i, 1], W[i, 2]
    r10, r11, r12 = W[i, 3], W[i, 4], W[i, 5]
    r20, r21, r22 = W[i, 6], W[i, 7], W[i, 8]
    g0 = r00 * f0 + r01 * f1 + r02 * f2
    g1 = r10 * f0 + r11 * f1 + r12 * f2
    g2 = r20 * f0 + r21 * f1 + r22 * f2
    px, py, pz = W[i, _P], W[i, _P + 1], W[i, _P + 2]
    return (r00 * n0 + r01 * n1 + r02 * n2 + py * g2 - pz * g1,
            r10 * n0 + r11 * n1 + r12 * n2 + pz * g0 - px * g2,
            r20 * n0 + r21 * n1 + r22 * n2 + px * g1 - py * g0, g0, g1, g2)


@jit(inner=True, fastmath=_FM)
def _inertia_apply(pi, i, w0, w1, w2, u0, u1, u2):
    """Spatial inertia of body i (parameters ``pi[i]``) times the motion [w; u]."""
    m, hx, hy, hz = pi[i, 0], pi[i, 1], pi[i, 2], pi[i, 3]
    ixx, ixy, iyy, ixz, iyz, izz = pi[i, 4], pi[i, 5], pi[i, 6], pi[i, 7], pi[i, 8], pi[i, 9]
    return (ixx * w0 + ixy * w1 + ixz * w2 + hy * u2 - hz * u1,
            ixy * w0 + iyy * w1 + iyz * w2 + hz * u0 - hx * u2,
            ixz * w0 + iyz * w1 + izz * w2 + hx * u1 - hy * u0,
            m * u0 + w1 * hz - w2 * hy,
            m * u1 + w2 * hx - w0 * hz,
            m * u2 + w0 * hy - w1 * hx)


@jit(inner=True, fastmath=_FM)
def _cross_force(w0, w1, w2, v0, v1, v2, n0, n1, n2, f0, f1, f2):
    """``[w; v] x* [n; f] = [w x n + v x f; w x f]``."""
    return (w1 * n2 - w2 * n1 + v1 * f2 - v2 * f1,
            w2 * n0 - w0 * n2 + v2 * f0 - v0 * f2,
            w0 * n1 - w1 * n0 + v0 * f1 - v1 * f0,
            w1 * f2 - w2 * f1, w2 * f0 - w0 * f2, w0 * f1 - w1 * f0)


@jit(inner=True, fastmath=_FM)
def _cross_motion(w0, w1, w2, v0, v1, v2, x0, x1, x2, y0, y1, y2):
    """``[w; v] x [x; y] = [w x x; w x y + v x x]``."""
    return (w1 * x2 - w2 * x1, w2 * x0 - w0 * x2, w0 * x1 - w1 * x0,
            w1 * y2 - w2 * y1 + v1 * x2 - v2 * x1,
            w2 * y0 - w0 * y2 + v2 * x0 - v0 * x2,
            w0 * y1 - w1 * y0 + v0 * x1 - v1 * x0)


@jit(inner=True, fastmath=_FM)
def _axis(model, i):
    """Motion subspace S_i = [a; 0] (revolute) or [0; a] (prismatic), in frame i."""
    a0, a1, a2 = model.axis[i, 0], model.axis[i, 1], model.axis[i, 2]
    if model.jtype[i] == PRISMATIC:
        return 0.0, 0.0, 0.0, a0, a1, a2
    return a0, a1, a2, 0.0, 0.0, 0.0


# ---------------------------------------------------------------------- kinematics
@jit(inner=True, fastmath=_FM, _nrt=False)
def tree_placements(model, q, W):
    """Write ``(R_i, p_i)``, frame i in its parent's frame at q, into rows of W."""
    n = q.size
    for i in range(n):
        a0, a1, a2 = model.axis[i, 0], model.axis[i, 1], model.axis[i, 2]
        E = model.E
        if model.jtype[i] == PRISMATIC:
            for r in range(3):
                for c in range(3):
                    W[i, 3 * r + c] = E[i, r, c]
                W[i, _P + r] = model.r[i, r] + q[i] * (E[i, r, 0] * a0 + E[i, r, 1] * a1 + E[i, r, 2] * a2)
        else:
            c, s = math.cos(q[i]), math.sin(q[i])
            t = 1.0 - c
            # Rodrigues: Rj = c 1 + s [a]x + (1 - c) a a^T
            j00, j01, j02 = c + t * a0 * a0, t * a0 * a1 - s * a2, t * a0 * a2 + s * a1
            j10, j11, j12 = t * a1 * a0 + s * a2, c + t * a1 * a1, t * a1 * a2 - s * a0
            j20, j21, j22 = t * a2 * a0 - s * a1, t * a2 * a1 + s * a0, c + t * a2 * a2
            for r in range(3):
                e0, e1, e2 = E[i, r, 0], E[i, r, 1], E[i, r, 2]
                W[i, 3 * r] = e0 * j00 + e1 * j10 + e2 * j20
                W[i, 3 * r + 1] = e0 * j01 + e1 * j11 + e2 * j21
                W[i, 3 * r + 2] = e0 * j02 + e1 * j12 + e2 * j22
                W[i, _P + r] = model.r[i, r]


@jit(fastmath=_FM, _nrt=False)
def tree_world_placements(model, q, W, Rw, pw):
    """Frame i in the base frame: ``Rw`` (n, 3, 3), ``pw`` (n, 3)."""
    tree_placements(model, q, W)
    for i in range(q.size):
        lam = model.parent[i]
        for r in range(3):
            for c in range(3):
                if lam < 0:
                    Rw[i, r, c] = W[i, 3 * r + c]
                else:
                    Rw[i, r, c] = Rw[lam, r, 0] * W[i, c] + Rw[lam, r, 1] * W[i, 3 + c] + Rw[lam, r, 2] * W[i, 6 + c]
            if lam < 0:
                pw[i, r] = W[i, _P + r]
            else:
                pw[i, r] = pw[lam, r] + (Rw[lam, r, 0] * W[i, _P] + Rw[lam, r, 1] * W[i, _P + 1]
                                         + Rw[lam, r, 2] * W[i, _P + 2])


# ---------------------------------------------------------------------- inverse dynamics
@jit(inner=True, forceinline=True, fastmath=_FM)
def _forward_pass(model, W, qd, v, vd, use_vel, use_acc, use_grav):
    """Rows V (qd), Vr (v) and Ar (vd, Jdot(qd) v, gravity) of every body; placements done."""
    n = W.shape[0]
    g = model.gravity
    for i in range(n):
        lam = model.parent[i]
        if lam < 0:
            V = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            Vr = V
            if use_grav:
                A = _motion_to_child(W, i, 0.0, 0.0, 0.0, -g[0], -g[1], -g[2])
            else:
                A = V
        else:
            V = _motion_to_child(W, i, W[lam, _V], W[lam, _V + 1], W[lam, _V + 2],
                                 W[lam, _V + 3], W[lam, _V + 4], W[lam, _V + 5])
            Vr = _motion_to_child(W, i, W[lam, _VR], W[lam, _VR + 1], W[lam, _VR + 2],
                                  W[lam, _VR + 3], W[lam, _VR + 4], W[lam, _VR + 5])
            A = _motion_to_child(W, i, W[lam, _AR], W[lam, _AR + 1], W[lam, _AR + 2],
                                 W[lam, _AR + 3], W[lam, _AR + 4], W[lam, _AR + 5])
        s = _axis(model, i)
        qdi = qd[i] if use_vel else 0.0
        vi = v[i] if use_vel else 0.0
        vdi = vd[i] if use_acc else 0.0
        for k in range(6):
            W[i, _V + k] = V[k] + s[k] * qdi
            W[i, _VR + k] = Vr[k] + s[k] * vi
        c = _cross_motion(W[i, _VR], W[i, _VR + 1], W[i, _VR + 2], W[i, _VR + 3], W[i, _VR + 4], W[i, _VR + 5],
                          s[0] * qdi, s[1] * qdi, s[2] * qdi, s[3] * qdi, s[4] * qdi, s[5] * qdi)
        for k in range(6):
            W[i, _AR + k] = A[k] + s[k] * vdi + c[k]


@jit(inner=True, fastmath=_FM, _nrt=False)
def tree_rnea(model, W, q, qd, v, vd, use_vel, use_acc, use_grav, out):
    """``M(q) vd + C(q, qd) v + g(q)`` into ``out`` (modified RNEA; see the module notes).

    ``use_vel = False`` takes qd = v = 0, ``use_acc = False`` vd = 0, ``use_grav = False``
    drops gravity (the arrays passed for the dropped terms are not read).
    """
    tree_placements(model, q, W)
    _tree_rnea_placed(model, W, qd, v, vd, use_vel, use_acc, use_grav, out)


@jit(inner=True, forceinline=True, fastmath=_FM)
def _tree_rnea_placed(model, W, qd, v, vd, use_vel, use_acc, use_grav, out):
    n = W.shape[0]
    pi = model.inertia
    _forward_pass(model, W, qd, v, vd, use_vel, use_acc, use_grav)
    for i in range(n):
        w0, w1, w2, u0, u1, u2 = W[i, _V], W[i, _V + 1], W[i, _V + 2], W[i, _V + 3], W[i, _V + 4], W[i, _V + 5]
        r0, r1, r2, s0, s1, s2 = (W[i, _VR], W[i, _VR + 1], W[i, _VR + 2],
                                  W[i, _VR + 3], W[i, _VR + 4], W[i, _VR + 5])
        x = _cross_motion(w0, w1, w2, u0, u1, u2, r0, r1, r2, s0, s1, s2)
        fa = _inertia_apply(pi, i, W[i, _AR] + 0.5 * x[0], W[i, _AR + 1] + 0.5 * x[1], W[i, _AR + 2] + 0.5 * x[2],
                            W[i, _AR + 3] + 0.5 * x[3], W[i, _AR + 4] + 0.5 * x[4], W[i, _AR + 5] + 0.5 * x[5])
        ir = _inertia_apply(pi, i, r0, r1, r2, s0, s1, s2)
        iv = _inertia_apply(pi, i, w0, w1, w2, u0, u1, u2)
        b1 = _cross_force(w0, w1, w2, u0, u1, u2, ir[0], ir[1], ir[2], ir[3], ir[4], ir[5])
        b2 = _cross_force(r0, r1, r2, s0, s1, s2, iv[0], iv[1], iv[2], iv[3], iv[4], iv[5])
        for k in range(6):
            W[i, _F + k] = fa[k] + 0.5 * (b1[k] + b2[k])
    for i in range(n - 1, -1, -1):
        s = _axis(model, i)
        acc = 0.0
        for k in range(6):
            acc += s[k] * W[i, _F + k]
        out[i] = acc
        lam = model.parent[i]
        if lam >= 0:
            f = _force_to_parent(W, i, W[i, _F], W[i, _F + 1], W[i, _F + 2], W[i, _F + 3], W[i, _F + 4], W[i, _F + 5])
            for k in range(6):
                W[lam, _F + k] += f[k]


@jit(inner=True, forceinline=True, fastmath=_FM)
def _tree_bias_placed(model, W, qd, out):
    """``C(q, qd) qd + g(q)`` by the classical RNEA (v = qd, vd = 0: ``f = I a + V x* I V``)."""
    n = W.shape[0]
    g = model.gravity
    pi = model.inertia
    for i in range(n):
        lam = model.parent[i]
        if lam < 0:
            V = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            A = _motion_to_child(W, i, 0.0, 0.0, 0.0, -g[0], -g[1], -g[2])
        else:
            V = _motion_to_child(W, i, W[lam, _V], W[lam, _V + 1], W[lam, _V + 2],
                                 W[lam, _V + 3], W[lam, _V + 4], W[lam, _V + 5])
            A = _motion_to_child(W, i, W[lam, _AR], W[lam, _AR + 1], W[lam, _AR + 2],
                                 W[lam, _AR + 3], W[lam, _AR + 4], W[lam, _AR + 5])
        s = _axis(model, i)
        qdi = qd[i]
        for k in range(6):
            W[i, _V + k] = V[k] + s[k] * qdi
        w0, w1, w2, u0, u1, u2 = W[i, _V], W[i, _V + 1], W[i, _V + 2], W[i, _V + 3], W[i, _V + 4], W[i, _V + 5]
        c = _cross_motion(w0, w1, w2, u0, u1, u2, s[0] * qdi, s[1] * qdi, s[2] * qdi, s[3] * qdi, s[4] * qdi,
                          s[5] * qdi)
        for k in range(6):
            W[i, _AR + k] = A[k] + c[k]
        fa = _inertia_apply(pi, i, W[i, _AR], W[i, _AR + 1], W[i, _AR + 2], W[i, _AR + 3], W[i, _AR + 4],
                            W[i, _AR + 5])
        iv = _inertia_apply(pi, i, w0, w1, w2, u0, u1, u2)
        b = _cross_force(w0, w1, w2, u0, u1, u2, iv[0], iv[1], iv[2], iv[3], iv[4], iv[5])
        for k in range(6):
            W[i, _F + k] = fa[k] + b[k]
    for i in range(n - 1, -1, -1):
        s = _axis(model, i)
        acc = 0.0
        for k in range(6):
            acc += s[k] * W[i, _F + k]
        out[i] = acc
        lam = model.parent[i]
        if lam >= 0:
            f = _force_to_parent(W, i, W[i, _F], W[i, _F + 1], W[i, _F + 2], W[i, _F + 3], W[i, _F + 4], W[i, _F + 5])
            for k in range(6):
                W[lam, _F + k] += f[k]


# ---------------------------------------------------------------------- mass matrix, forward dynamics
@jit(inner=True, forceinline=True, fastmath=_FM)
def _inertia_to_parent(W, i, src, dst):
    """Add body-i parameters ``src`` (10,), expressed in frame i, to ``dst`` (10,) in the parent frame.

    ``m' = m``, ``h' = R h + m p``, ``I' = R I R^T + m (|p|^2 1 - p p^T) + 2 (p.h_R) 1 - p h_R^T - h_R p^T``
    with ``h_R = R h`` (parallel-axis theorem about the parent's origin).
    """
    m = src[0]
    R = W[i, 0:9]
    p0, p1, p2 = W[i, _P], W[i, _P + 1], W[i, _P + 2]
    h = (src[1], src[2], src[3])
    hr0 = R[0] * h[0] + R[1] * h[1] + R[2] * h[2]
    hr1 = R[3] * h[0] + R[4] * h[1] + R[5] * h[2]
    hr2 = R[6] * h[0] + R[7] * h[1] + R[8] * h[2]
    # symmetric inertia about the origin of frame i
    I00, I01, I11, I02, I12, I22 = src[4], src[5], src[6], src[7], src[8], src[9]
    # T = R I (3x3), then R I R^T
    t00 = R[0] * I00 + R[1] * I01 + R[2] * I02
    t01 = R[0] * I01 + R[1] * I11 + R[2] * I12
    t02 = R[0] * I02 + R[1] * I12 + R[2] * I22
    t10 = R[3] * I00 + R[4] * I01 + R[5] * I02
    t11 = R[3] * I01 + R[4] * I11 + R[5] * I12
    t12 = R[3] * I02 + R[4] * I12 + R[5] * I22
    t20 = R[6] * I00 + R[7] * I01 + R[8] * I02
    t21 = R[6] * I01 + R[7] * I11 + R[8] * I12
    t22 = R[6] * I02 + R[7] * I12 + R[8] * I22
    pp = p0 * p0 + p1 * p1 + p2 * p2
    ph = 2.0 * (p0 * hr0 + p1 * hr1 + p2 * hr2)
    dst[0] += m
    dst[1] += hr0 + m * p0
    dst[2] += hr1 + m * p1
    dst[3] += hr2 + m * p2
    dst[4] += t00 * R[0] + t01 * R[1] + t02 * R[2] + m * (pp - p0 * p0) + ph - 2.0 * p0 * hr0
    dst[5] += t00 * R[3] + t01 * R[4] + t02 * R[5] - m * p0 * p1 - p0 * hr1 - hr0 * p1
    dst[6] += t10 * R[3] + t11 * R[4] + t12 * R[5] + m * (pp - p1 * p1) + ph - 2.0 * p1 * hr1
    dst[7] += t00 * R[6] + t01 * R[7] + t02 * R[8] - m * p0 * p2 - p0 * hr2 - hr0 * p2
    dst[8] += t10 * R[6] + t11 * R[7] + t12 * R[8] - m * p1 * p2 - p1 * hr2 - hr1 * p2
    dst[9] += t20 * R[6] + t21 * R[7] + t22 * R[8] + m * (pp - p2 * p2) + ph - 2.0 * p2 * hr2


@jit(inner=True, forceinline=True, fastmath=_FM)
def _tree_crba_placed(model, W, M):
    """Composite-rigid-body algorithm (Featherstone 2008, sec. 6.2); placements done."""
    n = W.shape[0]
    for i in range(n):
        for k in range(10):
            W[i, _IC + k] = model.inertia[i, k]
    for i in range(n - 1, -1, -1):
        lam = model.parent[i]
        if lam >= 0:
            _inertia_to_parent(W, i, W[i, _IC:_IC + 10], W[lam, _IC:_IC + 10])
    Ic = W[:, _IC:_IC + 10]
    for i in range(n):
        for j in range(n):
            M[i, j] = 0.0  # bodies in other branches do not couple
    for i in range(n):
        s = _axis(model, i)
        F = _inertia_apply(Ic, i, s[0], s[1], s[2], s[3], s[4], s[5])
        acc = 0.0
        for k in range(6):
            acc += s[k] * F[k]
        M[i, i] = acc
        j = i
        while model.parent[j] >= 0:
            F = _force_to_parent(W, j, F[0], F[1], F[2], F[3], F[4], F[5])
            j = model.parent[j]
            sj = _axis(model, j)
            acc = 0.0
            for k in range(6):
                acc += sj[k] * F[k]
            M[i, j] = acc
            M[j, i] = acc


@jit(inner=True, fastmath=_FM, _nrt=False)
def tree_crba(model, W, q, M):
    """Mass matrix M(q) into ``M`` (n, n)."""
    tree_placements(model, q, W)
    _tree_crba_placed(model, W, M)


@jit(inner=True, fastmath=_FM, _nrt=False)
def tree_accel(model, W, q, qd, tau, out):
    """Forward dynamics ``q'' = M^-1 (tau - C q' - g)``: CRBA, RNEA bias and Cholesky.

    ``W`` holds M and its Cholesky factor in the columns after the ancestor axes; ``out``
    receives the bias, then the solution.
    """
    n = q.size
    tree_placements(model, q, W)
    _tree_bias_placed(model, W, qd, out)
    L = W[:, _J + 6 * n:_J + 7 * n]
    _tree_crba_placed(model, W, L)
    for i in range(n):
        out[i] = tau[i] - out[i]
    # in-place Cholesky M = L L^T (lower triangle); the diagonal holds 1 / L_jj, so the two
    # triangular solves multiply where they would divide (one division per column, not three)
    for j in range(n):
        d = L[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        inv = 1.0 / math.sqrt(d)
        L[j, j] = inv
        for i in range(j + 1, n):
            s = L[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * inv
    for i in range(n):
        s = out[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s * L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s * L[i, i]


# ---------------------------------------------------------------------- regressor
@jit(inner=True, fastmath=_FM)
def _project(t0, t1, t2, t3, t4, t5, w0, w1, w2, u0, u1, u2):
    """``t . (I W)`` as a linear form in the 10 parameters (a 10-tuple of coefficients).

    With ``t = [ta; tb]``, ``W = [w; u]``: ``t . I W = m tb.u + h.(u x ta + tb x w) + ta^T I_O w``.
    """
    return (t3 * u0 + t4 * u1 + t5 * u2,
            u1 * t2 - u2 * t1 + t4 * w2 - t5 * w1,
            u2 * t0 - u0 * t2 + t5 * w0 - t3 * w2,
            u0 * t1 - u1 * t0 + t3 * w1 - t4 * w0,
            t0 * w0, t0 * w1 + t1 * w0, t1 * w1, t0 * w2 + t2 * w0, t1 * w2 + t2 * w1, t2 * w2)


@jit(inner=True, forceinline=True, fastmath=_FM)
def _ancestor_axes(model, W, n):
    """Ancestor axes S_j of every body i expressed in frame i, into ``W[i, _J + 6 j:_J + 6 j + 6]``."""
    for i in range(n):
        s = _axis(model, i)
        for k in range(6):
            W[i, _J + 6 * i + k] = s[k]
        lam = model.parent[i]
        j = lam
        while j >= 0:
            y = _motion_to_child(W, i, W[lam, _J + 6 * j], W[lam, _J + 6 * j + 1], W[lam, _J + 6 * j + 2],
                                 W[lam, _J + 6 * j + 3], W[lam, _J + 6 * j + 4], W[lam, _J + 6 * j + 5])
            for k in range(6):
                W[i, _J + 6 * j + k] = y[k]
            j = model.parent[j]


@jit(inner=True, forceinline=True, fastmath=_FM)
def _body_regressor(model, W, i, Y, col):
    """Body i's ten columns of the regressor: ``Y[j, col + k] = H[j, 10 i + k]`` for j = i and its ancestors.

    ``H[j, 10 i + k]`` is ``S_j . Y_i e_k`` with ``S_j`` joint j's axis seen in frame i (rows of
    :func:`_ancestor_axes`), written with ``S . (V x* F) = -(V x S) . F`` as
    ``S . I_k A' - (V x S) . I_k Vr / 2 - (Vr x S) . I_k V / 2``, ``A' = Ar + V x Vr / 2``.
    The forward pass is done; other rows of Y are not written.
    """
    w0, w1, w2, u0, u1, u2 = W[i, _V], W[i, _V + 1], W[i, _V + 2], W[i, _V + 3], W[i, _V + 4], W[i, _V + 5]
    r0, r1, r2, z0, z1, z2 = (W[i, _VR], W[i, _VR + 1], W[i, _VR + 2],
                              W[i, _VR + 3], W[i, _VR + 4], W[i, _VR + 5])
    x = _cross_motion(w0, w1, w2, u0, u1, u2, r0, r1, r2, z0, z1, z2)
    a0, a1, a2 = W[i, _AR] + 0.5 * x[0], W[i, _AR + 1] + 0.5 * x[1], W[i, _AR + 2] + 0.5 * x[2]
    a3, a4, a5 = W[i, _AR + 3] + 0.5 * x[3], W[i, _AR + 4] + 0.5 * x[4], W[i, _AR + 5] + 0.5 * x[5]
    j = i
    while j >= 0:
        o = _J + 6 * j
        s0, s1, s2, s3, s4, s5 = W[i, o], W[i, o + 1], W[i, o + 2], W[i, o + 3], W[i, o + 4], W[i, o + 5]
        y1 = _project(s0, s1, s2, s3, s4, s5, a0, a1, a2, a3, a4, a5)
        t = _cross_motion(w0, w1, w2, u0, u1, u2, s0, s1, s2, s3, s4, s5)
        y2 = _project(t[0], t[1], t[2], t[3], t[4], t[5], r0, r1, r2, z0, z1, z2)
        t = _cross_motion(r0, r1, r2, z0, z1, z2, s0, s1, s2, s3, s4, s5)
        y3 = _project(t[0], t[1], t[2], t[3], t[4], t[5], w0, w1, w2, u0, u1, u2)
        for k in range(10):
            Y[j, col + k] = y1[k] - 0.5 * (y2[k] + y3[k])
        j = model.parent[j]


@jit(inner=True, fastmath=_FM, _nrt=False)
def tree_regressor(model, W, q, qd, v, vd, H):
    """Slotine-Li regressor into ``H`` (n, 10 n + 10): ``H @ model.p = M vd + C(q, qd) v + g``.

    Columns ``10 i .. 10 i + 9`` belong to body i (its parameters about frame i, see
    :func:`_body_regressor`), the last 10 to the payload (its parameters about the payload
    frame, mapped to the payload's body by ``model.payload_T``).
    """
    n = q.size
    tree_placements(model, q, W)
    _forward_pass(model, W, qd, v, vd, True, True, True)
    for j in range(n):
        for c in range(H.shape[1]):
            H[j, c] = 0.0
    _ancestor_axes(model, W, n)
    for i in range(n):
        _body_regressor(model, W, i, H, 10 * i)
    b = model.payload_body
    T = model.payload_T
    for j in range(n):
        for c in range(10):
            # T[k, c] = 0 for k < lo: m' depends on m only, h' on m and h (_inertia_to_parent)
            lo = 0 if c == 0 else (1 if c < 4 else 4)
            acc = 0.0
            for k in range(lo, 10):
                acc += H[j, 10 * b + k] * T[k, c]
            H[j, 10 * n + c] = acc


@jit(inner=True, fastmath=_FM, _nrt=False)
def tree_regressor_terms(model, W, q, qd, v, vd, cols, Y, est, HB):
    """What a robust law needs of (4) without forming H: ``est = H p`` and the columns ``cols`` of H.

    ``est = M vd + C(q, qd) v + g`` by the modified RNEA (the identity ``H p = M vd + C v + g``,
    module notes); ``HB[:, b] = H[:, cols[b]]`` from the regressors of the bodies those columns
    belong to (:func:`_body_regressor`; the payload's through ``model.payload_T``). ``Y`` is an
    (n, 10) scratch. Equal to :func:`tree_regressor` to rounding, at a fraction of its cost when
    few columns are asked for (a law's bounds P weigh only the uncertain parameters).
    """
    n = q.size
    tree_placements(model, q, W)
    _tree_rnea_placed(model, W, qd, v, vd, True, True, True, est)
    _ancestor_axes(model, W, n)
    done = -1
    for b in range(cols.size):   # every row of HB[:, b] is written below (Y is zero off the ancestors)
        c = cols[b]
        body = c // 10 if c < 10 * n else model.payload_body
        if body != done:
            for j in range(n):
                for k in range(10):
                    Y[j, k] = 0.0
            _body_regressor(model, W, body, Y, 0)
            done = body
        if c < 10 * n:
            for j in range(n):
                HB[j, b] = Y[j, c % 10]
        else:
            c0 = c - 10 * n
            lo = 0 if c0 == 0 else (1 if c0 < 4 else 4)
            T = model.payload_T
            for j in range(n):
                acc = 0.0
                for k in range(lo, 10):
                    acc += Y[j, k] * T[k, c0]
                HB[j, b] = acc


def parameter_transform(R, p):
    """The 10 x 10 matrix T with ``pi_parent = T pi_child`` for a frame at (R, p) in its parent.

    Column k is :func:`_inertia_to_parent` applied to the unit vector e_k (the map is linear
    in the parameters). Run once per tree, by the Python of that compiled helper: compiling it
    cost 4.9 s of a first UR5 run (issue 19).
    """
    R, p = np.asarray(R, dtype=float), np.asarray(p, dtype=float)
    W = np.zeros((1, _J + 7))
    for r in range(3):
        for c in range(3):
            W[0, 3 * r + c] = R[r, c]
        W[0, _P + r] = p[r]
    T = np.zeros((10, 10))
    e = np.zeros(10)
    col = np.zeros(10)
    for k in range(10):
        e[:] = 0.0
        e[k] = 1.0
        col[:] = 0.0
        _inertia_to_parent.py_func(W, 0, e, col)
        T[:, k] = col
    return T
