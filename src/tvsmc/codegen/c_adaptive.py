"""C of the laws with an adapted gain, an integral or an estimate in their state, and of Gao's reaching law.

===========================================  ==================================================  =====================
law (compiled model)                          mirrors                                              plant functions
===========================================  ==================================================  =====================
AdaptiveSuperTwistingSMC (ASTModel)           :func:`tvsmc.control.adaptive_super_twisting`        inverse dynamics
IntegralSMC (ISMCModel)                       :func:`tvsmc.control.integral_smc.ismc_update`       regressor (terms)
SlotineLiAdaptive (SlotineLiModel)            :func:`tvsmc.control.slotine_li.slotine_li_update`   regressor (terms)
GaoReachingLaw (GaoModel)                     ``_update`` of :mod:`tvsmc.control.gao`              inverse dynamics
===========================================  ==================================================  =====================

Operation for operation in the order of the compiled Python, with the same state layout
(a state vector of the Python law and of the C compare one to one):

* adaptive super-twisting: ``[t_prev, v (n), alpha (n), s_prev (n)]``, v and alpha by
  forward Euler with the previous period's s, alpha kept >= alpha_m / 2;
* integral SMC: ``[t_prev, z (n), w_prev (n)]``, z by forward Euler, z(0) = e'(0);
* Slotine-Li: ``[t_prev, p_hat_A (k), rate_prev (k)]``, p_hat_A by forward Euler, starting at
  the model's values.

On a rigid tree the regressor is not formed whole: integral SMC takes H p_hat by the RNEA and
the columns with P_j > 0 (:func:`tvsmc.codegen.c_robust.robust_c`), Slotine-Li H p_hat by the
RNEA and the adapted columns of H (``plant_regressor_terms`` with those columns). Equal to the
full regressor to rounding (the UR5 tests compare to 1e-12), bit for bit on the two-link arm,
where the full regressor is used as the Python does.
"""

from __future__ import annotations

from .c_gsmc import LawC
from .c_laws import _check_inputs, _stateless_init, _switch_c, _use_sign
from .c_robust import robust_c
from .ctext import CPrecision
from .plant_c import PlantC

__all__ = ["adaptive_super_twisting_c", "integral_smc_c", "slotine_li_c", "gao_c"]


def _sgn_c(P: CPrecision) -> str:
    zero, one = P.lit(0.0), P.lit(1.0)
    return f"""\
static tvsmc_real sgn(tvsmc_real x)
{{
    return x > {zero} ? {one} : (x < {zero} ? -{one} : {zero});
}}
"""


def adaptive_super_twisting_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """AdaptiveSuperTwistingSMC, (1)-(5) of :mod:`tvsmc.control.adaptive_super_twisting` (Shtessel et al. 2012)."""
    lit = P.lit
    zero, two, half = lit(0.0), lit(2.0), lit(0.5)
    consts = [P.table("C_SLOPE", model.c, "c_i, slopes of s = e' + c e (1) [1/s]", "c"),
              P.table("ALPHA0", model.alpha0, "alpha_i(0), initial gains", "alpha0"),
              P.table("ALPHA_M", model.alpha_m, "alpha_m_i, threshold of the adaptation (3)", "alpha_m"),
              P.table("RATE", model.rate, "omega1 sqrt(gamma1 / 2), adaptation rate of (3)", "omega1 sqrt(gamma1/2)"),
              P.table("ETA_A", model.eta_a, "eta_a_i, growth rate of alpha below alpha_m (3)", "eta_a"),
              P.table("EPS", model.eps, "eps_i of beta = 2 eps alpha + beta0 (4)", "eps"),
              P.table("BETA0", model.beta0, "beta0_i of (4) [rad/s^3]", "beta0"),
              P.table("MU", model.mu, "mu_i, width of the real-sliding band |s| <= mu [rad/s]", "mu")]
    init = f"""\
    int i;
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {{
        return TVSMC_ERR_NONFINITE;
    }}
    state[0] = t0;  /* t_prev */
    for (i = 0; i < TVSMC_N; ++i) {{
        state[1 + i] = {zero};                   /* v = 0 */
        state[1 + TVSMC_N + i] = ALPHA0[i];      /* alpha = alpha0 */
        state[1 + 2 * TVSMC_N + i] = {zero};     /* s_prev = 0 */
    }}
    return TVSMC_OK;
"""
    step = f"""\
    tvsmc_real a[TVSMC_N];
    tvsmc_real dt;
    int i;
{_check_inputs(True)}    dt = t - state[0];
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real s_prev = state[1 + 2 * TVSMC_N + i];
        tvsmc_real alpha = state[1 + TVSMC_N + i];
        const tvsmc_real beta_prev = {two} * EPS[i] * alpha + BETA0[i];                      /* (4) */
        const tvsmc_real v = state[1 + i] - dt * beta_prev * sgn(s_prev);                   /* (2), forward Euler */
        const tvsmc_real floor_a = {half} * ALPHA_M[i];
        const tvsmc_real c = C_SLOPE[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        tvsmc_real s, w;
        if (alpha > ALPHA_M[i]) {{                                                          /* (3) */
            alpha = alpha + dt * RATE[i] * sgn({P.fn('fabs')}(s_prev) - MU[i]);
        }} else {{
            alpha = alpha + dt * ETA_A[i];
        }}
        alpha = alpha >= floor_a ? alpha : floor_a;                                         /* alpha >= alpha_m / 2 */
        s = ed + c * e;                                                                     /* (1) */
        w = -alpha * {P.fn('sqrt')}({P.fn('fabs')}(s)) * sgn(s) + v;
        a[i] = qdd_d[i] - c * ed + w;                                                       /* (5) */
        diag[0][i] = s;
        diag[1][i] = v;
        diag[2][i] = alpha;
        diag[3][i] = {two} * EPS[i] * alpha + BETA0[i];
        new_state[1 + i] = v;
        new_state[1 + TVSMC_N + i] = alpha;
        new_state[1 + 2 * TVSMC_N + i] = s;
    }}
    new_state[0] = t;
    plant_inverse_dynamics(q, qd, qd, a, u);  /* u = M_hat a + C_hat q' + g_hat */
    return TVSMC_OK;
"""
    return LawC(1 + 3 * plant.n, ("s", "v", "alpha", "beta"), "[t_prev, v (n), alpha (n), s_prev (n)]",
                "\n".join(consts), _sgn_c(P), init, step,
                "adaptive-gain super-twisting SMC on s = e' + c e (Shtessel, Taleb and Plestan 2012)",
                ("inverse_dynamics",))


def integral_smc_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """IntegralSMC, (1)-(5) of :mod:`tvsmc.control.integral_smc` (Utkin and Shi 1996); state [t_prev, z, w_prev]."""
    n = plant.n
    consts = [P.table("KP", model.Kp, "Kp_i, nominal proportional gains of (1) [1/s^2]", "Kp"),
              P.table("KD", model.Kd, "Kd_i, nominal derivative gains of (1) [1/s]", "Kd"),
              P.table("ETA", model.eta, "eta_i, acceleration-level switching gains (3) [rad/s^2]", "eta"),
              P.table("D_BOUND", model.D, "D_i, torque-level disturbance bounds (5) [N m]", "D"),
              P.table("PHI", model.phi, "phi_i, boundary layers of sat(s / phi_i) [rad/s]", "phi"),
              _use_sign(model, n)]
    # H(q, q', q', a) p_hat and gamma_i = D_i + sum_j |H_ij| P_j: robust_model_torque of tvsmc.control._law
    rob = robust_c(plant, model.P, "D_BOUND[i]", "qd", "a", P)
    init = """\
    int i;
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {
        return TVSMC_ERR_NONFINITE;
    }
    state[0] = t0;  /* t_prev */
    for (i = 0; i < TVSMC_N; ++i) {
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        state[1 + i] = ed;                                  /* z(0) = e'(0): s(0) = 0 */
        state[1 + TVSMC_N + i] = -KD[i] * ed - KP[i] * e;   /* w = -Kd e' - Kp e */
    }
    return TVSMC_OK;
"""
    step = f"""\
    tvsmc_real a[TVSMC_N];
    {rob.decl}
    tvsmc_real dt;
    int i;
{_check_inputs(True)}    dt = t - state[0];
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real z = state[1 + i] + dt * state[1 + TVSMC_N + i];  /* (2), forward Euler */
        const tvsmc_real w = -KD[i] * ed - KP[i] * e;
        const tvsmc_real s = ed - z;
        diag[0][i] = s;
        diag[1][i] = z;
        a[i] = qdd_d[i] + w - ETA[i] * switch_fn(s, PHI[i], USE_SIGN[i]);  /* (1), (3) */
        new_state[1 + i] = z;
        new_state[1 + TVSMC_N + i] = w;
    }}
    new_state[0] = t;
    {rob.call}
    for (i = 0; i < TVSMC_N; ++i) {{
{rob.terms}        u[i] = est - gamma * switch_fn(diag[0][i], PHI[i], USE_SIGN[i]);  /* (4)-(5) */
    }}
    return TVSMC_OK;
"""
    return LawC(1 + 2 * n, ("s", "z"), "[t_prev, z (n), w_prev (n)]", "\n".join(consts + rob.tables),
                _switch_c(P), init, step, "integral SMC around computed torque, s = e' - z (Utkin and Shi 1996)",
                rob.needs, rob.cols)


def slotine_li_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """SlotineLiAdaptive, (1)-(3) of :mod:`tvsmc.control.slotine_li` (Slotine and Li 1987)."""
    idx = tuple(int(j) for j in model.idx)
    k = len(idx)
    names = [plant.parameter_names[j] for j in idx]
    full = "regressor_terms" not in plant.parts
    consts = [P.table("LAM", model.lam, "Lam_i of s = e' + Lam e (1) [1/s]", "lam"),
              P.table("K_GAIN", model.K, "K_i, gains K_D of (2) [N m s/rad]", "K"),
              P.table("GAMMA_A", model.gamma, "Gamma_j, adaptation gains of (3), of " + ", ".join(names), "Gamma"),
              P.table("P_MODEL_A", [plant.p_hat[j] for j in idx], "the model's values of the adapted parameters "
                      + ", ".join(names) + " (the initial estimates)", "p_A")]
    if full:
        consts.insert(0, P.table("P_HAT", plant.p_hat, "p, the model's parameters " + ", ".join(plant.parameter_names)
                                 + " (the adapted entries replaced by their estimates in (2))", "p"))
        consts.append(f"static const int IDX_A[{k}] = {{{', '.join(map(str, idx))}}};  /* columns of H of the "
                      f"adapted parameters {', '.join(names)} */")
        decl = "tvsmc_real H[TVSMC_N][TVSMC_M];"
        call = "plant_regressor(q, qd, v, vd, H);"
        est = """\
        tvsmc_real est = ZERO;
        int j;
        for (j = 0; j < TVSMC_M; ++j) {
            est += H[i][j] * P_HAT[j];  /* H p: M_hat qr'' + C_hat qr' + g_hat (4) */
        }
"""
        col = "H[i][IDX_A[b]]"
        needs, cols = ("regressor",), ()
    else:
        decl = f"tvsmc_real est_m[TVSMC_N], HA[TVSMC_N][{k}];"
        call = "plant_regressor_terms(q, qd, v, vd, est_m, HA);  /* H p by the RNEA; the adapted columns of H */"
        est = """\
        const tvsmc_real est = est_m[i];  /* H p: M_hat qr'' + C_hat qr' + g_hat (4), by the RNEA */
"""
        col = "HA[i][b]"
        needs, cols = ("regressor_terms",), idx
    init = f"""\
    int b;
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {{
        return TVSMC_ERR_NONFINITE;
    }}
    state[0] = t0;  /* t_prev */
    for (b = 0; b < {k}; ++b) {{
        state[1 + b] = P_MODEL_A[b];   /* p_hat_A(0): the model's values */
        state[1 + {k} + b] = {P.lit(0.0)};   /* rate_prev */
    }}
    return TVSMC_OK;
"""
    step = f"""\
    tvsmc_real v[TVSMC_N], vd[TVSMC_N], s[TVSMC_N];
    {decl}
    tvsmc_real dt;
    int i, b;
{_check_inputs(True)}    dt = t - state[0];
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real lam = LAM[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        s[i] = ed + lam * e;        /* (1) */
        v[i] = qd_d[i] - lam * e;   /* qr' */
        vd[i] = qdd_d[i] - lam * ed;  /* qr'' */
        diag[0][i] = s[i];
    }}
    {call}
    for (i = 0; i < TVSMC_N; ++i) {{
{est.replace('ZERO', P.lit(0.0))}        u[i] = est - K_GAIN[i] * s[i];  /* (2) at the model's p */
    }}
    for (b = 0; b < {k}; ++b) {{
        const tvsmc_real ph = state[1 + b] + dt * state[1 + {k} + b];  /* (3), forward Euler */
        const tvsmc_real p_a = P_MODEL_A[b];
        tvsmc_real rate = {P.lit(0.0)};
        for (i = 0; i < TVSMC_N; ++i) {{
            const tvsmc_real h = {col};
            u[i] += h * (ph - p_a);  /* (2): p_hat_A replaces p_A */
            rate -= h * s[i];
            diag[1 + b][i] = ph;
        }}
        new_state[1 + b] = ph;
        new_state[1 + {k} + b] = GAMMA_A[b] * rate;  /* p_hat_A' = -Gamma H_A^T s */
    }}
    new_state[0] = t;
    return TVSMC_OK;
"""
    return LawC(1 + 2 * k, ("s", *(f"p_hat[{x}]" for x in names)), "[t_prev, p_hat_A (k), rate_prev (k)], k = "
                f"{k} ({', '.join(names)})", "\n".join(consts), "", init, step,
                f"Slotine-Li adaptive control, estimating {', '.join(names)} (Slotine and Li 1987)", needs, cols)


def gao_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """GaoReachingLaw: a = qdd_d - lam e' - q s - eps sgn(s), u = M_hat a + C_hat q' + g_hat (Gao et al. 1995)."""
    zero, one = P.lit(0.0), P.lit(1.0)
    consts = [P.table("LAM", model.lam, "lam_i, slopes of s = e' + lam e [1/s]", "lam"),
              P.table("Q_RATE", model.q, "q_i, exponential reaching rates of (9) [1/s]", "q"),
              P.table("EPS", model.eps, "eps_i, constant reaching rates of (9) [rad/s^2]", "eps")]
    step = f"""\
    tvsmc_real a[TVSMC_N];
    int i;
    (void)state;
    (void)new_state;
{_check_inputs(False)}    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real s = ed + LAM[i] * e;
        const tvsmc_real sg = s > {zero} ? {one} : (s < {zero} ? -{one} : {zero});
        a[i] = qdd_d[i] - LAM[i] * ed - Q_RATE[i] * s - EPS[i] * sg;  /* s' = -q s - eps sgn(s), Gao et al. (9) */
        diag[0][i] = s;
    }}
    plant_inverse_dynamics(q, qd, qd, a, u);  /* u = M_hat a + C_hat q' + g_hat */
    return TVSMC_OK;
"""
    return LawC(0, ("s",), "no state", "\n".join(consts), "", _stateless_init(), step,
                "Gao's discrete reaching law on s = e' + lam e (Gao, Wang and Homaifa 1995)", ("inverse_dynamics",))
