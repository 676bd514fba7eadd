"""Levant's arbitrary-order robust exact differentiator, in the homogeneous discrete form.

**Continuous differentiator** (A. Levant, "Higher-order sliding modes, differentiation and
output-feedback control", Int. J. Control 76 (2003) 924-941, the recursive form). For a
signal f whose n-th derivative is L-Lipschitz (|f^(n+1)| <= L), the n-th order differentiator

    z_0' = v_0,  v_0 = -lam_n L^(1/(n+1)) |z_0 - f|^(n/(n+1)) sign(z_0 - f) + z_1
    z_i' = v_i,  v_i = -lam_(n-i) L^(1/(n-i+1)) |z_i - v_(i-1)|^((n-i)/(n-i+1)) sign(z_i - v_(i-1)) + z_(i+1)
    z_n' = -lam_0 L sign(z_n - v_(n-1))

gives z_i = f^(i) exactly after a finite transient; under a bounded noise of size eps,
|z_i - f^(i)| <= mu_i L^(i/(n+1)) eps^((n-i+1)/(n+1)) (Levant 2003). The gains are
Levant's (2003) sequence lam = (1.1, 1.5, 2, 3, 5, 8), valid for n <= 5
(:data:`LAM_RECURSIVE`).

**Non-recursive form** (A. Levant, "Homogeneity approach to high-order sliding mode design",
Automatica 41 (2005) 823-830): expanding v_(i-1) gives, with e = z_0 - f,

    z_j' = -kap_j L^((j+1)/(n+1)) |e|^((n-j)/(n+1)) sign(e) + z_(j+1),   j = 0..n (z_(n+1) = 0)

with kap_j = lt_(n-j), lt_n = lam_n and lt_i = lam_i lt_(i+1)^(i/(i+1)) (:func:`levant_gains`;
for n = 2: kap = (2, 2.12, 1.1); n = 3: (3, 4.16, 3.06, 1.1), the values printed by Levant 2005).

**Discrete form** (M. Livne and A. Levant, "Proper discretization of homogeneous
differentiators", Automatica 50 (2014) 2007-2014): with sampling step tau and samples
f_k = f(t_k),

    z_j(t_(k+1)) = sum_(l=j..n) z_l(t_k) tau^(l-j) / (l-j)!
                   - tau kap_j L^((j+1)/(n+1)) |e_k|^((n-j)/(n+1)) sign(e_k),    e_k = z_0(t_k) - f_k

(:func:`hd_step`). The Taylor-like terms keep the scheme homogeneous, so it keeps the
continuous differentiator's accuracy orders: |z_i - f^(i)| <= mu_i L rho^(n-i+1) with
rho = max(tau, (eps / L)^(1/(n+1))) (Livne and Levant 2014). Without noise the
discrete scheme is therefore exact only asymptotically, to O(L tau^(n-i+1)), not to round-off:
the sign term switches at every sample and leaves a residual of the size of one correction,
tau kap_j L^((j+1)/(n+1)) |e|^((n-j)/(n+1)) with |e| ~ L tau^(n+1). Even a polynomial of degree
<= n started on it (a fixed point in exact arithmetic: the Taylor terms are exact and e_k = 0)
drifts into that band, because the fractional power amplifies the round-off of e_k. With
L = 0 the corrections vanish and the scheme is the Taylor predictor, exact on such polynomials.

**As a sensor** (:func:`levant_measure`): fed by the quantised encoder angle
(:func:`tvsmc.hardware.encoder.encoder_angle`, an error of at most delta / 2: eps = delta / 2);
at period k it reports the encoder angle and z_1(t_k) (the state before the sample of t_k is
used, Livne and Levant's z(t_k)), then advances the state with that sample over tau = Ts. The
state starts at (q(0), 0, ..., 0): the arm at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, require, require_int
from ..control._fracpow import spow
from .base import Sensor
from .encoder import encoder_angle

__all__ = ["LAM_RECURSIVE", "MAX_ORDER", "levant_gains", "effective_gains", "hd_step", "hd_run", "LevantSensorModel",
           "levant_make_data", "levant_measure", "LevantDifferentiator"]

#: Levant's (2003) gains lam_0 ... lam_5 of the recursive form (for orders n <= 5).
LAM_RECURSIVE = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)
#: The largest differentiator order with published standard gains.
MAX_ORDER = len(LAM_RECURSIVE) - 1


def levant_gains(order: int) -> np.ndarray:
    """Gains kap_0 ... kap_n of the non-recursive differentiator of order n (module notes).

    Parameters
    ----------
    order : int
        Differentiator order n, 0 <= n <= 5 (n = 0 is a first-order sliding-mode filter).

    Returns
    -------
    ndarray, shape (n + 1,)
        kap_j multiplies L^((j+1)/(n+1)) |e|^((n-j)/(n+1)) sign(e) in the equation of z_j.
    """
    n = int(order)
    if not 0 <= n <= MAX_ORDER:
        raise ValueError(f"levant_gains: order = {order!r} is invalid: must be an integer in [0, {MAX_ORDER}]")
    lt = [0.0] * (n + 1)
    lt[n] = LAM_RECURSIVE[n]
    for i in range(n - 1, -1, -1):
        lt[i] = LAM_RECURSIVE[i] * lt[i + 1] ** (i / (i + 1))
    return np.array([lt[n - j] for j in range(n + 1)])


def effective_gains(order: int, L) -> np.ndarray:
    """kap_j L^((j+1)/(n+1)) per joint: the gains :func:`hd_step` reads.

    Parameters
    ----------
    order : int
    L : ndarray, shape (m,)
        Lipschitz constants of f^(n) per joint (> 0).

    Returns
    -------
    ndarray, shape (m, n + 1)
    """
    kap = levant_gains(order)
    n = int(order)
    L = np.asarray(L, dtype=float)
    return np.ascontiguousarray(kap[None, :] * L[:, None] ** (np.arange(1, n + 2) / (n + 1))[None, :])


@jit(inner=True)
def hd_step(z, f, tau, g):
    """One step of the homogeneous discrete differentiator (Livne and Levant 2014), in place.

    Parameters
    ----------
    z : ndarray, shape (n + 1,)
        State z_0 ... z_n at t_k in, at t_(k+1) out (estimates of f, f', ..., f^(n)).
    f : float
        The sample f(t_k).
    tau : float
        Sampling step t_(k+1) - t_k [s].
    g : ndarray, shape (n + 1,)
        Effective gains kap_j L^((j+1)/(n+1)) (:func:`effective_gains`).
    """
    n = z.size - 1
    e = z[0] - f
    for j in range(n + 1):
        # z_j reads z_j ... z_n only, so ascending j can overwrite in place
        acc = 0.0
        c = 1.0
        for m in range(j, n + 1):
            acc += z[m] * c
            c *= tau / (m - j + 1)
        z[j] = acc - tau * g[j] * spow(e, (n - j) / (n + 1))


@jit
def hd_run(f, tau, g, z0, out):
    """Run :func:`hd_step` over samples ``f`` (T,) from state ``z0``; estimates at t_k into ``out`` (T, n+1).

    ``out[k]`` is the state at t_k, before the sample f_k is used (what a loop reads at t_k).
    """
    z = z0.copy()
    for k in range(f.size):
        for j in range(z.size):
            out[k, j] = z[j]
        hd_step(z, f[k], tau, g)


# ------------------------------------------------------------------------------ sensor component
class LevantSensorModel(NamedTuple):
    """Compiled differentiator sensor: encoder step delta [rad] (0: exact angles), gains (n, order + 1)."""

    delta: float
    g: np.ndarray


def levant_make_data(model, q0):
    """Per joint i: ``data[i] = (q(0), z_0 ... z_n)``, z started at (q(0), 0, ..., 0) (at rest)."""
    n = q0.size
    data = np.zeros((n, model.g.shape[1] + 1))
    for i in range(n):
        data[i, 0] = q0[i]
        data[i, 1] = q0[i]
    return data


def levant_measure(model, data, k, t, Ts, q, qd, u, qm, qdm):
    """The encoder angle and z_1 at t_k; then the step of :func:`hd_step` with that angle."""
    for i in range(q.size):
        y = encoder_angle(q[i], data[i, 0], model.delta)
        qm[i] = y
        z = data[i, 1:]
        qdm[i] = z[1]
        hd_step(z, y, Ts, model.g[i])


def _encoder_step(owner: str, counts_per_rev) -> float:
    require_int(owner, "counts_per_rev", counts_per_rev, or_none=True)
    return 0.0 if counts_per_rev is None else 2.0 * math.pi / counts_per_rev


def _per_joint_L(owner: str, L, n: int, unit: str) -> np.ndarray:
    arr = as_float_array(owner, "L", L)
    require(arr > 0, owner, "L", arr, f"be > 0 [{unit}]")
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{owner}: L has shape {arr.shape}, expected a scalar or ({n},) for {n} joints")
    return arr


@register("sensor", "differentiator", model=LevantSensorModel, make_data=levant_make_data, measure=levant_measure)
@dataclass(frozen=True, slots=True, eq=False)
class LevantDifferentiator(Sensor):
    """Encoders, and joint rates from Levant's robust exact differentiator (module notes).

    Parameters
    ----------
    counts_per_rev : int or None
        Encoder counts per revolution after quadrature (default 8192); None: exact angles.
    order : int
        Differentiator order n in [1, 5] (default 2): estimates of q, q', ..., q^(n).
    L : float or ndarray, shape (n_joints,)
        Bound on |q^(order+1)| per joint [rad/s^(order+1)], > 0 (default 2000).

    Examples
    --------
    >>> LevantDifferentiator(order=0)
    Traceback (most recent call last):
    ...
    ValueError: LevantDifferentiator: order = 0 is invalid: must be an integer in [1, 5]
    """

    counts_per_rev: int | None = param(8192, kind="int", lo=1, allow_false=True,
                                       doc="encoder counts per revolution after quadrature (false: exact angles)")
    order: int = param(2, kind="int", lo=1, hi=MAX_ORDER,
                       doc="differentiator order n (Levant 2003; gains 1.1, 1.5, 2, 3, 5, 8)")
    L: np.ndarray = param(2000.0, kind="joint", unit="rad/s^(order+1)", lo=0, lo_open=True,
                          doc="bound L on |q^(order+1)| (Lipschitz constant of q^(order)) per joint")

    def __post_init__(self) -> None:
        o = "LevantDifferentiator"
        _encoder_step(o, self.counts_per_rev)
        require_int(o, "order", self.order, 1, MAX_ORDER)
        arr = as_float_array(o, "L", self.L)
        require(arr > 0, o, "L", arr, "be > 0 [rad/s^(order+1)]")
        object.__setattr__(self, "L", float(arr) if arr.ndim == 0 else arr)   # a scalar: every joint

    def compiled(self, n: int) -> LevantSensorModel:
        L = _per_joint_L("LevantDifferentiator", self.L, n, "rad/s^(order+1)")
        return LevantSensorModel(_encoder_step("LevantDifferentiator", self.counts_per_rev), effective_gains(self.order, L))

    __eq__ = params_eq
    __hash__ = params_hash
