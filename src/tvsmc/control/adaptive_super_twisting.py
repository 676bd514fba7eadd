"""Adaptive-gain super-twisting sliding-mode control (Shtessel, Taleb and Plestan 2012).

Y. Shtessel, M. Taleb and F. Plestan, "A novel adaptive-gain supertwisting sliding mode
controller: methodology and application", Automatica 48(5) (2012) 759-769. Per joint i,
with e = q - q_d::

    s      = e' + c e                                                                       (1)
    w      = -alpha sig(s)^(1/2) + v,        v' = -beta sgn(s)                              (2)
    alpha' = omega1 sqrt(gamma1 / 2) sgn(|s| - mu)   if alpha > alpha_m,   eta_a otherwise    (3)
    beta   = 2 eps alpha + beta0                                                             (4)
    a      = qdd_d - c e' + w,    u = M_hat(q) a + C_hat(q, q') q' + g_hat(q)                  (5)

(2)-(4) are the paper's (7) and (10) (there beta0 = 0; beta0 >= 0 here lets the designer add
the constant lambda + 4 eps^2 of the paper's Lyapunov matrix). The gains grow while |s| > mu
and shrink once |s| <= mu, so they settle at the smallest values that keep the real sliding
|s| <= mu against a perturbation of unknown bound (the paper's Theorem 1: finite-time reaching
of |s| <= mu for a perturbation with a bounded derivative).

**Lyapunov function.** With zeta = (sig(s)^(1/2), v) and the paper's

    P = [[lambda + 4 eps^2, -2 eps], [-2 eps, 1]],     V0 = zeta^T P zeta,                   (6)

the unperturbed dynamics (exact model: s' = w) give V0' = zeta^T (A^T P + P A) zeta / |s|^(1/2),
A = [[-alpha / 2, 1/2], [-beta, 0]]: V0 is non-increasing whenever A^T P + P A <= 0 for the
current (alpha, beta) -- V0 depends on the state only, not on the gains.

**Discretisation** (as :mod:`tvsmc.control.super_twisting`): v and alpha advance by forward
Euler over the elapsed time with the previous period's s; alpha is kept >= alpha_m / 2 > 0.

State layout (length 1 + 3 n): ``[t_prev, v (n), alpha (n), s_prev (n)]``. Units: s in rad/s,
alpha in (rad/s)^(1/2)/s, beta in rad/s^3, mu in rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint, require
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._law import require_model
from .base import Controller

__all__ = ["AdaptiveSuperTwistingSMC", "ASTModel", "ast_update"]


class ASTModel(NamedTuple):
    """Compiled model of :class:`AdaptiveSuperTwistingSMC` (per-joint arrays of shape (n,))."""

    c: np.ndarray
    alpha0: np.ndarray
    alpha_m: np.ndarray
    rate: np.ndarray          # omega1 sqrt(gamma1 / 2)
    eta_a: np.ndarray
    eps: np.ndarray
    beta0: np.ndarray
    mu: np.ndarray
    plant: tuple


@jit(inner=True)
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit(inline="always")
def ast_init(model, t0, n, state):
    state[0] = t0
    for i in range(n):
        state[1 + i] = 0.0
        state[1 + n + i] = model.alpha0[i]
        state[1 + 2 * n + i] = 0.0


@jit(inline="always")
def ast_update(model, pdata, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, a):
    """One period of adaptive super-twisting SMC, (1)-(5) of the module; diag rows s, v, alpha, beta."""
    n = q.size
    dt = t - state[0]
    for i in range(n):
        s_prev = state[1 + 2 * n + i]
        alpha = state[1 + n + i]
        beta_prev = 2.0 * model.eps[i] * alpha + model.beta0[i]                          # (4)
        v = state[1 + i] - dt * beta_prev * _sgn(s_prev)                                  # (2), forward Euler
        if alpha > model.alpha_m[i]:                                                       # (3)
            alpha = alpha + dt * model.rate[i] * _sgn(abs(s_prev) - model.mu[i])
        else:
            alpha = alpha + dt * model.eta_a[i]
        alpha = max(alpha, 0.5 * model.alpha_m[i])
        c = model.c[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s = ed + c * e                                                                     # (1)
        w = -alpha * math.sqrt(abs(s)) * _sgn(s) + v
        a[i] = qdd_d[i] - c * ed + w                                                       # (5)
        diag[0, i] = s
        diag[1, i] = v
        diag[2, i] = alpha
        diag[3, i] = 2.0 * model.eps[i] * alpha + model.beta0[i]
        new_state[1 + i] = v
        new_state[1 + n + i] = alpha
        new_state[1 + 2 * n + i] = s
    new_state[0] = t
    plant_inverse_dynamics(model.plant, pdata, q, qd, qd, a, u)


def _state_size(model, n):
    return 1 + 3 * n


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    ast_init(model, t0, q.size, state)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    ast_update(model, data[0], t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, data[1])


@register("controller", "adaptive_super_twisting", model=ASTModel, state_size=_state_size, make_data=_make_data, init=_init, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class AdaptiveSuperTwistingSMC(Controller):
    """Adaptive-gain super-twisting SMC on s = e' + c e (Shtessel, Taleb and Plestan 2012).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    c : float or ndarray, shape (n,)
        Slope of the sliding variable [1/s], > 0 (default 10).
    alpha0 : float or ndarray, shape (n,)
        Initial gain alpha(0) [(rad/s)^(1/2)/s], > 0 (default 5).
    alpha_m : float or ndarray, shape (n,)
        Lower threshold alpha_m of (3), > 0 (default 0.5).
    omega1, gamma1 : float or ndarray, shape (n,)
        Adaptation gains of (3), > 0 (default 200, 2: rate omega1 sqrt(gamma1 / 2) = 200).
    eta_a : float or ndarray, shape (n,)
        Growth rate of alpha below alpha_m, > 0 (default 10).
    eps : float or ndarray, shape (n,)
        beta = 2 eps alpha + beta0, eps > 0 (default 1).
    beta0 : float or ndarray, shape (n,)
        Constant part of beta [rad/s^3], >= 0 (default 0, the paper's (10)).
    mu : float or ndarray, shape (n,)
        Width of the real-sliding band |s| <= mu [rad/s], > 0 (default 0.01).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> from tvsmc.control.adaptive_super_twisting import AdaptiveSuperTwistingSMC
    >>> AdaptiveSuperTwistingSMC(TwoLinkArm(), omega1=0.0)
    Traceback (most recent call last):
    ...
    ValueError: AdaptiveSuperTwistingSMC: omega1 = [0., 0.] is invalid: must be > 0 (adaptation gain of (3))
    """

    model: Manipulator
    c: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="slope of s = e' + c e")
    alpha0: np.ndarray = param(5.0, kind="joint", lo=0, lo_open=True, doc="initial gain alpha(0)")
    alpha_m: np.ndarray = param(0.5, kind="joint", lo=0, lo_open=True, doc="threshold alpha_m of the adaptation")
    omega1: np.ndarray = param(200.0, kind="joint", lo=0, lo_open=True, doc="adaptation gain omega1 (Shtessel et al. 2012 (10))")
    gamma1: np.ndarray = param(2.0, kind="joint", lo=0, lo_open=True, doc="adaptation gain gamma1 (Shtessel et al. 2012 (10))")
    eta_a: np.ndarray = param(10.0, kind="joint", lo=0, lo_open=True, doc="growth rate of alpha below alpha_m")
    eps: np.ndarray = param(1.0, kind="joint", lo=0, lo_open=True, doc="beta = 2 eps alpha + beta0")
    beta0: np.ndarray = param(0.0, kind="joint", unit="rad/s^3", lo=0, doc="constant part of beta")
    mu: np.ndarray = param(0.01, kind="joint", unit="rad/s", lo=0, lo_open=True, doc="real-sliding band |s| <= mu")
    _compiled_cache: ASTModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "AdaptiveSuperTwistingSMC"
        plant = require_model(o, self.model)
        n = self.model.n
        pos = lambda x: x > 0  # noqa: E731
        vals = {"c": per_joint(o, "c", self.c, n, pos, "be > 0 [1/s]"),
                "alpha0": per_joint(o, "alpha0", self.alpha0, n, pos, "be > 0 [(rad/s)^(1/2)/s]"),
                "alpha_m": per_joint(o, "alpha_m", self.alpha_m, n, pos, "be > 0 [(rad/s)^(1/2)/s]"),
                "omega1": per_joint(o, "omega1", self.omega1, n, pos, "be > 0 (adaptation gain of (3))"),
                "gamma1": per_joint(o, "gamma1", self.gamma1, n, pos, "be > 0 (adaptation gain of (3))"),
                "eta_a": per_joint(o, "eta_a", self.eta_a, n, pos, "be > 0 (adaptation gain of (3))"),
                "eps": per_joint(o, "eps", self.eps, n, pos, "be > 0 (beta = 2 eps alpha + beta0)"),
                "beta0": per_joint(o, "beta0", self.beta0, n, lambda x: x >= 0, "be >= 0 [rad/s^3]"),
                "mu": per_joint(o, "mu", self.mu, n, pos, "be > 0 [rad/s]")}
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        rate = vals["omega1"] * np.sqrt(vals["gamma1"] / 2.0)
        require(np.isfinite(rate), o, "omega1", vals["omega1"], "be finite")
        object.__setattr__(self, "_compiled_cache", ASTModel(
            vals["c"], vals["alpha0"], vals["alpha_m"], rate, vals["eta_a"], vals["eps"], vals["beta0"], vals["mu"],
            plant))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 1 + 3 * self.n

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s", "v", "alpha", "beta")``: the sliding variable, the integral state and the two gains."""
        return ("s", "v", "alpha", "beta")

    def compiled(self) -> ASTModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, **{k: getattr(self, k) for k in
                                        ("c", "alpha0", "alpha_m", "omega1", "gamma1", "eta_a", "eps", "beta0", "mu")}}

    __eq__ = params_eq
    __hash__ = params_hash
