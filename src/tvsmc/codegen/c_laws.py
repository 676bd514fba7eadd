"""C of the package's other control laws, each the mirror of its compiled update.

One emitter per law, reading the law's *compiled model* (the NamedTuple the compiled code
reads) so the C uses exactly the numbers the numba law uses:

=========================  ==========================================  ==================
law (compiled model)        mirrors                                      plant functions
=========================  ==========================================  ==================
ConventionalSMC (SMCModel)  :func:`tvsmc.control.smc.smc_update`          regressor
TerminalSMC (TSMCModel)     :func:`tvsmc.control.terminal.tsmc_update`    regressor
NonsingularTerminalSMC      :func:`~tvsmc.control.nonsingular_terminal`   regressor
FastTerminalSMC             :func:`~tvsmc.control.fast_terminal`          regressor
SuperTwistingSMC (STModel)  :func:`tvsmc.control.super_twisting`          inverse dynamics
ComputedTorque (CTModel)    :func:`tvsmc.control.computed_torque`         inverse dynamics
PDGravity (PDGModel)        :func:`tvsmc.control.pd_gravity.pdg_update`   gravity
=========================  ==========================================  ==================

Operation for operation in the same order (C and Python share precedence and left
associativity of ``+ - * /``), so a double build on the two-link arm gives the bits of the
compiled law. The signed powers of the terminal laws are :mod:`tvsmc.control._fracpow`'s
``apow`` / ``spow`` (exp(a log|x|), capped); the float build caps at 1e30 instead of 1e300
(the largest power of ten whose square still overflows float, as 1e300 is for double).
"""

from __future__ import annotations

import math

from ..control._fracpow import POW_MAX
from .c_gsmc import LawC
from .c_robust import robust_c
from .ctext import CPrecision
from .plant_c import PlantC

__all__ = ["smc_c", "tsmc_c", "ntsmc_c", "ftsmc_c", "st_c", "ct_c", "pdg_c"]

_ARGS = ("t", "q", "qd", "q_d", "qd_d", "qdd_d")


def _voids(names) -> str:
    return "".join(f"    (void){x};\n" for x in names)


def _switch_c(P: CPrecision) -> str:
    one, zero = P.lit(1.0), P.lit(0.0)
    return f"""\
/* sgn(s) (sign_mode, or phi = 0) or the boundary layer sat(s / phi): tvsmc.control._law.switch. */
static tvsmc_real switch_fn(tvsmc_real s, tvsmc_real phi, int sign_mode)
{{
    tvsmc_real x;
    if (sign_mode) {{
        return s > {zero} ? {one} : (s < {zero} ? -{one} : {zero});
    }}
    x = s / phi;
    if (x < -{one}) {{
        x = -{one};
    }}
    return x > {one} ? {one} : x;
}}
"""


def _fracpow_c(P: CPrecision, spow: bool = True) -> str:
    cap = POW_MAX if not P.float32 else 1e30
    lit = P.lit
    zero, one = lit(0.0), lit(1.0)
    text = f"""\
#define POW_CAP {lit(cap)}  /* cap on |x|^a (tvsmc.control._fracpow.POW_MAX{'' if not P.float32 else '; 1e30 in float'}) */
#define LOG_POW_CAP {lit(math.log(cap))}  /* log(POW_CAP) */

/* |x|^a, capped at POW_CAP; apow(0, a) = 0 for a > 0, POW_CAP for a < 0; apow(x, 0) = 1 (_fracpow.apow). */
static tvsmc_real apow(tvsmc_real x, tvsmc_real a)
{{
    tvsmc_real ax, la;
    if (x != x) {{
        return x;
    }}
    ax = {P.fn('fabs')}(x);
    if (a == {zero}) {{
        return {one};
    }}
    if (ax == {zero}) {{
        return a > {zero} ? {zero} : POW_CAP;
    }}
    la = a * {P.fn('log')}(ax);
    if (la >= LOG_POW_CAP) {{
        return POW_CAP;
    }}
    return {P.fn('exp')}(la);
}}
"""
    if spow:
        text += f"""
/* sign(x) |x|^a, the signed power sig(x)^a (_fracpow.spow); spow(0, a) = 0. */
static tvsmc_real spow(tvsmc_real x, tvsmc_real a)
{{
    tvsmc_real r;
    if (x != x) {{
        return x;
    }}
    if (x == {zero}) {{
        return {zero};
    }}
    r = apow(x, a);
    return x > {zero} ? r : -r;
}}
"""
    return text


def _use_sign(model, n) -> str:
    flags = [int(bool(model.sign_mode) or float(model.phi[i]) == 0.0) for i in range(n)]
    return (f"static const int USE_SIGN[{n}] = {{{', '.join(map(str, flags))}}};  /* 1: sgn(s) (switching = "
            "\"sign\", or phi_i = 0); 0: sat(s / phi_i) */")


def _stateless_init() -> str:
    return """\
    (void)state;
    return inputs_finite(t0, q, qd, q_d, qd_d, qdd_d) ? TVSMC_OK : TVSMC_ERR_NONFINITE;
"""


def _check_inputs(stateful: bool) -> str:
    st = " || !state_finite(state)" if stateful else ""
    return f"""\
    if (!inputs_finite(t, q, qd, q_d, qd_d, qdd_d){st}) {{
        return TVSMC_ERR_NONFINITE;
    }}
"""


def _sliding_tables(model, n: int, P: CPrecision) -> list[str]:
    return [P.table("D_BOUND", model.D, "D_i, disturbance bounds [N m]", "D"),
            P.table("PHI", model.phi, "phi_i, boundary layers of sat(s / phi_i)", "phi"),
            _use_sign(model, n)]


def _stateless_law(ctl, model, plant: PlantC, P: CPrecision, *, description, consts, helpers, surface,
                   k_init="D_BOUND[i]", k_lin="", decl="tvsmc_real a[TVSMC_N];", reg_args=("qd", "a")) -> LawC:
    """A stateless sliding law: per joint ``surface`` (sets diag[0][i] = s and the regressor's v, v'),
    H(q, q', ``reg_args``) p_hat and gamma (:func:`~tvsmc.codegen.c_robust.robust_c`), then
    u = est [- K s] - gamma sw."""
    n = plant.n
    rob = robust_c(plant, model.P, k_init, *reg_args, P)
    step = f"""\
    {decl}
    {rob.decl}
    int i;
    (void)state;
    (void)new_state;
{_check_inputs(False)}    for (i = 0; i < TVSMC_N; ++i) {{
{surface}    }}
    {rob.call}
    for (i = 0; i < TVSMC_N; ++i) {{
{rob.terms}        u[i] = est{k_lin} - gamma * switch_fn(diag[0][i], PHI[i], USE_SIGN[i]);
    }}
    return TVSMC_OK;
"""
    return LawC(0, ("s",), "no state", "\n".join(consts + rob.tables + _sliding_tables(model, n, P)),
                helpers, _stateless_init(), step, description, rob.needs, rob.cols)


def smc_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """ConventionalSMC: s = e' + lam e, u = H(q, q', qr', qr'') p_hat - K s - k sat(s / phi) (Slotine and Li 1991)."""
    consts = [P.table("LAM", model.lam, "lam_i, slopes of s = e' + lam e [1/s]", "lam"),
              P.table("K_GAIN", model.K, "K_i, linear gains K_D [N m s/rad]", "K"),
              P.table("ETA", model.eta, "eta_i, reaching margins [N m]", "eta")]
    surface = """\
        const tvsmc_real lam = LAM[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        diag[0][i] = ed + lam * e;         /* s */
        v[i] = qd_d[i] - lam * e;          /* qr' */
        vd[i] = qdd_d[i] - lam * ed;       /* qr'' */
"""
    # H(q, q', qr', qr''): v and vd are the reference velocity and acceleration
    return _stateless_law(ctl, model, plant, P, consts=consts, helpers=_switch_c(P), surface=surface,
                          description="conventional SMC, s = e' + lam e (Slotine and Li 1991, sec. 9.4)",
                          k_init="D_BOUND[i] + ETA[i]", k_lin=" - K_GAIN[i] * diag[0][i]",
                          decl="tvsmc_real v[TVSMC_N], vd[TVSMC_N];", reg_args=("v", "vd"))


def tsmc_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """TerminalSMC: s = e' + beta sig(e)^(q/p) (Man, Paplinski and Wu 1994), the singular factor at max(|e|, e_min)."""
    lit = P.lit
    consts = [P.table("BETA", model.beta, "beta_i, gains of the terminal term", "beta"),
              P.table("K_GAIN", model.K, "K_i, linear reaching gains [1/s]", "K"),
              P.table("ETA", model.eta, "eta_i, switching gains [rad/s^2]", "eta"),
              f"static const tvsmc_real R_POW = {lit(model.r, 'q/p')};  /* r = q/p, the power of e, in (0, 1) */",
              f"static const tvsmc_real R_POW_M1 = {lit(float(model.r) - 1.0, 'q/p - 1')};  /* r - 1 */",
              f"static const tvsmc_real E_MIN = {lit(model.e_min, 'e_min')};  /* e_min, regularisation of "
              "|e|^(r - 1) [rad] */"]
    surface = f"""\
        const tvsmc_real beta = BETA[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real s = ed + beta * spow(e, R_POW);       /* terminal surface */
        const tvsmc_real ae = {P.fn('fabs')}(e);
        const tvsmc_real factor = apow(ae >= E_MIN ? ae : E_MIN, R_POW_M1);
        diag[0][i] = s;
        a[i] = qdd_d[i] - beta * R_POW * factor * ed - K_GAIN[i] * s - ETA[i] * switch_fn(s, PHI[i], USE_SIGN[i]);
"""
    return _stateless_law(ctl, model, plant, P, consts=consts, helpers=_switch_c(P) + "\n" + _fracpow_c(P),
                          surface=surface, description="terminal SMC, s = e' + beta sig(e)^(q/p) (Man, Paplinski "
                                                       "and Wu 1994)")


def ntsmc_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """NonsingularTerminalSMC: s = e + (1/beta) sig(e')^(p/q) (Feng, Yu and Man 2002)."""
    lit = P.lit
    consts = [P.table("BETA", model.beta, "beta_i, gains of the surface", "beta"),
              P.table("K_GAIN", model.K, "K_i, linear reaching gains [1/s^2]", "K"),
              P.table("ETA", model.eta, "eta_i, switching gains [rad/s^2]", "eta"),
              f"static const tvsmc_real R_POW = {lit(model.r, 'p/q')};  /* r = p/q, the power of e', in (1, 2) */",
              f"static const tvsmc_real R_POW_2M = {lit(2.0 - float(model.r), '2 - p/q')};  /* 2 - r */"]
    surface = """\
        const tvsmc_real beta = BETA[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real s = e + spow(ed, R_POW) / beta;       /* NTSM surface, Feng et al. (2002) */
        diag[0][i] = s;
        a[i] = qdd_d[i] - beta * spow(ed, R_POW_2M) / R_POW - K_GAIN[i] * s - ETA[i] * switch_fn(s, PHI[i], USE_SIGN[i]);
"""
    return _stateless_law(ctl, model, plant, P, consts=consts,
                          helpers=_switch_c(P) + "\n" + _fracpow_c(P), surface=surface,
                          description="nonsingular terminal SMC, s = e + sig(e')^(p/q) / beta (Feng, Yu and Man 2002)")


def ftsmc_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """FastTerminalSMC: s = e + k1 sig(e)^lam1 + k2 sig(e')^lam2 (Yang and Yang 2011)."""
    lit = P.lit
    l1, l2 = float(model.lam1), float(model.lam2)
    consts = [P.table("K1", model.k1, "k1_i, gains of sig(e)^lam1", "k1"),
              P.table("K2", model.k2, "k2_i, gains of sig(e')^lam2", "k2"),
              P.table("K_GAIN", model.K, "K_i, linear reaching gains [1/s^2]", "K"),
              P.table("ETA", model.eta, "eta_i, switching gains [rad/s^2]", "eta"),
              f"static const tvsmc_real LAM1 = {lit(l1, 'lam1')};  /* lam1 > lam2 */",
              f"static const tvsmc_real LAM2 = {lit(l2, 'lam2')};  /* 1 < lam2 < 2 */",
              f"static const tvsmc_real LAM1_M1 = {lit(l1 - 1.0, 'lam1 - 1')};  /* lam1 - 1 */",
              f"static const tvsmc_real LAM2_2M = {lit(2.0 - l2, '2 - lam2')};  /* 2 - lam2 */"]
    surface = """\
        const tvsmc_real k1 = K1[i];
        const tvsmc_real k2 = K2[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real s = e + k1 * spow(e, LAM1) + k2 * spow(ed, LAM2);   /* NFTSM surface */
        diag[0][i] = s;
        a[i] = qdd_d[i] - (ONE + k1 * LAM1 * apow(e, LAM1_M1)) * spow(ed, LAM2_2M) / (k2 * LAM2)
               - K_GAIN[i] * s - ETA[i] * switch_fn(s, PHI[i], USE_SIGN[i]);
""".replace("ONE", lit(1.0))
    return _stateless_law(ctl, model, plant, P, consts=consts,
                          helpers=_switch_c(P) + "\n" + _fracpow_c(P), surface=surface,
                          description="nonsingular fast terminal SMC, s = e + k1 sig(e)^lam1 + k2 sig(e')^lam2 "
                                      "(Yang and Yang 2011)")


def st_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """SuperTwistingSMC on s = e' + c e (Levant 1993), z by forward Euler; state [t_prev, z (n), s_prev (n)]."""
    lit = P.lit
    zero, one = lit(0.0), lit(1.0)
    consts = [P.table("C_SLOPE", model.c, "c_i, slopes of s = e' + c e [1/s]", "c"),
              P.table("K1", model.k1, "k1_i, gains of sig(s)^(1/2) [(rad/s)^(1/2)/s]", "k1"),
              P.table("K2", model.k2, "k2_i, gains of the integral sign term [rad/s^3]", "k2")]
    helpers = f"""\
static tvsmc_real sgn(tvsmc_real x)
{{
    return x > {zero} ? {one} : (x < {zero} ? -{one} : {zero});
}}
"""
    init = f"""\
    int i;
    if (!inputs_finite(t0, q, qd, q_d, qd_d, qdd_d)) {{
        return TVSMC_ERR_NONFINITE;
    }}
    state[0] = t0;  /* t_prev */
    for (i = 0; i < 2 * TVSMC_N; ++i) {{
        state[1 + i] = {zero};  /* z = 0, s_prev = 0 */
    }}
    return TVSMC_OK;
"""
    step = f"""\
    tvsmc_real a[TVSMC_N];
    tvsmc_real dt;
    int i;
{_check_inputs(True)}    dt = t - state[0];
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real c = C_SLOPE[i];
        const tvsmc_real e = q[i] - q_d[i];
        const tvsmc_real ed = qd[i] - qd_d[i];
        const tvsmc_real z = state[1 + i] - dt * K2[i] * sgn(state[1 + TVSMC_N + i]);  /* forward Euler, z' = -k2 sgn(s) */
        const tvsmc_real s = ed + c * e;
        const tvsmc_real w = -K1[i] * {P.fn('sqrt')}({P.fn('fabs')}(s)) * sgn(s) + z;           /* super-twisting */
        a[i] = qdd_d[i] - c * ed + w;
        diag[0][i] = s;
        diag[1][i] = z;
        new_state[1 + i] = z;
        new_state[1 + TVSMC_N + i] = s;
    }}
    new_state[0] = t;
    plant_inverse_dynamics(q, qd, qd, a, u);  /* u = M_hat a + C_hat q' + g_hat */
    return TVSMC_OK;
"""
    return LawC(1 + 2 * plant.n, ("s", "z"), "[t_prev, z (n), s_prev (n)]", "\n".join(consts), helpers, init, step,
                "super-twisting SMC on s = e' + c e (Levant 1993)", ("inverse_dynamics",))


def ct_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """ComputedTorque: u = M_hat (qdd_d - Kd e' - Kp e) + C_hat q' + g_hat (Spong et al. 2006, sec. 8.3)."""
    consts = [P.table("KP", model.Kp, "Kp_i, proportional gains [1/s^2]", "Kp"),
              P.table("KD", model.Kd, "Kd_i, derivative gains [1/s]", "Kd")]
    step = f"""\
    tvsmc_real a[TVSMC_N];
    int i;
    (void)state;
    (void)new_state;
    (void)diag;
{_check_inputs(False)}    for (i = 0; i < TVSMC_N; ++i) {{
        a[i] = qdd_d[i] - KD[i] * (qd[i] - qd_d[i]) - KP[i] * (q[i] - q_d[i]);
    }}
    plant_inverse_dynamics(q, qd, qd, a, u);
    return TVSMC_OK;
"""
    return LawC(0, (), "no state", "\n".join(consts), "", _stateless_init(), step,
                "computed torque with PD feedback (Spong, Hutchinson and Vidyasagar 2006, sec. 8.3)",
                ("inverse_dynamics",))


def pdg_c(ctl, model, plant: PlantC, P: CPrecision) -> LawC:
    """PDGravity: u = -Kp e - Kd e' + g_hat(q) (Takegaki and Arimoto 1981)."""
    consts = [P.table("KP", model.Kp, "Kp_i, proportional gains [N m/rad]", "Kp"),
              P.table("KD", model.Kd, "Kd_i, derivative gains [N m s/rad]", "Kd")]
    step = f"""\
    int i;
    (void)state;
    (void)new_state;
    (void)diag;
{_check_inputs(False)}    plant_gravity(q, u);
    for (i = 0; i < TVSMC_N; ++i) {{
        u[i] += -KP[i] * (q[i] - q_d[i]) - KD[i] * (qd[i] - qd_d[i]);
    }}
    return TVSMC_OK;
"""
    return LawC(0, (), "no state", "\n".join(consts), "", _stateless_init(), step,
                "PD with gravity compensation (Takegaki and Arimoto 1981)", ("gravity",))
