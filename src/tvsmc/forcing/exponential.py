"""REA-GSMC: the exponential forcing function of robust eigenvalue assignment, (7), (8)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import jit
from .base import ForcingFunction, broadcast_eval

__all__ = ["ExponentialForcing", "rea_state"]


@jit(inner=True)
def rea_state(t, c, e0, de0):
    """(f, f', e, e', e'') of REA-GSMC at time t >= 0 for one joint, (7), (8).

    f = k exp(-c t); e = (e0 + k t) exp(-c t): a double eigenvalue at -c.
    """
    k = de0 + c * e0
    ex = math.exp(-c * t)
    f = k * ex
    fd = -c * k * ex
    e = (e0 + k * t) * ex
    ed = (de0 - c * k * t) * ex
    edd = c * (c * k * t - k - de0) * ex
    return f, fd, e, ed, edd


@jit
def _rea_eval(which, t, c, e0, de0, out):
    """out[i] = component ``which`` of :func:`rea_state` at element i (flat arrays)."""
    for i in range(out.size):
        out[i] = rea_state(t[i], c[i], e0[i], de0[i])[which]


@dataclass(frozen=True, slots=True)
class ExponentialForcing(ForcingFunction):
    """REA-GSMC forcing f(t) = k exp(-c t), k = de0 + c e0 (paper eq. (7)).

    Parameters
    ----------
    c : float or ndarray, shape (n,)
        Slope of the switching function (2), c > 0 [1/s].
    e0, de0 : float or ndarray, shape (n,)
        Error and error rate at t = 0.

    Notes
    -----
    The ideal sliding motion e' = -c e + f has the double eigenvalue -c (8)::

        e(t) = e0 exp(-c t) + k t exp(-c t)

    so e tends to zero only as t -> infinity (no finite-time convergence).

    Examples
    --------
    >>> from tvsmc import ExponentialForcing
    >>> fn = ExponentialForcing(c=10.0, e0=-1.0, de0=0.0)
    >>> float(fn.error(0.1))  # (-1 - 10*0.1) exp(-1)
    -0.7357588823428847
    """

    c: np.ndarray
    e0: np.ndarray
    de0: np.ndarray

    kind = "exponential"

    def __post_init__(self) -> None:
        self._check_common()

    def _evaluate(self, which: int, t: np.ndarray) -> np.ndarray:
        return broadcast_eval(_rea_eval, which, t, self.c, self.e0, self.de0)
