"""Prescribed-time control with a time-varying gain (Song, Wang, Holloway and Krstic 2017).

Y. Song, Y. Wang, J. Holloway and M. Krstic, "Time-varying feedback for regulation of
normal-form nonlinear systems in prescribed finite time", Automatica 83 (2017) 243-251, scale
the feedback by a function mu(t) that grows without bound as t -> t0 + T, so that the state
reaches 0 at exactly the prescribed T whatever the initial state, with a bounded control.
Per joint i, with e = q - q_d, tau = t - t0 and the scaling mu(tau) = T / (T - tau) of their
paper (their mu with exponent 1)::

    lam(t) = k mu / T = k / (T - tau),      rho(t) = k2 mu / T                                (1)
    s      = e' + lam e                                                                       (2)
    a      = qdd_d - lam e' - lam' e - rho s,   lam' = k mu^2 / T^2                           (3)
    u      = M_hat(q) a + C_hat(q, q') q' + g_hat(q)                                          (4)

With an exact model s' = -rho s, so s = s0 (1 - tau/T)^k2 and, solving (2),

    e(tau) = e0 r^k + s0 T (r^k - r^(k2 + 1)) / (k2 - k + 1),   r = 1 - tau / T   (k2 != k - 1) (5)

**e reaches 0 at exactly tau = T** from any initial state; e' = O(r^(k - 1)), and the command
a - qdd_d = O(r^(k - 2)) + O(r^(k2 - 1)) stays bounded up to T for k >= 2, k2 >= 1 (the range
this class accepts, read off (5)).

**The gain near T (how it is kept safe).** mu is unbounded at T, and in sampled time the loop
gain rho Ts would exceed 1 (the discrete loop goes unstable) just before T. Here the gain
is saturated: mu is held at ``mu_max`` from the instant
tau_sw = T (1 - 1 / mu_max) on (and after T), with lam' = 0 from then: the law becomes the
fixed-gain linear sliding law s = e' + lam_max e, s' = -rho_max s (a nominal exponentially
stable law), while the exact-model error at tau_sw is already |e| = O(mu_max^-k) times the
initial scale. Default mu_max = 100: rho_max Ts = k2 mu_max Ts / T (0.03 at the paper's 12.2 kHz
with T = 0.8 s, k2 = 3).

State layout (length 1): ``[t0]``. Units: T in s, k and k2 dimensionless.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, per_joint, require
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._law import require_model
from .base import Controller

__all__ = ["PrescribedTimeControl", "PrescribedTimeModel", "prescribed_error", "ptc_update"]


def prescribed_error(tau, e0, s0, T: float, k: float, k2: float):
    """Exact-model error (5) of the module at times tau in [0, T] (before the gain saturates).

    Parameters
    ----------
    tau : ndarray, shape (N,)
    e0, s0 : float
        e and s = e' + (k / T) e at tau = 0.
    T, k, k2 : float

    Returns
    -------
    ndarray, shape (N,)
    """
    r = 1.0 - np.asarray(tau, float) / T
    if abs(k2 - k + 1.0) < 1e-12:                                # the degenerate case of (5): r^k log r
        return e0 * r ** k - s0 * T * r ** k * np.log(np.where(r > 0, r, 1.0))
    return e0 * r ** k + s0 * T * (r ** k - r ** (k2 + 1.0)) / (k2 - k + 1.0)


class PrescribedTimeModel(NamedTuple):
    """Compiled model of :class:`PrescribedTimeControl`."""

    T: float
    k: np.ndarray
    k2: np.ndarray
    mu_max: float
    plant: tuple


@jit(inline="always")
def ptc_update(model, pdata, t, q, qd, q_d, qd_d, qdd_d, state, u, diag, a):
    """One period of prescribed-time control, (1)-(4) of the module; diag rows s, mu."""
    n = q.size
    T, mu_max = model.T, model.mu_max
    tau = t - state[0]
    # mu = T / (T - tau) up to mu_max, then held (the saturation of the module notes)
    if tau < T * (1.0 - 1.0 / mu_max):
        mu = T / (T - tau)
        held = False
    else:
        mu = mu_max
        held = True
    for i in range(n):
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        lam = model.k[i] * mu / T                                                         # (1)
        dlam = 0.0 if held else model.k[i] * mu * mu / (T * T)
        s = ed + lam * e                                                                  # (2)
        diag[0, i] = s
        diag[1, i] = mu
        a[i] = qdd_d[i] - lam * ed - dlam * e - model.k2[i] * mu / T * s                 # (3)
    plant_inverse_dynamics(model.plant, pdata, q, qd, qd, a, u)                         # (4)


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    state[0] = t0


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    t0 = state[0]
    ptc_update(model, data[0], t, q, qd, q_d, qd_d, qdd_d, state, u, diag, data[1])
    new_state[0] = t0


@register("controller", "prescribed_time", model=PrescribedTimeModel, state_size=1, make_data=_make_data, init=_init, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class PrescribedTimeControl(Controller):
    """Prescribed-time control: e = 0 at exactly t0 + T (Song, Wang, Holloway and Krstic 2017).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    T : float
        The prescribed time [s], > 0 (default 0.8), counted from the controller's ``init``.
    k : float or ndarray, shape (n,)
        Gain of lam = k / (T - tau), >= 2 (bounded control; default 3).
    k2 : float or ndarray, shape (n,)
        Gain of rho = k2 / (T - tau), >= 1 (default 3).
    mu_max : float
        Saturation of mu = T / (T - tau), > 1 (default 100).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> from tvsmc.control.prescribed_time import PrescribedTimeControl
    >>> PrescribedTimeControl(TwoLinkArm(), T=0.8).T_max
    0.8
    >>> PrescribedTimeControl(TwoLinkArm(), T=0.0)
    Traceback (most recent call last):
    ...
    ValueError: PrescribedTimeControl: T = 0.0 is invalid: must be > 0 [s]
    """

    model: Manipulator
    T: float = param(0.8, unit="s", lo=0, lo_open=True, doc="the prescribed time (Song et al. 2017), at most the run's T")
    k: np.ndarray = param(3.0, kind="joint", lo=2, doc="gain of lam = k / (T - t) (>= 2: bounded torque)")
    k2: np.ndarray = param(3.0, kind="joint", lo=1, doc="gain of rho = k2 / (T - t) (>= 1: bounded torque)")
    mu_max: float = param(100.0, lo=1, lo_open=True, doc="saturation of mu = T / (T - t)")
    _compiled_cache: PrescribedTimeModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "PrescribedTimeControl"
        plant = require_model(o, self.model)
        n = self.model.n
        scal = {}
        for name, ok, allowed in (("T", lambda x: x > 0, "be > 0 [s]"),
                                  ("mu_max", lambda x: x > 1, "be > 1")):
            v = as_float_array(o, name, getattr(self, name))
            if v.ndim != 0:
                raise ValueError(f"{o}: {name} = {v!r} is invalid: must be a number")
            require(ok(v), o, name, float(v), allowed)
            scal[name] = float(v)
        k = per_joint(o, "k", self.k, n, lambda x: x >= 2,
                      "be >= 2 (the prescribed-time torque stays bounded up to T for k >= 2)")
        k2 = per_joint(o, "k2", self.k2, n, lambda x: x >= 1,
                       "be >= 1 (the prescribed-time torque stays bounded up to T for k2 >= 1)")
        for name, v in (*scal.items(), ("k", k), ("k2", k2)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "_compiled_cache", PrescribedTimeModel(scal["T"], k, k2, scal["mu_max"], plant))

    @property
    def T_max(self) -> float:
        """The prescribed time T [s] (e = 0 at t0 + T in the exact-model loop)."""
        return self.T

    @property
    def t_saturate(self) -> float:
        """tau at which mu reaches mu_max and the gain is held: T (1 - 1 / mu_max) [s]."""
        return self.T * (1.0 - 1.0 / self.mu_max)

    @property
    def promise(self) -> tuple[str, float]:
        """(field, value) of the promised settling time [s]: a scenario checks it against its run length."""
        return ("T", self.T)

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 1

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s", "mu")``: the sliding variable (2) and the (saturated) scaling mu."""
        return ("s", "mu")

    def compiled(self) -> PrescribedTimeModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "T": self.T, "k": self.k, "k2": self.k2, "mu_max": self.mu_max}

    def with_gain(self, name: str, value: float, q_ref=None) -> "PrescribedTimeControl":
        """``name = "speed"``: 1 / T [1/s] (T = 1 / value); otherwise a field (:meth:`Controller.with_gain`)."""
        if name == "speed":
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"PrescribedTimeControl: speed = {value!r} is invalid: must be > 0 [1/s]")
            return dataclasses.replace(self, T=1.0 / value)
        return Controller.with_gain(self, name, value, q_ref)

    __eq__ = params_eq
    __hash__ = params_hash
