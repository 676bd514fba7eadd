"""Fixed-time sliding-mode control (Polyakov 2012; nonsingular second-order form of Zuo 2015).

Per joint i, with e = q - q_d, 0 < a1 < 1 < b1 and 0 < a2 < 1 < b2::

    s   = e' + phi(e),       phi(e) = alpha1 sig(e)^a1 + beta1 sig(e)^b1       for |e| >= eps   (1)
                             phi(e) = alpha1 (l1 e + l2 sig(e)^2) + beta1 sig(e)^b1  for |e| < eps (2)
    l1  = (2 - a1) eps^(a1 - 1),  l2 = (a1 - 1) eps^(a1 - 2)                                    (3)
    a   = qdd_d - phi'(e) e' - alpha2 sig(s)^a2 - beta2 sig(s)^b2                             (4)
    u   = M_hat(q) a + C_hat(q, q') q' + g_hat(q)                                              (5)

sig(x)^r = sign(x) |x|^r. The bound is Lemma 1 of A. Polyakov, "Nonlinear feedback design for
fixed-time stabilization of linear control systems", IEEE Trans. Automatic Control 57(8) (2012)
2106-2110: if V' <= -alpha V^a - beta V^b with 0 < a < 1 < b, then V = 0 after at most

    T(alpha, a, beta, b) = 1 / (alpha (1 - a)) + 1 / (beta (b - 1)),                          (6)

whatever V(0). With an exact model, (4)-(5) give s' = -alpha2 sig(s)^a2 - beta2 sig(s)^b2, so
s = 0 after at most T2 = T(alpha2, a2, beta2, b2) (V = |s|); on s = 0 with |e| >= eps,
e' = -alpha1 sig(e)^a1 - beta1 sig(e)^b1 and |e| falls to eps after at most T1 = T(alpha1, a1,
beta1, b1). Hence ``T_max = T1 + T2`` (the larger over the joints): **|e| <= eps by T_max,
from any initial state** (exact model, continuous time); inside |e| < eps the motion on s = 0 is
e' = -alpha1 (l1 + l2 |e|) e - beta1 sig(e)^b1, at least exponential with rate alpha1 eps^(a1-1).

**The singularity and its removal.** The term phi'(e) e' of (4) contains alpha1 a1 |e|^(a1 - 1) e',
unbounded as e -> 0 with e' != 0. Z. Zuo, "Non-singular fixed-time terminal sliding mode
control of non-linear systems", IET Control Theory Appl. 9(4) (2015) 545-552, replaces the
fractional term near the origin by the C^1 continuation (2)-(3) (equal value and slope at
|e| = eps), so phi' is bounded by alpha1 (2 - a1) eps^(a1 - 1) + beta1 b1 |e|^(b1 - 1) there.
Zuo switches to (1) on s = 0 as well; in sampled time s is never exactly 0, so here the switch
is on |e| alone (the surface is then C^1 in e and continuous in time).

Stateless (state_size 0). Units: alpha1 [rad^(1-a1)/s], beta1 [rad^(1-b1)/s], alpha2
[(rad/s)^(1-a2)/s], beta2 [(rad/s)^(1-b2)/s], eps [rad].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint, require
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._fracpow import apow, spow
from ._law import require_model
from .base import Controller

__all__ = ["FixedTimeSMC", "FixedTimeModel", "fixed_time_bound", "fts_update"]


def fixed_time_bound(alpha, a, beta, b):
    """Polyakov (2012) Lemma 1, eq. (6) of the module: 1 / (alpha (1 - a)) + 1 / (beta (b - 1)) [s].

    Parameters
    ----------
    alpha, beta : float or ndarray, > 0
    a : float or ndarray, in (0, 1)
    b : float or ndarray, > 1

    Returns
    -------
    float or ndarray (broadcast shape)
    """
    return 1.0 / (np.asarray(alpha, float) * (1.0 - np.asarray(a, float))) \
        + 1.0 / (np.asarray(beta, float) * (np.asarray(b, float) - 1.0))


class FixedTimeModel(NamedTuple):
    """Compiled model of :class:`FixedTimeSMC` (per-joint arrays of shape (n,))."""

    a1: np.ndarray
    b1: np.ndarray
    alpha1: np.ndarray
    beta1: np.ndarray
    a2: np.ndarray
    b2: np.ndarray
    alpha2: np.ndarray
    beta2: np.ndarray
    eps: np.ndarray
    l1: np.ndarray
    l2: np.ndarray
    plant: tuple


@jit(inline="always")
def fts_update(model, pdata, q, qd, q_d, qd_d, qdd_d, u, diag, a):
    """One period of fixed-time SMC, (1)-(5) of the module; diag row 0 is s."""
    n = q.size
    for i in range(n):
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        a1, b1, al1, be1 = model.a1[i], model.b1[i], model.alpha1[i], model.beta1[i]
        ae = abs(e)
        if ae >= model.eps[i]:                                                    # (1)
            phi = al1 * spow(e, a1)
            dphi = al1 * a1 * apow(e, a1 - 1.0)
        else:                                                                     # (2)-(3)
            phi = al1 * (model.l1[i] * e + model.l2[i] * e * ae)
            dphi = al1 * (model.l1[i] + 2.0 * model.l2[i] * ae)
        phi += be1 * spow(e, b1)
        dphi += be1 * b1 * apow(e, b1 - 1.0)
        s = ed + phi
        diag[0, i] = s
        a[i] = qdd_d[i] - dphi * ed - model.alpha2[i] * spow(s, model.a2[i]) - model.beta2[i] * spow(s, model.b2[i])
    plant_inverse_dynamics(model.plant, pdata, q, qd, qd, a, u)                 # (5)


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    fts_update(model, data[0], q, qd, q_d, qd_d, qdd_d, u, diag, data[1])


_EXPONENTS = {"a1": (0.0, 1.0), "a2": (0.0, 1.0), "b1": (1.0, np.inf), "b2": (1.0, np.inf)}


@register("controller", "fixed_time", model=FixedTimeModel, state_size=0, make_data=_make_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class FixedTimeSMC(Controller):
    """Nonsingular fixed-time SMC (Polyakov 2012; Zuo 2015); settling bound :attr:`T_max`.

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    a1, b1 : float or ndarray, shape (n,)
        Exponents of the sliding surface, 0 < a1 < 1 < b1 (default 0.5, 1.5).
    alpha1, beta1 : float or ndarray, shape (n,)
        Gains of the sliding surface, > 0 (default 10, 10: T1 = 0.4 s).
    a2, b2 : float or ndarray, shape (n,)
        Exponents of the reaching law, 0 < a2 < 1 < b2 (default 0.5, 1.5).
    alpha2, beta2 : float or ndarray, shape (n,)
        Gains of the reaching law, > 0 (default 10, 10: T2 = 0.4 s).
    eps : float or ndarray, shape (n,)
        Radius of the nonsingular continuation (2) [rad], > 0 (default 1e-3).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> from tvsmc.control.fixed_time import FixedTimeSMC
    >>> round(FixedTimeSMC(TwoLinkArm()).T_max, 12)
    0.8
    >>> round(FixedTimeSMC.for_settling_time(TwoLinkArm(), 0.5).T_max, 12)
    0.5
    >>> FixedTimeSMC(TwoLinkArm(), a1=1.0)
    Traceback (most recent call last):
    ...
    ValueError: FixedTimeSMC: a1 = [1., 1.] is invalid: must be in (0, 1) (Polyakov 2012 Lemma 1: 0 < a1 < 1 < b1)
    """

    model: Manipulator
    a1: np.ndarray = param(0.5, kind="joint", lo=0, hi=1, lo_open=True, hi_open=True,
                           doc="exponent a1 of the surface alpha1 sig(e)^a1 (Polyakov 2012 Lemma 1: 0 < a1 < 1)")
    b1: np.ndarray = param(1.5, kind="joint", lo=1, lo_open=True, doc="exponent b1 of the surface beta1 sig(e)^b1 (b1 > 1)")
    alpha1: np.ndarray = param(10.0, kind="joint", unit="rad^(1-a1)/s", lo=0, lo_open=True, doc="surface gain alpha1")
    beta1: np.ndarray = param(10.0, kind="joint", unit="rad^(1-b1)/s", lo=0, lo_open=True, doc="surface gain beta1")
    a2: np.ndarray = param(0.5, kind="joint", lo=0, hi=1, lo_open=True, hi_open=True,
                           doc="exponent a2 of the reaching law -alpha2 sig(s)^a2 (0 < a2 < 1)")
    b2: np.ndarray = param(1.5, kind="joint", lo=1, lo_open=True, doc="exponent b2 of the reaching law -beta2 sig(s)^b2 (b2 > 1)")
    alpha2: np.ndarray = param(10.0, kind="joint", lo=0, lo_open=True, doc="reaching gain alpha2")
    beta2: np.ndarray = param(10.0, kind="joint", lo=0, lo_open=True, doc="reaching gain beta2")
    eps: np.ndarray = param(1e-3, kind="joint", unit="rad", lo=0, lo_open=True,
                            doc="radius of the nonsingular continuation of Zuo (2015)")
    _compiled_cache: FixedTimeModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "FixedTimeSMC"
        plant = require_model(o, self.model)
        n = self.model.n
        vals = {}
        for name, (lo, hi) in _EXPONENTS.items():
            span = f"be in ({lo:g}, 1)" if hi == 1.0 else f"be > {lo:g}"
            k = name[1]
            vals[name] = per_joint(o, name, getattr(self, name), n, lambda x, lo=lo, hi=hi: (x > lo) & (x < hi),
                                   f"{span} (Polyakov 2012 Lemma 1: 0 < a{k} < 1 < b{k})")
        for name in ("alpha1", "beta1", "alpha2", "beta2"):
            vals[name] = per_joint(o, name, getattr(self, name), n, lambda x: x > 0, "be > 0")
        vals["eps"] = per_joint(o, "eps", self.eps, n, lambda x: x > 0, "be > 0 [rad]")
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        a1, eps = vals["a1"], vals["eps"]
        l1 = (2.0 - a1) * eps ** (a1 - 1.0)                                          # (3)
        l2 = (a1 - 1.0) * eps ** (a1 - 2.0)
        require(np.isfinite(l1) & np.isfinite(l2), o, "eps", eps, "be large enough that eps^(a1 - 2) is finite")
        object.__setattr__(self, "_compiled_cache", FixedTimeModel(
            vals["a1"], vals["b1"], vals["alpha1"], vals["beta1"], vals["a2"], vals["b2"], vals["alpha2"],
            vals["beta2"], eps, l1, l2, plant))

    @classmethod
    def for_settling_time(cls, model: Manipulator, T: float, split: float = 0.5, **kwargs) -> "FixedTimeSMC":
        """The law whose bound :attr:`T_max` equals ``T``: T1 = (1 - split) T, T2 = split T.

        Each of T1, T2 is shared equally by its two terms of (6): alpha = 2 / (T_k (1 - a)),
        beta = 2 / (T_k (b - 1)). Exponents and ``eps`` are passed through ``kwargs``.
        """
        T = float(T)
        require(np.isfinite(T) and T > 0, "FixedTimeSMC", "T", T, "be > 0 [s]")
        require(0 < split < 1, "FixedTimeSMC", "split", split, "be in (0, 1)")
        ex = {k: np.asarray(kwargs.get(k, cls.__dataclass_fields__[k].default), float) for k in _EXPONENTS}
        T1, T2 = (1.0 - split) * T, split * T
        return cls(model, alpha1=2.0 / (T1 * (1.0 - ex["a1"])), beta1=2.0 / (T1 * (ex["b1"] - 1.0)),
                   alpha2=2.0 / (T2 * (1.0 - ex["a2"])), beta2=2.0 / (T2 * (ex["b2"] - 1.0)), **kwargs)

    @property
    def T_sliding(self) -> np.ndarray:
        """T1 per joint [s]: on s = 0, |e| <= eps after at most T1 (eq. (6))."""
        return fixed_time_bound(self.alpha1, self.a1, self.beta1, self.b1)

    @property
    def T_reaching(self) -> np.ndarray:
        """T2 per joint [s]: s = 0 after at most T2 (eq. (6))."""
        return fixed_time_bound(self.alpha2, self.a2, self.beta2, self.b2)

    @property
    def T_max(self) -> float:
        """Settling-time bound [s]: |e_i| <= eps_i for every joint after max_i (T1_i + T2_i)."""
        return float(np.max(self.T_sliding + self.T_reaching))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the fixed-time sliding variable (1)-(2)."""
        return ("s",)

    def compiled(self) -> FixedTimeModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, **{k: getattr(self, k) for k in
                                        ("a1", "b1", "alpha1", "beta1", "a2", "b2", "alpha2", "beta2", "eps")}}

    def with_gain(self, name: str, value: float, q_ref=None) -> "FixedTimeSMC":
        """``name = "speed"``: 1 / T_max [1/s], the gains of :meth:`for_settling_time` for T_max = 1 / value
        (same exponents, eps, and T2 / T_max share); otherwise a field (:meth:`Controller.with_gain`)."""
        if name == "speed":
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"FixedTimeSMC: speed = {value!r} is invalid: must be > 0 [1/s]")
            split = float(np.max(self.T_reaching / (self.T_sliding + self.T_reaching)))
            return FixedTimeSMC.for_settling_time(self.model, 1.0 / value, split, a1=self.a1, b1=self.b1, a2=self.a2,
                                                  b2=self.b2, eps=self.eps)
        return Controller.with_gain(self, name, value, q_ref)

    __eq__ = params_eq
    __hash__ = params_hash
