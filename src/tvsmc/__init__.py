"""tvsmc: finite-time sliding-mode control of robot manipulators.

Implements, and goes beyond, Lu, Chiu and Chen, "Time-varying sliding-mode control for
finite-time convergence", Electrical Engineering 92 (2010) 257-268.
"""

from .forcing import ExponentialForcing, ForcingFunction, TimeVaryingForcing, ZeroForcing

__version__ = "0.1.0"

__all__ = [
    "ForcingFunction",
    "ZeroForcing",
    "ExponentialForcing",
    "TimeVaryingForcing",
]
