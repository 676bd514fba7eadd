"""Closed-loop performance benchmark of tvsmc.

Measures, after warm-up, medians over repeated runs:

(a) one 1 s run of the paper's step experiment (about 12,209 control periods, RK4 with one
    sub-step, default Hardware): ``simulate(ex)`` and the compiled kernel
    ``run_closed_loop`` alone, plus the Python overhead around the kernel;
(b) batch throughput of ``simulate_batch(..., keep="metrics")`` over a payload x tf x tn grid,
    workers = 2 and workers = 1 (control periods per second), and the same members run as bare
    kernels on threads, to separate Python overhead from the compiled loop;
(c) one controller step ``ctl.step(t, q, qd, ref, state)`` called from Python;
(d) a straightforward per-step NumPy implementation of the same closed loop (encoder,
    tachometer, sliding law (2), (3), (6) with the ``TwoLinkArm`` methods, RK4, DAC and limits,
    friction), run over a short horizon, scaled to 1 s, and checked against the compiled loop;
(e) cold start (fresh process, empty ``NUMBA_CACHE_DIR``: import + compile + first simulate)
    and warm start (fresh process reusing that cache).

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_closed_loop.py            # full, about 1-2 min
    PYTHONPATH=src python benchmarks/bench_closed_loop.py --quick    # fewer repeats, about 40 s

Timings are wall-clock (``time.perf_counter``) on whatever else the machine is doing; the
load average is printed in the header so a noisy run can be recognised.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

import tvsmc
from tvsmc import (Experiment, SimulationConfig, SlidingModeController, StepReference, TimeVaryingForcing,
                   TwoLinkArm, simulate, simulate_batch)
from tvsmc.sim.kernel import run_closed_loop
from tvsmc.sim.result import result_metrics
from tvsmc.sim.simulate import _prepare

SRC = Path(tvsmc.__file__).resolve().parents[1]   # the directory holding the tvsmc package

# ----------------------------------------------------------------------------- targets
TARGET_SIM_MS = 9.6           # (a) one 1 s run: no slower than before the component seam (issue 11)
GOAL_SIM_MS = 5.0             # (a) the goal of issue 11
TARGET_COLD_S = 5.0           # (e) first simulate in a fresh process (compile)
TARGET_WARM_S = 0.1           # (e) first simulate in a new process with the cache
TARGET_BATCH_RATE = 5.0e6     # (b) control periods / s with 2 workers (issue 19; 2 M/s in issue 11)
TARGET_STEP_US = 2.0           # (c) one controller step from Python (issue 19; 5 us in issue 11)
TARGET_SPEEDUP = 100.0        # (d) compiled vs per-step NumPy
PAPER_BUDGET_US = 81.92       # the paper's control period


def paper_experiment(payload: float = 0.2, tf: float = 0.8, tn: float = 0.4, T: float = 1.0,
                     model_payload: float = 0.2) -> Experiment:
    """The paper's step experiment: true payload ``payload``, controller model ``model_payload``."""
    ctl = SlidingModeController.paper(TwoLinkArm(payload=model_payload), "time_varying", tf=tf, tn=tn)
    cfg = SimulationConfig() if T == 1.0 else SimulationConfig(T=T)
    return Experiment(TwoLinkArm(payload=payload), ctl, StepReference([-math.pi / 2 + 1, 1.0]), config=cfg)


def median_time(fn, repeats: int, warmup: int = 2) -> tuple[float, list[float]]:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts


# ----------------------------------------------------------------------------- (a)
def kernel_args(ex: Experiment):
    """Everything ``run_closed_loop`` takes, prepared once (record arrays preallocated)."""
    cfg = ex.config
    n = ex.plant.n
    q_d, qd_d, qdd_d, ext = _prepare(ex)
    R = q_d.shape[0]
    rec = (np.empty(R), np.empty((R, n)), np.empty((R, n)), np.empty((R, n)), np.empty((R, n)),
           np.empty((R, n)), np.empty((R, n)), np.empty((R, 3, n)))
    sensor, actuator, delay, disturbance = ex.hardware.compiled(n)
    return (cfg.Ts, cfg.substeps, cfg.q0, cfg.qd0, q_d, qd_d, qdd_d, ext, ex.plant.compiled(), ex.controller.compiled(),
            sensor, delay, actuator, disturbance, cfg.integrator.compiled(), cfg.state_bound, 1) + rec


def bench_single(ex: Experiment, repeats: int) -> dict:
    """Times simulate(ex), the bare kernel on reused arrays, and the kernel on fresh arrays.

    The three are interleaved in one loop so that background load hits them alike.
    """
    res = simulate(ex)
    assert res.ok, res.status
    args = kernel_args(ex)
    fns = dict(sim=lambda: simulate(ex),
               kernel=lambda: run_closed_loop(*args),
               fresh=lambda: run_closed_loop(*kernel_args(ex)))   # _prepare + new record arrays + kernel
    for fn in fns.values():
        fn(), fn()
    ts = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            ts[k].append(time.perf_counter() - t0)
    out = {k: statistics.median(v) for k, v in ts.items()}
    out.update({k + "_min": min(v) for k, v in ts.items()})
    # paired differences (same loop iteration) are steadier than differences of medians
    out["d_sim_kernel"] = statistics.median(a - b for a, b in zip(ts["sim"], ts["kernel"]))
    out["d_fresh_kernel"] = statistics.median(a - b for a, b in zip(ts["fresh"], ts["kernel"]))
    out["prepare"] = median_time(lambda: _prepare(ex), repeats)[0]
    out["N"] = res.t.size
    return out


# ----------------------------------------------------------------------------- (b)
def batch_grid() -> list[Experiment]:
    """4 true payloads x 4 terminal times x 4 switching fractions = 64 members (model payload 0.2)."""
    exps = []
    for mp in (0.10, 0.15, 0.25, 0.30):
        for tf in (0.4, 0.6, 0.8, 1.0):
            for frac in (0.2, 0.4, 0.6, 0.8):
                ex = paper_experiment(payload=mp, tf=tf, tn=frac * tf)
                exps.append(Experiment(ex.plant, ex.controller, ex.reference, label=f"mp={mp} tf={tf} tn={frac * tf:.2f}"))
    return exps


def bench_batch(exps: list[Experiment], repeats: int) -> dict:
    periods = sum(ex.config.n_periods for ex in exps)
    out = dict(members=len(exps), periods=periods)
    for w in (2, 1):
        res = simulate_batch(exps, workers=w, keep="metrics")   # warm-up (and sanity)
        bad = [r.status for r in res if not r.ok]
        assert not bad, bad[:3]
        walls, cpus = [], []
        for _ in range(repeats):
            c0, t0 = time.process_time(), time.perf_counter()
            simulate_batch(exps, workers=w, keep="metrics")
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        med = statistics.median(walls)
        out[f"w{w}"] = periods / med
        out[f"w{w}_best"] = periods / min(walls)
        out[f"w{w}_cpu"] = statistics.median(c / wl for c, wl in zip(cpus, walls))   # busy cores
    # the same members as bare kernels on threads (no _prepare / record slicing / metrics)
    allargs = [kernel_args(ex) for ex in exps]
    for w in (2, 1):
        def run(w=w):
            with ThreadPoolExecutor(max_workers=w) as pool:
                list(pool.map(lambda a: run_closed_loop(*a), allargs))
        med, _ = median_time(run, repeats, warmup=1)
        out[f"k{w}"] = periods / med

        def run_fresh(w=w):   # the same, but each member prepares and allocates its own arrays
            with ThreadPoolExecutor(max_workers=w) as pool:
                list(pool.map(lambda ex: run_closed_loop(*kernel_args(ex)), exps))
        med, _ = median_time(run_fresh, repeats, warmup=1)
        out[f"f{w}"] = periods / med
    # metrics of one member (runs under the GIL in simulate_batch)
    a = allargs[0]
    t, q, u, diag = a[17], a[18], a[23], a[24]
    e = q - a[4]
    out["metrics_ms"] = median_time(lambda: result_metrics(t, e, u, diag[:, 1], 1.0), repeats * 3)[0] * 1e3
    # the same metrics compiled (what simulate_batch runs now, without the GIL)
    from tvsmc.metrics import RUN_METRIC_ROWS, run_metrics
    buf = np.empty((len(RUN_METRIC_ROWS), q.shape[1]))
    out["metrics_compiled_ms"] = median_time(lambda: run_metrics(t, q, a[4], u, diag, 1, 1.0, 0.05, buf),
                                             repeats * 3)[0] * 1e3
    return out


# ----------------------------------------------------------------------------- (c)
def bench_step(n_calls: int) -> dict:
    ctl = SlidingModeController.paper(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4)
    q = np.array([-math.pi / 2, 0.0])
    qd = np.zeros(2)
    ref = (np.array([-math.pi / 2 + 1, 1.0]), np.zeros(2), np.zeros(2))
    state = ctl.init(0.0, q, qd, ref)
    batch = 500
    n_batches = max(1, n_calls // batch)
    step = ctl.step
    Ts = SimulationConfig().Ts
    for k in range(2000):     # warm-up
        u, state, diag = step(k * Ts, q, qd, ref, state)
    per_call = []
    k = 0
    for _ in range(n_batches):
        t0 = time.perf_counter()
        for _ in range(batch):
            u, state, diag = step(k * Ts, q, qd, ref, state)
            k += 1
        per_call.append((time.perf_counter() - t0) / batch)
    return dict(calls=n_batches * batch, median=statistics.median(per_call), p95=float(np.percentile(per_call, 95)))


# ----------------------------------------------------------------------------- (d)
class _Tach:
    """The tachometer of tvsmc.hardware (pulse timing), in plain Python, one joint."""

    def __init__(self, q_zero, delta, clock, timeout):
        self.q_zero, self.delta, self.clock, self.timeout = q_zero, delta, clock, timeout
        self.t_last, self.interval, self.direction, self.edges = 0.0, 0.0, 0.0, 1.0   # start = an edge

    def count(self, q):
        return math.floor((q - self.q_zero) / self.delta + 0.5)

    def edges_between(self, qa, qb, ta, tb):
        ca, cb = self.count(qa), self.count(qb)
        if ca == cb:
            return
        direction = 1.0 if cb > ca else -1.0
        for j in range(int(abs(cb - ca))):
            q_edge = self.q_zero + (ca + direction * j + 0.5 * direction) * self.delta
            te = ta + (q_edge - qa) / (qb - qa) * (tb - ta)
            if self.clock > 0.0:
                te = math.floor(te / self.clock) * self.clock
            if self.edges > 0.0:
                self.interval = te - self.t_last
            self.t_last, self.direction = te, direction
            self.edges += 1.0

    def velocity(self, t):
        if self.edges < 2.0:
            return 0.0
        since = t - self.t_last
        if since > self.timeout:
            return 0.0
        interval = max(self.interval, since)
        return 0.0 if interval <= 0.0 else self.direction * self.delta / interval


def numpy_closed_loop(ex: Experiment) -> np.ndarray:
    """The closed loop, one period at a time, with NumPy and the TwoLinkArm methods.

    Same equations and order of operations as tvsmc.sim.kernel.run_closed_loop (tachometer
    mode, DAC and limits on, RK4 with one sub-step, torque held over the period). Returns q at
    the start of every period, shape (N, 2).

    Agreement with the compiled loop is to round-off, not bit for bit: ``TwoLinkArm.accel``
    solves M qdd = rhs with ``np.linalg.solve`` on M built from the physical fields (the kernel
    uses Cramer's rule on M built from p), ``TwoLinkArm.regressor`` groups the m_r2 column as
    c2 (2 vd1 + vd2) (the kernel: 2 c2 vd1 + c2 vd2), and ``H @ p_hat`` / ``|H| @ P`` may sum in
    another order than the kernel's loop. These differences are ~1e-16 relative; they would
    only grow if one of them moved an angle across an encoder edge (a count flip), which the
    check reports as "encoder-count mismatches".
    """
    cfg, hw, ctl = ex.config, ex.hardware, ex.controller
    plant, model = ex.plant, ctl.model
    sen, act, dis = hw.sensor, hw.actuator, hw.disturbance   # the registry's hardware components
    assert cfg.substeps == 1 and sen.velocity == "tachometer" and act.torque_limit is not None
    Ts, N = cfg.Ts, cfg.n_periods
    t_grid = np.arange(N) * Ts
    q_d, qd_d, qdd_d = ex.reference.sample(t_grid)
    delta = 2.0 * math.pi / sen.counts_per_rev
    clock = 1.0 / sen.tach_clock_hz
    lim = act.torque_limit
    lsb = lim / 2.0 ** (act.dac_bits - 1)
    top = 2.0 ** (act.dac_bits - 1)
    Fc, Fv, vs = dis.coulomb, dis.viscous, dis.friction_velocity
    c, K, D, phi, P, p_hat = ctl.c, ctl.K, ctl.D, ctl.phi, ctl.P, model.parameters
    q0 = cfg.q0.copy()
    q, qd = cfg.q0.copy(), cfg.qd0.copy()
    tachs = [_Tach(q0[i], delta, clock, sen.tach_timeout) for i in range(2)]

    def qdd(qs, vs_, u):   # true plant with friction (part of the disturbance d)
        return plant.accel(qs, vs_, u - (Fc * np.tanh(vs_ / vs) + Fv * vs_))

    out = np.empty((N, 2))
    for k in range(N):
        t = k * Ts
        out[k] = q
        # 1. measure: encoder (zeroed at the start) and tachometer
        qm = q0 + np.floor((q - q0) / delta + 0.5) * delta
        qdm = np.array([tachs[0].velocity(t), tachs[1].velocity(t)])
        e, ed = qm - q_d[k], qdm - qd_d[k]
        if k == 0:   # forcing function from the initial error; integral state
            fn = TimeVaryingForcing(c=c, e0=e, de0=ed, tf=ctl.tf, tn=ctl.tn)
            t_prev, s_prev, int_s = 0.0, np.zeros(2), np.zeros(2)
        # 2. sliding law (2), (3), (6)
        f, fd = fn.value(t), fn.rate(t)
        int_s = int_s + (t - t_prev) * s_prev                 # forward rule
        s = ed + c * e - f                                    # (2)
        sigma = s + c * int_s                                 # (3)
        v = qd_d[k] - c * e + f - c * int_s
        vd = qdd_d[k] - c * ed + fd - c * s
        H = model.regressor(qm, qdm, v, vd)
        gamma = D + np.abs(H) @ P
        u_cmd = H @ p_hat - K * sigma - gamma * np.clip(sigma / phi, -1.0, 1.0)   # (6)
        t_prev, s_prev = t, s
        # 3. torque limits and DAC
        u = np.clip(np.floor(np.clip(u_cmd, -lim, lim) / lsb + 0.5), -top, top - 1.0) * lsb
        # 4. RK4 over one period, torque held
        h = Ts
        k1 = qdd(q, qd, u)
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * k1
        k2 = qdd(q2, v2, u)
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * k2
        k3 = qdd(q3, v3, u)
        q4, v4 = q + h * v3, qd + h * k3
        k4 = qdd(q4, v4, u)
        q_new = q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
        qd = qd + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        for i in range(2):
            tachs[i].edges_between(q[i], q_new[i], t, t + h)
        q = q_new
    return out


def bench_numpy(T: float, repeats: int, sim_full: float, N_full: int) -> dict:
    ex = paper_experiment(T=T)
    numpy_closed_loop(paper_experiment(T=0.002))      # warm-up (imports, ufunc caches)
    med, _ = median_time(lambda: numpy_closed_loop(ex), repeats, warmup=0)
    q_np = numpy_closed_loop(ex)
    res = simulate(ex)
    N = ex.config.n_periods
    dq = np.abs(res.q - q_np)
    enc_mismatch = int(np.sum(np.floor((res.q - ex.config.q0) / (2 * math.pi / 8192) + 0.5)
                              != np.floor((q_np - ex.config.q0) / (2 * math.pi / 8192) + 0.5)))
    scaled = med * N_full / N
    return dict(T=T, N=N, time=med, per_period=med / N, scaled=scaled, speedup=scaled / sim_full,
                max_dq=float(dq.max()), rms_q=float(np.sqrt(np.mean(res.q ** 2))), enc_mismatch=enc_mismatch)


# ----------------------------------------------------------------------------- (e)
_CHILD = r"""
import json, math, time
t0 = time.perf_counter()
import tvsmc
from tvsmc import Experiment, SlidingModeController, StepReference, TwoLinkArm, simulate
t1 = time.perf_counter()
ex = Experiment(TwoLinkArm(payload=0.2), SlidingModeController.paper(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4),
                StepReference([-math.pi / 2 + 1, 1.0]))
t2 = time.perf_counter()
r = simulate(ex)
t3 = time.perf_counter()
r = simulate(ex)
t4 = time.perf_counter()
print(json.dumps(dict(imp=t1 - t0, build=t2 - t1, first=t3 - t2, second=t4 - t3, status=r.status)))
"""


def _child(cache_dir: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, PYTHONPATH=os.pathsep.join(
        [str(SRC)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"child failed:\n{p.stderr}")
    d = json.loads(p.stdout.strip().splitlines()[-1])
    d["wall"] = wall
    return d


def bench_start() -> dict:
    with tempfile.TemporaryDirectory(prefix="tvsmc-numba-cache-") as cache:
        cold = _child(cache)
        n_files = sum(len(f) for _, _, f in os.walk(cache))
        warm = _child(cache)
    return dict(cold=cold, warm=warm, cache_files=n_files)


# ----------------------------------------------------------------------------- report
def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter NumPy horizon (about 40 s)")
    ap.add_argument("--no-start", action="store_true", help="skip the cold/warm start subprocesses (e)")
    args = ap.parse_args(argv)
    quick = args.quick
    rep_a = 10 if quick else 40
    rep_b = 2 if quick else 5
    n_calls = 100_000 if quick else 200_000
    T_np = 0.05 if quick else 0.1
    rep_np = 1 if quick else 3

    import numba
    t_start = time.perf_counter()
    print(f"tvsmc closed-loop benchmark  ({'quick' if quick else 'full'})")
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, numba {numba.__version__}, "
          f"cpus {os.cpu_count()}, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")

    ex = paper_experiment()
    print("(a) single run ...", flush=True)
    a = bench_single(ex, rep_a)
    print("(b) batch ...", flush=True)
    exps = batch_grid()
    b = bench_batch(exps, rep_b)
    print("(c) controller step ...", flush=True)
    c = bench_step(n_calls)
    print("(d) NumPy baseline ...", flush=True)
    d = bench_numpy(T_np, rep_np, a["sim"], a["N"])
    e = None
    if not args.no_start:
        print("(e) cold / warm start (subprocesses) ...", flush=True)
        e = bench_start()

    N = a["N"]
    rows = []   # (label, value, target, verdict)
    rows.append(("(a) simulate(ex), 1 s, %d periods" % N, f"{a['sim'] * 1e3:8.2f} ms",
                 f"<= {TARGET_SIM_MS:g} ms, goal {GOAL_SIM_MS:g} (best {a['sim_min'] * 1e3:.2f})",
                 verdict(a["sim"] * 1e3 <= TARGET_SIM_MS)))
    rows.append(("(a) run_closed_loop alone (arrays reused)", f"{a['kernel'] * 1e3:8.2f} ms",
                 f"<= {TARGET_SIM_MS:g} ms (best {a['kernel_min'] * 1e3:.2f})", verdict(a["kernel"] * 1e3 <= TARGET_SIM_MS)))
    rows.append(("    per control period (kernel)", f"{a['kernel'] / N * 1e9:8.1f} ns",
                 f"{a['kernel'] / N * 1e6 / PAPER_BUDGET_US * 100:.2f} % of real time", ""))
    rows.append(("    Python overhead: simulate - kernel", f"{a['d_sim_kernel'] * 1e3:8.3f} ms",
                 f"{a['d_sim_kernel'] / a['sim'] * 100:.1f} % of simulate (paired median)", ""))
    rows.append(("      _prepare (reference sampling, checks)", f"{a['prepare'] * 1e3:8.3f} ms", "", ""))
    rows.append(("      new record arrays (alloc, first touch)", f"{(a['d_fresh_kernel'] - a['prepare']) * 1e3:8.3f} ms",
                 "fresh-array kernel - reused - _prepare (allocator dependent)", ""))
    rows.append(("(b) batch %d members, workers=2" % b["members"], f"{b['w2'] / 1e6:8.2f} M/s",
                 f">= {TARGET_BATCH_RATE / 1e6:g} M/s (best {b['w2_best'] / 1e6:.2f})", verdict(b["w2"] >= TARGET_BATCH_RATE)))
    rows.append(("(b) batch, workers=1", f"{b['w1'] / 1e6:8.2f} M/s",
                 f"best {b['w1_best'] / 1e6:.2f}; ratio w2/w1 = {b['w2'] / b['w1']:.2f}", ""))
    rows.append(("    busy cores during batch (CPU/wall)", f"{b['w2_cpu']:8.2f}", f"workers=1: {b['w1_cpu']:.2f}", ""))
    rows.append(("    bare kernels, 2 threads, arrays reused", f"{b['k2'] / 1e6:8.2f} M/s", f"ratio 2/1 = {b['k2'] / b['k1']:.2f}", ""))
    rows.append(("    bare kernels, 1 thread, arrays reused", f"{b['k1'] / 1e6:8.2f} M/s",
                 f"batch w1 / this = {b['w1'] / b['k1'] * 100:.0f} %", ""))
    rows.append(("    bare kernels, 2 threads, fresh arrays", f"{b['f2'] / 1e6:8.2f} M/s", f"ratio 2/1 = {b['f2'] / b['f1']:.2f}", ""))
    rows.append(("    bare kernels, 1 thread, fresh arrays", f"{b['f1'] / 1e6:8.2f} M/s", "", ""))
    rows.append(("    batch w2 / bare kernels k2 (overhead left)", f"{b['w2'] / b['k2'] * 100:8.0f} %",
                 "100 % = the batch costs what its kernels cost", ""))
    rows.append(("    result_metrics (NumPy) per member", f"{b['metrics_ms']:8.3f} ms",
                 f"{b['metrics_ms'] / (a['kernel'] * 1e3) * 100:.0f} % of one kernel run (no longer in the batch)", ""))
    rows.append(("    run_metrics (compiled, GIL free) per member", f"{b['metrics_compiled_ms']:8.3f} ms",
                 f"{b['metrics_compiled_ms'] / (a['kernel'] * 1e3) * 100:.0f} % of one kernel run", ""))
    rows.append(("(c) ctl.step from Python, %d calls" % c["calls"], f"{c['median'] * 1e6:8.2f} us",
                 f"<= {TARGET_STEP_US:g} us", verdict(c["median"] * 1e6 <= TARGET_STEP_US)))
    rows.append(("    95th percentile of batch means", f"{c['p95'] * 1e6:8.2f} us",
                 f"{c['median'] * 1e6 / PAPER_BUDGET_US * 100:.1f} % of {PAPER_BUDGET_US} us period", ""))
    rows.append(("(d) NumPy per-step loop, %g s (%d periods)" % (d["T"], d["N"]), f"{d['time']:8.3f} s",
                 f"{d['per_period'] * 1e6:.1f} us / period", ""))
    rows.append(("    scaled to %d periods" % N, f"{d['scaled']:8.2f} s", "", ""))
    rows.append(("(d) speed-up of simulate() over NumPy", f"{d['speedup']:8.0f} x", f">= {TARGET_SPEEDUP:g} x",
                 verdict(d["speedup"] >= TARGET_SPEEDUP)))
    rows.append(("    max |q_numpy - q_compiled| over %g s" % d["T"], f"{d['max_dq']:8.1e} rad",
                 f"encoder-count mismatches: {d['enc_mismatch']}", verdict(d["max_dq"] < 1e-9)))
    if e is not None:
        co, wa = e["cold"], e["warm"]
        rows.append(("(e) cold: import (incl. ufunc compile)", f"{co['imp']:8.2f} s", "", ""))
        rows.append(("(e) cold: first simulate (JIT compile)", f"{co['first']:8.2f} s", f"<= {TARGET_COLD_S:g} s",
                     verdict(co["first"] <= TARGET_COLD_S)))
        rows.append(("(e) cold: process wall, start to exit", f"{co['wall']:8.2f} s",
                     f"{e['cache_files']} cache files written", ""))
        rows.append(("(e) warm: import (cache load)", f"{wa['imp']:8.2f} s", "", ""))
        rows.append(("(e) warm: first simulate (cache load)", f"{wa['first']:8.3f} s",
                     f"<= {TARGET_WARM_S:g} s; second call {wa['second'] * 1e3:.1f} ms", verdict(wa["first"] <= TARGET_WARM_S)))
        rows.append(("(e) warm: process wall, start to exit", f"{wa['wall']:8.2f} s",
                     f"cold / warm = {co['wall'] / wa['wall']:.1f}", ""))

    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    w2 = max(len(r[2]) for r in rows)
    line = "-" * (w0 + w1 + w2 + 12)
    print()
    print(line)
    print(f"{'measure':<{w0}}  {'value':>{w1}}  {'target / note':<{w2}}  verdict")
    print(line)
    for r in rows:
        print(f"{r[0]:<{w0}}  {r[1]:>{w1}}  {r[2]:<{w2}}  {r[3]}")
    print(line)
    n_miss = sum(r[3] == "MISS" for r in rows)
    print(f"{sum(r[3] == 'PASS' for r in rows)} PASS, {n_miss} MISS; benchmark took {time.perf_counter() - t_start:.0f} s; "
          f"load average now {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if os.getloadavg()[0] > 0.5 * (os.cpu_count() or 1):
        print("note: the machine was busy with other work; timings (mostly (b)) are pessimistic, rerun when idle")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
