"""The compiled sampled-data loop, generic over its parts.

Each control period k (t_k = k Ts):

1. sense: the sensor measures (q, q') (:func:`~tvsmc.hardware.base.sensor_measure`);
2. control: the law computes the command from the measurement and the reference
   (:func:`~tvsmc.control.base.ctrl_update`; :func:`~tvsmc.control.base.ctrl_init` at k = 0);
3. delay and actuate: the command reaches the actuator after the computation delay
   (:func:`~tvsmc.hardware.base.delay_push`) and is limited and quantised
   (:func:`~tvsmc.hardware.base.actuator_apply`);
4. integrate the plant over [t_k, t_k + Ts] with ``substeps`` sub-steps of the integrator
   (:func:`~tvsmc.sim.integrators.integrator_step`; RK4 by default), the torque held, the disturbance (friction) at every
   stage, an external torque held over the period; the sensor sees each sub-step
   (:func:`~tvsmc.hardware.base.sensor_substep`).

The loop knows the roles only: plant, controller, sensor, delay, actuator, disturbance, integrator are
compiled models whose implementations are chosen by type (numba ``@overload``), so the cache
holds one machine-code loop per combination of component types and survives across
processes. Its compiled parts are nopython and nogil: a batch runs members on several threads.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from .._jit import jit
from ..control.base import ctrl_init, ctrl_make_data, ctrl_state_size, ctrl_update
from ..hardware.base import actuator_apply, delay_make_data, delay_push, sensor_make_data, sensor_measure, sensor_substep
from ..plants.base import plant_make_data
from .integrators import integrator_step

__all__ = ["run_closed_loop", "Status", "COMPILED"]


class Status(enum.StrEnum):
    """How a run ended. A str enum: ``status == "ok"`` and ``f"{status}"`` read as text."""

    OK = "ok"
    NONFINITE_TORQUE = "non-finite torque"
    STATE_BOUND = "state bound exceeded"
    NONFINITE_STATE = "non-finite state"
    ERROR = "error"  # the run could not start or raised (batch members)

    @classmethod
    def from_code(cls, code: int) -> "Status":
        """The status of the loop's return code (0 ok, 1 torque, 2 bound, 3 state)."""
        return (cls.OK, cls.NONFINITE_TORQUE, cls.STATE_BOUND, cls.NONFINITE_STATE)[code]


def run_closed_loop(Ts, substeps, q0, qd0, ref_q, ref_qd, ref_qdd, ext_tau, plant, ctrl, sensor, delay, actuator,
                    disturbance, integrator, state_bound, record_every, rec_t, rec_q, rec_qd, rec_qm, rec_qdm, rec_ucmd, rec_u,
                    rec_diag):
    """Run the closed loop for ``ref_q.shape[0]`` control periods.

    Records every ``record_every``-th period into the ``rec_*`` arrays (first axis time;
    ``rec_diag`` has shape (R, n_diag, n)). ``ext_tau`` has shape (N, n), or (0, n) for none.
    Returns (status, failed_step, n_recorded): status a :class:`Status` code; failed_step the
    period index or -1; n_recorded the number of rows written (all finite).

    Two compiled calls (:data:`COMPILED`): :func:`_loop_data` allocates every array of the run
    (the components' data through their ``*_make_data``), then :func:`_periods`, which allocates
    nothing, runs the periods. Both are called from here, not the second from the first: a
    compiled caller links its callee's code into its own and optimises and compiles all of it
    again. Called from Python, the loop is compiled once: a first ``simulate`` from an empty
    cache takes a median 0.91x the time on the two-link arm and 0.94x on the UR5 (14 pairs each,
    run side by side: ``benchmarks/bench_first_run.py --against``), for about 30 us more per run
    (the arrays pass through Python once). This function holds them for the call.
    """
    q, qd, work, diag, pdata, cdata, state, sdata, ddata = _loop_data(q0, qd0, rec_diag.shape[1], plant, ctrl, sensor,
                                                                      delay)
    return _periods(Ts, substeps, q0, q, qd, ref_q, ref_qd, ref_qdd, ext_tau, plant, pdata, ctrl, cdata, state,
                    sensor, sdata, delay, ddata, actuator, disturbance, integrator, state_bound, record_every, work, diag, rec_t,
                    rec_q, rec_qd, rec_qm, rec_qdm, rec_ucmd, rec_u, rec_diag)


@jit
def _loop_data(q0, qd0, n_diag, plant, ctrl, sensor, delay):
    """Every array :func:`_periods` works in: (q, qd, work, diag, the plant's, the law's, its state, the
    sensor's and the delay's data)."""
    n = q0.size
    return (q0.copy(), qd0.copy(), np.empty((17, n)), np.empty((n_diag, n)), plant_make_data(plant),
            ctrl_make_data(ctrl, n), np.empty(ctrl_state_size(ctrl, n)), sensor_make_data(sensor, q0),
            delay_make_data(delay, n))


@jit(_nrt=False)
def _periods(Ts, substeps, q0, q, qd, ref_q, ref_qd, ref_qdd, ext_tau, plant, pdata, ctrl, cdata, state, sensor,
             sdata, delay, ddata, actuator, disturbance, integrator, state_bound, record_every, work, diag, rec_t, rec_q, rec_qd,
             rec_qm, rec_qdm, rec_ucmd, rec_u, rec_diag):
    """The time loop (see the module notes).

    Compiled without reference counting (``_nrt=False``): the arrays belong to
    :func:`run_closed_loop`, which outlives this call, so the reads of the components' array
    fields in the loop cost nothing; and nothing here may allocate, which the compiler
    enforces.
    """
    n = q.size
    N = ref_q.shape[0]
    n_diag = diag.shape[0]
    qm, qdm, u_cmd, u_del, u, ext, q_prev_sub, w = work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7:]
    for i in range(n):
        ext[i] = 0.0
        u[i] = 0.0    # the torque applied before the first period (what the sensor is told at k = 0)
    h = Ts / substeps
    r = 0
    for k in range(N):
        t = k * Ts
        # 1. sense
        sensor_measure(sensor, sdata, k, t, Ts, q, qd, u, qm, qdm)
        # 2. control
        if k == 0:
            ctrl_init(ctrl, cdata, 0.0, qm, qdm, ref_q[0], ref_qd[0], ref_qdd[0], state)
        ctrl_update(ctrl, cdata, t, qm, qdm, ref_q[k], ref_qd[k], ref_qdd[k], state, state, u_cmd, diag)
        # 3. delay and actuate
        for i in range(n):
            if not math.isfinite(u_cmd[i]):
                return 1, k, r
            ext[i] = ext_tau[k, i] if ext_tau.shape[0] > 0 else 0.0
        delay_push(delay, ddata, u_cmd, u_del)
        actuator_apply(actuator, u_del, u)
        if k % record_every == 0:
            rec_t[r] = t
            for i in range(n):
                rec_q[r, i] = q[i]
                rec_qd[r, i] = qd[i]
                rec_qm[r, i] = qm[i]
                rec_qdm[r, i] = qdm[i]
                rec_ucmd[r, i] = u_cmd[i]
                rec_u[r, i] = u[i]
                for j in range(n_diag):
                    rec_diag[r, j, i] = diag[j, i]
            r += 1
        # 4. plant, the integrator with zero-order-hold torque; the state is checked after every sub-step
        for j in range(substeps):
            for i in range(n):
                q_prev_sub[i] = q[i]
            integrator_step(integrator, plant, pdata, disturbance, q, qd, u, ext, h, w)
            for i in range(n):
                if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
                    return 3, k, r
                if abs(q[i]) > state_bound or abs(qd[i]) > state_bound:
                    return 2, k, r
            ta = t + j * h
            sensor_substep(sensor, sdata, q_prev_sub, q, ta, ta + h)
    return 0, -1, r


#: The compiled functions of :func:`run_closed_loop` (numba dispatchers), one machine-code entry
#: each per combination of component types: their statistics (``.stats``, ``.overloads``) say what a
#: process compiled and what it loaded from the disk cache. ``"periods"`` is the loop itself.
COMPILED = {"data": _loop_data, "periods": _periods}
