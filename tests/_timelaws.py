"""Shared set-up of the issue-16 law tests: the exact-model, exact-sensor loop on the two-link arm and the UR5."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvsmc import Experiment, Hardware, SimulationConfig, StepReference, TrajectoryReference, TwoLinkArm, simulate

ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
#: the UR5 built-in's start and move (src/tvsmc/scenarios/ur5.toml)
UR5_Q0 = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
UR5_DELTA = np.array([0.5, -0.5, 0.5, 0.5, 0.5, 0.5])


def run(plant, ctl, ref, T=1.0, Ts=1e-4, q0=None, qd0=None):
    """One exact-sensor run (Hardware.ideal: no encoder, DAC, limits or friction)."""
    n = plant.n
    q0 = Q0 if q0 is None else np.asarray(q0, float)
    qd0 = np.zeros(n) if qd0 is None else np.asarray(qd0, float)
    res = simulate(Experiment(plant, ctl, ref, Hardware.ideal(n), SimulationConfig(T=T, Ts=Ts, q0=q0, qd0=qd0)))
    assert res.ok and not res.runaway, res.message
    return res


def step(q0, delta):
    return StepReference(tuple(np.asarray(q0, float) + delta))


def sinusoid(q0, A, w):
    """q_d = q0 + A sin(w t) per joint (a persistently exciting reference for several frequencies)."""
    A, w = np.asarray(A, float), np.asarray(w, float)
    return TrajectoryReference(lambda t: q0 + A * np.sin(np.multiply.outer(t, w)),
                               lambda t: A * w * np.cos(np.multiply.outer(t, w)),
                               lambda t: -A * w ** 2 * np.sin(np.multiply.outer(t, w)), len(A))


def ur5(payload: float):
    """The UR5 of example-robot-data with ``payload`` kg at its last joint (skips without the urdf extra)."""
    import importlib.metadata

    pytest.importorskip("pinocchio")
    from tvsmc.plants.urdf import from_urdf

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - the urdf extra is not installed
        pytest.skip("example-robot-data (urdf extra) is not installed")
    path = dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    if not path.exists():  # pragma: no cover
        pytest.skip("example-robot-data has no UR5")
    return from_urdf(str(path), payload=payload)


def first_time_below(t, x, level):
    """First t after which |x| stays <= level for good (x of shape (N,) or (N, n): every column)."""
    a = np.abs(x) if x.ndim == 1 else np.abs(x).max(axis=1)
    above = np.nonzero(a > level)[0]
    if above.size == 0:
        return t[0]
    if above[-1] == a.size - 1:
        return math.inf
    return t[above[-1] + 1]
