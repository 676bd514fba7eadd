"""Levant and Livne's robust exact filtering differentiator, in a homogeneous discrete form.

**Continuous filtering differentiator** (A. Levant and M. Livne, "Robust exact filtering
differentiators", European Journal of Control 55 (2020) 33-44): differentiation
order n, filtering order nf >= 1, total order N = n + nf; with w_1 the innovation,

    w_m'      = -kap_(m-1) L^(m/(N+1)) |w_1|^((N-m+1)/(N+1)) sign(w_1) + w_(m+1),   m = 1..nf-1
    w_nf'     = -kap_(nf-1) L^(nf/(N+1)) |w_1|^((n+1)/(N+1)) sign(w_1) + z_0 - f
    z_j'      = -kap_(nf+j) L^((nf+j+1)/(N+1)) |w_1|^((n-j)/(N+1)) sign(w_1) + z_(j+1),  j = 0..n

(z_(n+1) = 0), with kap the gains of the standard differentiator of order N
(:func:`tvsmc.hardware.differentiator.levant_gains`: the filtering differentiator is the N-th
order differentiator of the nf-times integrated signal, whose integrals w need not be formed).
For |f^(n+1)| <= L it is exact after a finite transient, it keeps the standard accuracy
|z_i - f^(i)| <= mu_i L^(i/(n+1)) eps^((n-i+1)/(n+1)) under a bounded noise of size eps, and
it also filters out noise whose nf-fold integrals are small (high-frequency noise of any
amplitude; Levant and Livne 2020). Valid for N <= 5 with the standard gains.

**Discrete form** used here (:func:`fd_step`): the z chain exactly as in Livne and Levant
(2014), with Taylor-like terms; the w chain (integrals of z_0 - f, no Taylor structure) by the
explicit Euler rule (our reading of Levant and Livne 2020's discrete form: the
Taylor terms belong to the z chain only; see the accuracy tests). With sampling step tau and
e_k = w_1(t_k),

    w_m(t_(k+1))  = w_m + tau (w_(m+1) - kap_(m-1) L^(m/(N+1)) |e_k|^((N-m+1)/(N+1)) sign(e_k))
    w_nf(t_(k+1)) = w_nf + tau (z_0 - f_k - kap_(nf-1) ...)
    z_j(t_(k+1))  = sum_(l=j..n) z_l tau^(l-j)/(l-j)! - tau kap_(nf+j) L^((nf+j+1)/(N+1)) |e_k|^((n-j)/(N+1)) sign(e_k)

Every term has the homogeneity weight of its left-hand side (w_m weight N + 2 - m, z_j weight
n + 1 - j, tau weight 1), so the scheme is homogeneous and, like the standard one, accurate to
O(L tau^(n-i+1)) without noise (exact only asymptotically) and to O(eps^((n-i+1)/(n+1))) with it.

**As a sensor** (:func:`filtering_measure`): as :mod:`tvsmc.hardware.differentiator`'s, fed by
the quantised encoder angle; reports z_1(t_k), then steps; starts at w = 0, z = (q(0), 0, ...).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, require, require_int
from ..control._fracpow import spow
from .base import Sensor
from .differentiator import MAX_ORDER, _encoder_step, _per_joint_L, effective_gains
from .encoder import encoder_angle

__all__ = ["filtering_gains", "fd_step", "fd_run", "FilteringSensorModel", "filtering_make_data", "filtering_measure",
           "FilteringDifferentiator"]


def filtering_gains(order: int, filtering_order: int, L) -> np.ndarray:
    """Effective gains of :func:`fd_step` per joint, shape (m, N + 1), N = order + filtering_order.

    Parameters
    ----------
    order : int
        Differentiation order n >= 0.
    filtering_order : int
        Filtering order nf >= 1 (N = n + nf <= 5).
    L : ndarray, shape (m,)
        Lipschitz constants of f^(n) (> 0).
    """
    N = int(order) + int(filtering_order)
    if int(filtering_order) < 1 or N > MAX_ORDER:
        raise ValueError(f"filtering_gains: filtering_order = {filtering_order!r} is invalid: must be >= 1 with "
                         f"order + filtering_order <= {MAX_ORDER} (order = {order!r})")
    return effective_gains(N, L)


@jit(inner=True)
def fd_step(x, nf, f, tau, g):
    """One step of the discrete filtering differentiator (module notes), in place.

    Parameters
    ----------
    x : ndarray, shape (N + 1,)
        State (w_1 ... w_nf, z_0 ... z_n) at t_k in, at t_(k+1) out.
    nf : int
        Filtering order (>= 1).
    f : float
        The sample f(t_k).
    tau : float
        Sampling step [s].
    g : ndarray, shape (N + 1,)
        Effective gains (:func:`filtering_gains`).
    """
    N = x.size - 1
    n = N - nf
    e = x[0]
    for m in range(nf):
        # x_m reads x_(m+1) (and f): ascending m overwrites in place
        nxt = x[m + 1] - f if m == nf - 1 else x[m + 1]
        x[m] = x[m] + tau * (nxt - g[m] * spow(e, (N - m) / (N + 1)))
    for j in range(n + 1):
        acc = 0.0
        c = 1.0
        for l in range(j, n + 1):
            acc += x[nf + l] * c
            c *= tau / (l - j + 1)
        x[nf + j] = acc - tau * g[nf + j] * spow(e, (n - j) / (N + 1))


@jit
def fd_run(f, nf, tau, g, x0, out):
    """Run :func:`fd_step` over samples ``f`` (T,) from ``x0``; the state at t_k into ``out`` (T, N+1)."""
    x = x0.copy()
    for k in range(f.size):
        for j in range(x.size):
            out[k, j] = x[j]
        fd_step(x, nf, f[k], tau, g)


# ------------------------------------------------------------------------------ sensor component
class FilteringSensorModel(NamedTuple):
    """Compiled filtering-differentiator sensor: encoder step delta [rad], nf, gains (n, N + 1)."""

    delta: float
    nf: int
    g: np.ndarray


def filtering_make_data(model, q0):
    """Per joint i: ``data[i] = (q(0), w_1 ... w_nf, z_0 ... z_n)``, w = 0, z = (q(0), 0, ..., 0)."""
    n = q0.size
    data = np.zeros((n, model.g.shape[1] + 1))
    for i in range(n):
        data[i, 0] = q0[i]
        data[i, 1 + model.nf] = q0[i]
    return data


def filtering_measure(model, data, k, t, Ts, q, qd, u, qm, qdm):
    """The encoder angle and z_1 at t_k; then the step of :func:`fd_step` with that angle."""
    nf = model.nf
    for i in range(q.size):
        y = encoder_angle(q[i], data[i, 0], model.delta)
        qm[i] = y
        x = data[i, 1:]
        qdm[i] = x[nf + 1]
        fd_step(x, nf, y, Ts, model.g[i])


@register("sensor", "filtering_differentiator", model=FilteringSensorModel, make_data=filtering_make_data,
          measure=filtering_measure)
@dataclass(frozen=True, slots=True, eq=False)
class FilteringDifferentiator(Sensor):
    """Encoders, and joint rates from Levant and Livne's filtering differentiator (module notes).

    Parameters
    ----------
    counts_per_rev : int or None
        Encoder counts per revolution after quadrature (default 8192); None: exact angles.
    order : int
        Differentiation order n >= 1 (default 2).
    filtering_order : int
        Filtering order nf >= 1 (default 1), with order + filtering_order <= 5.
    L : float or ndarray, shape (n_joints,)
        Bound on |q^(order+1)| per joint [rad/s^(order+1)], > 0 (default 2000).

    Examples
    --------
    >>> FilteringDifferentiator(order=3, filtering_order=3)
    Traceback (most recent call last):
    ...
    ValueError: FilteringDifferentiator: filtering_order = 3 is invalid: must be an integer in [1, 2] (order + filtering_order <= 5, order = 3)
    """

    counts_per_rev: int | None = param(8192, kind="int", lo=1, allow_false=True,
                                       doc="encoder counts per revolution after quadrature (false: exact angles)")
    order: int = param(2, kind="int", lo=1, hi=MAX_ORDER - 1, doc="differentiation order n")
    filtering_order: int = param(1, kind="int", lo=1, hi=MAX_ORDER - 1,
                                 doc="filtering order nf (Levant and Livne 2020), order + filtering_order <= 5")
    L: np.ndarray = param(2000.0, kind="joint", unit="rad/s^(order+1)", lo=0, lo_open=True,
                          doc="bound L on |q^(order+1)| per joint")

    def __post_init__(self) -> None:
        o = "FilteringDifferentiator"
        _encoder_step(o, self.counts_per_rev)
        require_int(o, "order", self.order, 1, MAX_ORDER - 1)
        hi = MAX_ORDER - self.order
        if not (not isinstance(self.filtering_order, bool) and isinstance(self.filtering_order, (int, np.integer))
                and 1 <= self.filtering_order <= hi):
            raise ValueError(f"{o}: filtering_order = {self.filtering_order!r} is invalid: must be an integer in "
                             f"[1, {hi}] (order + filtering_order <= {MAX_ORDER}, order = {self.order})")
        arr = as_float_array(o, "L", self.L)
        require(arr > 0, o, "L", arr, "be > 0 [rad/s^(order+1)]")
        object.__setattr__(self, "L", float(arr) if arr.ndim == 0 else arr)   # a scalar: every joint

    def compiled(self, n: int) -> FilteringSensorModel:
        o = "FilteringDifferentiator"
        L = _per_joint_L(o, self.L, n, "rad/s^(order+1)")
        return FilteringSensorModel(_encoder_step(o, self.counts_per_rev), self.filtering_order,
                                    filtering_gains(self.order, self.filtering_order, L))

    __eq__ = params_eq
    __hash__ = params_hash
