"""An independent closed loop in plain Python/NumPy, the reference of test_closed_loop_reference.

Written from the documented models, not from the compiled code, and importing none of it:

* plant: the two-link arm of paper.md section 5 (M, B in Christoffel form, g) from the
  arm's physical fields, M q'' = tau - B q' - g solved per stage; classical RK4 on the first-
  order state x = (q, q') with ``substeps`` steps of h = Ts / substeps per control period, the
  torque held over the period (zero-order hold), friction evaluated at every stage;
* controller: the sliding law (2), (3), (6) of paper.md sections 2-3, the forcing functions of
  section 4 ((7) for REA-GSMC, (10) and the closed form (14) of alpha for TVSMC, 0 for SMC), the
  integral of s by the forward (rectangle) rule with the s of the previous period, Gamma from
  the regressor ``TwoLinkArm.regressor`` (the NumPy route, checked against Pinocchio in
  test_plants) and the model term M_hat v' + B_hat v + g_hat from the controller model's fields;
* hardware: the models of the docstring of tvsmc.hardware (encoder zeroed at q(0), pulse-
  timing tachometer with clock, reversal restart, since-edge bound and timeout, differenced
  velocity, torque limits, bipolar DAC, Coulomb + viscous friction), handled one encoder edge
  at a time;
* velocity estimators (issue 15), from their documented equations: Levant's differentiator in
  the Livne-Levant discrete form (gains from Levant's recursive sequence 1.1, 1.5, 2, 3, 5, 8,
  expanded here), the filtering differentiator (Euler w chain, Taylor z chain), the high-gain
  observer discretised by scipy's matrix exponential of the augmented (first-order-hold, held
  phi) system, an independent route to the closed forms of tvsmc.hardware.observer, with the
  controller model's acceleration for the torque applied over the period that just ended;
* the implicit switch of GSMC (Acary and Brogliato 2010): proj(((M_hat - h K) sigma)_i /
  (h gamma_i)), h the period since the previous step (sgn((M_hat sigma)_i) at the first);
* a computation delay of ``delay_periods`` whole periods (the command computed at t_k is applied
  from t_{k+d}; 0 N m before the first one arrives);
* an external torque sampled at the control instants and held over each period;
* the record of every ``record_every``-th period, and the run stopped (with its status) when a
  state leaves ``state_bound`` after a sub-step or a torque command is not finite.

It also counts how often each branch of the tachometer and actuator fired (``stats``), so a
test can check that its settings exercise the feature it is about.

The controller, hardware and config objects are read only through their public fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ReferenceResult", "reference_run"]


# ------------------------------------------------------------------------------- plant (spec 5)
class _Arm:
    """M(q), B(q, q') and g(q) of paper.md section 5 from a TwoLinkArm's physical fields."""

    def __init__(self, arm):
        a = arm
        mp = a.payload
        self.M22 = a.m2 * a.l2c ** 2 + a.I2 + a.Im2 + mp * a.l2 ** 2
        self.M11c = (a.m1 * a.l1c ** 2 + a.I1 + a.Im1 + (a.m2 + a.mb2 + mp) * a.l1 ** 2
                     + a.m2 * a.l2c ** 2 + a.I2 + a.Im2 + a.IM2 + mp * a.l2 ** 2)
        self.h = (a.m2 * a.l2c + mp * a.l2) * a.l1
        self.g2c = a.g * (a.m2 * a.l2c + mp * a.l2)
        self.g1c = a.g * (a.m1 * a.l1c + a.m2 * a.l1 + a.mb2 * a.l1 + mp * a.l1)

    def terms(self, q, qd, v):
        """(M, B v + g) at (q, qd): M as (m11, m12, m22), B(q, qd) v + g as (b1, b2)."""
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        m11 = self.M11c + 2.0 * self.h * c2
        m12 = self.M22 + self.h * c2
        hs = self.h * s2
        g2 = self.g2c * math.cos(q[0] + q[1])
        g1 = self.g1c * math.cos(q[0]) + g2
        b1 = -hs * qd[1] * v[0] - hs * (qd[0] + qd[1]) * v[1] + g1
        b2 = hs * qd[0] * v[0] + g2
        return (m11, m12, self.M22), (b1, b2)

    def inverse_dynamics(self, q, qd, v, vd):
        """M(q) vd + B(q, qd) v + g(q), shape (2,)."""
        (m11, m12, m22), (b1, b2) = self.terms(q, qd, v)
        return np.array([m11 * vd[0] + m12 * vd[1] + b1, m12 * vd[0] + m22 * vd[1] + b2])

    def accel(self, q, qd, tau):
        """q'' from M q'' = tau - B(q, qd) qd - g(q) (2 x 2 solve)."""
        (m11, m12, m22), (b1, b2) = self.terms(q, qd, qd)
        r1, r2 = tau[0] - b1, tau[1] - b2
        det = m11 * m22 - m12 * m12
        return ((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)


# ------------------------------------------------------------------------------- forcing (spec 4)
def _tv_alpha(c, e0, de0, tn, tf):
    """alpha of (14), in the paper's form (paper.md section 4)."""
    k = de0 + c * e0
    w = math.pi / (2.0 * tn)
    W = math.pi / (tf - tn)
    A0 = 1.0 / (c * c + w * w)
    A9 = 1.0 / (c * c + W * W)
    L1 = 1.0 / (2.0 * c) - c * A9 / 2.0
    L2 = -1.0 / (2.0 * c) + c * A0 - c * A9 / 2.0
    L3 = w * A0
    num = L1 * k * (1.0 + math.exp(-c * (tf - tn))) - (de0 / c) * math.exp(-c * tf)
    den = L1 + L2 * math.exp(-c * (tf - tn)) + L3 * math.exp(-c * tf)
    return num / den


def _forcing(kind, t, c, k, alpha, tn, tf):
    """(f, f') at t >= 0 for one joint: 'none' (f = 0), 'exponential' (7), 'time_varying' (10)."""
    if kind == "none":
        return 0.0, 0.0
    if kind == "exponential":
        ex = math.exp(-c * t)
        return k * ex, -c * k * ex
    if t <= tn:
        w = math.pi / (2.0 * tn)
        return k - alpha * math.sin(w * t), -alpha * w * math.cos(w * t)
    if t <= tf:
        W = math.pi / (tf - tn)
        return 0.5 * (k - alpha) * (1.0 + math.cos(W * (t - tn))), -0.5 * (k - alpha) * W * math.sin(W * (t - tn))
    return 0.0, 0.0


def _switch(sigma, phi, sign_switch):
    """sgn(sigma) (with sgn(0) = 0) for switching = "sign" or phi = 0, else sat(sigma / phi) (section 3)."""
    if sign_switch or phi == 0.0:
        return 1.0 if sigma > 0.0 else (-1.0 if sigma < 0.0 else 0.0)
    return min(1.0, max(-1.0, sigma / phi))


# ------------------------------------------------------------------------------- tachometer
class _Tachometer:
    """Pulse-timing tachometer of one joint (module notes of tvsmc.hardware).

    The start counts as an edge at t = 0 (timer reset), in no direction. Each edge: its time by
    linear interpolation within the sub-step, floored to the timer clock; an edge against the
    previous direction restarts the timing (reading 0 until the next edge that way); otherwise
    the interval since the previous edge is the new period. Reading at t: 0 before the second
    edge or after ``timeout`` without an edge, else direction * delta / max(period, t - t_edge).
    """

    def __init__(self, q_zero, delta, clock, timeout, stats):
        self.q_zero, self.delta, self.clock, self.timeout = q_zero, delta, clock, timeout
        self.t_edge, self.period, self.direction, self.edges = 0.0, 0.0, 0.0, 1
        self.stats = stats

    def count(self, q):
        return math.floor((q - self.q_zero) / self.delta + 0.5)

    def crossings(self, qa, qb, ta, tb):
        ca, cb = self.count(qa), self.count(qb)
        if ca == cb:
            return
        d = 1 if cb > ca else -1
        if abs(cb - ca) >= 2:
            self.stats["multi_edge_substeps"] += 1
        for j in range(abs(cb - ca)):
            q_edge = self.q_zero + (ca + d * j + 0.5 * d) * self.delta
            te = ta + (q_edge - qa) / (qb - qa) * (tb - ta)
            if self.clock > 0.0:
                te_exact = te
                te = math.floor(te / self.clock) * self.clock
                if abs(te - te_exact) > 1e-3 * self.clock:
                    self.stats["clock_rounded"] += 1
            if self.direction != 0 and d != self.direction:
                self.edges = 1          # reversal: the rate passed through zero, time afresh
                self.stats["reversals"] += 1
            else:
                self.period = te - self.t_edge
                self.edges += 1
            self.t_edge, self.direction = te, d

    def reading(self, t):
        if self.edges < 2:
            return 0.0
        since = t - self.t_edge
        if since > self.timeout:
            self.stats["timeouts"] += 1
            return 0.0
        if since > self.period:
            self.stats["since_bound"] += 1
        interval = max(self.period, since)
        if interval <= 0.0:
            return 0.0
        return self.direction * self.delta / interval


# ------------------------------------------------------------------------------- estimators
_LAM = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)


def _nonrecursive_gains(N):
    """kap_j, j = 0..N, of the non-recursive differentiator of order N (Levant 2005 expansion)."""
    lt = [0.0] * (N + 1)
    lt[N] = _LAM[N]
    for i in range(N - 1, -1, -1):
        lt[i] = _LAM[i] * lt[i + 1] ** (i / (i + 1))
    return [lt[N - j] for j in range(N + 1)]


def _sig(x, a):
    return 0.0 if x == 0.0 else math.copysign(abs(x) ** a, x)


class _Differentiator:
    """One joint's discrete (filtering) differentiator: state (w_1..w_nf, z_0..z_n)."""

    def __init__(self, n, nf, L, y0):
        self.n, self.nf, self.N = n, nf, n + nf
        kap = _nonrecursive_gains(self.N)
        self.g = [kap[m] * L ** ((m + 1) / (self.N + 1)) for m in range(self.N + 1)]
        self.x = [0.0] * (self.N + 1)
        self.x[nf] = y0

    def rate(self):
        return self.x[self.nf + 1]

    def step(self, f, tau):
        x, n, nf, N, g = self.x, self.n, self.nf, self.N, self.g
        e = x[0] - f if nf == 0 else x[0]
        new = list(x)
        for m in range(nf):
            nxt = x[m + 1] - (f if m == nf - 1 else 0.0)
            new[m] = x[m] + tau * (nxt - g[m] * _sig(e, (N - m) / (N + 1)))
        for j in range(n + 1):
            taylor = sum(x[nf + l] * tau ** (l - j) / math.factorial(l - j) for l in range(j, n + 1))
            new[nf + j] = taylor - tau * g[nf + j] * _sig(e, (n - j) / (N + 1))
        self.x = new


class _Observer:
    """The high-gain observer of all joints: exact discretisation by scipy.linalg.expm."""

    def __init__(self, eps, y0, model_arm):
        self.eps, self.model_arm = np.asarray(eps, dtype=float), model_arm
        self.xh = np.array(y0, dtype=float)
        self.vh = np.zeros(len(y0))
        self.y_prev = np.array(y0, dtype=float)
        self.maps = None

    def _map(self, eps, T):
        from scipy.linalg import expm

        a = 1.0 / eps
        # state (q_hat, qd_hat, y, r, phi): y' = r (the ramp between samples), r' = phi' = 0
        A = np.zeros((5, 5))
        A[0, :] = [-2 * a, 1.0, 2 * a, 0.0, 0.0]
        A[1, :] = [-a * a, 0.0, a * a, 0.0, 1.0]
        A[2, 3] = 1.0
        return expm(A * T)[:2]

    def step(self, y, u, T):
        if self.maps is None:
            self.maps = [self._map(e, T) for e in self.eps]
        (m11, m12, m22), (b1, b2) = self.model_arm.terms(self.xh, self.vh, self.vh)
        r1, r2 = u[0] - b1, u[1] - b2
        det = m11 * m22 - m12 * m12
        phi = ((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)
        for i in range(len(y)):
            z = np.array([self.xh[i], self.vh[i], self.y_prev[i], (y[i] - self.y_prev[i]) / T, phi[i]])
            self.xh[i], self.vh[i] = self.maps[i] @ z
        self.y_prev = np.array(y, dtype=float)


# ------------------------------------------------------------------------------- result
@dataclass
class ReferenceResult:
    """The reference run's record, with the fields of tvsmc's SimulationResult."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    q_d: np.ndarray
    e: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    s: np.ndarray
    sigma: np.ndarray
    f: np.ndarray
    status: str                      # "ok", "state bound exceeded" or "non-finite torque"
    failed_step: int                 # period index of the failure, -1 if ok
    stats: dict = field(default_factory=dict)


def _stats():
    return dict(multi_edge_substeps=0, clock_rounded=0, reversals=0, timeouts=0, since_bound=0,
                clipped=0, top_code=0, bottom_code=0)


# ------------------------------------------------------------------------------- the loop
def reference_run(plant, controller, reference, hardware, config, external_torque=None) -> ReferenceResult:
    """Run the closed loop one period at a time (see module notes).

    Parameters are the public objects an ``Experiment`` holds: ``plant`` a TwoLinkArm,
    ``controller`` a SlidingModeController (read through its fields), ``reference`` a
    tvsmc reference (sampled at the control instants), ``hardware`` a Hardware, ``config`` a
    SimulationConfig, ``external_torque`` a callable t (N,) -> (N, 2) or None.
    """
    n = 2
    cfg, hw, ctl = config, hardware, controller
    Ts, substeps, every = cfg.Ts, cfg.substeps, cfg.record_every
    N = math.ceil(cfg.T / Ts - 1e-9) + 1        # ceil(T / Ts) + 1 periods cover [0, T] (T = N Ts counts as N)
    t_grid = np.arange(N) * Ts
    q_d_all, qd_d_all, qdd_d_all = (np.asarray(a, dtype=float) for a in reference.sample(t_grid))
    ext_all = np.zeros((N, n)) if external_torque is None else np.asarray(external_torque(t_grid), dtype=float)

    true_arm = _Arm(plant)
    model_arm = _Arm(ctl.model)
    model = ctl.model
    c, K, D, phi, P = (np.asarray(a, dtype=float) for a in (ctl.c, ctl.K, ctl.D, ctl.phi, ctl.P))
    tf, tn = np.asarray(ctl.tf, dtype=float), np.asarray(ctl.tn, dtype=float)
    kind, sign_switch = ctl.forcing, ctl.switching == "sign"
    implicit = getattr(ctl, "discretisation", "explicit") == "implicit"

    # hardware: the settings of the standard components (encoder + rate source, limits + DAC,
    # delay, friction), read as plain numbers
    sens, act, dist = hw.sensor, hw.actuator, hw.disturbance
    exact_angle = sens.counts_per_rev is None
    delta = 0.0 if exact_angle else 2.0 * math.pi / sens.counts_per_rev
    estimator = type(sens).__name__    # EncoderSensor, LevantDifferentiator, FilteringDifferentiator, VelocityObserver
    velocity = getattr(sens, "velocity", "estimator")
    clock = 0.0 if getattr(sens, "tach_clock_hz", 0) == 0 else 1.0 / sens.tach_clock_hz
    limits = act.torque_limit is not None
    lim = np.broadcast_to(np.asarray(act.torque_limit, dtype=float), (n,)) if limits else None
    dac = limits and act.dac_bits is not None
    if dac:
        top = 2.0 ** (act.dac_bits - 1)
        lsb = lim / top
    Fc = np.broadcast_to(np.asarray(dist.coulomb, dtype=float), (n,))
    Fv = np.broadcast_to(np.asarray(dist.viscous, dtype=float), (n,))
    vs = dist.friction_velocity

    q0 = np.asarray(cfg.q0, dtype=float).copy()
    q = q0.copy()
    qd = np.asarray(cfg.qd0, dtype=float).copy()
    stats = _stats()
    tachs = [_Tachometer(q0[i], delta, clock, getattr(sens, "tach_timeout", 0.0), stats) for i in range(n)]
    if estimator in ("LevantDifferentiator", "FilteringDifferentiator"):
        Ls = np.broadcast_to(np.asarray(sens.L, dtype=float), (n,))
        nf = getattr(sens, "filtering_order", 0)
        diffs = [_Differentiator(sens.order, nf, Ls[i], q0[i]) for i in range(n)]
    elif estimator == "VelocityObserver":
        obs = _Observer(np.broadcast_to(np.asarray(sens.eps, dtype=float), (n,)), q0, _Arm(sens.model))
    u_applied = np.zeros(n)                      # the torque applied over the period that just ended
    qm_prev = q0.copy()
    delay = hw.delay.periods                      # periods between sampling and applying a command
    sent = []                                    # every command computed so far

    def deriv(x, u_total):
        """x = (q1, q2, qd1, qd2) -> x'; friction at the stage's rate (paper: part of d)."""
        qq, vv = x[:2], x[2:]
        tau = [u_total[i] - (Fc[i] * math.tanh(vv[i] / vs) + Fv[i] * vv[i]) for i in range(n)]
        a1, a2 = true_arm.accel(qq, vv, tau)
        return np.array([vv[0], vv[1], a1, a2])

    rows = {k: [] for k in ("t", "q", "qd", "q_meas", "qd_meas", "q_d", "u_cmd", "u", "s", "sigma", "f")}
    status, failed = "ok", -1
    h = Ts / substeps
    for k in range(N):
        t = k * Ts
        q_d, qd_d, qdd_d = q_d_all[k], qd_d_all[k], qdd_d_all[k]
        # 1. measure
        if exact_angle:
            qm = q.copy()
        else:
            qm = q0 + np.array([tachs[i].count(q[i]) for i in range(n)]) * delta
        if estimator in ("LevantDifferentiator", "FilteringDifferentiator"):
            qdm = np.array([d.rate() for d in diffs])         # z_1(t_k), then the step with y_k
            for i in range(n):
                diffs[i].step(qm[i], Ts)
        elif estimator == "VelocityObserver":
            if k > 0:
                obs.step(qm, u_applied, Ts)
            qdm = obs.vh.copy()
        elif velocity == "ideal":
            qdm = qd.copy()
        elif velocity == "difference":
            qdm = np.zeros(n) if k == 0 else (qm - qm_prev) / Ts
        else:
            qdm = np.array([tachs[i].reading(t) for i in range(n)])
        qm_prev = qm
        e, ed = qm - q_d, qdm - qd_d
        # 2. control: forcing built at the start, (2), (3), (6)
        if k == 0:
            kk = ed + c * e                          # k = de0 + c e0 = f(0), condition (C1)
            alpha = np.array([_tv_alpha(c[i], e[i], ed[i], tn[i], tf[i]) for i in range(n)]) \
                if kind == "time_varying" else np.zeros(n)
            t_prev, s_prev, int_s = 0.0, np.zeros(n), np.zeros(n)
        fpair = [_forcing(kind, t, c[i], kk[i], alpha[i], tn[i], tf[i]) for i in range(n)]
        f = np.array([p[0] for p in fpair])
        fd = np.array([p[1] for p in fpair])
        int_s = int_s + (t - t_prev) * s_prev        # forward rule: s of the previous period
        s = ed + c * e - f                           # (2)
        sigma = s + c * int_s                        # (3)
        v = qd_d - c * e + f - c * int_s
        vd = qdd_d - c * ed + fd - c * s
        gamma = D + np.abs(model.regressor(qm, qdm, v, vd)) @ P
        if implicit:
            hh = t - t_prev                           # the period since the previous step (0 at k = 0)
            (m11, m12, m22), _ = model_arm.terms(qm, qdm, v)
            w = np.array([[m11, m12], [m12, m22]]) @ sigma - hh * K * sigma
            sw = np.array([min(1.0, max(-1.0, w[i] / (hh * gamma[i]))) if hh * gamma[i] > 0 else float(np.sign(w[i]))
                           for i in range(n)])
        else:
            sw = np.array([_switch(sigma[i], phi[i], sign_switch) for i in range(n)])
        u_cmd = model_arm.inverse_dynamics(qm, qdm, v, vd) - K * sigma - gamma * sw   # (6)
        t_prev, s_prev = t, s
        if not np.all(np.isfinite(u_cmd)):
            status, failed = "non-finite torque", k
            break
        # 3. computation delay (the command of `delay` periods ago, 0 before the first), then
        # actuate: limits, then the bipolar DAC spanning +-limit
        sent.append(u_cmd.copy())
        u = sent[k - delay].copy() if k >= delay else np.zeros(n)
        if limits:
            stats["clipped"] += int(np.sum(np.abs(u) > lim))
            u = np.clip(u, -lim, lim)
            if dac:
                code = np.floor(u / lsb + 0.5)
                stats["top_code"] += int(np.sum(code > top - 1))   # +limit has no code: top - 1 is the last
                stats["bottom_code"] += int(np.sum(code <= -top))
                u = np.clip(code, -top, top - 1) * lsb
        if k % every == 0:
            for name, val in (("t", t), ("q", q.copy()), ("qd", qd.copy()), ("q_meas", qm), ("qd_meas", qdm),
                              ("q_d", q_d), ("u_cmd", u_cmd), ("u", u), ("s", s), ("sigma", sigma), ("f", f)):
                rows[name].append(val)
        # 4. plant: RK4, torque and external torque held over the period
        u_total = u + ext_all[k]
        u_applied = u.copy()
        stop = False
        for j in range(substeps):
            x = np.concatenate([q, qd])
            k1 = deriv(x, u_total)
            k2 = deriv(x + 0.5 * h * k1, u_total)
            k3 = deriv(x + 0.5 * h * k2, u_total)
            k4 = deriv(x + h * k3, u_total)
            x_new = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            q_new, qd = x_new[:2], x_new[2:]
            if np.any(np.abs(x_new) > cfg.state_bound):
                status, failed, stop = "state bound exceeded", k, True
                break
            if velocity == "tachometer":
                ta = t + j * h
                for i in range(n):
                    tachs[i].crossings(q[i], q_new[i], ta, ta + h)
            q = q_new
        if stop:
            break

    out = {name: np.array(vals) for name, vals in rows.items()}
    return ReferenceResult(t=out["t"], q=out["q"], qd=out["qd"], q_meas=out["q_meas"], qd_meas=out["qd_meas"],
                           q_d=out["q_d"], e=out["q"] - out["q_d"], u_cmd=out["u_cmd"], u=out["u"], s=out["s"],
                           sigma=out["sigma"], f=out["f"], status=status, failed_step=failed, stats=stats)
