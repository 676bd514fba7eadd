"""tvsmc: finite-time sliding-mode control of robot manipulators.

Implements, and goes beyond, Lu, Chiu and Chen, "Time-varying sliding-mode control for
finite-time convergence", Electrical Engineering 92 (2010) 257-268.
"""

from ._registry import param, register
from .control import (ComputedTorque, Controller, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                      SlidingModeController, SuperTwistingSMC, TerminalSMC)
from .forcing import ExponentialForcing, ForcingFunction, TimeVaryingForcing, ZeroForcing
from .plants import Manipulator, TwoLinkArm
from .sim import (BatchResult, Experiment, Hardware, SimulationConfig, SimulationResult, simulate,
                  simulate_batch)
from .trajectories import CircleReference, Reference, StepReference, TrajectoryReference
from . import experiment_config, reproduce, scenarios  # noqa: E402,F401  submodules as attributes: tvsmc.experiment_config.load_scenario(...)

from ._version import __version__  # noqa: E402

__all__ = [
    "ForcingFunction",
    "ZeroForcing",
    "ExponentialForcing",
    "TimeVaryingForcing",
    "Manipulator",
    "TwoLinkArm",
    "SlidingModeController",
    "ConventionalSMC",
    "TerminalSMC",
    "NonsingularTerminalSMC",
    "FastTerminalSMC",
    "SuperTwistingSMC",
    "ComputedTorque",
    "PDGravity",
    "Reference",
    "StepReference",
    "CircleReference",
    "TrajectoryReference",
    "Hardware",
    "SimulationConfig",
    "Experiment",
    "SimulationResult",
    "BatchResult",
    "Controller",
    "register",
    "param",
    "simulate",
    "simulate_batch",
]
