"""Unforced GSMC: no forcing function, f = 0 (the paper's "conventional" sliding surface e' + c e = 0).

Not to be confused with :class:`tvsmc.control.ConventionalSMC` (Slotine and Li), a law of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import jit
from .._validation import fmt
from .base import ForcingFunction, broadcast_eval

__all__ = ["ZeroForcing", "zero_state"]


@jit(inner=True)
def zero_state(t, c, e0, de0):
    """(f, f', e, e', e'') of unforced GSMC (f = 0) on the sliding surface e' = -c e.

    Valid for the error only when s(0) = de0 + c e0 = 0.
    """
    ex = math.exp(-c * t)
    return 0.0, 0.0, e0 * ex, -c * e0 * ex, c * c * e0 * ex


@jit
def _zero_eval(which, t, c, e0, de0, out):
    """out[i] = component ``which`` of :func:`zero_state` at element i (flat arrays)."""
    for i in range(out.size):
        out[i] = zero_state(t[i], c[i], e0[i], de0[i])[which]


@dataclass(frozen=True, slots=True)
class ZeroForcing(ForcingFunction):
    """Conventional sliding-mode control: f(t) = 0 in (2).

    Parameters
    ----------
    c : float or ndarray, shape (n,)
        Slope of the sliding surface s = e' + c e, c > 0.
    e0, de0 : float or ndarray, shape (n,)
        Error and error rate at t = 0.

    Notes
    -----
    f = 0 violates condition (C1) unless s(0) = de0 + c e0 = 0: in general the motion starts
    off the surface and has a *reaching phase*, during which the controller's switching term
    enforces the reaching condition

        sigma_i sigma_i' <= -eta_i |sigma_i|,   eta_i > 0,

    so sigma_i reaches 0 in a time of at most |sigma_i(0)| / eta_i, and only then the
    error follows the surface e' = -c e. The ideal sliding response e(t) = e0 exp(-c t)
    therefore exists only when s(0) = 0; :meth:`error` and its derivatives raise
    ``ValueError`` otherwise. :meth:`value` and :meth:`rate` (both zero) always work.
    """

    c: np.ndarray
    e0: np.ndarray
    de0: np.ndarray

    kind = "none"

    def __post_init__(self) -> None:
        self._check_common()

    @property
    def on_surface(self) -> np.ndarray:
        """Whether s(0) = de0 + c e0 = 0 (to rounding), per joint."""
        scale = np.abs(self.de0) + self.c * np.abs(self.e0)
        return np.abs(self.k) <= 1e-12 * np.maximum(scale, 1e-300)

    def _evaluate(self, which: int, t: np.ndarray) -> np.ndarray:
        if which >= 2 and not np.all(self.on_surface):
            raise ValueError(
                "ZeroForcing: the ideal sliding response exists only when s(0) = de0 + c e0 = 0, "
                f"but s(0) = {fmt(self.k)}; unforced GSMC first has a reaching phase "
                "(sigma sigma' <= -eta |sigma|), so use ExponentialForcing or TimeVaryingForcing "
                "for a motion that starts on the surface"
            )
        return broadcast_eval(_zero_eval, which, t, self.c, self.e0, self.de0)
