"""tvsmc's closed loop against MuJoCo's own RK4 rollout of the same URDF's physics (issue 19 items 4, 5).

For the UR5 of example-robot-data and the paper's two-link arm (``tvsmc.plants.urdf.TWO_LINK_URDF``):

* **MuJoCo**: the URDF with its meshes removed (``<visual>`` and ``<collision>`` dropped, no
  contacts), ``opt.integrator = RK4``, ``opt.timestep`` = the paper's control period
  (0.08192 ms), no joint damping or armature; ``mujoco.rollout.rollout`` (C, one thread) over
  12,209 steps from rest with zero applied torque: the physics alone, no control;
* **tvsmc**: the whole 1 s closed loop at the same period, RK4 with one sub-step:
  UR5 as ``benchmarks/bench_tree.py`` (a) (TVSMC GSMC with the payload regressor, ideal hardware);
  two-link as ``bench_closed_loop.py`` (a) (the paper's step experiment, paper hardware).

Both run in this process, interleaved, timed in process CPU seconds (``time.process_time``: on a
shared machine the time spent waiting for a core is left out). Targets: UR5 <= 35 ms and MuJoCo /
tvsmc >= 3; two-link <= 5 ms and >= 15.

Two floors, timed in the same rounds, bound what any closed loop of this design can reach: the
plant alone (tvsmc's own RK4 of the arm, ``plant_accel`` four times per period, the torque held
at g(q0): no law, sensor, record or Python), and the plant plus one ``plant_inverse_dynamics``
per period, the least a model-based law computes (M v' + C v + g; GSMC's is that plus its
regressor columns). MuJoCo over a floor is the largest ratio a loop of that much work could show.

A third engine with ``--pinocchio-cpp``: Pinocchio's own forward dynamics (``pinocchio::aba``,
C++, its joints specialised to their axes) in the same RK4 rollout as the plant floor, no Python
in the loop (``benchmarks/pinocchio_rk4.cpp``, built with g++ -O3 -march=native against the
headers of the ``pin`` and ``cmeel-eigen`` wheels, timed inside its process, a round of it
between each round of the others). For the UR5 only; its final q must agree with tvsmc's RK4 of
the same unforced motion.

Run from the repository root (needs the ``bench`` and ``urdf`` extras)::

    PYTHONPATH=src python benchmarks/bench_mujoco.py [--repeats 7] [--pinocchio-cpp]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from tvsmc import (Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm,
                   simulate)
from tvsmc._jit import jit
from tvsmc.plants.base import plant_accel, plant_inverse_dynamics, plant_make_data
from tvsmc.plants.urdf import TWO_LINK_URDF, from_urdf

TS = 0.08192e-3
N = int(math.ceil(1.0 / TS - 1e-9)) + 1   # 12,209 periods, as SimulationConfig(T=1)
TARGETS = {"ur5": (35.0, 3.0), "two-link": (5.0, 15.0)}


def ur5_path() -> str:
    dist = importlib.metadata.distribution("example-robot-data")
    return str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))


def mujoco_model(urdf: str) -> mujoco.MjModel:
    """The URDF's kinematics and inertias in MuJoCo, without meshes or contacts, RK4 at TS."""
    root = ET.parse(urdf).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false")
    m = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = TS
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    m.dof_damping[:] = 0.0
    m.dof_armature[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    return m


def mujoco_rollout(m: mujoco.MjModel, q0: np.ndarray):
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    state = np.empty((1, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return lambda: rollout.rollout(m, d, state, nstep=N)


def agreement(m: mujoco.MjModel, urdf: str, q0: np.ndarray, steps: int = 1220) -> float:
    """max |q_MuJoCo - q_tvsmc| [rad] of the unforced motion from rest at q0 over ``steps`` RK4 steps.

    tvsmc's side: the URDF through ``from_urdf`` (no payload), ``tvsmc.sim.integrators.integrate``
    with RK4 and no friction. Same ODE, same method, same step: round-off apart, the same numbers
    (this checks that both sides simulate the same physics).
    """
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    state = np.empty((1, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    traj = rollout.rollout(m, d, state, nstep=steps)[0][0]
    q_mj = traj[-1, 1:1 + m.nq]
    return float(np.max(np.abs(q_mj - unforced_q(urdf, q0, steps))))


def ur5_experiment() -> Experiment:
    q0 = np.array([0.0, -1.2, 1.4, -1.6, -1.57, 0.0])
    plant = from_urdf(ur5_path(), payload_frame="tool0", payload=3.0, payload_com=(0.0, 0.0, 0.05))
    ctl = SlidingModeController(plant.with_payload(2.0), "time_varying", P={"payload.m": 1.5}, c=10.0, tf=0.4,
                                tn=0.2, K=20.0, D=1.0, phi=0.05)
    return Experiment(plant, ctl, StepReference(q0 + 0.3), hardware=Hardware.ideal(6),
                      config=SimulationConfig(T=1.0, q0=q0, qd0=np.zeros(6)))


def two_link_experiment() -> Experiment:
    ctl = SlidingModeController.paper(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4)
    return Experiment(TwoLinkArm(payload=0.2), ctl, StepReference([-math.pi / 2 + 1, 1.0]))


@jit
def _plant_floor(model, q0, qd0, tau, Ts, N, law):
    """The plant's RK4 over N periods, torque held (as the loop's RK4 stage); ``law``: one inverse dynamics a period."""
    n = q0.size
    data = plant_make_data(model)
    q, qd = q0.copy(), qd0.copy()
    qs, v2, v3, v4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    vd, est = np.zeros(n), np.empty(n)
    for _ in range(N):
        if law:
            plant_inverse_dynamics(model, data, q, qd, qd, vd, est)
        plant_accel(model, data, q, qd, tau, k1)
        for j in range(n):
            qs[j] = q[j] + 0.5 * Ts * qd[j]
            v2[j] = qd[j] + 0.5 * Ts * k1[j]
        plant_accel(model, data, qs, v2, tau, k2)
        for j in range(n):
            qs[j] = q[j] + 0.5 * Ts * v2[j]
            v3[j] = qd[j] + 0.5 * Ts * k2[j]
        plant_accel(model, data, qs, v3, tau, k3)
        for j in range(n):
            qs[j] = q[j] + Ts * v3[j]
            v4[j] = qd[j] + Ts * k3[j]
        plant_accel(model, data, qs, v4, tau, k4)
        for j in range(n):
            q[j] += Ts / 6.0 * (qd[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j])
            qd[j] += Ts / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return q, qd, est


def floors(ex: Experiment) -> dict:
    """The two floors as functions of no arguments (compiled on the first call)."""
    model, cfg = ex.plant.compiled(), ex.config
    tau = np.ascontiguousarray(ex.plant.gravload(cfg.q0), dtype=float)
    return {"plant": lambda: _plant_floor(model, cfg.q0, cfg.qd0, tau, TS, N, False),
            "plant+ID": lambda: _plant_floor(model, cfg.q0, cfg.qd0, tau, TS, N, True)}


def pinocchio_cpp(urdf: str, q0: np.ndarray, build_dir: str):
    """Build ``pinocchio_rk4.cpp``; a function of no arguments that runs one rollout in it and
    returns (its process CPU seconds, the final q). None, saying why, where it cannot be built."""
    try:
        pin = importlib.metadata.distribution("pin").locate_file("cmeel.prefix")
        eigen = importlib.metadata.distribution("cmeel-eigen").locate_file("cmeel.prefix/include/eigen3")
    except importlib.metadata.PackageNotFoundError as e:
        print(f"--pinocchio-cpp: {e.name} is not installed (pip install pin cmeel-eigen)")
        return None
    if shutil.which("g++") is None:
        print("--pinocchio-cpp: no g++")
        return None
    import pinocchio

    exe, model = os.path.join(build_dir, "pinocchio_rk4"), os.path.join(build_dir, "model.txt")
    pinocchio.buildModelFromUrdf(urdf).saveToText(model)   # the wheels carry no urdfdom headers for C++
    # Pinocchio's own compile definitions (its CMake targets'), every template from the headers
    defs = ["-DNDEBUG", "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
    cmd = ["g++", "-O3", "-march=native", "-std=c++17", *defs, f"-I{pin}/include", f"-I{eigen}",
           str(Path(__file__).with_name("pinocchio_rk4.cpp")), "-o", exe, f"-L{pin}/lib", f"-Wl,-rpath,{pin}/lib",
           "-lboost_serialization"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        print("--pinocchio-cpp: the build failed:\n" + proc.stderr[-2000:])
        return None
    print(f"--pinocchio-cpp: built in {time.perf_counter() - t0:.0f} s")
    args = [exe, model, str(N), repr(TS), "1", *map(repr, map(float, q0))]

    def run():
        out = subprocess.run(args, capture_output=True, text=True, check=True).stdout.split("\n")
        return float(out[0]), np.array(out[1].split(), dtype=float)

    return run


def cpu_times(fns: dict, repeats: int, self_timed: dict | None = None) -> dict:
    """Process CPU seconds of each function, round by round; ``self_timed``: functions that time
    themselves (another process) and return (seconds, ...)."""
    self_timed = self_timed or {}
    for fn in (*fns.values(), *self_timed.values()):
        fn(), fn()
    ts = {k: [] for k in (*fns, *self_timed)}
    for _ in range(repeats):
        for k, fn in fns.items():
            c0 = time.process_time()
            fn()
            ts[k].append(time.process_time() - c0)
        for k, fn in self_timed.items():
            ts[k].append(fn()[0])
    return ts


def unforced_q(urdf: str, q0: np.ndarray, steps: int) -> np.ndarray:
    """tvsmc's RK4 of the unforced motion from rest at q0 (no payload, no friction): q after ``steps``."""
    from tvsmc.sim.integrators import RK4, integrate

    plant = from_urdf(urdf, payload_frame="tool0" if "ur5" in urdf else "tip", payload=0.0)
    no_friction = Hardware.ideal(plant.n).compiled(plant.n)[3]
    return integrate(RK4().compiled(), plant.compiled(), no_friction, np.array(q0, dtype=float), np.zeros(plant.n),
                     np.zeros(plant.n), TS, steps)[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--pinocchio-cpp", action="store_true",
                    help="also Pinocchio's C++ aba in the same RK4 rollout (UR5; pin, cmeel-eigen and g++)")
    args = ap.parse_args(argv)
    print(f"tvsmc vs MuJoCo {mujoco.__version__}: cpus {os.cpu_count()}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}; {N} steps of {TS * 1e3:g} ms, process CPU medians")
    rows = []
    build = tempfile.TemporaryDirectory()
    pin_row = None
    for name, ex, urdf in (("ur5", ur5_experiment(), ur5_path()), ("two-link", two_link_experiment(), str(TWO_LINK_URDF))):
        m = mujoco_model(urdf)
        assert m.nv == ex.plant.n, (m.nv, ex.plant.n)
        res = simulate(ex)
        assert res.ok, res.status
        dq = agreement(m, urdf, ex.config.q0)
        extra = {}
        if args.pinocchio_cpp and name == "ur5":
            run = pinocchio_cpp(urdf, ex.config.q0, build.name)
            if run is not None:
                extra["pinocchio"] = run
        ts = cpu_times({"tvsmc": lambda ex=ex: simulate(ex), "mujoco": mujoco_rollout(m, ex.config.q0), **floors(ex)},
                       args.repeats, extra)
        med = {k: statistics.median(v) * 1e3 for k, v in ts.items()}
        ratio = {k: statistics.median(b / a for a, b in zip(ts[k], ts["mujoco"])) for k in ("tvsmc", "plant", "plant+ID",
                                                                                          *extra)}
        if extra:
            dq_pin = float(np.max(np.abs(extra["pinocchio"]()[1] - unforced_q(urdf, ex.config.q0, N))))
            pin_row = (name, med, ratio, dq_pin)
        rows.append((name, med, ratio, dq))
    print(f"{'arm':<9} {'tvsmc loop ms':>13} {'MuJoCo physics ms':>17} {'MuJoCo/tvsmc':>12} {'max dq 0.1 s':>12}  targets")
    for name, med, ratio, dq in rows:
        t_ms, t_ratio = TARGETS[name]
        ours, r = med["tvsmc"], ratio["tvsmc"]
        print(f"{name:<9} {ours:13.2f} {med['mujoco']:17.2f} {r:12.2f} {dq:12.1e}  <= {t_ms:g} ms: "
              f"{'PASS' if ours <= t_ms else 'MISS'}, >= {t_ratio:g}x: {'PASS' if r >= t_ratio else 'MISS'}")
    print("floors, same rounds: the plant's RK4 alone (4 forward dynamics a period), and with one inverse dynamics "
          "a period")
    print(f"{'arm':<9} {'plant ms':>9} {'MuJoCo/plant':>12} {'plant+ID ms':>11} {'MuJoCo/(plant+ID)':>17} "
          f"{'loop - plant ms':>15}")
    for name, med, ratio, _ in rows:
        print(f"{name:<9} {med['plant']:9.2f} {ratio['plant']:12.2f} {med['plant+ID']:11.2f} {ratio['plant+ID']:17.2f} "
              f"{med['tvsmc'] - med['plant']:15.2f}")
    if pin_row is not None:
        name, med, ratio, dq_pin = pin_row
        print("Pinocchio's C++ aba in the same RK4 rollout (4 forward dynamics a period, zero torque), same rounds")
        print(f"{'arm':<9} {'Pinocchio ms':>12} {'MuJoCo/Pinocchio':>16} {'tvsmc plant ms':>14} "
              f"{'Pinocchio/plant':>15} {'max dq 1 s':>10}")
        print(f"{name:<9} {med['pinocchio']:12.2f} {ratio['pinocchio']:16.2f} {med['plant']:14.2f} "
              f"{med['pinocchio'] / med['plant']:15.2f} {dq_pin:10.1e}")
    build.cleanup()
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
