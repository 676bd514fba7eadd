"""C of the implicit (chattering-free) discretisations of the sliding laws (``discretisation = "implicit"``).

Mirrors :mod:`tvsmc.control._implicit` as the laws call it, operation for operation:

* GSMC (TVSMC, REA-GSMC, unforced) and conventional SMC: the switch sgn / sat of (6) replaced
  by xi_i = proj_[-1, 1](((M_hat(q) - h K) sigma)_i / (h gamma_i)) over the period h since the
  previous step (:func:`~tvsmc.control._implicit.implicit_switch_i`; Acary and Brogliato,
  Systems & Control Letters 59 (2010) 284-293), with M_hat(q) the model's mass matrix
  (:func:`tvsmc.plants.two_link.two_link_mass`); conventional SMC then keeps t_prev as its
  state (length 1), as the Python law does;
* super-twisting: the closed-form implicit step of Brogliato, Polyakov and Efimov, IEEE TAC 65
  (2020) 3707-3713 (:func:`~tvsmc.control._implicit.implicit_super_twisting`), which needs no
  mass matrix.

The GSMC and SMC forms are the explicit emitters' C (:mod:`tvsmc.codegen.c_gsmc`,
:mod:`tvsmc.codegen.c_laws`) with the switch and its tables replaced, so everything else is the
same text. The mass matrix M_hat(q): the two-link arm's closed form (``two_link_mass``), or on a
rigid tree :func:`tree_mass_c` (column j the at-rest RNEA for v' = e_j, equal to numba's CRBA to
rounding); any other model is refused by name.
"""

from __future__ import annotations

import dataclasses

from .ctext import CPrecision

__all__ = ["with_implicit", "gsmc_implicit_c", "smc_implicit_c", "st_implicit_c"]


def with_implicit(explicit, implicit):
    """A law emitter that writes ``implicit`` when the compiled model's ``implicit`` flag is set, else ``explicit``."""
    def emit(ctl, model, plant, P):
        return (implicit if getattr(model, "implicit", False) else explicit)(ctl, model, plant, P)
    return emit


def tree_mass_c(P: CPrecision) -> str:
    """``tree_mass(q, M)``: M(q) of a rigid tree, column j the RNEA of the placed tree at rest, without gravity,
    for v' = e_j (only joint j's subtree accelerates; with zero velocities the body forces are I_i a_i).

    Needs the tree's ``_placements``, ``_spatial`` and ``_inertia`` parts (:mod:`tvsmc.codegen.c_tree`) written
    before it. numba forms M by the CRBA (``tree_crba``): the same matrix, equal to rounding.
    """
    zero = P.lit(0.0)
    return f"""\
/* M(q) of the tree at p_hat, column by column: the RNEA at rest with no gravity and v' = e_j. */
static void tree_mass(const tvsmc_real q[TVSMC_N], tvsmc_real M[TVSMC_N][TVSMC_N])
{{
    tvsmc_real R[TVSMC_N][9], p[TVSMC_N][3], AR[TVSMC_N][6], F[TVSMC_N][6], ax[6];
    int moving[TVSMC_N];
    int i, j, k;
    tree_placements(q, R, p);
    for (j = 0; j < TVSMC_N; ++j) {{
        for (i = 0; i < TVSMC_N; ++i) {{  /* forward: a_i = X a_parent + s_i [i = j], f_i = I_i a_i */
            const int lam = TREE_PARENT[i];
            moving[i] = i == j || (lam >= 0 && moving[lam]);
            if (!moving[i]) {{
                for (k = 0; k < 6; ++k) {{
                    F[i][k] = {zero};
                }}
                continue;
            }}
            if (i == j) {{
                joint_axis(i, ax);
                if (lam >= 0 && moving[lam]) {{
                    motion_to_child(R[i], p[i], AR[lam], AR[i]);
                    for (k = 0; k < 6; ++k) {{
                        AR[i][k] += ax[k];
                    }}
                }} else {{
                    for (k = 0; k < 6; ++k) {{
                        AR[i][k] = ax[k];
                    }}
                }}
            }} else {{
                motion_to_child(R[i], p[i], AR[lam], AR[i]);
            }}
            inertia_apply(i, AR[i], F[i]);
        }}
        for (i = TVSMC_N - 1; i >= 0; --i) {{  /* backward: M_ij = s_i . (f of the subtree of i) */
            const int lam = TREE_PARENT[i];
            tvsmc_real acc = {zero};
            joint_axis(i, ax);
            for (k = 0; k < 6; ++k) {{
                acc += ax[k] * F[i][k];
            }}
            M[i][j] = acc;
            if (lam >= 0) {{
                tvsmc_real f[6];
                force_to_parent(R[i], p[i], F[i], f);
                for (k = 0; k < 6; ++k) {{
                    F[lam][k] += f[k];
                }}
            }}
        }}
    }}
}}
"""


def _mass_c(ctl, P: CPrecision) -> str:
    from ..plants.rigid_tree import RigidTreeModel
    from ..plants.two_link import TwoLinkModel

    pm = ctl.model.compiled()
    if type(pm) is RigidTreeModel:
        return tree_mass_c(P) + """
/* M_hat(q) for the implicit switch (the tree's M by tree_mass). */
static void implicit_mass(const tvsmc_real q[TVSMC_N], tvsmc_real M[TVSMC_N][TVSMC_N])
{
    tree_mass(q, M);
}
"""
    if type(pm) is not TwoLinkModel:
        raise ValueError(f"controller.discretisation = 'implicit' on controller.model = {type(ctl.model).__name__} "
                         f"(compiled model {type(pm).__name__}) has no C emitter: the implicit switch needs the mass "
                         "matrix M_hat(q), which codegen writes for the two-link arm and rigid trees")
    p = [float(x) for x in pm.p]
    l1, l2 = float(pm.consts[0]), float(pm.consts[1])
    mp = p[4]
    th1, th2, th3 = p[0] + mp * l1 * l1, p[1] + mp * l2 * l2, p[2] + mp * l2   # _thetas_from
    lit = P.lit
    return f"""\
static const tvsmc_real IMP_TH12 = {lit(th1 + th2, 'theta1 + theta2')};  /* theta1 + theta2 (p_hat) */
static const tvsmc_real IMP_TH2 = {lit(th2, 'theta2')};  /* theta2 = J2 + m_p l2^2 */
static const tvsmc_real IMP_TH3L1 = {lit(th3 * l1, 'theta3 l1')};  /* theta3 l1, theta3 = mr2 + m_p l2 */

/* M_hat(q) of the two-link arm (tvsmc.plants.two_link.two_link_mass), for the implicit switch. */
static void implicit_mass(const tvsmc_real q[TVSMC_N], tvsmc_real M[TVSMC_N][TVSMC_N])
{{
    const tvsmc_real hc = IMP_TH3L1 * {P.fn('cos')}(q[1]);
    M[0][0] = IMP_TH12 + {lit(2.0)} * hc;
    M[0][1] = IMP_TH2 + hc;
    M[1][0] = IMP_TH2 + hc;
    M[1][1] = IMP_TH2;
}}
"""


def _switch_c(P: CPrecision) -> str:
    zero, one = P.lit(0.0), P.lit(1.0)
    return f"""\
/* The implicit switch of joint i (Acary and Brogliato 2010; tvsmc.control._implicit.implicit_switch_i):
   xi_i = proj_[-1, 1](((M - h K) sigma)_i / (h gamma_i)); sgn((M sigma)_i) when h gamma_i = 0. */
static tvsmc_real implicit_switch_i(tvsmc_real M[TVSMC_N][TVSMC_N], tvsmc_real K_i, tvsmc_real gamma_i,
                                    tvsmc_real h, const tvsmc_real sigma[TVSMC_N], int i)
{{
    tvsmc_real w = -h * K_i * sigma[i], hg, x;
    int j;
    for (j = 0; j < TVSMC_N; ++j) {{
        w += M[i][j] * sigma[j];
    }}
    hg = h * gamma_i;
    if (!(hg > {zero})) {{
        return w > {zero} ? {one} : (w < {zero} ? -{one} : {zero});
    }}
    x = w / hg;
    x = x < -{one} ? -{one} : x;   /* proj_box: min(1, max(-1, x)) */
    return x > {one} ? {one} : x;
}}
"""


def _drop_tables(consts: str) -> str:
    """The explicit switch's tables (PHI, USE_SIGN) removed: unused by the implicit form (-Werror)."""
    keep = [ln for ln in consts.splitlines()
            if not (ln.startswith("static const tvsmc_real PHI[") or ln.startswith("static const int USE_SIGN["))]
    return "\n".join(keep)


def _replace(text: str, old: str, new: str, what: str) -> str:
    if text.count(old) != 1:   # the explicit emitter changed: fail loudly rather than emit a wrong law
        raise RuntimeError(f"c_implicit: the explicit {what} C does not have the expected form ({old.strip()[:60]!r})")
    return text.replace(old, new)


def _insert_mass(step: str, what: str) -> str:
    """``implicit_mass(q, M_IMP)`` after the law's plant call (the full regressor, or a tree's terms / RNEA)."""
    for call in ("    plant_regressor(q, qd, v, vd, H);\n", "    plant_regressor_terms(q, qd, v, vd, est_m, HB);\n",
                 "    plant_inverse_dynamics(q, qd, v, vd, est_m);\n"):
        if step.count(call) == 1:
            return step.replace(call, call + "    implicit_mass(q, M_IMP);  /* M_hat(q) */\n")
    raise RuntimeError(f"c_implicit: the explicit {what} C has no plant call where M_hat(q) goes")


def gsmc_implicit_c(ctl, model, plant, P: CPrecision):
    """GSMC with the implicit switch: :func:`tvsmc.codegen.c_gsmc.gsmc_c` with xi_i in place of sgn / sat."""
    from .c_gsmc import gsmc_c

    mass = _mass_c(ctl, P)
    lc = gsmc_c(ctl, plant, P)
    step = lc.step_body
    step = _replace(step, "    tvsmc_real tau, dt;\n",
                    "    tvsmc_real tau, dt;\n    tvsmc_real M_IMP[TVSMC_N][TVSMC_N];\n", "GSMC")
    step = _insert_mass(step, "GSMC")
    start = step.index("        tvsmc_real sw;\n        if (USE_SIGN[i]) {")
    end = step.index("        u[i] = est - K_GAIN[i] * sigma - gamma * sw;  /* (6) */")
    step = (step[:start] + "        const tvsmc_real sw = implicit_switch_i(M_IMP, K_GAIN[i], gamma, dt, diag[1], i);"
            "  /* implicit (Acary and Brogliato 2010) */\n" + step[end:])
    return dataclasses.replace(lc, constants=_drop_tables(lc.constants), helpers=lc.helpers + "\n" + mass + "\n"
                               + _switch_c(P), step_body=step,
                               description=lc.description + ", implicit switch (Acary and Brogliato 2010)")


def smc_implicit_c(ctl, model, plant, P: CPrecision):
    """Conventional SMC with the implicit switch; state [t_prev] (the period h), as smc_update."""
    from .c_laws import _check_inputs, smc_c

    mass = _mass_c(ctl, P)
    lc = smc_c(ctl, model, plant, P)
    step = lc.step_body
    step = _replace(step, "    (void)state;\n    (void)new_state;\n" + _check_inputs(False),
                    "    tvsmc_real h, M_IMP[TVSMC_N][TVSMC_N];\n" + _check_inputs(True)
                    + "    h = t - state[0];  /* the period since the previous step */\n    new_state[0] = t;\n", "SMC")
    step = _insert_mass(step, "SMC")
    step = _replace(step, "gamma * switch_fn(diag[0][i], PHI[i], USE_SIGN[i]);",
                    "gamma * implicit_switch_i(M_IMP, K_GAIN[i], gamma, h, diag[0], i);", "SMC")
    init = f"""\
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {{
        return TVSMC_ERR_NONFINITE;
    }}
    state[0] = t0;  /* t_prev */
    return TVSMC_OK;
"""
    return dataclasses.replace(lc, state_size=1, state_layout="[t_prev]", constants=_drop_tables(lc.constants),
                               helpers=mass + "\n" + _switch_c(P), init_body=init, step_body=step,
                               description=lc.description + ", implicit switch (Acary and Brogliato 2010)")


def st_implicit_c(ctl, model, plant, P: CPrecision):
    """Super-twisting with the implicit step of Brogliato, Polyakov and Efimov (2020), as st_update."""
    from .c_laws import st_c

    lc = st_c(ctl, model, plant, P)
    lit = P.lit
    zero, two, four = lit(0.0), lit(2.0), lit(4.0)
    fabs, sqrt = P.fn("fabs"), P.fn("sqrt")
    helper = f"""
/* One implicit super-twisting step (Brogliato, Polyakov and Efimov 2020; _implicit.implicit_super_twisting):
   s_(k+1) and z_(k+1) of the scalar inclusion, by its closed-form (cancellation-free) root. */
static void implicit_super_twisting(tvsmc_real s, tvsmc_real z, tvsmc_real h, tvsmc_real k1, tvsmc_real k2,
                                    tvsmc_real *s1, tvsmc_real *z1)
{{
    tvsmc_real r, thr, sg, b, c, x;
    if (h <= {zero}) {{
        *s1 = s;
        *z1 = z;
        return;
    }}
    r = s + h * z;
    thr = h * h * k2;
    if ({fabs}(r) <= thr) {{
        *s1 = {zero};
        *z1 = z - r / h;
        return;
    }}
    sg = sgn(r);
    b = h * k1;
    c = {fabs}(r) - thr;
    x = {two} * c / (b + {sqrt}(b * b + {four} * c));  /* the positive root of x^2 + b x = c */
    *s1 = sg * x * x;
    *z1 = z - h * k2 * sg;
}}
"""
    step = lc.step_body
    old_z = ("        const tvsmc_real z = state[1 + i] - dt * K2[i] * sgn(state[1 + TVSMC_N + i]);  "
             "/* forward Euler, z' = -k2 sgn(s) */\n        const tvsmc_real s = ed + c * e;\n")
    new_z = ("        const tvsmc_real s = ed + c * e;\n        tvsmc_real s1, z;\n"
             "        implicit_super_twisting(s, state[1 + i], dt, K1[i], K2[i], &s1, &z);  /* implicit (2020) */\n")
    step = _replace(step, old_z, new_z, "super-twisting")
    step = _replace(step, f"-K1[i] * {sqrt}({fabs}(s)) * sgn(s) + z;", f"-K1[i] * {sqrt}({fabs}(s1)) * sgn(s1) + z;",
                    "super-twisting")
    return dataclasses.replace(lc, helpers=lc.helpers + helper, step_body=step,
                               description=lc.description + ", implicit step (Brogliato, Polyakov and Efimov 2020)")
