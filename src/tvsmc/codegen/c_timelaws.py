"""C of the time laws: fixed-, predefined- and prescribed-time control, each the mirror of its compiled update.

==============================  ===================================================  ================
law (compiled model)             mirrors                                               state
==============================  ===================================================  ================
FixedTimeSMC (FixedTimeModel)    :func:`tvsmc.control.fixed_time.fts_update`            none
PredefinedTimeSMC                :func:`tvsmc.control.predefined_time.pts_update`       none
PrescribedTimeControl            :func:`tvsmc.control.prescribed_time.ptc_update`       ``[t0]``
==============================  ===================================================  ================

All three command an acceleration ``a`` and send it through the model,
``u = M_hat(q) a + C_hat(q, q') q' + g_hat(q)`` (``plant_inverse_dynamics``). Operation for
operation in the order of the compiled Python (C and Python share precedence and left
associativity of ``+ - * /``), so a double build on the two-link arm gives its bits. What the
Python forms once from the design and the compiled code then reads (``l1``, ``l2`` of the
fixed-time law; ``T1 = rho Tc``, ``T2 = (1 - rho) Tc`` of the predefined-time law) is taken from
the compiled model; what the compiled code recomputes every period from design numbers alone
(``a1 - 1``, ``1 - p``, ``T (1 - 1 / mu_max)``) is computed here with the same double
operation and baked in as a constant (the same bits).

The signed powers are :mod:`tvsmc.control._fracpow`'s (C in :func:`tvsmc.codegen.c_laws._fracpow_c`);
the float build caps them at 1e30 and the exponent of exp(|x|^p) (predefined time, 700 in
double: exp(700) < DBL_MAX) at log(1e30) = 69.08 (exp of it < FLT_MAX): only the overflow
guards differ, never the value of an in-range command.

The prescribed-time law uses t: mu = T / (T - (t - t0)), t0 the time of ``init`` held in the
state.
"""

from __future__ import annotations

import math

from ..control.predefined_time import _EXP_CAP
from .c_gsmc import LawC
from .c_laws import _check_inputs, _fracpow_c, _stateless_init
from .ctext import CPrecision
from .plant_c import PlantC

__all__ = ["fixed_time_c", "predefined_time_c", "prescribed_time_c"]

_ID = ("inverse_dynamics",)


def _stateless_accel_step(body: str) -> str:
    """A stateless step: per joint ``body`` sets a[i] and diag, then u = M_hat a + C_hat q' + g_hat."""
    return f"""\
    tvsmc_real a[TVSMC_N];
    int i;
    (void)state;
    (void)new_state;
{_check_inputs(False)}    for (i = 0; i < TVSMC_N; ++i) {{
{body}    }}
    plant_inverse_dynamics(q, qd, qd, a, u);  /* u = M_hat a + C_hat q' + g_hat */
    return TVSMC_OK;
"""


def fixed_time_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """FixedTimeSMC, (1)-(5) of :mod:`tvsmc.control.fixed_time` (Polyakov 2012; Zuo 2015)."""
    a1 = [float(x) for x in model.a1]
    b1 = [float(x) for x in model.b1]
    consts = [P.table("A1", model.a1, "a1_i, exponents of alpha1 sig(e)^a1, 0 < a1 < 1 (1)", "a1"),
              P.table("B1", model.b1, "b1_i, exponents of beta1 sig(e)^b1, b1 > 1 (1)", "b1"),
              P.table("A1_M1", [x - 1.0 for x in a1], "a1_i - 1, power of phi'(e) (1)", "a1 - 1"),
              P.table("B1_M1", [x - 1.0 for x in b1], "b1_i - 1, power of phi'(e) (1)", "b1 - 1"),
              P.table("ALPHA1", model.alpha1, "alpha1_i, surface gains [rad^(1-a1)/s]", "alpha1"),
              P.table("BETA1", model.beta1, "beta1_i, surface gains [rad^(1-b1)/s]", "beta1"),
              P.table("A2", model.a2, "a2_i, exponents of the reaching law -alpha2 sig(s)^a2 (4)", "a2"),
              P.table("B2", model.b2, "b2_i, exponents of the reaching law -beta2 sig(s)^b2 (4)", "b2"),
              P.table("ALPHA2", model.alpha2, "alpha2_i, reaching gains (4)", "alpha2"),
              P.table("BETA2", model.beta2, "beta2_i, reaching gains (4)", "beta2"),
              P.table("EPS", model.eps, "eps_i, radius of the nonsingular continuation (2) (Zuo 2015) [rad]", "eps"),
              P.table("L1", model.l1, "l1 = (2 - a1) eps^(a1 - 1) of (3)", "l1"),
              P.table("L2", model.l2, "l2 = (a1 - 1) eps^(a1 - 2) of (3)", "l2")]
    two = P.lit(2.0)
    body = f"""\
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real al1 = ALPHA1[i];
        const tvsmc_real be1 = BETA1[i];
        const tvsmc_real ae = {P.fn('fabs')}(e);
        tvsmc_real phi, dphi, s;
        if (ae >= EPS[i]) {{  /* (1) */
            phi = al1 * spow(e, A1[i]);
            dphi = al1 * A1[i] * apow(e, A1_M1[i]);
        }} else {{  /* (2)-(3): the C^1 continuation near e = 0 */
            phi = al1 * (L1[i] * e + L2[i] * e * ae);
            dphi = al1 * (L1[i] + {two} * L2[i] * ae);
        }}
        phi += be1 * spow(e, B1[i]);
        dphi += be1 * B1[i] * apow(e, B1_M1[i]);
        s = ed + phi;  /* s = e' + phi(e) */
        diag[0][i] = s;
        a[i] = qdd_d[i] - dphi * ed - ALPHA2[i] * spow(s, A2[i]) - BETA2[i] * spow(s, B2[i]);  /* (4) */
"""
    return LawC(0, ("s",), "no state", "\n".join(consts), _fracpow_c(P), _stateless_init(),
                _stateless_accel_step(body),
                "nonsingular fixed-time SMC, s = e' + alpha1 sig(e)^a1 + beta1 sig(e)^b1 (Polyakov 2012; Zuo 2015)",
                _ID)


def predefined_time_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """PredefinedTimeSMC, (1)-(5) of :mod:`tvsmc.control.predefined_time` (Sanchez-Torres et al. 2018)."""
    lit = P.lit
    p = float(model.p)
    cap = _EXP_CAP if not P.float32 else math.log(1e30)
    consts = [f"static const tvsmc_real P_EXP = {lit(p, 'p')};  /* p of Phi_T(x) = exp(|x|^p) sig(x)^(1-p) / (p T) "
              "(1), 0 < p < 1 */",
              f"static const tvsmc_real ONE_M_P = {lit(1.0 - p, '1 - p')};  /* 1 - p */",
              f"static const tvsmc_real E_MIN = {lit(model.e_min, 'e_min')};  /* e_min, regularisation of |e|^(-p) "
              "in (5) [rad] */",
              f"#define EXP_CAP {lit(cap)}  /* cap on |x|^p in exp(|x|^p) ({_EXP_CAP:g} in double, as "
              f"tvsmc.control.predefined_time{'' if not P.float32 else '; log(1e30) in float'}) */",
              P.table("T1", model.T1, "Tc1_i = rho Tc_i, predefined time of the sliding phase (2) [s]", "T1"),
              P.table("T2", model.T2, "Tc2_i = (1 - rho) Tc_i, predefined time of the reaching phase (3) [s]", "T2")]
    helpers = _fracpow_c(P) + f"""
/* exp(min(|x|^p, EXP_CAP)): the factor of (1) and (5). */
static tvsmc_real exp_pow(tvsmc_real x)
{{
    const tvsmc_real ap = apow(x, P_EXP);
    return {P.fn('exp')}(ap < EXP_CAP ? ap : EXP_CAP);
}}

/* Phi_T(x) = exp(|x|^p) sig(x)^(1 - p) / (p T), (1) (Sanchez-Torres et al. 2018). */
static tvsmc_real phi_t(tvsmc_real x, tvsmc_real T)
{{
    return exp_pow(x) * spow(x, ONE_M_P) / (P_EXP * T);
}}
"""
    body = f"""\
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real T1i = T1[i];
        const tvsmc_real s = ed + phi_t(e, T1i);  /* (2) */
        const tvsmc_real ae0 = {P.fn('fabs')}(e);
        const tvsmc_real ae = ae0 > E_MIN ? ae0 : E_MIN;  /* max(|e|, e_min) */
        const tvsmc_real dphi = exp_pow(e) * (P_EXP + ONE_M_P * apow(ae, -P_EXP)) / (P_EXP * T1i);  /* (5) */
        diag[0][i] = s;
        a[i] = qdd_d[i] - dphi * ed - phi_t(s, T2[i]);  /* (3) */
"""
    return LawC(0, ("s",), "no state", "\n".join(consts), helpers, _stateless_init(), _stateless_accel_step(body),
                "predefined-time SMC, s = e' + Phi_Tc1(e) (Sanchez-Torres et al. 2018; Jimenez-Rodriguez et al. 2017)",
                _ID)


def prescribed_time_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """PrescribedTimeControl, (1)-(4) of :mod:`tvsmc.control.prescribed_time` (Song et al. 2017); state [t0]."""
    lit = P.lit
    T, mu_max = float(model.T), float(model.mu_max)
    consts = [f"static const tvsmc_real T_PRESC = {lit(T, 'T')};  /* T, the prescribed time from init's t0 [s] */",
              f"static const tvsmc_real MU_MAX = {lit(mu_max, 'mu_max')};  /* saturation of mu = T / (T - tau) */",
              f"static const tvsmc_real TAU_SW = {lit(T * (1.0 - 1.0 / mu_max), 'T (1 - 1/mu_max)')};  /* T (1 - "
              "1 / mu_max): mu is held at MU_MAX from this tau on */",
              P.table("K_LAM", model.k, "k_i, gains of lam = k mu / T (1)", "k"),
              P.table("K2", model.k2, "k2_i, gains of rho = k2 mu / T (1)", "k2")]
    zero = lit(0.0)
    init = """\
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {
        return TVSMC_ERR_NONFINITE;
    }
    state[0] = t0;  /* t0: tau = t - t0 */
    return TVSMC_OK;
"""
    step = f"""\
    tvsmc_real a[TVSMC_N];
    tvsmc_real tau, mu;
    int held, i;
{_check_inputs(True)}    tau = t - state[0];
    if (tau < TAU_SW) {{  /* mu = T / (T - tau) up to MU_MAX, then held */
        mu = T_PRESC / (T_PRESC - tau);
        held = 0;
    }} else {{
        mu = MU_MAX;
        held = 1;
    }}
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real lam = K_LAM[i] * mu / T_PRESC;                                    /* (1) */
        const tvsmc_real dlam = held ? {zero} : K_LAM[i] * mu * mu / (T_PRESC * T_PRESC);
        const tvsmc_real s = ed + lam * e;                                                  /* (2) */
        diag[0][i] = s;
        diag[1][i] = mu;
        a[i] = qdd_d[i] - lam * ed - dlam * e - K2[i] * mu / T_PRESC * s;                  /* (3) */
    }}
    new_state[0] = state[0];
    plant_inverse_dynamics(q, qd, qd, a, u);  /* (4) */
    return TVSMC_OK;
"""
    return LawC(1, ("s", "mu"), "[t0]", "\n".join(consts), "", init, step,
                "prescribed-time control, lam = k / (T - tau), mu saturated at mu_max (Song, Wang, Holloway and "
                "Krstic 2017)", _ID)
