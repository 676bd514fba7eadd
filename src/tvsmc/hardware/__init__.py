"""Hardware components of the sampled-data loop: sensors, actuator, delay, disturbances.

:class:`Hardware` composes one component per role; each component is a registered class in its
own file (see :mod:`tvsmc.hardware.base` for the roles and their contracts).
"""

from .base import Actuator, Delay, Disturbance, Sensor
from .config import FLAT_KEYS, VELOCITY_MODES, Hardware
from .dac import TorqueDac
from .delay import PeriodDelay
from .friction import Friction
from .sensor import EncoderSensor
from .differentiator import LevantDifferentiator            # registers "differentiator"
from .filtering_differentiator import FilteringDifferentiator  # registers "filtering_differentiator"
from .observer import VelocityObserver                      # registers "observer"

__all__ = ["Hardware", "Sensor", "Actuator", "Delay", "Disturbance", "EncoderSensor", "TorqueDac", "PeriodDelay",
           "Friction", "VELOCITY_MODES", "FLAT_KEYS", "LevantDifferentiator", "FilteringDifferentiator",
           "VelocityObserver"]
