"""Predefined-time sliding-mode control (Sanchez-Torres et al. 2018; Jimenez-Rodriguez et al. 2017).

The predefined-time stabilising function of J. D. Sanchez-Torres, D. Gomez-Gutierrez, E. Lopez
and A. G. Loukianov, "A class of predefined-time stable dynamical systems", IMA J. Math.
Control Inf. 35 (2018) i1-i29 (Theorem 2, with 0 < p <= 1, Tc > 0)::

    Phi_T(x) = 1 / (p T) exp(|x|^p) sig(x)^(1 - p)                                          (1)

makes x' = -Phi_T(x) reach x = 0 at exactly t(x0) = T (1 - exp(-|x0|^p)) < T, so T is the
least upper bound of the settling time over all initial states (w = |x|^p obeys
w' = -exp(w) / T). E. Jimenez-Rodriguez, J. D. Sanchez-Torres and A. G. Loukianov, "On optimal
predefined-time stabilization", Int. J. Robust Nonlinear Control 27 (2017) 3620-3642, build the
second-order sliding design from it: per joint i, with e = q - q_d, Tc1 = rho Tc,
Tc2 = (1 - rho) Tc::

    s  = e' + Phi_Tc1(e)                                                                   (2)
    a  = qdd_d - Phi'_Tc1(e) e' - Phi_Tc2(s)                                                (3)
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q)                                            (4)
    Phi'_T(x) = 1 / (p T) exp(|x|^p) (p + (1 - p) |x|^(-p))                                (5)

With an exact model s' = -Phi_Tc2(s): s = 0 at t_r = Tc2 (1 - exp(-|s(0)|^p)) < Tc2, then e = 0
at t_r + Tc1 (1 - exp(-|e(t_r)|^p)) < Tc: **e = 0 before Tc from any initial state** (exact
model, continuous time). Here 0 < p < 1 (p = 1 makes (2) discontinuous at e = 0).

**The singular factor.** |x|^(-p) in (5) is unbounded at e = 0 (the surface is not C^1 there).
As in :mod:`tvsmc.control.terminal`, it is evaluated at max(|e|, e_min) (``e_min`` > 0, default
1e-6 rad): the command is exact wherever |e| >= e_min and bounded everywhere. exp(|x|^p) is
evaluated with |x|^p capped at 700 (no overflow).

Stateless (state_size 0). Units: s in rad/s, Tc in s, e_min in rad.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, per_joint, require
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._fracpow import apow, spow
from ._law import require_model
from .base import Controller

__all__ = ["PredefinedTimeSMC", "PredefinedTimeModel", "predefined_settling_time", "pts_update"]

_EXP_CAP = 700.0


def predefined_settling_time(x0, p: float, T: float):
    """Exact settling time T (1 - exp(-|x0|^p)) of x' = -Phi_T(x) (Sanchez-Torres et al. 2018) [s]."""
    return T * (1.0 - np.exp(-np.abs(np.asarray(x0, float)) ** p))


@jit(inline="always")
def _phi(x, p, T):
    """Phi_T(x) of (1)."""
    ap = apow(x, p)
    return math.exp(min(ap, _EXP_CAP)) * spow(x, 1.0 - p) / (p * T)


class PredefinedTimeModel(NamedTuple):
    """Compiled model of :class:`PredefinedTimeSMC`."""

    p: float
    T1: np.ndarray
    T2: np.ndarray
    e_min: float
    plant: tuple


@jit(inline="always")
def pts_update(model, pdata, q, qd, q_d, qd_d, qdd_d, u, diag, a):
    """One period of predefined-time SMC, (2)-(5) of the module; diag row 0 is s."""
    n = q.size
    p = model.p
    for i in range(n):
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        T1 = model.T1[i]
        s = ed + _phi(e, p, T1)                                                          # (2)
        diag[0, i] = s
        ae = max(abs(e), model.e_min)
        dphi = math.exp(min(apow(e, p), _EXP_CAP)) * (p + (1.0 - p) * apow(ae, -p)) / (p * T1)   # (5)
        a[i] = qdd_d[i] - dphi * ed - _phi(s, p, model.T2[i])                            # (3)
    plant_inverse_dynamics(model.plant, pdata, q, qd, qd, a, u)                        # (4)


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    pts_update(model, data[0], q, qd, q_d, qd_d, qdd_d, u, diag, data[1])


@register("controller", "predefined_time", model=PredefinedTimeModel, state_size=0, make_data=_make_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class PredefinedTimeSMC(Controller):
    """Predefined-time SMC: e = 0 before the design time Tc (Sanchez-Torres et al. 2018).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    Tc : float or ndarray, shape (n,)
        Predefined bound on the settling time [s], > 0 (default 0.8).
    rho : float
        Share of Tc given to the sliding phase, Tc1 = rho Tc, in (0, 1) (default 0.5).
    p : float
        Exponent of (1), 0 < p < 1 (default 0.5).
    e_min : float
        Regularisation of |e|^(-p) in (5) [rad], > 0 (default 1e-6).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> from tvsmc.control.predefined_time import PredefinedTimeSMC
    >>> PredefinedTimeSMC(TwoLinkArm(), Tc=0.8).T_max
    0.8
    >>> PredefinedTimeSMC(TwoLinkArm(), p=1.0)
    Traceback (most recent call last):
    ...
    ValueError: PredefinedTimeSMC: p = 1.0 is invalid: must be in (0, 1) (Sanchez-Torres et al. 2018 (1); p = 1 makes s discontinuous)
    """

    model: Manipulator
    Tc: np.ndarray = param(0.8, kind="joint", unit="s", lo=0, lo_open=True,
                           doc="predefined bound on the settling time (Sanchez-Torres et al. 2018)")
    rho: float = param(0.5, lo=0, hi=1, lo_open=True, hi_open=True, doc="share of Tc for the sliding phase")
    p: float = param(0.5, lo=0, hi=1, lo_open=True, hi_open=True, doc="exponent p of Phi_T (0 < p < 1)")
    e_min: float = param(1e-6, unit="rad", lo=0, lo_open=True, doc="regularisation of |e|^(-p)")
    _compiled_cache: PredefinedTimeModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "PredefinedTimeSMC"
        plant = require_model(o, self.model)
        n = self.model.n
        Tc = per_joint(o, "Tc", self.Tc, n, lambda x: x > 0, "be > 0 [s]")
        scal = {}
        for name, ok, allowed in (
                ("rho", lambda x: (x > 0) & (x < 1), "be in (0, 1)"),
                ("p", lambda x: (x > 0) & (x < 1), "be in (0, 1) (Sanchez-Torres et al. 2018 (1); p = 1 makes s "
                                                  "discontinuous)"),
                ("e_min", lambda x: x > 0, "be > 0 [rad]")):
            v = as_float_array(o, name, getattr(self, name))
            if v.ndim != 0:
                raise ValueError(f"{o}: {name} = {v!r} is invalid: must be a number")
            require(ok(v), o, name, float(v), allowed)
            scal[name] = float(v)
        object.__setattr__(self, "Tc", Tc)
        for k, v in scal.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_compiled_cache", PredefinedTimeModel(
            scal["p"], scal["rho"] * Tc, (1.0 - scal["rho"]) * Tc, scal["e_min"], plant))

    @property
    def T_max(self) -> float:
        """The predefined bound [s]: max over the joints of Tc."""
        return float(np.max(self.Tc))

    @property
    def promise(self) -> tuple[str, float]:
        """(field, value) of the promised settling time [s]: a scenario checks it against its run length."""
        return ("Tc", float(np.max(self.Tc)))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the predefined-time sliding variable (2)."""
        return ("s",)

    def compiled(self) -> PredefinedTimeModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "Tc": self.Tc, "rho": self.rho, "p": self.p, "e_min": self.e_min}

    def with_gain(self, name: str, value: float, q_ref=None) -> "PredefinedTimeSMC":
        """``name = "speed"``: 1 / Tc [1/s] (Tc = 1 / value on every joint); otherwise a field
        (:meth:`Controller.with_gain`)."""
        if name == "speed":
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"PredefinedTimeSMC: speed = {value!r} is invalid: must be > 0 [1/s]")
            return dataclasses.replace(self, Tc=1.0 / value)
        return Controller.with_gain(self, name, value, q_ref)

    __eq__ = params_eq
    __hash__ = params_hash
