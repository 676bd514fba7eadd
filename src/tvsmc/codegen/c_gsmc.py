"""C of the GSMC sliding law (2), (3), (6) with its forcing function (7), (10), (14).

The C follows :func:`tvsmc.control.gsmc.gsmc_init`, :func:`~tvsmc.control.gsmc.gsmc_update`,
:func:`tvsmc.forcing.time_varying.tv_alpha`, :func:`~tvsmc.forcing.time_varying.tv_state` and
:func:`tvsmc.forcing.exponential.rea_state` operation for operation, in the same order, so a
double build computes the same bits as the compiled Python. What depends only on the design
(c, tn, tf) is evaluated here, in Python with the same expressions, and baked in as constants:
w = pi / (2 tn) of (11), W = pi / (tf - tn) of (12), and L1, L2, L3, exp(-c (tf - tn)),
exp(-c tf) of (14). As in :mod:`tvsmc.forcing.time_varying`, exp(c tn) is never formed alone,
and L1, L2 are in their cancellation-free forms W^2 A9 / (2c) and L1 - w^2 A0 / c.

State layout, as gsmc (length 2 + 5 n):
``[t0, t_prev, s_prev (n), int_s (n), e0 (n), de0 (n), alpha (n)]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .c_robust import robust_c
from .ctext import CPrecision
from .plant_c import PlantC

__all__ = ["LawC", "gsmc_c", "tv_design_constants"]


@dataclass(frozen=True, slots=True)
class LawC:
    """The C of a control law: its constants and the bodies of init and step.

    ``state_size`` and ``diag_names`` are those of the Python controller; ``state_layout``
    documents the state vector; ``helpers`` holds the law's static functions.
    """

    state_size: int
    diag_names: tuple
    state_layout: str
    constants: str
    helpers: str
    init_body: str
    step_body: str
    description: str
    #: plant functions the law calls (:data:`tvsmc.codegen.plant_c.PLANT_FUNCTIONS`)
    needs: tuple = ("regressor",)
    #: columns of H the law's bounds weigh (``regressor_terms`` of a tree)
    cols: tuple = ()


def tv_design_constants(c: float, tn: float, tf: float) -> dict:
    """The design-only numbers of (11), (12), (14) for one joint, as :func:`tv_alpha` forms them.

    Returns
    -------
    dict
        ``w``, ``W``, ``L1``, ``L2``, ``L3``, ``E2`` = exp(-c (tf - tn)), ``Ef`` = exp(-c tf).
    """
    w = math.pi / (2.0 * tn)
    W = math.pi / (tf - tn)
    A0 = 1.0 / (c * c + w * w)
    A9 = 1.0 / (c * c + W * W)
    L1 = W * W * A9 / (2.0 * c)
    L2 = L1 - w * w * A0 / c
    L3 = w * A0
    return {"w": w, "W": W, "L1": L1, "L2": L2, "L3": L3, "E2": math.exp(-c * (tf - tn)), "Ef": math.exp(-c * tf)}


def gsmc_c(ctl, plant: PlantC, P: CPrecision) -> LawC:
    """The C of a :class:`~tvsmc.control.SlidingModeController` on the plant model ``plant``."""
    n = ctl.n
    lit = P.lit
    fabs, sin, cos, exp = P.fn("fabs"), P.fn("sin"), P.fn("cos"), P.fn("exp")
    zero, one, half = lit(0.0), lit(1.0), lit(0.5)
    use_sign = [int(ctl.switching == "sign" or float(phi) == 0.0) for phi in ctl.phi]
    const = [
        P.table("C_SLOPE", ctl.c, "c_i, slopes of the switching function (2) [1/s]", "c"),
        P.table("K_GAIN", ctl.K, "k_i, linear feedback gains K of the control law (6)", "K"),
        P.table("D_BOUND", ctl.D, "D_i, disturbance bounds |d_i| <= D_i in gamma_i of (6) [N m]", "D"),
        P.table("PHI", ctl.phi, "phi_i, boundary layers of sat(sigma_i / phi_i) replacing sgn in (6) [rad/s]", "phi"),
        f"static const int USE_SIGN[{n}] = {{{', '.join(map(str, use_sign))}}};"
        f"  /* 1: sgn(sigma_i) in (6) (switching = \"sign\", or phi_i = 0); 0: sat(sigma_i / phi_i); "
        f"here switching = \"{ctl.switching}\" */",
    ]
    rob = robust_c(plant, ctl.P, "D_BOUND[i]", "v", "vd", P)
    const += rob.tables
    helpers = []
    if ctl.forcing == "time_varying":
        d = [tv_design_constants(float(c), float(tn), float(tf))
             for c, tn, tf in zip(ctl.c, ctl.tn, ctl.tf, strict=True)]
        col = {key: [x[key] for x in d] for key in d[0]}
        const += [
            P.table("TF", ctl.tf, "tf_i, terminal times of the forcing function (10) [s]", "tf"),
            P.table("TN", ctl.tn, "tn_i, switching times of the forcing function (10), 0 < tn < tf [s]", "tn"),
            P.table("W_SIN", col["w"], "w = pi / (2 tn), frequency of the sine piece of (10), (11) [rad/s]", "w"),
            P.table("W_COS", col["W"], "W = pi / (tf - tn), frequency of the raised-cosine piece of (10), (12) [rad/s]",
                    "W"),
            P.table("L1", col["L1"], "L1 = 1/(2c) - c A9/2 = W^2 A9 / (2c) of (14), A9 = 1/(c^2 + W^2)", "L1"),
            P.table("L2", col["L2"], "L2 = -1/(2c) + c A0 - c A9/2 = L1 - w^2 A0 / c of (14), A0 = 1/(c^2 + w^2)",
                    "L2"),
            P.table("L3", col["L3"], "L3 = w A0 of (14)", "L3"),
            P.table("E2", col["E2"], "exp(-c (tf - tn)) of (14)", "exp(-c (tf - tn))"),
            P.table("EF", col["Ef"], "exp(-c tf) of (14)", "exp(-c tf)"),
        ]
        helpers.append(f"""\
/* alpha of (14): the amplitude of (10) that makes the ideal error reach e(tf) = 0. */
static tvsmc_real tv_alpha(int i, tvsmc_real e0, tvsmc_real de0)
{{
    const tvsmc_real c = C_SLOPE[i];
    const tvsmc_real k = de0 + c * e0;  /* k = f(0) = de0 + c e0, condition (C1) */
    return (L1[i] * k * ({one} + E2[i]) - (de0 / c) * EF[i]) / (L1[i] + L2[i] * E2[i] + L3[i] * EF[i]);
}}

/* TVSMC forcing function f and f' of (10) at tau = t - t0 >= 0, joint i. */
static void forcing(int i, tvsmc_real tau, tvsmc_real e0, tvsmc_real de0, tvsmc_real alpha, tvsmc_real *f,
                    tvsmc_real *fd)
{{
    tvsmc_real c, k;
    if (tau > TF[i]) {{  /* (10), t > tf */
        *f = {zero};
        *fd = {zero};
        return;
    }}
    c = C_SLOPE[i];
    k = de0 + c * e0;  /* (C1) */
    if (tau <= TN[i]) {{  /* (10), 0 <= t <= tn */
        const tvsmc_real w = W_SIN[i];
        *f = k - alpha * {sin}(w * tau);
        *fd = -alpha * w * {cos}(w * tau);
    }} else {{  /* (10), tn < t <= tf */
        const tvsmc_real W = W_COS[i];
        const tvsmc_real Kp = k - alpha;
        const tvsmc_real x = W * (tau - TN[i]);
        *f = {half} * Kp * ({one} + {cos}(x));
        *fd = -{half} * Kp * W * {sin}(x);
    }}
}}
""")
        alpha_init = "tv_alpha(i, e0, de0)"
        forcing_call = "forcing(i, tau, e0, de0, alpha, &f, &fd);"
        forcing_text = "TVSMC, time-varying forcing (10) with alpha (14)"
    elif ctl.forcing == "exponential":
        helpers.append(f"""\
/* REA-GSMC forcing function f = k exp(-c t) and f' of (7) at tau = t - t0 >= 0, joint i. */
static void forcing(int i, tvsmc_real tau, tvsmc_real e0, tvsmc_real de0, tvsmc_real *f, tvsmc_real *fd)
{{
    const tvsmc_real c = C_SLOPE[i];
    const tvsmc_real k = de0 + c * e0;  /* (C1) */
    const tvsmc_real ex = {exp}(-c * tau);
    *f = k * ex;
    *fd = -c * k * ex;
}}
""")
        alpha_init = zero
        forcing_call = "forcing(i, tau, e0, de0, &f, &fd);"
        forcing_text = "REA-GSMC, exponential forcing (7)"
    elif ctl.forcing == "none":
        alpha_init = zero
        forcing_call = f"f = {zero};  /* unforced GSMC: f = 0 in (2) */\n        fd = {zero};"
        forcing_text = "unforced GSMC, no forcing function (f = 0)"
    else:  # pragma: no cover - SlidingModeController validates forcing
        raise ValueError(f"controller.forcing = {ctl.forcing!r} is invalid: codegen supports none, exponential, "
                         "time_varying")
    unused_names = {"none": ("e0", "de0", "alpha", "tau"), "exponential": ("alpha",)}.get(ctl.forcing, ())
    unused = "".join(f"        (void){name};\n" for name in unused_names)
    init_body = f"""\
    int i, ok = 1;
    (void)qdd_d;
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {{
        return TVSMC_ERR_NONFINITE;
    }}
    state[0] = t0;  /* t0: the forcing function runs on t - t0 */
    state[1] = t0;  /* t_prev */
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real e0 = q[i] - q_d[i];
        const tvsmc_real de0 = qd[i] - qd_d[i];
        state[2 + i] = {zero};                 /* s_prev: s(t0) = 0 by (C1) */
        state[2 + TVSMC_N + i] = {zero};       /* int_0^t s */
        state[2 + 2 * TVSMC_N + i] = e0;
        state[2 + 3 * TVSMC_N + i] = de0;
        state[2 + 4 * TVSMC_N + i] = {alpha_init};  /* alpha */
        ok = ok && isfinite(state[2 + 4 * TVSMC_N + i]);
    }}
    return ok ? TVSMC_OK : TVSMC_ERR_NONFINITE;
"""
    step_body = f"""\
    tvsmc_real v[TVSMC_N], vd[TVSMC_N];
    {rob.decl}
    tvsmc_real tau, dt;
    int i;
    if (!inputs_finite(t, q, qd, q_d, qd_d, qdd_d) || !state_finite(state)) {{
        return TVSMC_ERR_NONFINITE;
    }}
    tau = t - state[0];  /* time since the start, for f */
    dt = t - state[1];
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real c = C_SLOPE[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real e0 = state[2 + 2 * TVSMC_N + i];
        const tvsmc_real de0 = state[2 + 3 * TVSMC_N + i];
        const tvsmc_real alpha = state[2 + 4 * TVSMC_N + i];
        tvsmc_real f, fd, integ, s, sigma;
{unused}        {forcing_call}
        integ = state[2 + TVSMC_N + i] + dt * state[2 + i];  /* int_0^t s, forward rule */
        s = ed + c * e - f;                                  /* (2) */
        sigma = s + c * integ;                               /* (3) */
        v[i] = qd_d[i] - c * e + f - c * integ;              /* v, so that sigma = q' - v */
        vd[i] = qdd_d[i] - c * ed + fd - c * s;              /* v' */
        diag[0][i] = s;
        diag[1][i] = sigma;
        diag[2][i] = f;
        new_state[2 + i] = s;
        new_state[2 + TVSMC_N + i] = integ;
        new_state[2 + 2 * TVSMC_N + i] = e0;
        new_state[2 + 3 * TVSMC_N + i] = de0;
        new_state[2 + 4 * TVSMC_N + i] = alpha;
    }}
    new_state[0] = state[0];
    new_state[1] = t;
    {rob.call}
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real sigma = diag[1][i];
{rob.terms}        tvsmc_real sw;
        if (USE_SIGN[i]) {{
            sw = sigma > {zero} ? {one} : (sigma < {zero} ? -{one} : {zero});
        }} else {{
            sw = sigma / PHI[i];
            if (sw < -{one}) {{
                sw = -{one};
            }}
            if (sw > {one}) {{
                sw = {one};
            }}
        }}
        u[i] = est - K_GAIN[i] * sigma - gamma * sw;  /* (6) */
    }}
    return TVSMC_OK;
"""
    return LawC(2 + 5 * n, ("s", "sigma", "f"), "[t0, t_prev, s_prev (n), int_s (n), e0 (n), de0 (n), alpha (n)]",
                "\n".join(const), "\n".join(helpers), init_body, step_body,
                f"GSMC sliding law (2), (3), (6), {forcing_text}", rob.needs, rob.cols)

