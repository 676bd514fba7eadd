"""Speed of the compiled rigid-body tree (UR5 from example-robot-data) against Pinocchio from Python.

Measures, after warm-up (compiled code loaded from the cache or compiled first):

(a) ``tvsmc.simulate``: UR5 for 1 s at the paper's 12.2 kHz (12,209 control periods), RK4 with
    one sub-step, TVSMC GSMC whose model is the same UR5 with another payload (regressor with
    the payload columns; P on ``payload.m``), ideal hardware (exact sensors, no DAC or limits);
    median and minimum over repeats;
(b) the same closed loop written in Python, stepping Pinocchio: ``pin.aba`` for each RK4 stage
    of the plant, and for the law ``pin.crba``, ``pin.computeCoriolisMatrix`` and
    ``pin.computeGeneralizedGravity`` on the controller's model (M v' + C v + g) and on a model
    holding only a unit point mass at the payload frame (the regressor's ``payload.m`` column,
    for gamma of (6)); the forcing function from ``tvsmc.forcing.time_varying.tv_state``. It runs
    over a shorter horizon (``--python-horizon``, default 0.1 s) and its time is scaled to 1 s;
    its trajectory is checked against (a) over that horizon;
(c) per-call times: our compiled forward dynamics (CRBA + RNEA bias + Cholesky, the one the plant
    uses; and our articulated-body algorithm, the alternative it was measured against), modified RNEA,
    CRBA and Slotine-Li regressor (called in a compiled loop, and once from Python through the
    NumPy methods) against ``pin.aba``, ``pin.rnea``, ``pin.crba`` and
    ``pin.computeJointTorqueRegressor`` called from Python.

Targets (issue 11, item 8): (a) <= 50 ms, and (b) / (a) >= 5.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_tree.py [--quick]

Timings are wall-clock and this thread's CPU time (``time.thread_time``, which leaves out the
time spent waiting for a core on a shared machine); the load average is printed.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import math
import os
import statistics
import time

import numpy as np
import pinocchio as pin

from tvsmc import Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference, simulate
from tvsmc._jit import jit
from tvsmc.forcing.time_varying import tv_alpha, tv_state
from tvsmc.plants import _tree_aba as aba
from tvsmc.plants import _tree_dynamics as td
from tvsmc.plants.urdf import from_urdf

TARGET_MS = 50.0
TARGET_RATIO = 5.0
TS = 0.08192e-3
Q0 = np.array([0.0, -1.2, 1.4, -1.6, -1.57, 0.0])
GAINS = dict(c=10.0, tf=0.4, tn=0.2, K=20.0, D=1.0, phi=0.05)
P_MASS = 1.5


def ur5_path() -> str:
    dist = importlib.metadata.distribution("example-robot-data")
    return str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))


def experiment(T: float = 1.0):
    plant = from_urdf(ur5_path(), payload_frame="tool0", payload=3.0, payload_com=(0.0, 0.0, 0.05))
    ctl = SlidingModeController(plant.with_payload(2.0), "time_varying", P={"payload.m": P_MASS}, **GAINS)
    cfg = SimulationConfig(T=T, q0=Q0, qd0=np.zeros(6))
    return Experiment(plant, ctl, StepReference(Q0 + 0.3), hardware=Hardware.ideal(6), config=cfg)


def timed(fn, repeats: int, warmup: int = 1, cpu: bool = False):
    """(median, min) of wall-clock times, or of this thread's CPU times with ``cpu``."""
    clock = time.thread_time if cpu else time.perf_counter
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        ts.append(clock() - t0)
    return statistics.median(ts), min(ts)


# ----------------------------------------------------------------------------- (b) Python + Pinocchio
def pinocchio_models(payload: float, com):
    """Pinocchio's UR5 with a point payload of ``payload`` kg at ``com`` in tool0."""
    model = pin.buildModelFromUrdf(ur5_path())
    f = model.frames[model.getFrameId("tool0")]
    model.inertias[f.parentJoint] += f.placement.act(pin.Inertia(payload, np.asarray(com, float), np.zeros((3, 3))))
    return model, f


def python_loop(T: float):
    """The closed loop of (a) in Python with Pinocchio's dynamics; returns q over the run."""
    plant, _ = pinocchio_models(3.0, (0.0, 0.0, 0.05))
    law, f = pinocchio_models(2.0, (0.0, 0.0, 0.05))
    unit = pin.buildModelFromUrdf(ur5_path())  # only a unit point mass at tool0's origin: the payload.m column
    for j in range(unit.njoints):
        unit.inertias[j] = pin.Inertia.Zero()
    unit.inertias[f.parentJoint] = f.placement.act(pin.Inertia(1.0, np.zeros(3), np.zeros((3, 3))))
    dp, dl, du = plant.createData(), law.createData(), unit.createData()
    c, K, D, phi, tf, tn = (GAINS[k] for k in ("c", "K", "D", "phi", "tf", "tn"))
    q_d = Q0 + 0.3
    N = int(math.ceil(T / TS - 1e-9)) + 1
    q, qd = Q0.copy(), np.zeros(6)
    e0, de0 = q - q_d, qd.copy()
    alpha = np.array([tv_alpha(c, e0[i], de0[i], tn, tf) for i in range(6)])
    s_prev, integ = np.zeros(6), np.zeros(6)
    out = np.empty((N, 6))
    for k in range(N):
        t = k * TS
        out[k] = q
        # sliding law (2), (3), (6), the forward rule for int s (as tvsmc.control.gsmc)
        integ = integ + (TS if k > 0 else 0.0) * s_prev
        e, ed = q - q_d, qd.copy()
        fs = [tv_state(t, c, e0[i], de0[i], alpha[i], tn, tf) for i in range(6)]
        fv = np.array([x[0] for x in fs])
        fd = np.array([x[1] for x in fs])
        s = ed + c * e - fv
        sigma = s + c * integ
        v = -c * e + fv - c * integ
        vd = -c * ed + fd - c * s
        s_prev = s
        M = pin.crba(law, dl, q)
        M = np.triu(M) + np.triu(M, 1).T
        est = M @ vd + pin.computeCoriolisMatrix(law, dl, q, qd) @ v + pin.computeGeneralizedGravity(law, dl, q)
        Mu = pin.crba(unit, du, q)
        Mu = np.triu(Mu) + np.triu(Mu, 1).T
        h = Mu @ vd + pin.computeCoriolisMatrix(unit, du, q, qd) @ v + pin.computeGeneralizedGravity(unit, du, q)
        gamma = D + np.abs(h) * P_MASS
        u = est - K * sigma - gamma * np.clip(sigma / phi, -1.0, 1.0)
        # RK4 of the plant with pin.aba, torque held
        k1v = pin.aba(plant, dp, q, qd, u)
        q2, v2 = q + 0.5 * TS * qd, qd + 0.5 * TS * k1v
        k2v = pin.aba(plant, dp, q2, v2, u)
        q3, v3 = q + 0.5 * TS * v2, qd + 0.5 * TS * k2v
        k3v = pin.aba(plant, dp, q3, v3, u)
        q4, v4 = q + TS * v3, qd + TS * k3v
        k4v = pin.aba(plant, dp, q4, v4, u)
        q = q + TS / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
        qd = qd + TS / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return out


# ----------------------------------------------------------------------------- (c) per call
@jit
def _loop_accel(model, q, qd, tau, N):
    W = td.tree_work(q.size)
    out = np.empty(q.size)
    for _ in range(N):
        q[0] += 1e-12
        td.tree_accel(model, W, q, qd, tau, out)
    return out


@jit
def _loop_aba(model, q, qd, tau, N):
    W = aba.tree_aba_work(q.size)
    out = np.empty(q.size)
    for _ in range(N):
        q[0] += 1e-12
        aba.tree_aba(model, W, q, qd, tau, out)
    return out


@jit
def _loop_rnea(model, q, qd, v, vd, N):
    W = td.tree_work(q.size)
    out = np.empty(q.size)
    for _ in range(N):
        q[0] += 1e-12
        td.tree_rnea(model, W, q, qd, v, vd, True, True, True, out)
    return out


@jit
def _loop_crba(model, q, N):
    W = td.tree_work(q.size)
    M = np.empty((q.size, q.size))
    for _ in range(N):
        q[0] += 1e-12
        td.tree_crba(model, W, q, M)
    return M


@jit
def _loop_regressor(model, q, qd, v, vd, N):
    W = td.tree_work(q.size)
    H = np.empty((q.size, model.p.size))
    for _ in range(N):
        q[0] += 1e-12
        td.tree_regressor(model, W, q, qd, v, vd, H)
    return H


def per_call(repeats: int):
    tree = experiment().plant
    m = tree.compiled()
    model = pin.buildModelFromUrdf(ur5_path())
    data = model.createData()
    rng = np.random.default_rng(0)
    q, qd, v, vd, tau = (rng.uniform(-1, 1, 6) for _ in range(5))
    N = 2000
    rows = []
    compiled = {
        "forward dynamics": lambda: _loop_accel(m, q.copy(), qd, tau, N),
        "forward dynamics (ABA)": lambda: _loop_aba(m, q.copy(), qd, tau, N),
        "inverse dynamics (RNEA)": lambda: _loop_rnea(m, q.copy(), qd, v, vd, N),
        "mass matrix (CRBA)": lambda: _loop_crba(m, q.copy(), N),
        "regressor (n x 70)": lambda: _loop_regressor(m, q.copy(), qd, v, vd, N),
    }
    numpy_face = {
        "forward dynamics": lambda: tree.accel(q, qd, tau),
        "inverse dynamics (RNEA)": lambda: tree.inverse_dynamics(q, qd, v, vd),
        "mass matrix (CRBA)": lambda: tree.inertia(q),
        "regressor (n x 70)": lambda: tree.regressor(q, qd, v, vd),
    }
    pinocchio = {
        "forward dynamics": ("pin.aba", lambda: pin.aba(model, data, q, qd, tau)),
        "forward dynamics (ABA)": ("pin.aba", lambda: pin.aba(model, data, q, qd, tau)),
        "inverse dynamics (RNEA)": ("pin.rnea", lambda: pin.rnea(model, data, q, qd, vd)),
        "mass matrix (CRBA)": ("pin.crba", lambda: pin.crba(model, data, q)),
        "regressor (n x 70)": ("pin.computeJointTorqueRegressor (n x 60, v = qd)",
                               lambda: pin.computeJointTorqueRegressor(model, data, q, qd, vd)),
    }
    for key in compiled:
        t_c = timed(compiled[key], repeats, cpu=True)[1] / N
        face = numpy_face.get(key)  # the NumPy methods use CRBA + Cholesky only
        t_np = math.nan if face is None else timed(lambda: [face() for _ in range(200)], repeats, cpu=True)[1] / 200
        name, fn = pinocchio[key]
        t_p = timed(lambda: [fn() for _ in range(200)], repeats, cpu=True)[1] / 200
        rows.append((key, t_c, t_np, name, t_p))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--python-horizon", type=float, default=0.1, help="horizon of (b) [s] (scaled to 1 s)")
    args = ap.parse_args()
    reps = 3 if args.quick else 9
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; pin {pin.__version__}")

    ex = experiment()
    res = simulate(ex)  # warm-up (compile or load from the cache)
    assert res.status == "ok", res.message
    med, best = timed(lambda: simulate(ex), reps)
    cmed, cbest = timed(lambda: simulate(ex), reps, cpu=True)
    print(f"(a) tvsmc.simulate, UR5 1 s at 12.2 kHz (12,209 periods), RK4, GSMC + payload regressor: "
          f"wall median {med * 1e3:.1f} ms (min {best * 1e3:.1f}), CPU median {cmed * 1e3:.1f} ms "
          f"(min {cbest * 1e3:.1f})  (target <= {TARGET_MS:.0f} ms)")

    Tp = args.python_horizon
    t0, c0 = time.perf_counter(), time.thread_time()
    qp = python_loop(Tp)
    tp, cp = time.perf_counter() - t0, time.thread_time() - c0
    scaled, cscaled = tp / Tp, cp / Tp
    n_chk = qp.shape[0]
    dev = float(np.abs(res.q[:n_chk] - qp).max())
    print(f"(b) Python loop stepping Pinocchio: wall {tp:.2f} s (CPU {cp:.2f} s) for {Tp:g} s ({n_chk} periods), "
          f"scaled to 1 s: wall {scaled:.2f} s, CPU {cscaled:.2f} s; max |q - q_tvsmc| over that horizon {dev:.2e} rad")
    print(f"    ratio (b) / (a): {scaled / med:.1f}x wall, {cscaled / cmed:.1f}x CPU (medians)  "
          f"(target >= {TARGET_RATIO:.0f}x)")

    print("(c) per call, UR5 (n = 6), best CPU time: ours compiled (in a compiled loop) | ours from Python (NumPy "
          "method) | Pinocchio from Python")
    for key, t_c, t_np, name, t_p in per_call(reps):
        print(f"    {key:26s} {t_c * 1e6:7.3f} us | {t_np * 1e6:7.2f} us | {name} {t_p * 1e6:7.2f} us")


if __name__ == "__main__":
    main()
