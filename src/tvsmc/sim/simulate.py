"""Run the closed loop: one experiment (:func:`simulate`) or many (:func:`simulate_batch`)."""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .._params import params_eq, params_hash
from ..metrics import RUN_METRIC_ROWS, run_metrics
from .._validation import as_float_array, require, require_int, writable_c
from ..control.base import Controller
from ..hardware import Hardware
from ..plants.base import Manipulator, check_mass_matrix
from ..trajectories import Reference
from .integrators import RK4, Integrator
from .kernel import Status, run_closed_loop
from .result import SimulationResult

__all__ = ["SimulationConfig", "Experiment", "BatchResult", "simulate", "simulate_batch"]

PAPER_TS = 0.08192e-3  # the paper's control period [s] (about 12.2 kHz)
MAX_PERIODS = 100_000_000  # a run's record must fit in memory: 1e8 periods is about 14 GB of records
MAX_SUBSTEPS = 10_000


@dataclass(frozen=True, slots=True, eq=False)
class SimulationConfig:
    """Time settings and initial state of a run.

    Parameters
    ----------
    T : float
        Horizon [s] (default 1). The run has ceil(T / Ts) + 1 control periods (at most 1e8), so
        the record covers [0, T].
    Ts : float
        Control period [s] (default 0.08192 ms, the paper's 12.2 kHz).
    substeps : int
        RK4 sub-steps per control period (default 1, at most 10,000).
    q0, qd0 : ndarray, shape (n,)
        Initial state (default at rest, hanging down: (-pi/2, 0)).
    state_bound : float
        A run whose |q| or |qd| exceeds this stops as diverged (default 1e3).
    record_every : int
        Keep every k-th period in the result (default 1).
    integrator : Integrator
        The plant's integrator over each sub-step (default :class:`~tvsmc.sim.integrators.RK4`).
    """

    T: float = 1.0
    Ts: float = PAPER_TS
    substeps: int = 1
    q0: np.ndarray = field(default_factory=lambda: np.array([-math.pi / 2, 0.0]))
    qd0: np.ndarray = field(default_factory=lambda: np.zeros(2))
    state_bound: float = 1e3
    record_every: int = 1
    integrator: Integrator = field(default_factory=RK4)

    def __post_init__(self) -> None:
        o = "SimulationConfig"
        for name in ("T", "Ts", "state_bound"):
            val = float(as_float_array(o, name, getattr(self, name)))
            require(val > 0, o, name, val, "be > 0")
            object.__setattr__(self, name, val)
        for name in ("substeps", "record_every"):
            require_int(o, name, getattr(self, name))
        if not isinstance(self.integrator, Integrator):
            raise ValueError(f"{o}: integrator = {self.integrator!r} is invalid: must be a tvsmc integrator "
                             "(e.g. tvsmc.sim.integrators.RK4())")
        q0 = as_float_array(o, "q0", self.q0)
        qd0 = as_float_array(o, "qd0", self.qd0)
        if q0.ndim != 1 or qd0.shape != q0.shape:
            raise ValueError(f"{o}: q0 and qd0 must have the same shape (n,), got {q0.shape} and {qd0.shape}")
        object.__setattr__(self, "q0", q0)
        object.__setattr__(self, "qd0", qd0)
        for name, x in (("q0", q0), ("qd0", qd0)):  # else the run stops at step 0 blaming the state bound
            require(np.abs(x) < self.state_bound, o, name, x, f"lie within the state bound |x| < state_bound = "
                    f"{self.state_bound:g}")
        require(self.record_every <= max(1, int(round(self.T / self.Ts))), o, "record_every", self.record_every,
                f"be <= the run's {int(round(self.T / self.Ts))} control periods (T / Ts): else only t = 0 is recorded")
        require(self.Ts < self.T, o, "Ts", self.Ts, f"be < T = {self.T}")
        require(self.substeps <= MAX_SUBSTEPS, o, "substeps", self.substeps, f"be <= {MAX_SUBSTEPS}")
        periods = self.T / self.Ts
        require(periods <= MAX_PERIODS, o, "T", self.T,
                f"be at most {MAX_PERIODS:.0e} control periods of Ts = {self.Ts:g} s, i.e. T <= {MAX_PERIODS * self.Ts:g} s "
                f"(T / Ts = {periods:.3g}; the record must fit in memory)")

    def to_dict(self) -> dict:
        return {"T": self.T, "Ts": self.Ts, "substeps": self.substeps, "q0": self.q0, "qd0": self.qd0,
                "state_bound": self.state_bound, "record_every": self.record_every,
                "integrator": self.integrator.to_dict()}

    __eq__ = params_eq
    __hash__ = params_hash

    @property
    def n_periods(self) -> int:
        return int(math.ceil(self.T / self.Ts - 1e-9)) + 1

    @property
    def n_records(self) -> int:
        return (self.n_periods + self.record_every - 1) // self.record_every


@dataclass(frozen=True, slots=True)
class Experiment:
    """Everything one closed-loop run needs.

    Parameters
    ----------
    plant : Manipulator
        The true arm (e.g. ``TwoLinkArm(payload=0.3)``, or a URDF arm).
    controller : Controller
        Any control law (e.g. ``SlidingModeController``); carries its own model (e.g.
        payload 0.2).
    reference : Reference
        Desired joint motion.
    hardware : Hardware
        Measurement, actuation, friction (default: the paper's hardware).
    config : SimulationConfig
    external_torque : callable, optional
        ``external_torque(t)`` for an array t of shape (N,), returning (N, n) [N m]; sampled
        at the control instants and held over each period.
    label : str
    """

    plant: Manipulator
    controller: Controller
    reference: Reference
    hardware: Hardware = field(default_factory=Hardware.paper)
    config: SimulationConfig = field(default_factory=SimulationConfig)
    external_torque: Callable | None = None
    label: str = ""

    def __post_init__(self) -> None:
        o = "Experiment"
        if not isinstance(self.plant, Manipulator):
            raise ValueError(f"{o}: plant = {self.plant!r} is invalid: must be a tvsmc.plants.Manipulator")
        check_mass_matrix(o, self.plant)
        if not isinstance(self.controller, Controller):
            raise ValueError(f"{o}: controller = {self.controller!r} is invalid: must be a tvsmc.control.Controller "
                             "(e.g. SlidingModeController)")
        if not isinstance(self.hardware, Hardware):
            raise ValueError(f"{o}: hardware = {self.hardware!r} is invalid: must be a tvsmc.Hardware")
        if not isinstance(self.config, SimulationConfig):
            raise ValueError(f"{o}: config = {self.config!r} is invalid: must be a tvsmc.SimulationConfig")
        if self.external_torque is not None and not callable(self.external_torque):
            raise ValueError(f"{o}: external_torque = {self.external_torque!r} is invalid: must be a function of t or None")
        if not isinstance(self.reference, Reference):
            raise ValueError(f"{o}: reference = {self.reference!r} is invalid: must be a tvsmc.trajectories.Reference")
        n = self.plant.n
        for name, val in (("controller", self.controller.n), ("reference", self.reference.n),
                          ("hardware", self.hardware.n), ("config.q0", self.config.q0.size)):
            if val is not None and val != n:
                raise ValueError(f"{o}: {name} has {val} joints but the plant has {n}")
        periods = int(round(self.config.T / self.config.Ts))
        delay = getattr(getattr(self.hardware, "delay", None), "periods", 0)
        if isinstance(delay, (int, np.integer)) and delay >= periods:
            raise ValueError(f"{o}: hardware.delay_periods = {delay} is invalid (the delay's periods): must be < the "
                             f"run's {periods} control periods (T / Ts = {self.config.T:g} / {self.config.Ts:g}): no "
                             "command would reach the plant")


def _sample_reference(ex: Experiment, t: np.ndarray):
    q_d, qd_d, qdd_d = (writable_c(a) for a in ex.reference.sample(t))
    for name, arr in (("q_d", q_d), ("qd_d", qd_d), ("qdd_d", qdd_d)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"Experiment: the reference's {name} is not finite everywhere")
    return q_d, qd_d, qdd_d


class _SharedSamples:
    """The reference samples of a batch's recent members, reused by members with an equal reference.

    A grid over plant, law or hardware keys runs one reference many times; sampling it was 3 % of
    each member (``benchmarks/bench_closed_loop.py`` (b)). References are immutable and equal
    ones give equal samples (the :class:`~tvsmc.trajectories.Reference` contract), so a member
    whose (reference, Ts, periods) equals a kept entry reads the kept arrays, which the loop
    only reads. At most ``size`` entries are kept (the oldest goes first), so memory stays flat
    however many distinct references a batch holds; an unhashable reference is sampled each time.
    """

    def __init__(self, size: int):
        self.size = size
        self._kept: dict = {}
        self._lock = threading.Lock()

    def get(self, ex: Experiment, times: Callable[[], np.ndarray]):
        """The samples of ``ex.reference`` at ``times()``, the grid of ``ex.config``'s periods."""
        key = (ex.reference, ex.config.Ts, ex.config.n_periods)
        try:
            with self._lock:
                hit = self._kept.get(key)
        except TypeError:   # an unhashable reference
            return _sample_reference(ex, times())
        if hit is not None:
            return hit
        samples = _sample_reference(ex, times())
        with self._lock:
            self._kept[key] = samples
            while len(self._kept) > self.size:
                del self._kept[next(iter(self._kept))]
        return samples


def _prepare(ex: Experiment, shared: _SharedSamples | None = None):
    cfg = ex.config
    N = cfg.n_periods

    def times() -> np.ndarray:
        t = np.arange(N, dtype=np.float64)   # k exactly; one array, scaled in place
        t *= cfg.Ts
        return t

    q_d, qd_d, qdd_d = _sample_reference(ex, times()) if shared is None else shared.get(ex, times)
    if ex.external_torque is None:
        ext = np.zeros((0, ex.plant.n))
    else:
        t = times()
        ext = writable_c(ex.external_torque(t))
        if ext.shape != (N, ex.plant.n):
            raise ValueError(f"Experiment: external_torque(t) must return shape ({N}, {ex.plant.n}) for the {N} control "
                             f"instants, got shape {ext.shape}")
        if not np.all(np.isfinite(ext)):
            bad = np.argwhere(~np.isfinite(ext))[0]
            raise ValueError(f"Experiment: external_torque(t) is not finite: {ext[bad[0], bad[1]]} at t = "
                             f"{t[bad[0]]:.6g} s, joint {bad[1] + 1}; it must be finite everywhere [N m]")
    return q_d, qd_d, qdd_d, ext


_BUFFERS = threading.local()


def _records(R: int, n: int, n_diag: int, reuse: bool) -> dict:
    """Record arrays for R samples; with ``reuse`` a per-thread buffer (batch metrics mode)."""
    if reuse:
        cached = getattr(_BUFFERS, "rec", None)
        if cached is not None and cached["t"].shape[0] == R and cached["diag"].shape[1:] == (n_diag, n):
            return cached
    # one block, cut into C-contiguous views: the allocator then hands the same pages to the next
    # run (eight arrays of this size were each trimmed from the heap when freed, and every run
    # paid their first-touch page faults again: 2.2 ms on the paper's 1 s run, benchmarks/bench_closed_loop.py (a))
    block = np.empty(R * (1 + 6 * n + n_diag * n))
    rec = {"t": block[:R]}
    o = R
    for name in ("q", "qd", "q_meas", "qd_meas", "u_cmd", "u"):
        rec[name] = block[o:o + R * n].reshape(R, n)
        o += R * n
    rec["diag"] = block[o:].reshape(R, n_diag, n)
    if reuse:
        _BUFFERS.rec = rec
    return rec


def _run(ex: Experiment, record_every: int, reuse: bool = False, shared: _SharedSamples | None = None):
    cfg = ex.config
    n = ex.plant.n
    q_d, qd_d, qdd_d, ext = _prepare(ex, shared)
    N = q_d.shape[0]
    R = (N + record_every - 1) // record_every
    rec = _records(R, n, len(ex.controller.diag_names), reuse)
    sensor, actuator, delay, disturbance = ex.hardware.compiled(n)
    code, step, keep = run_closed_loop(cfg.Ts, cfg.substeps, cfg.q0, cfg.qd0, q_d, qd_d, qdd_d, ext,
                                       ex.plant.compiled(), ex.controller.compiled(), sensor, delay, actuator,
                                       disturbance, cfg.integrator.compiled(), cfg.state_bound, record_every, rec["t"], rec["q"], rec["qd"],
                                       rec["q_meas"], rec["qd_meas"], rec["u_cmd"], rec["u"], rec["diag"])
    status = Status.from_code(code)
    message = "ok" if code == 0 else f"{status} at step {step} (t = {step * cfg.Ts:.6g} s)"
    sl = slice(0, keep)
    q_ref = q_d[::record_every][sl]
    out = {k: v[sl] for k, v in rec.items()}
    return status, message, out, q_ref


def _config_dict(ex: Experiment) -> dict:
    return {"label": ex.label, "plant": ex.plant, "controller": ex.controller, "reference": ex.reference,
            "hardware": ex.hardware, "simulation": ex.config}


def _to_result(ex: Experiment, status: Status, message: str, rec: dict, q_d: np.ndarray, every: int = 1,
               copy: bool = False) -> SimulationResult:
    """Build the frozen result from record arrays, decimated by ``every`` (copied if asked or decimated)."""
    r = {k: np.array(v[::every]) if copy or every > 1 else v for k, v in rec.items()}
    q_d = np.array(q_d[::every]) if copy or every > 1 else q_d
    diag = r["diag"]
    diagnostics = {name: diag[:, j] for j, name in enumerate(ex.controller.diag_names)}
    return SimulationResult(t=r["t"], q=r["q"], qd=r["qd"], q_meas=r["q_meas"], qd_meas=r["qd_meas"], q_d=q_d,
                            e=r["q"] - q_d, u_cmd=r["u_cmd"], u=r["u"], diagnostics=diagnostics, status=status,
                            message=message, config=_config_dict(ex))


def simulate(ex: Experiment) -> SimulationResult:
    """Run one experiment and return its full :class:`SimulationResult`.

    A diverging run (non-finite torque, state beyond ``config.state_bound``) stops there:
    ``status`` says why, ``message`` names the step and the time, the arrays end at that step,
    and ``metrics()`` raises rather than score the truncated run.
    """
    if not isinstance(ex, Experiment):
        raise ValueError(f"simulate: ex = {ex!r} is invalid: must be a tvsmc.Experiment")
    status, message, rec, q_d = _run(ex, ex.config.record_every)
    return _to_result(ex, status, message, rec, q_d)


@dataclass(frozen=True, slots=True)
class BatchResult:
    """One member of a batch: its label, status, metrics and (optionally) a decimated result."""

    label: str
    status: Status
    metrics: dict[str, np.ndarray] | None
    result: SimulationResult | None = None
    message: str = "ok"

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    def to_pandas(self):
        """This member as a one-row pandas DataFrame (label, status, ``<metric>_<joint>``); needs pandas.

        For a whole batch: ``tvsmc.sweep.to_pandas(batch)``.
        """
        from .frames import batch_frame

        return batch_frame([self])


def _member(ex: Experiment, keep: str, record_every: int, T: float, shared: _SharedSamples | None = None) -> BatchResult:
    try:
        status, message, rec, q_d = _run(ex, 1, reuse=True, shared=shared)
        mets = None
        if status == Status.OK:  # tvsmc.sim.result.result_metrics, compiled: the GIL is free meanwhile
            names = ex.controller.diag_names
            out = np.empty((len(RUN_METRIC_ROWS), ex.plant.n))
            run_metrics(rec["t"], rec["q"], q_d, rec["u"], rec["diag"], names.index("sigma") if "sigma" in names else -1,
                        float(T), 0.05, out)
            mets = dict(zip(RUN_METRIC_ROWS, out))
        res = _to_result(ex, status, message, rec, q_d, record_every, copy=True) if keep == "trajectories" else None
        return BatchResult(ex.label, status, mets, res, message)
    except Exception as exc:  # a failed member must not lose the others' results
        return BatchResult(getattr(ex, "label", ""), Status.ERROR, None, None, f"error: {type(exc).__name__}: {exc}")


def simulate_batch(experiments: Sequence[Experiment], workers: int | None = None, keep: str = "metrics",
                   record_every: int = 100, T: float = 1.0, progress: Callable[[int], None] | None = None) -> list[BatchResult]:
    """Run many experiments on all cores; results in input order.

    Parameters
    ----------
    experiments : sequence of Experiment
    workers : int, optional
        Threads (the compiled loop releases the GIL); default ``os.cpu_count()``.
    keep : {"metrics", "trajectories"}
        ``"metrics"`` (default) keeps only per-joint metrics, so memory stays flat as the batch
        grows; ``"trajectories"`` also keeps each run decimated by ``record_every``.
    T : float
        Horizon of IAE and ITAE.
    progress : callable, optional
        Called with 1 after each member finishes.

    A member that fails (bad input, divergence) gets its status and no metrics; the others
    are unaffected.
    """
    if keep not in ("metrics", "trajectories"):
        raise ValueError(f"simulate_batch: keep = {keep!r} is invalid: must be 'metrics' or 'trajectories'")
    if isinstance(experiments, Experiment) or not isinstance(experiments, Sequence) or isinstance(experiments, str):
        raise TypeError(f"simulate_batch: experiments = {type(experiments).__name__} is invalid: must be a list of "
                        "tvsmc.Experiment (for one, simulate(ex) or [ex])")
    for i, ex in enumerate(experiments):
        if not isinstance(ex, Experiment):
            raise TypeError(f"simulate_batch: experiments[{i}] = {ex!r} is invalid: must be a tvsmc.Experiment")
    require_int("simulate_batch", "record_every", record_every)
    require(math.isfinite(T) and T > 0, "simulate_batch", "T", T, "be > 0 [s] (the horizon of IAE and ITAE)")
    workers = (os.cpu_count() or 1) if workers is None else workers
    require_int("simulate_batch", "workers", workers)

    shared = _SharedSamples(size=2 * workers)

    def job(ex):
        r = _member(ex, keep, record_every, T, shared)
        if progress is not None:
            progress(1)
        return r

    try:
        if workers == 1:
            return [job(ex) for ex in experiments]
        with ThreadPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(job, experiments))
    finally:
        _BUFFERS.__dict__.pop("rec", None)  # this thread's record buffer is not kept after the batch
