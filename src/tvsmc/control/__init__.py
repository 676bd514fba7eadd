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
# issue 16: the laws with a designed settling time, and the adaptive and integral baselines
from .adaptive_super_twisting import AdaptiveSuperTwistingSMC
from .fixed_time import FixedTimeSMC
from .integral_smc import IntegralSMC
from .predefined_time import PredefinedTimeSMC
from .prescribed_time import PrescribedTimeControl
from .slotine_li import SlotineLiAdaptive

__all__ = ["Controller", "SlidingModeController", "GSMCModel", "gsmc_update", "FORCING_KINDS", "ConventionalSMC",
           "TerminalSMC", "NonsingularTerminalSMC", "FastTerminalSMC", "SuperTwistingSMC", "ComputedTorque",
           "PDGravity", "FixedTimeSMC", "PredefinedTimeSMC", "PrescribedTimeControl",
           "AdaptiveSuperTwistingSMC", "IntegralSMC", "SlotineLiAdaptive", "GaoReachingLaw"]
