"""C of a rigid-body tree (a URDF arm): RNEA, gravity and the Slotine-Li regressor for its fixed topology.

The C mirrors :mod:`tvsmc.plants._tree_dynamics` (Featherstone 2008 spatial algebra in body
coordinates; the modified RNEA of Niemeyer and Slotine 1991 with the skew-symmetric body term
of Echeandia and Wensing 2021; the regressor as the same recursion, linear in each body's 10
parameters), written for the tree at hand: the number of joints, the parent table, the joint
types and axes, the fixed placements, the bodies' inertial parameters at p_hat (payload merged)
and the payload's parameter transform are baked in as ``static const`` tables, one row per
body with the body's link name in a comment. Loops run over bodies and ancestors in the fixed
tables (no recursion); work arrays are fixed-size locals (no dynamic memory, no global mutable
state); only ``<math.h>``.

Not bit-identical to the numba tree: the numba kernels are compiled with contraction and
reassociation allowed (``fastmath={"contract", "reassoc"}``), so the same formulas are summed
in an order the compiler chose. The C agrees to rounding: the test bound is 1e-12 relative to
the largest entry (measured on the UR5 in tests/test_codegen_tree.py).

Functions (each only if the law calls it, with the helpers it needs):
``plant_inverse_dynamics`` (RNEA), ``plant_gravity`` (RNEA with q' = v = v' = 0) and
``plant_regressor``. The mass matrix / Cholesky are not generated: no law of the package calls
them (``plant_mass`` / ``plant_accel`` are the simulator's, not a controller's).
"""

from __future__ import annotations

import numpy as np

from ..plants._tree_dynamics import PRISMATIC
from .ctext import CPrecision, c_comment
from .plant_c import PlantC

__all__ = ["rigid_tree_c", "MAX_TREE_JOINTS"]

#: Largest tree codegen writes: the regressor H (n x (10 n + 10)) and the ancestor axes
#: (n x n x 6) are locals of step; at 12 joints they take 12.5 KB + 6.9 KB of stack in double.
MAX_TREE_JOINTS = 12


def _table2(P: CPrecision, name: str, rows, row_names, comment: str, ctype: str = "tvsmc_real") -> str:
    rows = [np.atleast_1d(np.asarray(r, dtype=float)).ravel() for r in rows]
    width = rows[0].size
    lines = [f"static const {ctype} {name}[{len(rows)}][{width}] = {{{c_comment(comment)}"]
    for k, (r, rn) in enumerate(zip(rows, row_names, strict=True)):
        if ctype == "int":
            body = ", ".join(str(int(v)) for v in r)
        else:
            body = ", ".join(P.lit(v, f"{name}[{k}][{j}]") for j, v in enumerate(r))
        lines.append(f"    {{{body}}}{',' if k < len(rows) - 1 else ''}{c_comment(rn)}")
    lines.append("};")
    return "\n".join(lines)


def rigid_tree_c(model, tree, P: CPrecision) -> PlantC:
    """The C of a :class:`~tvsmc.plants.rigid_tree.RigidTree`'s compiled model ``model``.

    Parameters
    ----------
    model : RigidTreeModel
        The controller's compiled tree (at p_hat).
    tree : RigidTree
        The tree itself, for its names and source.
    P : CPrecision

    Raises
    ------
    ValueError
        More than :data:`MAX_TREE_JOINTS` joints.
    """
    n = int(model.parent.size)
    if n > MAX_TREE_JOINTS:
        raise ValueError(f"controller.model = RigidTree with n = {n} joints is too large for codegen: at most "
                         f"{MAX_TREE_JOINTS} joints (the regressor H, n x (10 n + 10), and the ancestor axes, "
                         "n x n x 6, are fixed-size locals on the stack of step)")
    lit = P.lit
    zero, half, one = lit(0.0), lit(0.5), lit(1.0)
    sin, cos = P.fn("sin"), P.fn("cos")
    bodies = tuple(tree.body_names)
    joints = tuple(tree.joint_names)
    parent = [int(x) for x in model.parent]
    jtype = [int(x) for x in model.jtype]
    labels = [f"body {i}: {bodies[i]} (joint {joints[i]}, {tree.joint_types[i]}), parent "
              f"{bodies[parent[i]] if parent[i] >= 0 else 'base'}" for i in range(n)]
    g = np.asarray(model.gravity, dtype=float)
    constants = "\n".join([
        f"#define TREE_N {n}  /* bodies = joints of the tree */",
        "static const int TREE_PARENT[TVSMC_N] = {" + ", ".join(map(str, parent)) + "};  /* parent body, -1: base; "
        + "; ".join(f"{i} {b}" for i, b in enumerate(bodies)) + " */",
        _table2(P, "TREE_AXIS", model.axis, labels, "joint axes in the joint frames (unit vectors)"),
        _table2(P, "TREE_E", model.E.reshape(n, 9), bodies, "fixed placement rotations, joint frame at q = 0 in its "
                                                            "parent's frame, row-major"),
        _table2(P, "TREE_R", model.r, bodies, "fixed placement translations [m]"),
        P.table("TREE_NEG_G", [0.0, 0.0, 0.0, *(-g)], "-a_g as a spatial acceleration [0; -g] of the base [m/s^2]",
                "gravity"),
    ])
    has_prismatic = PRISMATIC in jtype
    has_revolute = any(t != PRISMATIC for t in jtype)
    prismatic = f"""\
        if (TREE_JTYPE[i] == {PRISMATIC}) {{  /* prismatic: fixed rotation, origin moved along the axis */
            for (r = 0; r < 3; ++r) {{
                for (k = 0; k < 3; ++k) {{
                    R[i][3 * r + k] = E[3 * r + k];
                }}
                p[i][r] = TREE_R[i][r] + q[i] * (E[3 * r] * a0 + E[3 * r + 1] * a1 + E[3 * r + 2] * a2);
            }}
            continue;
        }}
""" if has_prismatic else ""
    revolute = f"""\
        {{  /* revolute: Rodrigues, Rj = c 1 + s [a]x + (1 - c) a a^T; R = E Rj */
            const tvsmc_real c = {cos}(q[i]);
            const tvsmc_real s = {sin}(q[i]);
            const tvsmc_real t = {one} - c;
            const tvsmc_real j00 = c + t * a0 * a0, j01 = t * a0 * a1 - s * a2, j02 = t * a0 * a2 + s * a1;
            const tvsmc_real j10 = t * a1 * a0 + s * a2, j11 = c + t * a1 * a1, j12 = t * a1 * a2 - s * a0;
            const tvsmc_real j20 = t * a2 * a0 - s * a1, j21 = t * a2 * a1 + s * a0, j22 = c + t * a2 * a2;
            for (r = 0; r < 3; ++r) {{
                const tvsmc_real e0 = E[3 * r], e1 = E[3 * r + 1], e2 = E[3 * r + 2];
                R[i][3 * r] = e0 * j00 + e1 * j10 + e2 * j20;
                R[i][3 * r + 1] = e0 * j01 + e1 * j11 + e2 * j21;
                R[i][3 * r + 2] = e0 * j02 + e1 * j12 + e2 * j22;
                p[i][r] = TREE_R[i][r];
            }}
        }}
""" if has_revolute else ""
    jtype_table = ("static const int TREE_JTYPE[TVSMC_N] = {" + ", ".join(map(str, jtype))
                   + f"}};  /* 0 revolute, {PRISMATIC} prismatic */\n") if has_prismatic else ""
    parts = {}
    parts["_placements"] = f"""\
{jtype_table}/* Placement (R_i, p_i) of every body frame in its parent's frame at q (tree_placements). */
static void tree_placements(const tvsmc_real q[TVSMC_N], tvsmc_real R[TVSMC_N][9], tvsmc_real p[TVSMC_N][3])
{{
    int i, r{', k' if has_prismatic else ''};
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real a0 = TREE_AXIS[i][0], a1 = TREE_AXIS[i][1], a2 = TREE_AXIS[i][2];
        const tvsmc_real *E = TREE_E[i];
{prismatic}{revolute}    }}
}}
"""
    parts["_spatial"] = f"""\
/* Motion [w; v] of the parent's frame seen in frame (R, p): w' = R^T w, v' = R^T (v + w x p). */
static void motion_to_child(const tvsmc_real R[9], const tvsmc_real p[3], const tvsmc_real m[6], tvsmc_real out[6])
{{
    const tvsmc_real u0 = m[3] + m[1] * p[2] - m[2] * p[1];
    const tvsmc_real u1 = m[4] + m[2] * p[0] - m[0] * p[2];
    const tvsmc_real u2 = m[5] + m[0] * p[1] - m[1] * p[0];
    out[0] = R[0] * m[0] + R[3] * m[1] + R[6] * m[2];
    out[1] = R[1] * m[0] + R[4] * m[1] + R[7] * m[2];
    out[2] = R[2] * m[0] + R[5] * m[1] + R[8] * m[2];
    out[3] = R[0] * u0 + R[3] * u1 + R[6] * u2;
    out[4] = R[1] * u0 + R[4] * u1 + R[7] * u2;
    out[5] = R[2] * u0 + R[5] * u1 + R[8] * u2;
}}

/* [w; v] x [x; y] = [w x x; w x y + v x x] (spatial cross product of motions). */
static void cross_motion(const tvsmc_real a[6], const tvsmc_real b[6], tvsmc_real out[6])
{{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
    out[3] = a[1] * b[5] - a[2] * b[4] + a[4] * b[2] - a[5] * b[1];
    out[4] = a[2] * b[3] - a[0] * b[5] + a[5] * b[0] - a[3] * b[2];
    out[5] = a[0] * b[4] - a[1] * b[3] + a[3] * b[1] - a[4] * b[0];
}}

/* Motion subspace S_i of joint i in frame i: [a; 0] revolute, [0; a] prismatic. */
static void joint_axis(int i, tvsmc_real s[6])
{{
    int k;
    for (k = 0; k < 3; ++k) {{
        {'const int pr = TREE_JTYPE[i] == ' + str(PRISMATIC) + ';' if has_prismatic else ''}
        s[k] = {'pr ? ' + zero + ' : ' if has_prismatic else ''}TREE_AXIS[i][k];
        s[3 + k] = {'pr ? TREE_AXIS[i][k] : ' if has_prismatic else ''}{zero};
    }}
}}

/* Velocities V = J q', Vr = J v and accelerations Ar = J v' + Jdot(q') v - a_g of every body (_forward_pass).
   use_vel = 0: q' = v = 0; use_acc = 0: v' = 0 (those arrays are then not read). R, p are read only (not
   const: C99 does not convert tvsmc_real (*)[9] to const tvsmc_real (*)[9]). */
static void tree_forward(tvsmc_real R[TVSMC_N][9], tvsmc_real p[TVSMC_N][3], const tvsmc_real qd[TVSMC_N],
                         const tvsmc_real v[TVSMC_N], const tvsmc_real vd[TVSMC_N], int use_vel, int use_acc,
                         tvsmc_real V[TVSMC_N][6], tvsmc_real VR[TVSMC_N][6], tvsmc_real AR[TVSMC_N][6])
{{
    int i, k;
    for (i = 0; i < TVSMC_N; ++i) {{
        const int lam = TREE_PARENT[i];
        tvsmc_real V0[6], VR0[6], A[6], s[6], sq[6], c[6];
        const tvsmc_real qdi = use_vel ? qd[i] : {zero};
        const tvsmc_real vi = use_vel ? v[i] : {zero};
        const tvsmc_real vdi = use_acc ? vd[i] : {zero};
        if (lam < 0) {{
            for (k = 0; k < 6; ++k) {{
                V0[k] = {zero};
                VR0[k] = {zero};
            }}
            motion_to_child(R[i], p[i], TREE_NEG_G, A);
        }} else {{
            motion_to_child(R[i], p[i], V[lam], V0);
            motion_to_child(R[i], p[i], VR[lam], VR0);
            motion_to_child(R[i], p[i], AR[lam], A);
        }}
        joint_axis(i, s);
        for (k = 0; k < 6; ++k) {{
            V[i][k] = V0[k] + s[k] * qdi;
            VR[i][k] = VR0[k] + s[k] * vi;
            sq[k] = s[k] * qdi;
        }}
        cross_motion(VR[i], sq, c);
        for (k = 0; k < 6; ++k) {{
            AR[i][k] = A[k] + s[k] * vdi + c[k];
        }}
    }}
}}
"""
    parts["_inertia"] = _table2(P, "TREE_INERTIA", model.inertia, bodies,
                                "inertial parameters of each body at p_hat, payload merged, about its frame origin: "
                                "m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz [kg, kg m, kg m^2]") + f"""

/* Spatial inertia of body i times the motion [w; u]: [I_O w + h x u; m u + w x h], h = m c. */
static void inertia_apply(int i, const tvsmc_real w[6], tvsmc_real out[6])
{{
    const tvsmc_real *pi = TREE_INERTIA[i];
    out[0] = pi[4] * w[0] + pi[5] * w[1] + pi[7] * w[2] + pi[2] * w[5] - pi[3] * w[4];
    out[1] = pi[5] * w[0] + pi[6] * w[1] + pi[8] * w[2] + pi[3] * w[3] - pi[1] * w[5];
    out[2] = pi[7] * w[0] + pi[8] * w[1] + pi[9] * w[2] + pi[1] * w[4] - pi[2] * w[3];
    out[3] = pi[0] * w[3] + w[1] * pi[3] - w[2] * pi[2];
    out[4] = pi[0] * w[4] + w[2] * pi[1] - w[0] * pi[3];
    out[5] = pi[0] * w[5] + w[0] * pi[2] - w[1] * pi[1];
}}

/* [w; v] x* [n; f] = [w x n + v x f; w x f] (spatial cross product of a motion and a force). */
static void cross_force(const tvsmc_real a[6], const tvsmc_real f[6], tvsmc_real out[6])
{{
    out[0] = a[1] * f[2] - a[2] * f[1] + a[4] * f[5] - a[5] * f[4];
    out[1] = a[2] * f[0] - a[0] * f[2] + a[5] * f[3] - a[3] * f[5];
    out[2] = a[0] * f[1] - a[1] * f[0] + a[3] * f[4] - a[4] * f[3];
    out[3] = a[1] * f[5] - a[2] * f[4];
    out[4] = a[2] * f[3] - a[0] * f[5];
    out[5] = a[0] * f[4] - a[1] * f[3];
}}

/* Force [n; f] in frame (R, p) seen in the parent's frame: f' = R f, n' = R n + p x f'. */
static void force_to_parent(const tvsmc_real R[9], const tvsmc_real p[3], const tvsmc_real m[6], tvsmc_real out[6])
{{
    const tvsmc_real g0 = R[0] * m[3] + R[1] * m[4] + R[2] * m[5];
    const tvsmc_real g1 = R[3] * m[3] + R[4] * m[4] + R[5] * m[5];
    const tvsmc_real g2 = R[6] * m[3] + R[7] * m[4] + R[8] * m[5];
    out[0] = R[0] * m[0] + R[1] * m[1] + R[2] * m[2] + p[1] * g2 - p[2] * g1;
    out[1] = R[3] * m[0] + R[4] * m[1] + R[5] * m[2] + p[2] * g0 - p[0] * g2;
    out[2] = R[6] * m[0] + R[7] * m[1] + R[8] * m[2] + p[0] * g1 - p[1] * g0;
    out[3] = g0;
    out[4] = g1;
    out[5] = g2;
}}

/* Modified RNEA (Niemeyer and Slotine 1991; Echeandia and Wensing 2021): f_i = I Ar + B(V) Vr,
   B(V) W = (V x* I W + I (V x W) + W x* I V) / 2, tau_i = S_i . sum of the subtree's f. */
static void tree_rnea_placed(tvsmc_real R[TVSMC_N][9], tvsmc_real p[TVSMC_N][3], tvsmc_real V[TVSMC_N][6],
                             tvsmc_real VR[TVSMC_N][6], tvsmc_real AR[TVSMC_N][6], tvsmc_real out[TVSMC_N])
{{
    tvsmc_real F[TVSMC_N][6];
    int i, k;
    for (i = 0; i < TVSMC_N; ++i) {{
        tvsmc_real x[6], a[6], fa[6], ir[6], iv[6], b1[6], b2[6];
        cross_motion(V[i], VR[i], x);
        for (k = 0; k < 6; ++k) {{
            a[k] = AR[i][k] + {half} * x[k];
        }}
        inertia_apply(i, a, fa);
        inertia_apply(i, VR[i], ir);
        inertia_apply(i, V[i], iv);
        cross_force(V[i], ir, b1);
        cross_force(VR[i], iv, b2);
        for (k = 0; k < 6; ++k) {{
            F[i][k] = fa[k] + {half} * (b1[k] + b2[k]);
        }}
    }}
    for (i = TVSMC_N - 1; i >= 0; --i) {{
        const int lam = TREE_PARENT[i];
        tvsmc_real s[6], acc = {zero};
        joint_axis(i, s);
        for (k = 0; k < 6; ++k) {{
            acc += s[k] * F[i][k];
        }}
        out[i] = acc;
        if (lam >= 0) {{
            tvsmc_real f[6];
            force_to_parent(R[i], p[i], F[i], f);
            for (k = 0; k < 6; ++k) {{
                F[lam][k] += f[k];
            }}
        }}
    }}
}}
"""
    parts["_rnea"] = """\
/* The RNEA from q: placements, forward pass, tree_rnea_placed. */
static void tree_rnea(const tvsmc_real q[TVSMC_N], const tvsmc_real qd[TVSMC_N], const tvsmc_real v[TVSMC_N],
                      const tvsmc_real vd[TVSMC_N], int use_vel, int use_acc, tvsmc_real out[TVSMC_N])
{
    tvsmc_real R[TVSMC_N][9], p[TVSMC_N][3], V[TVSMC_N][6], VR[TVSMC_N][6], AR[TVSMC_N][6];
    tree_placements(q, R, p);
    tree_forward(R, p, qd, v, vd, use_vel, use_acc, V, VR, AR);
    tree_rnea_placed(R, p, V, VR, AR, out);
}
"""
    sig4 = ("const tvsmc_real q[TVSMC_N], const tvsmc_real qd[TVSMC_N], const tvsmc_real v[TVSMC_N],\n"
            "                                   const tvsmc_real vd[TVSMC_N]")
    parts["inverse_dynamics"] = f"""\
/* M(q) v' + C(q, q') v + g(q) of the tree at p_hat, C the Christoffel matrix (tree_rnea). */
static void plant_inverse_dynamics({sig4}, tvsmc_real out[TVSMC_N])
{{
    tree_rnea(q, qd, v, vd, 1, 1, out);
}}
"""
    parts["gravity"] = """\
/* g(q) of the tree at p_hat (tree_rnea with q' = v = v' = 0; those arguments are not read). */
static void plant_gravity(const tvsmc_real q[TVSMC_N], tvsmc_real out[TVSMC_N])
{
    tree_rnea(q, q, q, q, 0, 0, out);
}
"""
    T = np.asarray(model.payload_T, dtype=float)
    pb = int(model.payload_body)
    parts["_payload"] = _table2(P, "PAYLOAD_T", T, [f"row {k}" for k in range(10)],
                                f"payload parameters, payload frame {tree.payload_frame or '(last body)'} -> body "
                                f"{pb} ({bodies[pb]}) frame: pi_body = T pi_payload") + f"""
#define PAYLOAD_BODY {pb}  /* {bodies[pb]} carries the payload */

/* t . (I W) as a linear form in the 10 parameters: m tb.u + h.(u x ta + tb x w) + ta^T I_O w (_project). */
static void project(const tvsmc_real t[6], const tvsmc_real w[6], tvsmc_real y[10])
{{
    y[0] = t[3] * w[3] + t[4] * w[4] + t[5] * w[5];
    y[1] = w[4] * t[2] - w[5] * t[1] + t[4] * w[2] - t[5] * w[1];
    y[2] = w[5] * t[0] - w[3] * t[2] + t[5] * w[0] - t[3] * w[2];
    y[3] = w[3] * t[1] - w[4] * t[0] + t[3] * w[1] - t[4] * w[0];
    y[4] = t[0] * w[0];
    y[5] = t[0] * w[1] + t[1] * w[0];
    y[6] = t[1] * w[1];
    y[7] = t[0] * w[2] + t[2] * w[0];
    y[8] = t[1] * w[2] + t[2] * w[1];
    y[9] = t[2] * w[2];
}}
"""
    parts["regressor"] = f"""\
/* Slotine-Li regressor H(q, q', v, v') of the tree, H p = M v' + C(q, q') v + g (4) (tree_regressor):
   H[j][10 i + k] = S_j . Y_i e_k for j an ancestor of i (or i), S_j seen in frame i, with
   S . (V x* F) = -(V x S) . F: S . I_k A' - (V x S) . I_k Vr / 2 - (Vr x S) . I_k V / 2, A' = Ar + V x Vr / 2;
   the last 10 columns are the payload's, mapped to its body by PAYLOAD_T. */
static void plant_regressor({sig4}, tvsmc_real H[TVSMC_N][TVSMC_M])
{{
    tvsmc_real R[TVSMC_N][9], p[TVSMC_N][3], V[TVSMC_N][6], VR[TVSMC_N][6], AR[TVSMC_N][6];
    tvsmc_real S[TVSMC_N][TVSMC_N][6];  /* S[i][j]: axis of ancestor j seen in frame i */
    int i, j, k, c;
    tree_placements(q, R, p);
    tree_forward(R, p, qd, v, vd, 1, 1, V, VR, AR);
    for (j = 0; j < TVSMC_N; ++j) {{
        for (c = 0; c < TVSMC_M; ++c) {{
            H[j][c] = {zero};
        }}
    }}
    for (i = 0; i < TVSMC_N; ++i) {{
        const int lam = TREE_PARENT[i];
        tvsmc_real x[6], a[6];
        cross_motion(V[i], VR[i], x);
        for (k = 0; k < 6; ++k) {{
            a[k] = AR[i][k] + {half} * x[k];
        }}
        joint_axis(i, S[i][i]);
        for (j = lam; j >= 0; j = TREE_PARENT[j]) {{
            motion_to_child(R[i], p[i], S[lam][j], S[i][j]);
        }}
        for (j = i; j >= 0; j = TREE_PARENT[j]) {{
            tvsmc_real y1[10], y2[10], y3[10], t[6];
            project(S[i][j], a, y1);
            cross_motion(V[i], S[i][j], t);
            project(t, VR[i], y2);
            cross_motion(VR[i], S[i][j], t);
            project(t, V[i], y3);
            for (k = 0; k < 10; ++k) {{
                H[j][10 * i + k] = y1[k] - {half} * (y2[k] + y3[k]);
            }}
        }}
    }}
    for (j = 0; j < TVSMC_N; ++j) {{
        for (c = 0; c < 10; ++c) {{
            const int lo = c == 0 ? 0 : (c < 4 ? 1 : 4);  /* PAYLOAD_T[k][c] = 0 for k < lo */
            tvsmc_real acc = {zero};
            for (k = lo; k < 10; ++k) {{
                acc += H[j][10 * PAYLOAD_BODY + k] * PAYLOAD_T[k][c];
            }}
            H[j][10 * TVSMC_N + c] = acc;
        }}
    }}
}}
"""
    names = tuple(tree.parameter_names)

    def regressor_terms(cols) -> str:
        """``plant_regressor_terms``: H p_hat by the RNEA and the columns ``cols`` of H only."""
        cols = [int(c) for c in cols]
        nb = max(1, len(cols))
        by_body: dict = {}
        for b, c in enumerate(cols):
            body = c // 10 if c < 10 * n else pb
            by_body.setdefault(body, []).append((b, c))
        lines = []
        for body in sorted(by_body):
            lines.append(f"    body_regressor({body}, R, p, V, VR, AR, S, Y);  /* {bodies[body]} */")
            for b, c in by_body[body]:
                if c < 10 * n:
                    lines.append(f"    for (j = {body}; j >= 0; j = TREE_PARENT[j]) {{  /* column {c}: {names[c]} */\n"
                                 f"        HB[j][{b}] = Y[j][{c % 10}];\n    }}")
                else:
                    k0 = c - 10 * n
                    lo = 0 if k0 == 0 else (1 if k0 < 4 else 4)
                    lines.append(f"    for (j = {body}; j >= 0; j = TREE_PARENT[j]) {{  /* column {c}: {names[c]} */\n"
                                 f"        tvsmc_real acc = {zero};\n"
                                 f"        for (k = {lo}; k < 10; ++k) {{\n"
                                 f"            acc += Y[j][k] * PAYLOAD_T[k][{k0}];\n        }}\n"
                                 f"        HB[j][{b}] = acc;\n    }}")
        uses_k = any(c >= 10 * n for c in cols)
        body_calls = "\n".join(lines)
        return f"""\
/* Regressor of body i, Y[j][k] = H[j][10 i + k] for j = i and its ancestors (as plant_regressor). */
static void body_regressor(int i, tvsmc_real R[TVSMC_N][9], tvsmc_real p[TVSMC_N][3], tvsmc_real V[TVSMC_N][6],
                           tvsmc_real VR[TVSMC_N][6], tvsmc_real AR[TVSMC_N][6], tvsmc_real S[TVSMC_N][TVSMC_N][6],
                           tvsmc_real Y[TVSMC_N][10])
{{
    tvsmc_real x[6], a[6];
    int j, k;
    (void)R;
    (void)p;
    cross_motion(V[i], VR[i], x);
    for (k = 0; k < 6; ++k) {{
        a[k] = AR[i][k] + {half} * x[k];
    }}
    for (j = i; j >= 0; j = TREE_PARENT[j]) {{
        tvsmc_real y1[10], y2[10], y3[10], t[6];
        project(S[i][j], a, y1);
        cross_motion(V[i], S[i][j], t);
        project(t, VR[i], y2);
        cross_motion(VR[i], S[i][j], t);
        project(t, V[i], y3);
        for (k = 0; k < 10; ++k) {{
            Y[j][k] = y1[k] - {half} * (y2[k] + y3[k]);
        }}
    }}
}}

/* What the robust laws need of H (4): est = H(q, q', v, v') p_hat = M v' + C v + g by the RNEA (the identity
   of (4): no regressor needed for it), and HB = the {len(cols)} column(s) of H that the bounds P weigh in
   gamma_i = D_i + sum_j |H_ij| P_j (the other columns have P_j = 0). Same values as plant_regressor's to rounding. */
static void plant_regressor_terms({sig4}, tvsmc_real est[TVSMC_N], tvsmc_real HB[TVSMC_N][{nb}])
{{
    tvsmc_real R[TVSMC_N][9], p[TVSMC_N][3], V[TVSMC_N][6], VR[TVSMC_N][6], AR[TVSMC_N][6];
    tvsmc_real S[TVSMC_N][TVSMC_N][6], Y[TVSMC_N][10];
    int i, j{', k' if uses_k else ''};
    tree_placements(q, R, p);
    tree_forward(R, p, qd, v, vd, 1, 1, V, VR, AR);
    tree_rnea_placed(R, p, V, VR, AR, est);
    for (j = 0; j < TVSMC_N; ++j) {{
        for (i = 0; i < {nb}; ++i) {{
            HB[j][i] = {zero};
        }}
    }}
    for (i = 0; i < TVSMC_N; ++i) {{
        const int lam = TREE_PARENT[i];
        joint_axis(i, S[i][i]);
        for (j = lam; j >= 0; j = TREE_PARENT[j]) {{
            motion_to_child(R[i], p[i], S[lam][j], S[i][j]);
        }}
    }}
{body_calls}
}}
"""

    parts["regressor_terms"] = regressor_terms
    requires = {"regressor_terms": ("_inertia", "_payload"), "_spatial": ("_placements",), "_inertia": ("_spatial",), "_rnea": ("_inertia",),
                "inverse_dynamics": ("_rnea",), "gravity": ("_rnea",), "_payload": ("_spatial",), "regressor": ("_payload",)}
    src = f" from {tree.source}" if tree.source else ""
    return PlantC(n, int(model.p.size), tuple(float(x) for x in model.p), tuple(tree.parameter_names), constants,
                  parts, f"rigid-body tree{src}, {n} joints ({', '.join(joints)}), gravity {tuple(g.tolist())} m/s^2",
                  requires)
