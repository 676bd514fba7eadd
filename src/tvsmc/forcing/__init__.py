"""Forcing functions f(t) of the switching function (2): one file per variant."""

from .base import ForcingFunction
from .exponential import ExponentialForcing
from .time_varying import TimeVaryingForcing
from .zero import ZeroForcing

__all__ = ["ForcingFunction", "ZeroForcing", "ExponentialForcing", "TimeVaryingForcing"]
