"""Sliding-mode control laws."""

from .gsmc import FORCING_KINDS, SlidingModeController, gsmc_update

__all__ = ["SlidingModeController", "gsmc_update", "FORCING_KINDS"]
