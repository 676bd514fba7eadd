"""tvsmc: finite-time sliding-mode control of robot manipulators.

Implements, and goes beyond, Lu, Chiu and Chen, "Time-varying sliding-mode control for
finite-time convergence", Electrical Engineering 92 (2010) 257-268.

``import tvsmc`` is cheap: the names below and the subpackages (``tvsmc.sim``,
``tvsmc.experiment_config``, ...) are imported on first access (PEP 562), so a command that
needs only part of the package (``tvsmc --help``, a TOML check) never imports numba.
"""

from __future__ import annotations

import importlib

from ._version import __version__  # noqa: E402

#: Public name -> the submodule that defines it (imported on first access).
_EXPORTS = {
    "ForcingFunction": "forcing",
    "ZeroForcing": "forcing",
    "ExponentialForcing": "forcing",
    "TimeVaryingForcing": "forcing",
    "Manipulator": "plants",
    "TwoLinkArm": "plants",
    "SlidingModeController": "control",
    "ConventionalSMC": "control",
    "TerminalSMC": "control",
    "NonsingularTerminalSMC": "control",
    "FastTerminalSMC": "control",
    "SuperTwistingSMC": "control",
    "ComputedTorque": "control",
    "PDGravity": "control",
    "FixedTimeSMC": "control",
    "PredefinedTimeSMC": "control",
    "PrescribedTimeControl": "control",
    "AdaptiveSuperTwistingSMC": "control",
    "IntegralSMC": "control",
    "SlotineLiAdaptive": "control",
    "Reference": "trajectories",
    "StepReference": "trajectories",
    "CircleReference": "trajectories",
    "TrajectoryReference": "trajectories",
    "Hardware": "sim",
    "SimulationConfig": "sim",
    "Experiment": "sim",
    "SimulationResult": "sim",
    "BatchResult": "sim",
    "Controller": "control",
    "register": "_registry",
    "param": "_registry",
    "simulate": "sim",
    "simulate_batch": "sim",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is not None:
        value = getattr(importlib.import_module(f".{mod}", __name__), name)
        globals()[name] = value  # later accesses skip this hook
        return value
    if not name.startswith("_"):
        try:  # a submodule as an attribute: tvsmc.experiment_config.load_scenario(...)
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
