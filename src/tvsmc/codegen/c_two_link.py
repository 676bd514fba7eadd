"""C of the two-link arm's model (paper section 5), from :class:`~tvsmc.plants.TwoLinkModel`.

The expressions are those of :func:`tvsmc.plants.two_link.two_link_regressor`,
:func:`~tvsmc.plants.two_link.two_link_inverse_dynamics` and the arm's ``plant_gravity``,
operation for operation in the same order, so a double build gives the same bits as the
compiled Python. What depends only on p_hat and the lengths (theta_1..theta_4 of
``_thetas_from``, theta_3 l1, g theta_3, g theta_4) is computed here in Python with the same
expressions and baked in.
"""

from __future__ import annotations

from ..plants.two_link import TwoLinkModel
from .ctext import CPrecision
from .plant_c import PlantC

__all__ = ["two_link_c"]


def two_link_c(model: TwoLinkModel, names: tuple, P: CPrecision) -> PlantC:
    """The C of the two-link model with ``consts = [l1, l2, g]`` and p_hat baked in.

    Parameters
    ----------
    model : TwoLinkModel
        The controller's compiled plant model (p_hat, consts).
    names : tuple of str
        The parameter names, ``('J1', 'J2', 'mr2', 'mr1', 'm_p')``.
    P : CPrecision
    """
    l1, l2, g = (float(x) for x in model.consts)
    p = [float(x) for x in model.p]
    lit = P.lit
    sin, cos = P.fn("sin"), P.fn("cos")
    # _thetas_from(p, l1, l2), same expressions
    mp = p[4]
    th1, th2, th3, th4 = p[0] + mp * l1 * l1, p[1] + mp * l2 * l2, p[2] + mp * l2, p[3] + mp * l1
    constants = "\n".join([
        f"static const tvsmc_real LINK_L1 = {lit(l1, 'l1')};  /* l1, length of link 1 [m] (paper section 5) */",
        f"static const tvsmc_real LINK_L2 = {lit(l2, 'l2')};  /* l2, length of link 2 [m] (paper section 5) */",
        f"static const tvsmc_real GRAVITY = {lit(g, 'g')};  /* g [m/s^2], along -y (paper section 5) */",
    ])
    model_consts = "\n".join([
        f"static const tvsmc_real TH12 = {lit(th1 + th2, 'theta1 + theta2')};  /* theta1 + theta2, "
        "theta1 = J1 + m_p l1^2, theta2 = J2 + m_p l2^2 (p_hat) */",
        f"static const tvsmc_real TH2 = {lit(th2, 'theta2')};  /* theta2 = J2 + m_p l2^2 */",
        f"static const tvsmc_real TH3L1 = {lit(th3 * l1, 'theta3 l1')};  /* theta3 l1, theta3 = mr2 + m_p l2 */",
    ])
    grav_consts = "\n".join([
        f"static const tvsmc_real G_TH3 = {lit(g * th3, 'g theta3')};  /* g theta3 */",
        f"static const tvsmc_real G_TH4 = {lit(g * th4, 'g theta4')};  /* g theta4, theta4 = mr1 + m_p l1 */",
    ])
    zero, two = lit(0.0), lit(2.0)
    sig_q = "const tvsmc_real q[TVSMC_N]"
    sig4 = (f"{sig_q}, const tvsmc_real qd[TVSMC_N], const tvsmc_real v[TVSMC_N],\n"
            "                                   const tvsmc_real vd[TVSMC_N]")
    regressor = f"""\
/* Regressor H(q, q', v, v') of the two-link arm, H p = M(q) v' + C(q, q') v + g(q)  (4), (paper section 5).
   Columns: {', '.join(names)}; the m_p column is l1^2 H[:, J1] + l2^2 H[:, J2] + l2 H[:, mr2] + l1 H[:, mr1]. */
static void plant_regressor({sig4}, tvsmc_real H[TVSMC_N][TVSMC_M])
{{
    const tvsmc_real c2 = {cos}(q[1]);
    const tvsmc_real s2 = {sin}(q[1]);
    const tvsmc_real c12 = {cos}(q[0] + q[1]);
    int i;
    H[0][0] = vd[0];
    H[1][0] = {zero};
    H[0][1] = vd[0] + vd[1];
    H[1][1] = vd[0] + vd[1];
    H[0][2] = LINK_L1 * ({two} * c2 * vd[0] + c2 * vd[1] - s2 * (qd[1] * v[0] + (qd[0] + qd[1]) * v[1]));
    H[0][2] += GRAVITY * c12;
    H[1][2] = LINK_L1 * (c2 * vd[0] + s2 * qd[0] * v[0]) + GRAVITY * c12;
    H[0][3] = GRAVITY * {cos}(q[0]);
    H[1][3] = {zero};
    for (i = 0; i < 2; ++i) {{
        H[i][4] = LINK_L1 * LINK_L1 * H[i][0] + LINK_L2 * LINK_L2 * H[i][1] + LINK_L2 * H[i][2] + LINK_L1 * H[i][3];
    }}
}}
"""
    inverse_dynamics = f"""\
/* M(q) v' + C(q, q') v + g(q) of the two-link arm at p_hat (paper section 5, (1)). */
static void plant_inverse_dynamics({sig4}, tvsmc_real out[TVSMC_N])
{{
    const tvsmc_real hc = TH3L1 * {cos}(q[1]);
    const tvsmc_real s2 = {sin}(q[1]);
    const tvsmc_real g2 = G_TH3 * {cos}(q[0] + q[1]);
    const tvsmc_real b1 = -TH3L1 * s2 * (qd[1] * v[0] + (qd[0] + qd[1]) * v[1]) + G_TH4 * {cos}(q[0]) + g2;
    const tvsmc_real b2 = TH3L1 * s2 * qd[0] * v[0] + g2;
    out[0] = (TH12 + {two} * hc) * vd[0] + (TH2 + hc) * vd[1] + b1;
    out[1] = (TH2 + hc) * vd[0] + TH2 * vd[1] + b2;
}}
"""
    gravity = f"""\
/* g(q) of the two-link arm at p_hat (paper section 5). */
static void plant_gravity({sig_q}, tvsmc_real out[TVSMC_N])
{{
    const tvsmc_real g2 = G_TH3 * {cos}(q[0] + q[1]);
    out[0] = G_TH4 * {cos}(q[0]) + g2;
    out[1] = g2;
}}
"""
    parts = {"regressor": regressor, "inverse_dynamics": inverse_dynamics, "gravity": gravity,
             "_link_consts": constants + "\n", "_model_consts": model_consts + "\n", "_grav_consts": grav_consts + "\n"}
    requires = {"regressor": ("_link_consts",), "inverse_dynamics": ("_model_consts", "_grav_consts"),
                "gravity": ("_grav_consts",)}
    # every constant is written with the function that reads it (an unused static const is a warning in C)
    return PlantC(2, 5, tuple(p), tuple(names), "", parts,
                  f"two-link arm in the vertical plane (paper section 5), l1 = {l1:g} m, l2 = {l2:g} m, "
                  f"g = {g:g} m/s^2", requires)
