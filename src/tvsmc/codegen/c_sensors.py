"""C of the on-target parts of the hardware: the sensors' estimators and the torque DAC.

On the robot the controller board reads raw encoder counts and writes DAC codes; everything in
between runs on the target. This module writes that part of each hardware component as C, the
mirror of the component's compiled ``measure`` / ``apply`` operation for operation in the same
order, so a double build computes the bits of the numba component:

=====================================  ============================================  =================
sensor (``[hardware.sensor] type``)     mirrors                                       state per joint
=====================================  ============================================  =================
``encoder``, velocity = "difference"    :func:`tvsmc.hardware.sensor._measure`        q(0), q_meas[k-1]
``differentiator``                      :func:`~tvsmc.hardware.differentiator.        q(0), z_0 .. z_n
                                        levant_measure` (``hd_step``)
``filtering_differentiator``            :func:`~tvsmc.hardware.filtering_             q(0), w_1 .. w_nf,
                                        differentiator.filtering_measure`             z_0 .. z_n
``observer`` (two-link or tree model)   :func:`~tvsmc.hardware.observer.              q(0), q_hat, qd_hat,
                                        observer_measure` (``hgo_step``)              y[k-1], phi
=====================================  ============================================  =================

The encoder's angle is ``q(0) + count delta`` (:func:`tvsmc.hardware.encoder.encoder_angle`):
the C takes the raw count (``int32_t``, zeroed at the start as the simulated encoder is) and
the angle q(0) of count 0 at initialisation. What depends only on the design and the period
Ts is computed here in Python with the numba component's own expressions (or its own compiled
function, :func:`~tvsmc.hardware.observer.hgo_coefficients`) and baked in: the effective gains
kap_j L^((j+1)/(n+1)), the Taylor coefficients tau^(m-j)/(m-j)! as ``hd_step`` forms them, the
exponents, the observer's exact-discretisation coefficients and the model's theta constants.

Refused by name (no on-target code): the pulse-timing tachometer (``velocity = "tachometer"``:
an analogue/timer device that times encoder edges between the samples in hardware; its reading
is an input of the controller, not code on the target), the true rate (``velocity = "ideal"``:
not a measurement), exact angles (``counts_per_rev = false``: the target reads counts), the
observer on a model other than the two-link arm or a rigid tree, and any other sensor class.
The observer's forward dynamics on a tree: M(q) column by column by the tree's RNEA in C (zero
velocities and base acceleration, v' = e_j), the bias by the RNEA, then tree_accel's Cholesky.

The DAC (:func:`dac_c`) mirrors :func:`tvsmc.hardware.dac._apply`: clip to +-limit, code =
floor(u / lsb + 1/2) clipped to [-2^(b-1), 2^(b-1) - 1], applied torque code lsb.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .c_laws import _fracpow_c
from .ctext import CPrecision

__all__ = ["SensorC", "DacC", "sensor_c", "dac_c", "SENSOR_EMITTERS", "supported_sensors"]


@dataclass(frozen=True, slots=True)
class SensorC:
    """The C of a sensor's on-target part.

    Attributes
    ----------
    name : str
        The sensor as the scenario names it (e.g. ``"differentiator"``).
    state_size : int
        Length of its state (``TVSMC_SENSOR_DIM``).
    state_layout : str
    constants, helpers : str
        C definitions written before ``sensor_init`` / ``sensor_measure``.
    init_body : str
        Body of ``static void sensor_init(const tvsmc_real q0[TVSMC_N], tvsmc_real s[TVSMC_SENSOR_DIM])``.
    measure_body : str
        Body of ``static void sensor_measure(long k, const int32_t counts[TVSMC_N], const tvsmc_real u[TVSMC_N],
        tvsmc_real s[TVSMC_SENSOR_DIM], tvsmc_real qm[TVSMC_N], tvsmc_real qdm[TVSMC_N])``.
    uses_torque : bool
        ``measure`` reads ``u``, the torque applied over the period that just ended (the observer).
    description : str
    """

    name: str
    state_size: int
    state_layout: str
    constants: str
    helpers: str
    init_body: str
    measure_body: str
    uses_torque: bool
    description: str


def _refuse(sensor, why: str):
    from .._registry import role_of

    reg = role_of(type(sensor))
    name = reg[1] if reg is not None else type(sensor).__name__
    raise ValueError(f"hardware.sensor = {name!r} ({type(sensor).__name__}) {why}; codegen writes on-target C for "
                     f"the sensors {', '.join(supported_sensors())}")


def _delta(sensor, model, P: CPrecision) -> str:
    if not float(model.delta) > 0.0:
        _refuse(sensor, "has counts_per_rev = false (exact angles): the target reads encoder counts, so the pipeline "
                        "needs an encoder (set counts_per_rev)")
    return (f"static const tvsmc_real ENC_DELTA = {P.lit(model.delta, 'delta')};  /* delta = 2 pi / counts_per_rev "
            f"({sensor.counts_per_rev} counts), one encoder count [rad] (tvsmc.hardware.encoder) */")


_INIT_ROWS = """\
    int i, j;
    for (i = 0; i < TVSMC_N; ++i) {{
        tvsmc_real *row = s + i * {w};
        for (j = 0; j < {w}; ++j) {{
            row[j] = {zero};
        }}
        row[0] = q0[i];
        row[{z0}] = q0[i];
    }}
"""


def _taylor(tau: float, W: int) -> list[list[float]]:
    """c[j][m] = tau^(m-j)/(m-j)! formed as hd_step / fd_step form it (c = 1; c *= tau / (m - j + 1))."""
    rows = []
    for j in range(W):
        c, row = 1.0, [0.0] * W
        for m in range(j, W):
            row[m] = c
            c *= tau / (m - j + 1)
        rows.append(row)
    return rows


def _table2(P: CPrecision, name: str, rows, comment: str) -> str:
    rows = np.asarray(rows, dtype=float)
    body = ", ".join("{" + ", ".join(P.lit(v, f"{name}[{i}][{j}]") for j, v in enumerate(r)) + "}"
                     for i, r in enumerate(rows))
    return f"static const tvsmc_real {name}[{rows.shape[0]}][{rows.shape[1]}] = {{{body}}};  /* {comment} */"


def _levant(sensor, model, n: int, Ts: float, P: CPrecision) -> SensorC:
    g = np.asarray(model.g, dtype=float)
    W = g.shape[1]                      # order + 1
    order = W - 1
    lit = P.lit
    consts = "\n".join([
        _delta(sensor, model, P),
        f"#define DIFF_W {W}  /* z_0 .. z_n, order n = {order} */",
        _table2(P, "DIFF_G", g, "kap_j L_i^((j+1)/(n+1)) per joint: Levant (2003) gains 1.1, 1.5, 2, 3, 5, 8 in the "
                                "non-recursive form of Levant (2005) (differentiator.effective_gains)"),
        _table2(P, "DIFF_TAYLOR", _taylor(Ts, W), "tau^(m-j) / (m-j)! for tau = Ts: the Taylor-like terms of Livne and "
                                                 "Levant (2014), as hd_step forms them"),
        P.table("DIFF_POW", [(order - j) / (order + 1) for j in range(W)], "(n - j) / (n + 1): the powers of |e|"),
    ])
    body = f"""\
    int i, j, m;
    (void)k;
    (void)u;
    for (i = 0; i < TVSMC_N; ++i) {{
        tvsmc_real *row = s + i * (DIFF_W + 1);
        tvsmc_real *z = row + 1;
        const tvsmc_real y = row[0] + (tvsmc_real)counts[i] * ENC_DELTA;  /* the encoder angle */
        tvsmc_real e;
        qm[i] = y;
        qdm[i] = z[1];  /* z_1(t_k): the state before the sample of t_k is used */
        /* hd_step (Livne and Levant 2014): z_j ascending overwrites in place */
        e = z[0] - y;
        for (j = 0; j < DIFF_W; ++j) {{
            tvsmc_real acc = {lit(0.0)};
            for (m = j; m < DIFF_W; ++m) {{
                acc += z[m] * DIFF_TAYLOR[j][m];
            }}
            z[j] = acc - TVSMC_TS * DIFF_G[i][j] * spow(e, DIFF_POW[j]);
        }}
    }}
"""
    return SensorC("differentiator", n * (W + 1), f"per joint (q(0), z_0 .. z_{order}), {W + 1} values",
                   consts, _fracpow_c(P), _INIT_ROWS.format(w=W + 1, z0=1, zero=lit(0.0)), body, False,
                   f"Levant's robust exact differentiator of order {order} (Levant 2003), homogeneous discrete form "
                   "(Livne and Levant 2014)")


def _filtering(sensor, model, n: int, Ts: float, P: CPrecision) -> SensorC:
    g = np.asarray(model.g, dtype=float)
    W = g.shape[1]                      # N + 1
    N = W - 1
    nf = int(model.nf)
    order = N - nf
    lit = P.lit
    consts = "\n".join([
        _delta(sensor, model, P),
        f"#define FD_W {W}  /* w_1 .. w_nf, z_0 .. z_n: N + 1 = {W} (n = {order}, nf = {nf}) */",
        f"#define FD_NF {nf}  /* filtering order nf */",
        f"#define FD_NZ {order + 1}  /* z_0 .. z_n */",
        _table2(P, "FD_G", g, "kap_j L_i^((j+1)/(N+1)) per joint, the gains of the order-N differentiator "
                              "(filtering_differentiator.filtering_gains)"),
        _table2(P, "FD_TAYLOR", _taylor(Ts, order + 1), "tau^(l-j) / (l-j)! for tau = Ts, as fd_step forms them"),
        P.table("FD_POW_W", [(N - m) / (N + 1) for m in range(nf)], "(N - m) / (N + 1): powers of |w_1| in the w chain"),
        P.table("FD_POW_Z", [(order - j) / (N + 1) for j in range(order + 1)],
                "(n - j) / (N + 1): powers of |w_1| in the z chain"),
    ])
    body = f"""\
    int i, j, l, m;
    (void)k;
    (void)u;
    for (i = 0; i < TVSMC_N; ++i) {{
        tvsmc_real *row = s + i * (FD_W + 1);
        tvsmc_real *x = row + 1;
        const tvsmc_real y = row[0] + (tvsmc_real)counts[i] * ENC_DELTA;  /* the encoder angle */
        tvsmc_real e;
        qm[i] = y;
        qdm[i] = x[FD_NF + 1];  /* z_1(t_k), before the sample of t_k is used */
        /* fd_step (Levant and Livne 2020): the w chain by explicit Euler, then the z chain with Taylor terms */
        e = x[0];
        for (m = 0; m < FD_NF; ++m) {{
            const tvsmc_real nxt = m == FD_NF - 1 ? x[m + 1] - y : x[m + 1];
            x[m] = x[m] + TVSMC_TS * (nxt - FD_G[i][m] * spow(e, FD_POW_W[m]));
        }}
        for (j = 0; j < FD_NZ; ++j) {{
            tvsmc_real acc = {lit(0.0)};
            for (l = j; l < FD_NZ; ++l) {{
                acc += x[FD_NF + l] * FD_TAYLOR[j][l];
            }}
            x[FD_NF + j] = acc - TVSMC_TS * FD_G[i][FD_NF + j] * spow(e, FD_POW_Z[j]);
        }}
    }}
"""
    return SensorC("filtering_differentiator", n * (W + 1),
                   f"per joint (q(0), w_1 .. w_{nf}, z_0 .. z_{order}), {W + 1} values", consts, _fracpow_c(P),
                   _INIT_ROWS.format(w=W + 1, z0=1 + nf, zero=lit(0.0)), body, False,
                   f"Levant and Livne's filtering differentiator (2020), order {order}, filtering order {nf}")


def _observer_accel_two_link(plant_model, P: CPrecision) -> tuple[str, str]:
    """Constants and ``observer_accel``: two_link_accel (Cramer's rule) with the model's p and consts baked in."""
    p = [float(x) for x in plant_model.p]
    l1, l2, g = (float(x) for x in plant_model.consts)
    mp = p[4]
    th1, th2, th3, th4 = p[0] + mp * l1 * l1, p[1] + mp * l2 * l2, p[2] + mp * l2, p[3] + mp * l1   # _thetas_from
    lit = P.lit
    sin, cos = P.fn("sin"), P.fn("cos")
    consts = "\n".join([
        f"static const tvsmc_real OBS_TH12 = {lit(th1 + th2, 'theta1 + theta2')};  /* theta1 + theta2 of the "
        "observer's model (paper section 5) */",
        f"static const tvsmc_real OBS_TH2 = {lit(th2, 'theta2')};  /* theta2 = J2 + m_p l2^2 */",
        f"static const tvsmc_real OBS_H = {lit(th3 * l1, 'theta3 l1')};  /* theta3 l1, theta3 = mr2 + m_p l2 */",
        f"static const tvsmc_real OBS_G_TH3 = {lit(g * th3, 'g theta3')};  /* g theta3 */",
        f"static const tvsmc_real OBS_G_TH4 = {lit(g * th4, 'g theta4')};  /* g theta4, theta4 = mr1 + m_p l1 */",
    ])
    two = lit(2.0)
    fn = f"""\
/* The observer model's forward dynamics q'' = M^-1 (tau - C(q, q') q' - g(q)) of the two-link arm
   (tvsmc.plants.two_link.two_link_accel: the 2x2 system by Cramer's rule). */
static void observer_accel(const tvsmc_real q[TVSMC_N], const tvsmc_real qd[TVSMC_N], const tvsmc_real tau[TVSMC_N],
                           tvsmc_real out[TVSMC_N])
{{
    const tvsmc_real hc = OBS_H * {cos}(q[1]);
    const tvsmc_real m11 = OBS_TH12 + {two} * hc;
    const tvsmc_real m12 = OBS_TH2 + hc;
    const tvsmc_real m22 = OBS_TH2;
    const tvsmc_real s2 = {sin}(q[1]);
    const tvsmc_real g2 = OBS_G_TH3 * {cos}(q[0] + q[1]);
    const tvsmc_real b1 = -OBS_H * s2 * (qd[1] * qd[0] + (qd[0] + qd[1]) * qd[1]) + OBS_G_TH4 * {cos}(q[0]) + g2;
    const tvsmc_real b2 = OBS_H * s2 * qd[0] * qd[0] + g2;
    const tvsmc_real r1 = tau[0] - b1;
    const tvsmc_real r2 = tau[1] - b2;
    const tvsmc_real det = m11 * m22 - m12 * m12;
    out[0] = (m22 * r1 - m12 * r2) / det;
    out[1] = (m11 * r2 - m12 * r1) / det;
}}
"""
    return consts, fn


def _observer_accel_tree(sensor, plant_model, P: CPrecision) -> tuple[str, str]:
    """Constants and ``observer_accel`` of a tree: the bias C q' + g and M(q) by the tree's RNEA in C, Cholesky.

    tree_accel (numba) forms M by the CRBA; here column j of M is the RNEA of the placed tree
    with zero velocities, zero base acceleration (no gravity) and v' = e_j (M e_j exactly,
    without a subtraction of g; only the subtree of joint j moves, and with zero velocities the
    body forces are I_i a_i), and the bias is the RNEA with v = q', v' = 0. Then the same
    in-place Cholesky factorisation and the two triangular solves as tree_accel. Equal to the
    numba route to rounding (the tree kernels reassociate anyway).
    """
    from .c_implicit import tree_mass_c
    from .c_tree import rigid_tree_c

    pc = rigid_tree_c(plant_model, sensor.model, P)
    zero = P.lit(0.0)
    fn = pc.constants + "\n" + pc.code(("inverse_dynamics",)) + "\n" + tree_mass_c(P) + f"""
/* The observer model's forward dynamics q'' = M^-1 (tau - C(q, q') q' - g(q)) of the tree (tree_accel:
   Cholesky M = L L^T, then L y = tau - bias, L^T x = y). */
static void observer_accel(const tvsmc_real q[TVSMC_N], const tvsmc_real qd[TVSMC_N], const tvsmc_real tau[TVSMC_N],
                           tvsmc_real out[TVSMC_N])
{{
    tvsmc_real L[TVSMC_N][TVSMC_N];
    tvsmc_real zero_v[TVSMC_N];
    int i, j, k;
    for (i = 0; i < TVSMC_N; ++i) {{
        zero_v[i] = {zero};
    }}
    plant_inverse_dynamics(q, qd, qd, zero_v, out);  /* C(q, q') q' + g(q) */
    for (i = 0; i < TVSMC_N; ++i) {{
        out[i] = tau[i] - out[i];
    }}
    tree_mass(q, L);  /* M(q), lower triangle used */
    for (j = 0; j < TVSMC_N; ++j) {{  /* in-place Cholesky (lower triangle), as tree_accel */
        tvsmc_real d = L[j][j];
        for (k = 0; k < j; ++k) {{
            d -= L[j][k] * L[j][k];
        }}
        d = {P.fn('sqrt')}(d);
        L[j][j] = d;
        for (i = j + 1; i < TVSMC_N; ++i) {{
            tvsmc_real s = L[i][j];
            for (k = 0; k < j; ++k) {{
                s -= L[i][k] * L[j][k];
            }}
            L[i][j] = s / d;
        }}
    }}
    for (i = 0; i < TVSMC_N; ++i) {{
        tvsmc_real s = out[i];
        for (k = 0; k < i; ++k) {{
            s -= L[i][k] * out[k];
        }}
        out[i] = s / L[i][i];
    }}
    for (i = TVSMC_N - 1; i >= 0; --i) {{
        tvsmc_real s = out[i];
        for (k = i + 1; k < TVSMC_N; ++k) {{
            s -= L[k][i] * out[k];
        }}
        out[i] = s / L[i][i];
    }}
}}
"""
    return "", fn


def _observer(sensor, model, n: int, Ts: float, P: CPrecision) -> SensorC:
    from ..hardware.observer import N_COEF, hgo_coefficients
    from ..plants.rigid_tree import RigidTreeModel
    from ..plants.two_link import TwoLinkModel

    if type(model.plant) is TwoLinkModel:
        accel_consts, accel = _observer_accel_two_link(model.plant, P)
        on = "the two-link model"
    elif type(model.plant) is RigidTreeModel:
        accel_consts, accel = _observer_accel_tree(sensor, model.plant, P)
        on = f"the {n}-joint tree model (RNEA columns + Cholesky)"
    else:
        _refuse(sensor, f"on the model {type(sensor.model).__name__} (compiled model {type(model.plant).__name__}) "
                        "has no on-target C: the observer integrates the model's forward dynamics, which codegen "
                        "writes for the two-link arm and rigid trees")
    coef = np.zeros((n, N_COEF))
    for i in range(n):
        hgo_coefficients(float(model.eps[i]), float(Ts), coef[i])   # the component's own compiled function, at Ts
    consts = "\n".join([
        _delta(sensor, model, P),
        _table2(P, "OBS_COEF", coef, "per joint: exp(F T) (row major), G0 Gy, G0 Gphi, G1 Gy of the exact "
                                     "discretisation over T = Ts (observer.hgo_coefficients; Khalil and Praly 2014)"),
        accel_consts,
    ])
    body = """\
    tvsmc_real *q0 = s, *q_hat = s + TVSMC_N, *qd_hat = s + 2 * TVSMC_N, *y_prev = s + 3 * TVSMC_N;
    tvsmc_real *phi = s + 4 * TVSMC_N;
    int i;
    for (i = 0; i < TVSMC_N; ++i) {
        qm[i] = q0[i] + (tvsmc_real)counts[i] * ENC_DELTA;  /* the encoder angle */
    }
    if (k > 0) {
        observer_accel(q_hat, qd_hat, u, phi);  /* phi at t_(k-1) for the torque applied over the period */
        for (i = 0; i < TVSMC_N; ++i) {
            /* hgo_step: the estimate advanced over the period (first-order hold of y, phi held) */
            const tvsmc_real *c = OBS_COEF[i];
            const tvsmc_real dy = qm[i] - y_prev[i];
            const tvsmc_real a = c[0] * q_hat[i] + c[1] * qd_hat[i] + c[4] * y_prev[i] + c[6] * phi[i] + c[8] * dy;
            const tvsmc_real b = c[2] * q_hat[i] + c[3] * qd_hat[i] + c[5] * y_prev[i] + c[7] * phi[i] + c[9] * dy;
            q_hat[i] = a;
            qd_hat[i] = b;
        }
    }
    for (i = 0; i < TVSMC_N; ++i) {
        y_prev[i] = qm[i];
        qdm[i] = qd_hat[i];
    }
"""
    zero = P.lit(0.0)
    init = f"""\
    int i;
    for (i = 0; i < TVSMC_N; ++i) {{
        s[i] = q0[i];                  /* encoder zero */
        s[TVSMC_N + i] = q0[i];        /* q_hat */
        s[2 * TVSMC_N + i] = {zero};  /* qd_hat: at rest */
        s[3 * TVSMC_N + i] = q0[i];    /* previous angle sample */
        s[4 * TVSMC_N + i] = {zero};  /* phi */
    }}
"""
    return SensorC("observer", 5 * n, "rows q(0), q_hat, qd_hat, y[k-1], phi (n each)", consts, accel, init, body, True,
                   f"high-gain velocity observer (Khalil and Praly 2014) on {on}, exact discretisation over Ts")


def _encoder(sensor, model, n: int, Ts: float, P: CPrecision) -> SensorC:
    from ..hardware.sensor import VELOCITY_MODES

    if model.mode == VELOCITY_MODES["tachometer"]:
        _refuse(sensor, "with velocity = 'tachometer' has no on-target code: the pulse-timing tachometer is an "
                        "analogue/timer device (it times the encoder edges between the samples in hardware), so its "
                        "reading is an input of the controller, not code on the target; generate the controller alone "
                        "(without --pipeline), or use velocity = 'difference' or an estimator sensor")
    if model.mode != VELOCITY_MODES["difference"]:
        _refuse(sensor, f"with velocity = {sensor.velocity!r} has no on-target code: the true joint rate is not a "
                        "measurement; use velocity = 'difference' or an estimator sensor")
    consts = _delta(sensor, model, P)
    body = f"""\
    int i;
    for (i = 0; i < TVSMC_N; ++i) {{
        qm[i] = s[i] + (tvsmc_real)counts[i] * ENC_DELTA;  /* the encoder angle */
        qdm[i] = k == 0 ? {P.lit(0.0)} : (qm[i] - s[TVSMC_N + i]) / TVSMC_TS;  /* difference velocity */
        s[TVSMC_N + i] = qm[i];
    }}
    (void)u;
"""
    init = """\
    int i;
    for (i = 0; i < TVSMC_N; ++i) {
        s[i] = q0[i];            /* encoder zero */
        s[TVSMC_N + i] = q0[i];  /* previous angle */
    }
"""
    return SensorC("encoder", 2 * n, "rows q(0), q_meas[k-1] (n each)", consts, "", init, body, False,
                   f"{sensor.counts_per_rev}-count encoders, difference velocity (q_meas[k] - q_meas[k-1]) / Ts")


#: registered sensor name -> (compiled-model class path, emitter)
SENSOR_EMITTERS = {
    "encoder": ("tvsmc.hardware.sensor.JointSensorModel", _encoder),
    "differentiator": ("tvsmc.hardware.differentiator.LevantSensorModel", _levant),
    "filtering_differentiator": ("tvsmc.hardware.filtering_differentiator.FilteringSensorModel", _filtering),
    "observer": ("tvsmc.hardware.observer.ObserverSensorModel", _observer),
}


def supported_sensors() -> tuple:
    """The sensors with on-target C (``encoder`` with velocity = 'difference' only)."""
    return ("'encoder' (velocity = 'difference')", "'differentiator'", "'filtering_differentiator'",
            "'observer' (two-link or tree model)")


def sensor_c(sensor, n: int, Ts: float, P: CPrecision) -> SensorC:
    """The on-target C of ``sensor`` for n joints and the control period Ts.

    Raises
    ------
    ValueError
        A sensor without an on-target emitter (named: the tachometer, the true rate, any sensor
        class not in :data:`SENSOR_EMITTERS`), or one without an encoder.
    """
    from .._registry import role_of

    reg = role_of(type(sensor))
    name = reg[1] if reg is not None and reg[0] == "sensor" else None
    entry = SENSOR_EMITTERS.get(name)
    model = sensor.compiled(n)
    if entry is None or f"{type(model).__module__}.{type(model).__name__}" != entry[0]:
        _refuse(sensor, f"(compiled model {type(model).__name__}) has no on-target C emitter")
    return entry[1](sensor, model, n, float(Ts), P)


@dataclass(frozen=True, slots=True)
class DacC:
    """The C of the torque DAC: constants and ``dac_apply`` (see :func:`dac_c`)."""

    bits: int
    code: str
    description: str


def dac_c(actuator, n: int, P: CPrecision) -> DacC:
    """``dac_apply(u_cmd, code, u)``: limits and quantisation of :class:`~tvsmc.hardware.dac.TorqueDac`.

    Raises
    ------
    ValueError
        An actuator that is not a TorqueDac with torque limits and ``dac_bits`` (named): the
        pipeline's output is a DAC code.
    """
    from ..hardware.dac import LimitDacModel

    model = actuator.compiled(n)
    if type(model) is not LimitDacModel or not model.limits_on or not model.dac > 0.0:
        what = (f"hardware.actuator = {type(actuator).__name__}" if type(model) is not LimitDacModel else
                f"hardware.actuator has torque_limit = {getattr(actuator, 'torque_limit', None)!r}, "
                f"dac_bits = {getattr(actuator, 'dac_bits', None)!r}")
        raise ValueError(f"{what}: the pipeline writes DAC codes, so it needs a TorqueDac ('dac') with torque_limit "
                         "and dac_bits set")
    bits = int(actuator.dac_bits)
    lim = np.asarray(model.limit, dtype=float)
    lsb = [float(lim[i]) * float(model.dac) for i in range(n)]    # lsb = lim dac, as _apply forms it
    top = 1.0 / float(model.dac)
    lit = P.lit
    flo = P.fn("floor")
    code = "\n".join([
        P.table("DAC_LIMIT", lim, "torque limits [N m]: the DAC spans +-limit (tvsmc.hardware.dac)", "torque_limit"),
        P.table("DAC_LSB", lsb, f"one DAC step [N m]: limit / 2^(bits - 1), bits = {bits}", "lsb"),
        f"static const tvsmc_real DAC_TOP = {lit(top, 'DAC top')};  /* 2^(bits - 1): codes -DAC_TOP .. DAC_TOP - 1 */",
        "",
        f"""\
/* Torque command -> saturated, quantised DAC code and the torque it applies (tvsmc.hardware.dac._apply). */
static void dac_apply(const tvsmc_real u_cmd[TVSMC_N], int32_t code[TVSMC_N], tvsmc_real u[TVSMC_N])
{{
    int i;
    for (i = 0; i < TVSMC_N; ++i) {{
        const tvsmc_real lim = DAC_LIMIT[i];
        tvsmc_real v = u_cmd[i], c;
        v = v < -lim ? -lim : v;
        v = v > lim ? lim : v;
        c = {flo}(v / DAC_LSB[i] + {lit(0.5)});
        c = c < -DAC_TOP ? -DAC_TOP : c;
        c = c > DAC_TOP - {lit(1.0)} ? DAC_TOP - {lit(1.0)} : c;
        code[i] = (int32_t)c;
        u[i] = c * DAC_LSB[i];
    }}
}}
"""])
    return DacC(bits, code, f"{bits}-bit bipolar DAC spanning +-torque_limit")
