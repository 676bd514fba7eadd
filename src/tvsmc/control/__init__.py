"""Control laws: the :class:`Controller` contract and the laws that fill it."""

from .base import Controller
from .computed_torque import ComputedTorque
from .fast_terminal import FastTerminalSMC
from .gao import GaoReachingLaw
from .gsmc import FORCING_KINDS, GSMCModel, SlidingModeController, gsmc_update
from .nonsingular_terminal import NonsingularTerminalSMC
from .pd_gravity import PDGravity
from .smc import ConventionalSMC
from .super_twisting import SuperTwistingSMC
from .terminal import TerminalSMC

__all__ = ["Controller", "SlidingModeController", "GSMCModel", "gsmc_update", "FORCING_KINDS", "ConventionalSMC",
           "TerminalSMC", "NonsingularTerminalSMC", "FastTerminalSMC", "SuperTwistingSMC", "ComputedTorque",
           "PDGravity", "GaoReachingLaw"]
