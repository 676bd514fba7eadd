"""Super-twisting sliding-mode control on a linear sliding variable (Levant 1993), per joint.

Per joint i, with e = q - q_d::

    s  = e' + c e                                                  (sliding variable)
    w  = -k1 sig(s)^(1/2) + z,        z' = -k2 sgn(s)                (super-twisting)
    a  = qdd_d - c e' + w
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q)                    (model-based equivalent control)

A. Levant, "Sliding order and sliding accuracy in sliding mode control", Int. J. Control 58(6)
(1993) 1247-1263 (the super-twisting algorithm). With an exact model and an acceleration-level
perturbation rho(t) (e'' = a + rho), s' = -k1 sig(s)^(1/2) + z + rho; if |rho'| <= L,
s = s' = 0 is reached in finite time for k2 > L and k1 large enough; Levant (2003, Int. J.
Control 76, "Higher-order sliding modes, differentiation and output-feedback control")
recommends k1 = 1.5 sqrt(L), k2 = 1.1 L. The integral state z absorbs a slowly varying
perturbation, which a linear law in s cannot (it leaves s ~ rho / gain).

**Discretisation** (stated, and the one the loop and ``step`` use): z is advanced by the
explicit (forward) Euler rule over the elapsed time, z_k = z_(k-1) - (t_k - t_(k-1)) k2
sgn(s_(k-1)), with z_0 = 0; the command at t_k uses z_k and s_k. The discrete-time accuracy
is |s| = O(Ts^2) for the ideal system (Levant 1993).

``discretisation = "implicit"`` (B. Brogliato, A. Polyakov and D. Efimov, IEEE TAC 65 (2020)
3707-3713; :func:`tvsmc.control._implicit.implicit_super_twisting`): s and the switch are
taken at the next sample, h = t_k - t_(k-1): z_(k+1) = z_k - h k2 xi, xi in Sgn(s_(k+1)) with
s_(k+1) = s_k + h (-k1 sig(s_(k+1))^(1/2) + z_(k+1)), and the command uses w = -k1
sig(s_(k+1))^(1/2) + z_(k+1); the state's z is then z_(k+1) (diag row z the same).

State layout (length 1 + 2 n): ``[t_prev, z (n), s_prev (n)]``. Units: s in rad/s, k1 in
(rad/s)^(1/2) / s, k2 in rad/s^3.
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
from .._validation import per_joint
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._implicit import DISCRETISATIONS, check_discretisation, implicit_super_twisting
from ._law import require_model
from .base import Controller

__all__ = ["SuperTwistingSMC", "STModel", "st_update"]


class STModel(NamedTuple):
    """Compiled model of :class:`SuperTwistingSMC`."""

    c: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    plant: tuple
    implicit: bool = False   # the implicit step of Brogliato, Polyakov and Efimov (2020)


@jit(inner=True)
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit(inline="always")
def st_init(t0, n, state):
    state[0] = t0
    for i in range(2 * n):
        state[1 + i] = 0.0


@jit(inline="always")
def st_update(model, pdata, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, a):
    """One period of super-twisting SMC (module docstring); diag rows: s, z."""
    n = q.size
    dt = t - state[0]
    c_, k1, k2 = model.c, model.k1, model.k2
    for i in range(n):
        c = c_[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s = ed + c * e
        if model.implicit:
            s1, z, _ = implicit_super_twisting(s, state[1 + i], dt, k1[i], k2[i])
            w = -k1[i] * math.sqrt(abs(s1)) * _sgn(s1) + z
        else:
            z = state[1 + i] - dt * k2[i] * _sgn(state[1 + n + i])    # forward Euler of z' = -k2 sgn(s)
            w = -k1[i] * math.sqrt(abs(s)) * _sgn(s) + z
        a[i] = qdd_d[i] - c * ed + w
        diag[0, i] = s
        diag[1, i] = z
        new_state[1 + i] = z
        new_state[1 + n + i] = s
    new_state[0] = t
    plant_inverse_dynamics(model.plant, pdata, q, qd, qd, a, u)


def _state_size(model, n):
    return 1 + 2 * n


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    st_init(t0, q.size, state)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    st_update(model, data[0], t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, data[1])


@register("controller", "super_twisting", model=STModel, state_size=_state_size, make_data=_make_data, init=_init,
          update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class SuperTwistingSMC(Controller):
    """Super-twisting SMC on s = e' + c e with model-based equivalent control (Levant 1993).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    c : float or ndarray, shape (n,)
        Slope of the sliding variable [1/s], > 0 (the main gain).
    k1 : float or ndarray, shape (n,)
        Gain of the sig(s)^(1/2) term [(rad/s)^(1/2)/s], > 0.
    k2 : float or ndarray, shape (n,)
        Gain of the integral sign term [rad/s^3], > 0 (> L, the bound on the perturbation's rate).
    discretisation : {"explicit", "implicit"}
        Forward Euler of z with the switch at the current sample (default), or the implicit
        step of Brogliato, Polyakov and Efimov 2020 (module notes).

    Examples
    --------
    >>> from tvsmc import SuperTwistingSMC, TwoLinkArm
    >>> SuperTwistingSMC(TwoLinkArm(), k2=0.0)
    Traceback (most recent call last):
    ...
    ValueError: SuperTwistingSMC: k2 = [0., 0.] is invalid: must be > 0 [rad/s^3]
    """

    model: Manipulator
    c: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="slope of s = e' + c e")
    k1: np.ndarray = param(15.0, kind="joint", unit="(rad/s)^(1/2)/s", lo=0, lo_open=True,
                           doc="gain of -k1 sig(s)^(1/2) (Levant 1993; 1.5 sqrt(L) for |perturbation rate| <= L)")
    k2: np.ndarray = param(110.0, kind="joint", unit="rad/s^3", lo=0, lo_open=True, doc="gain of z' = -k2 sgn(s) (1.1 L)")
    discretisation: str = param("explicit", kind="str", choices=DISCRETISATIONS,
                                doc="explicit (forward Euler) or implicit (Brogliato, Polyakov and Efimov 2020) "
                                    "super-twisting step")
    _compiled_cache: STModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "SuperTwistingSMC"
        plant = require_model(o, self.model)
        n = self.model.n
        check_discretisation(o, self.discretisation)
        vals = {"c": per_joint(o, "c", self.c, n, lambda a: a > 0, "be > 0 [1/s]"),
                "k1": per_joint(o, "k1", self.k1, n, lambda a: a > 0, "be > 0 [(rad/s)^(1/2)/s]"),
                "k2": per_joint(o, "k2", self.k2, n, lambda a: a > 0, "be > 0 [rad/s^3]")}
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_compiled_cache", STModel(vals["c"], vals["k1"], vals["k2"], plant,
                                                              self.discretisation == "implicit"))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 1 + 2 * self.n

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s", "z")``: the sliding variable and the super-twisting integral state."""
        return ("s", "z")

    def compiled(self) -> STModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "c": self.c, "k1": self.k1, "k2": self.k2, "discretisation": self.discretisation}

    def with_gain(self, name: str, value: float, q_ref=None) -> "SuperTwistingSMC":
        """``name = "L"``: the perturbation-rate bound, k1 = 1.5 sqrt(L), k2 = 1.1 L (Levant 2003);
        otherwise a field (:meth:`Controller.with_gain`)."""
        if name == "L":
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"SuperTwistingSMC: L = {value!r} is invalid: must be > 0 [rad/s^3]")
            return dataclasses.replace(self, k1=1.5 * math.sqrt(value), k2=1.1 * value)
        return Controller.with_gain(self, name, value, q_ref)

    __eq__ = params_eq
    __hash__ = params_hash
