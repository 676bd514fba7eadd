"""The frozen result of a closed-loop run and its per-joint metrics."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

import numpy as np

from .. import metrics as mt
from .._validation import require_int
from .kernel import Status

__all__ = ["SimulationResult", "result_metrics", "METRIC_NAMES", "FailedRunError", "RUNAWAY_GROWTH", "ERROR_FLOOR"]

METRIC_NAMES = ("iae", "itae", "settling_time", "peak_torque", "sigma0", "final_error", "chattering")
#: A run is a *runaway* when some joint's largest |e| exceeds this multiple of its scale
#: max(|e(0)|, ERROR_FLOOR): the arm went far beyond where it started (e.g. spinning).
RUNAWAY_GROWTH = 5.0
ERROR_FLOOR = 0.05  # rad: the scale of a run that starts on the reference


class FailedRunError(ValueError):
    """Metrics were asked of a run that did not finish (diverged or failed)."""


def result_metrics(t, e, u, sigma, T: float = 1.0, fraction: float = 0.05) -> dict[str, np.ndarray]:
    """Per-joint indices of a closed-loop run, each an array of shape (n,).

    * ``iae``, ``itae``: over [0, T] (default 1 s; the run's end if shorter) [rad s, rad s^2];
    * ``settling_time``: into fraction (5 %) of |e(0)| [s];
    * ``peak_torque``: max |u| (applied torque) [N m];
    * ``sigma0``: |sigma(0)| (0 without a reaching phase); NaN if the law has no sigma;
    * ``final_error``: |e| at the last sample [rad];
    * ``chattering``: total variation of u per second of run [N m / s].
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
        "sigma0": np.abs(sigma[0]) if sigma is not None else np.full(e.shape[1], np.nan),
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
    q, qd : true joint angles [rad] and rates [rad/s] at t.
    q_meas, qd_meas : what the controller measured.
    q_d : reference angles [rad]; e = q - q_d the true tracking error [rad].
    u_cmd, u : commanded and applied torque [N m] (after delay, limits and DAC).
    diagnostics : dict of str to ndarray, shape (n_steps, n)
        What the control law reports, by the law's ``diag_names`` (GSMC: ``s``, ``sigma``,
        ``f``; each also readable as an attribute, ``res.sigma``).
    status : Status
        ``Status.OK`` (equal to ``"ok"``) or what stopped the run.
    message : str
        ``"ok"`` or, e.g., ``"state bound exceeded at step 812 (t = 0.0665 s)"``; the arrays
        then hold the samples up to that step.
    config : dict
        Everything that produced the run: ``label``, ``plant``, ``controller``, ``reference``,
        ``hardware`` and ``simulation`` (the :class:`SimulationConfig`).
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
    diagnostics: Mapping[str, np.ndarray]
    status: Status
    message: str
    config: dict[str, Any] = field(repr=False)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    def error_growth(self) -> np.ndarray:
        """Per joint, max |e| over the run / max(|e(0)|, ERROR_FLOOR), shape (n,)."""
        scale = np.maximum(np.abs(self.e[0]), ERROR_FLOOR)
        return np.max(np.abs(self.e), axis=0) / scale

    @property
    def runaway(self) -> bool:
        """True when the error grew far beyond its start on some joint (:data:`RUNAWAY_GROWTH`).

        Such a run may finish (``ok``) with finite numbers, yet it did not control the arm;
        reports flag it.
        """
        return bool(np.any(self.error_growth() > RUNAWAY_GROWTH))

    def _diag(self, name):
        try:
            return self.diagnostics[name]
        except KeyError:
            raise AttributeError(f"SimulationResult: this run's controller reports no {name!r}; its diagnostics are "
                                 f"{sorted(self.diagnostics)}") from None

    @property
    def s(self) -> np.ndarray:
        """Sliding variable s of the law, shape (n_steps, n) (GSMC: (2))."""
        return self._diag("s")

    @property
    def sigma(self) -> np.ndarray:
        """GSMC's integral sliding variable sigma (3), shape (n_steps, n)."""
        return self._diag("sigma")

    @property
    def f(self) -> np.ndarray:
        """GSMC's forcing function f(t), shape (n_steps, n)."""
        return self._diag("f")

    def decimate(self, k: int) -> "SimulationResult":
        """Every k-th sample (a new result sharing memory with this one; k = 1 returns self)."""
        require_int("SimulationResult.decimate", "k", k)
        if k == 1:
            return self
        skip = ("status", "message", "config", "diagnostics")
        arrays = {f.name: getattr(self, f.name)[::k] for f in fields(self) if f.name not in skip}
        return replace(self, diagnostics={name: a[::k] for name, a in self.diagnostics.items()}, **arrays)

    def metrics(self, T: float | None = None, fraction: float = 0.05) -> dict[str, np.ndarray]:
        """Per-joint metrics (:func:`result_metrics`) over [0, T] (default: 1 s, or the whole run if shorter).

        A ``T`` longer than the run is an error (the integrals would silently stop at its end).

        Raises
        ------
        FailedRunError
            If the run did not finish (``not ok``): its samples end where it diverged, and
            metrics of them would look better than a healthy run's.
        """
        if not self.ok:
            raise FailedRunError(f"SimulationResult.metrics: the run did not finish ({self.message}); "
                                 "check result.ok before asking for metrics")
        end = float(self.t[-1]) if len(self.t) else 0.0
        if T is None:
            T = min(1.0, end) if end > 0 else 1.0
        elif isinstance(T, (int, float)) and not isinstance(T, bool) and T > end + 1.5 * (
                (end - float(self.t[0])) / (len(self.t) - 1) if len(self.t) > 1 else 0.0) + 1e-9:  # one sample spacing
            raise ValueError(f"SimulationResult.metrics: T = {T:g} is invalid: must be <= the run's length "
                             f"{end:.6g} s (IAE and ITAE over [0, T] need samples there)")
        return result_metrics(self.t, self.e, self.u, self.diagnostics.get("sigma"), T, fraction)

    def to_pandas(self):
        """The samples as a pandas DataFrame: ``t`` and ``<series>_<joint>`` (``q_1``, ``sigma_2``, ...).

        Needs pandas (the ``sweep`` extra).
        """
        from .frames import result_frame

        return result_frame(self)

    def plot(self, t_torque: float = 0.2):
        """Errors, torques over the first ``t_torque`` s and sigma; returns (fig, axes)."""
        from ..plotting import plot_results

        return plot_results([self], [self.config.get("label") or "simulation"], t_torque=t_torque)
