"""The compiled closed loop: controller, hardware and plant, one control period at a time.

Each period k (t_k = k Ts):

1. measure: encoder-quantised angles, rates from the chosen velocity model;
2. control: the sliding law (6) via :func:`tvsmc.control.gsmc.gsmc_update`;
3. actuate: torque limits and DAC (:func:`tvsmc.sim.hardware.apply_actuator`);
4. integrate the plant over [t_k, t_k + Ts] by classical RK4 with ``substeps`` sub-steps,
   the torque held (zero-order hold), friction evaluated at every stage, an external torque
   held over the period.

Everything here is nopython, nogil and cached: a batch runs members on several threads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control.gsmc import gsmc_init, gsmc_update
from ..plants.two_link import two_link_accel
from .hardware import apply_actuator, encoder_count, friction, tach_edges, tach_velocity

__all__ = ["run_closed_loop", "rk4_integrate", "STATUS"]

STATUS = {0: "ok", 1: "non-finite torque", 2: "state bound exceeded", 3: "non-finite state"}


@njit(cache=True, nogil=True, error_model="numpy")
def _deriv(q, qd, u, ext, p, consts, hw, tau, out_qdd):
    n = q.size
    for i in range(n):
        tau[i] = u[i] + ext[i] + friction(qd[i], hw, i)
    two_link_accel(q, qd, tau, p, consts, out_qdd)


@njit(cache=True, nogil=True, error_model="numpy")
def _rk4(q, qd, u, ext, h, p, consts, hw, w):
    n = q.size
    k1v, k2v, k3v, k4v, qs, vs, tau = w[0], w[1], w[2], w[3], w[4], w[5], w[6]
    # k1
    _deriv(q, qd, u, ext, p, consts, hw, tau, k1v)
    for i in range(n):
        qs[i] = q[i] + 0.5 * h * qd[i]
        vs[i] = qd[i] + 0.5 * h * k1v[i]
    # k2 (k2q = vs)
    _deriv(qs, vs, u, ext, p, consts, hw, tau, k2v)
    for i in range(n):
        w[7, i] = vs[i]  # k2q
        qs[i] = q[i] + 0.5 * h * vs[i]
        vs[i] = qd[i] + 0.5 * h * k2v[i]
    # k3 (k3q = vs)
    _deriv(qs, vs, u, ext, p, consts, hw, tau, k3v)
    for i in range(n):
        w[8, i] = vs[i]  # k3q
        qs[i] = q[i] + h * vs[i]
        vs[i] = qd[i] + h * k3v[i]
    # k4 (k4q = vs)
    _deriv(qs, vs, u, ext, p, consts, hw, tau, k4v)
    for i in range(n):
        q[i] += h / 6.0 * (qd[i] + 2.0 * w[7, i] + 2.0 * w[8, i] + vs[i])
        qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])


@njit(cache=True, nogil=True, error_model="numpy")
def rk4_integrate(q0, qd0, u, h, n_steps, p, consts, hw):
    """Integrate the plant under a constant torque u for n_steps RK4 steps of size h.

    Returns (q, qd) at the end. Used to test the integrator's convergence order.
    """
    n = q0.size
    q = q0.copy()
    qd = qd0.copy()
    ext = np.zeros(n)
    w = np.empty((10, n))
    for _ in range(n_steps):
        _rk4(q, qd, u, ext, h, p, consts, hw, w)
    return q, qd


@njit(cache=True, nogil=True, error_model="numpy")
def run_closed_loop(Ts, substeps, q0, qd0, ref_q, ref_qd, ref_qdd, ext_tau, ctrl, p_true, consts, hw,
                    state_bound, record_every, rec_t, rec_q, rec_qd, rec_qm, rec_qdm, rec_ucmd, rec_u, rec_diag):
    """Run the closed loop for ``ref_q.shape[0]`` control periods.

    Records every ``record_every``-th period into the ``rec_*`` arrays (first axis time).
    ``ext_tau`` has shape (N, n), or (0, n) for no external torque.
    Returns (status, failed_step, n_recorded): status 0 = ok, 1 = non-finite torque command,
    2 = |q| or |qd| beyond ``state_bound``, 3 = non-finite state; failed_step is the period
    index or -1; n_recorded the number of rows written (all finite).
    """
    n = q0.size
    N = ref_q.shape[0]
    m = int(ctrl[1])
    q = q0.copy()
    qd = qd0.copy()
    qm = np.empty(n)
    qdm = np.empty(n)
    qm_prev = q0.copy()
    u_cmd = np.empty(n)
    u = np.empty(n)
    diag = np.empty((3, n))
    v = np.empty(n)
    vd = np.empty(n)
    H = np.empty((n, m))
    w = np.empty((10, n))
    state = np.empty(2 + 5 * n)
    delta = hw[0]
    mode = int(hw[1])
    clock = hw[2]
    timeout = hw[3]
    tach = np.zeros((5, n))
    for i in range(n):
        tach[4, i] = 1.0  # the start counts as an edge: the pulse timer is reset there
    h = Ts / substeps
    q_prev_sub = np.empty(n)
    ext = np.zeros(n)
    r = 0
    for k in range(N):
        t = k * Ts
        # 1. measure
        for i in range(n):
            if delta > 0.0:
                qm[i] = q0[i] + encoder_count(q[i], q0[i], delta) * delta
            else:
                qm[i] = q[i]
            if mode == 0:
                qdm[i] = qd[i]
            elif mode == 1:
                qdm[i] = 0.0 if k == 0 else (qm[i] - qm_prev[i]) / Ts
            else:
                qdm[i] = tach_velocity(t, delta, timeout, tach, i)
            qm_prev[i] = qm[i]
        if k == 0:
            gsmc_init(0.0, qm, qdm, ref_q[0], ref_qd[0], ctrl, state)
        # 2. control (6)
        gsmc_update(t, qm, qdm, ref_q[k], ref_qd[k], ref_qdd[k], ctrl, state, state, u_cmd, diag, v, vd, H)
        # 3. actuate
        for i in range(n):
            if not math.isfinite(u_cmd[i]):
                return 1, k, r
            ext[i] = ext_tau[k, i] if ext_tau.shape[0] > 0 else 0.0
        apply_actuator(u_cmd, hw, u)
        if k % record_every == 0:
            rec_t[r] = t
            for i in range(n):
                rec_q[r, i] = q[i]
                rec_qd[r, i] = qd[i]
                rec_qm[r, i] = qm[i]
                rec_qdm[r, i] = qdm[i]
                rec_ucmd[r, i] = u_cmd[i]
                rec_u[r, i] = u[i]
                rec_diag[r, 0, i] = diag[0, i]
                rec_diag[r, 1, i] = diag[1, i]
                rec_diag[r, 2, i] = diag[2, i]
            r += 1
        # 4. plant, RK4 with zero-order-hold torque; the state is checked after every sub-step
        for j in range(substeps):
            for i in range(n):
                q_prev_sub[i] = q[i]
            _rk4(q, qd, u, ext, h, p_true, consts, hw, w)
            for i in range(n):
                if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
                    return 3, k, r
                if abs(q[i]) > state_bound or abs(qd[i]) > state_bound:
                    return 2, k, r
            if mode == 2:
                ta = t + j * h
                for i in range(n):
                    tach_edges(q_prev_sub[i], q[i], ta, ta + h, q0[i], delta, clock, tach, i)
    return 0, -1, r
