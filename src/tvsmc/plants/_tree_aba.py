"""Forward dynamics of a rigid-body tree by the articulated-body algorithm (Featherstone 2008, sec. 7.3).

The measured alternative to :func:`tvsmc.plants._tree_dynamics.tree_accel` (CRBA + RNEA bias +
Cholesky), which the plants use: ``benchmarks/bench_tree.py`` times the two, and
``tests/test_rigid_tree.py`` checks this one against Pinocchio. Conventions (spatial vectors,
the work array's first columns) as in :mod:`tvsmc.plants._tree_dynamics`.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ._tree_dynamics import (_FM, _J, _V, _axis, _cross_force, _cross_motion, _force_to_parent, _inertia_apply,
                             _motion_to_child, tree_placements)

__all__ = ["tree_aba", "tree_aba_work"]


@jit
def tree_aba_work(n):
    """Work array of :func:`tree_aba`: the rows of :func:`tree_work` plus 62 columns per body."""
    return np.empty((n, _J + 7 * n + 62))


@jit(fastmath=_FM, _nrt=False)
def tree_aba(model, W, q, qd, tau, out):
    """Forward dynamics by the articulated-body algorithm (Featherstone 2008, sec. 7.3).

    An alternative to :func:`tree_accel` (CRBA + Cholesky), kept to compare the two
    (benchmarks/bench_tree.py); ``W`` from :func:`tree_aba_work`. Articulated inertias are
    full 6 x 6 matrices, moved to the parent as ``X^T I^a X`` by force transforms of columns.
    """
    n = q.size
    o = _J + 7 * n
    IA, PA, CC, UU, DD, AA = o, o + 36, o + 42, o + 48, o + 54, o + 56  # DD: D and u
    tree_placements(model, q, W)
    g = model.gravity
    pi = model.inertia
    for i in range(n):
        lam = model.parent[i]
        if lam < 0:
            V = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        else:
            V = _motion_to_child(W, i, W[lam, _V], W[lam, _V + 1], W[lam, _V + 2],
                                 W[lam, _V + 3], W[lam, _V + 4], W[lam, _V + 5])
        s = _axis(model, i)
        for k in range(6):
            W[i, _V + k] = V[k] + s[k] * qd[i]
        w0, w1, w2, u0, u1, u2 = W[i, _V], W[i, _V + 1], W[i, _V + 2], W[i, _V + 3], W[i, _V + 4], W[i, _V + 5]
        c = _cross_motion(w0, w1, w2, u0, u1, u2, s[0] * qd[i], s[1] * qd[i], s[2] * qd[i], s[3] * qd[i],
                          s[4] * qd[i], s[5] * qd[i])
        iv = _inertia_apply(pi, i, w0, w1, w2, u0, u1, u2)
        b = _cross_force(w0, w1, w2, u0, u1, u2, iv[0], iv[1], iv[2], iv[3], iv[4], iv[5])
        for k in range(6):
            W[i, CC + k] = c[k]
            W[i, PA + k] = b[k]
        for k in range(6):  # columns of the spatial inertia: I e_k
            e = _inertia_apply(pi, i, 1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0, 1.0 if k == 2 else 0.0,
                               1.0 if k == 3 else 0.0, 1.0 if k == 4 else 0.0, 1.0 if k == 5 else 0.0)
            for r in range(6):
                W[i, IA + 6 * r + k] = e[r]
    for i in range(n - 1, -1, -1):
        s = _axis(model, i)
        D = 0.0
        sp = 0.0
        for r in range(6):
            acc = 0.0
            for k in range(6):
                acc += W[i, IA + 6 * r + k] * s[k]
            W[i, UU + r] = acc
            D += s[r] * acc
            sp += s[r] * W[i, PA + r]
        u = tau[i] - sp
        W[i, DD] = D
        W[i, DD + 1] = u
        lam = model.parent[i]
        if lam < 0:
            continue
        # I^a = IA - U U^T / D;  p^a = pA + I^a c + U u / D
        for r in range(6):
            for k in range(6):
                W[i, IA + 6 * r + k] -= W[i, UU + r] * W[i, UU + k] / D
        for r in range(6):
            acc = W[i, PA + r] + W[i, UU + r] * u / D
            for k in range(6):
                acc += W[i, IA + 6 * r + k] * W[i, CC + k]
            W[i, AA + r] = acc  # p^a, parked in the acceleration slots
        f = _force_to_parent(W, i, W[i, AA], W[i, AA + 1], W[i, AA + 2], W[i, AA + 3], W[i, AA + 4], W[i, AA + 5])
        for k in range(6):
            W[lam, PA + k] += f[k]
        # Z = X^T I^a (force transform of the columns), then X^T I^a X = (X^T Z^T)^T
        for k in range(6):
            z = _force_to_parent(W, i, W[i, IA + k], W[i, IA + 6 + k], W[i, IA + 12 + k], W[i, IA + 18 + k],
                                 W[i, IA + 24 + k], W[i, IA + 30 + k])
            for r in range(6):
                W[i, IA + 6 * r + k] = z[r]
        for r in range(6):
            z = _force_to_parent(W, i, W[i, IA + 6 * r], W[i, IA + 6 * r + 1], W[i, IA + 6 * r + 2],
                                 W[i, IA + 6 * r + 3], W[i, IA + 6 * r + 4], W[i, IA + 6 * r + 5])
            for k in range(6):
                W[lam, IA + 6 * k + r] += z[k]
    for i in range(n):
        lam = model.parent[i]
        if lam < 0:
            a = _motion_to_child(W, i, 0.0, 0.0, 0.0, -g[0], -g[1], -g[2])
        else:
            a = _motion_to_child(W, i, W[lam, AA], W[lam, AA + 1], W[lam, AA + 2], W[lam, AA + 3], W[lam, AA + 4],
                                 W[lam, AA + 5])
        s = _axis(model, i)
        ua = 0.0
        for k in range(6):
            ua += W[i, UU + k] * (a[k] + W[i, CC + k])
        qdd = (W[i, DD + 1] - ua) / W[i, DD]
        out[i] = qdd
        for k in range(6):
            W[i, AA + k] = a[k] + W[i, CC + k] + s[k] * qdd
