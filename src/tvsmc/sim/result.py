"""The frozen result of a closed-loop run and its per-joint metrics."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .. import metrics as mt
from .._validation import require_int

__all__ = ["SimulationResult", "result_metrics", "METRIC_NAMES"]

METRIC_NAMES = ("iae", "itae", "settling_time", "peak_torque", "sigma0", "final_error", "chattering")


def result_metrics(t, e, u, sigma, T: float = 1.0, fraction: float = 0.05) -> dict[str, np.ndarray]:
    """Per-joint indices of a closed-loop run, each an array of shape (n,).

    * ``iae``, ``itae``: over [0, T] (default 1 s; the run's end if shorter);
    * ``settling_time``: into fraction (5 %) of |e(0)|;
    * ``peak_torque``: max |u| (applied torque);
    * ``sigma0``: |sigma(0)| (0 without a reaching phase);
    * ``final_error``: |e| at the last sample;
    * ``chattering``: total variation of u per second of run.
    """
    # trusted arrays from the simulator: the unchecked cores of tvsmc.metrics (the batch
    # computes these under the GIL, so the public functions' input checks are skipped)
    Tm = min(T, float(t[-1]))
    duration = float(t[-1] - t[0]) or 1.0
    tT, eT = mt._truncate(t, e, Tm)
    return {
        "iae": mt._iae(tT, eT),
        "itae": mt._itae(tT, eT),
        "settling_time": mt._settling_time(t, e, fraction * np.abs(e[0])),
        "peak_torque": mt._peak(u),
        "sigma0": np.abs(sigma[0]),
        "final_error": np.abs(e[-1]),
        "chattering": mt._total_variation(u) / duration,
    }


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """Trajectories of one closed-loop run (time first: arrays of shape (n_steps, n)).

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        Control instants [s] (every ``record_every``-th period).
    q, qd : true joint angles and rates at t.
    q_meas, qd_meas : what the controller measured.
    q_d : reference angles; e = q - q_d the true tracking error.
    u_cmd, u : commanded and applied torque [N m] (after limits and DAC).
    s, sigma, f : switching function (2), (3) and forcing function values.
    status : str
        ``"ok"`` or what stopped the run, e.g. ``"state bound exceeded at step 812 (t = 0.0665 s)"``;
        the arrays then hold the samples up to that step.
    config : dict
        Everything that produced the run (plant, controller, reference, hardware, settings).
    """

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
    status: str
    config: dict[str, Any] = field(repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def decimate(self, k: int) -> "SimulationResult":
        """Every k-th sample (a new result sharing memory with this one; k = 1 returns self)."""
        require_int("SimulationResult.decimate", "k", k)
        if k == 1:
            return self
        arrays = {f.name: getattr(self, f.name)[::k] for f in fields(self) if f.name not in ("status", "config")}
        return replace(self, **arrays)

    def metrics(self, T: float = 1.0, fraction: float = 0.05) -> dict[str, np.ndarray]:
        """Per-joint metrics (:func:`result_metrics`)."""
        return result_metrics(self.t, self.e, self.u, self.sigma, T, fraction)

    def plot(self, t_torque: float = 0.2):
        """Errors, torques over the first ``t_torque`` s and sigma; returns (fig, axes)."""
        from ..plotting import plot_results

        return plot_results([self], [self.config.get("label") or "simulation"], t_torque=t_torque)
