"""Fractional powers of signed quantities, safe at 0 and near it (no NaN, no overflow).

Terminal sliding-mode laws are written with signed powers ``sig(x)^a = sign(x) |x|^a``
(Man, Paplinski and Wu 1994; Feng, Yu and Man 2002; Yang and Yang 2011). Written naively,
``x ** a`` is NaN for x < 0 and fractional a, ``0.0 ** a`` is inf for a < 0, and ``|x|^a``
overflows for large |x| and a > 1. :func:`spow` and :func:`apow` are total functions on the
finite floats:

* ``spow(0, a) = 0`` for a > 0 and ``spow(x, 0) = sign(x)``; ``apow(0, a) = 0`` for a > 0 and
  ``apow(x, 0) = 1``;
* the magnitude is computed as exp(a log|x|) and capped at :data:`POW_MAX` (1e300), so a
  negative power near 0 (the singular factor of terminal SMC) or a large power of a large
  |x| returns a large finite number instead of inf (for a < 0 at x = 0 exactly: the cap);
* NaN in, NaN out (a sensor fault must not be hidden).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["spow", "apow", "signed_power", "POW_MAX"]

#: Cap on |x|^a: large and finite (its square still overflows, so use results linearly).
POW_MAX = 1e300
_LOG_MAX = math.log(POW_MAX)


@jit(inner=True)
def apow(x, a):
    """|x|^a for finite x and real a, capped at POW_MAX; apow(0, a) = 0 for a > 0, 1 for a = 0."""
    if x != x:
        return x
    ax = abs(x)
    if a == 0.0:
        return 1.0
    if ax == 0.0:
        return 0.0 if a > 0.0 else POW_MAX
    la = a * math.log(ax)
    if la >= _LOG_MAX:
        return POW_MAX
    return math.exp(la)


@jit(inner=True)
def spow(x, a):
    """sign(x) |x|^a (the signed power sig(x)^a), capped at +-POW_MAX; spow(0, a) = 0."""
    if x != x:
        return x
    if x == 0.0:
        return 0.0
    r = apow(x, a)
    return r if x > 0.0 else -r


@jit
def _spow_array(x, a, out):
    for i in range(x.size):
        out[i] = spow(x[i], a)


def signed_power(x, a) -> np.ndarray:
    """sign(x) |x|^a elementwise (:func:`spow` from NumPy).

    Parameters
    ----------
    x : array_like, any shape
    a : float
        The power (any real; a < 0 is singular at 0 and is capped at POW_MAX there).

    Returns
    -------
    ndarray, the shape of x

    Examples
    --------
    >>> signed_power([-8.0, 0.0, 8.0], 1.0 / 3.0).round(12).tolist()
    [-2.0, 0.0, 2.0]
    """
    arr = np.asarray(x, dtype=float)
    a = float(a)
    if not math.isfinite(a):
        raise ValueError(f"signed_power: a = {a!r} is invalid: must be a finite number")
    out = np.empty(arr.size)
    _spow_array(np.ascontiguousarray(arr).reshape(-1), a, out)
    return out.reshape(arr.shape)
