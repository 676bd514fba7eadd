"""What running a scenario yields: per case metrics, per claim a verdict (:mod:`tvsmc.reproduce`).

The plain records that :mod:`tvsmc.reproduce` computes, :mod:`tvsmc.claims` judges and
:mod:`tvsmc.scenario_report` writes; they import nothing of those three.
"""

from __future__ import annotations

from dataclasses import dataclass

from .experiment_config import Scenario
from .sim import SimulationResult

__all__ = ["CaseOutcome", "ClaimOutcome", "ScenarioOutcome", "JOINT_METRICS", "JSON_JOINT_KEYS", "UNITS"]

#: Per-joint metrics, in table order.
JOINT_METRICS = ("iae", "itae", "settling_time", "approach_time", "peak_torque", "final_error", "chattering",
                 "sigma0", "max_sigma", "final_sigma")
#: Unit of every metric, case field and extra (CSV headers, report tables, metrics.json).
UNITS = {"iae": "rad s", "itae": "rad s^2", "settling_time": "s", "approach_time": "s", "peak_torque": "N m",
         "final_error": "rad", "chattering": "N m/s", "sigma0": "rad/s", "max_sigma": "rad/s",
         "final_sigma": "rad/s", "tf": "s", "tn": "s", "payload": "kg", "contour_max_after": "m",
         "contour_iae": "m s", "e_after_tf": "rad", "peak_f": "rad/s", "error_growth": "1"}
#: The per-joint keys of ``tvsmc reproduce --json`` (fixed by the issue).
JSON_JOINT_KEYS = ("iae", "itae", "settling_time", "peak_torque", "final_error")


@dataclass(frozen=True, slots=True)
class CaseOutcome:
    """Metrics of one case.

    Attributes
    ----------
    label : str
    law : str
        The control law's type (``controller.type``: ``"gsmc"``, ``"terminal"``, ...), or
        ``"ideal"`` for the ideal sliding motion.
    forcing : str or None
        The forcing function of GSMC and of the ideal motion (``"none"``, ``"exponential"``,
        ``"time_varying"``); None for the other laws, which have none.
    tf, tn : float, list of float or None
    payload : float or None
    status : str
        ``"ok"`` or what stopped the run.
    joints : tuple of dict
        Per joint: metric name -> float or None (see :data:`JOINT_METRICS`).
    extras : dict
        Case-level values: ``error_growth`` (closed loop: the largest over the joints of
        :meth:`tvsmc.SimulationResult.error_growth`);
        ``contour_max_after``, ``contour_iae`` [m, m s] (circle); ``e_after_tf`` (max |e| over
        [tf, T] of the ODE solved numerically), ``peak_f`` (ideal).
    result : SimulationResult or None
        The full run (closed loop) for the figures.
    diverging : str
        ``""`` when the error stays bounded, else why the case counts as diverging.
    """

    label: str
    law: str
    forcing: str | None
    tf: object
    tn: object
    payload: float | None
    status: str
    joints: tuple
    extras: dict
    result: SimulationResult | None = None
    diverging: str = ""


@dataclass(frozen=True, slots=True)
class ClaimOutcome:
    """A claim, whether it held, and the numbers that decided it."""

    claim: str
    passed: bool
    evidence: str
    type: str


@dataclass(frozen=True, slots=True)
class ScenarioOutcome:
    """Everything :func:`run_scenario` computed for one scenario."""

    scenario: Scenario
    cases: tuple[CaseOutcome, ...]
    claims: tuple[ClaimOutcome, ...]

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.claims)
