"""Gao's discrete-time reaching law with model-based equivalent control, per joint.

W. Gao, Y. Wang and A. Homaifa, "Discrete-time variable structure control systems", IEEE Trans.
Industrial Electronics 42 (1995) 117-122. The reaching law (their eq. (9)), for a sample period T::

    s(k+1) - s(k) = -q T s(k) - eps T sgn(s(k)),        q > 0, eps > 0, 1 - q T > 0

With s = e' + lam e (e = q - q_d) and the model of the arm, the command that imposes it to
first order in T (the Euler step of s' = -q s - eps sgn(s)) is::

    a = qdd_d - lam e' - q s - eps sgn(s)
    u = M_hat(q) a + C_hat(q, q') q' + g_hat(q)

(the period T cancels: the law is static, state_size 0). Gao et al. (1995) prove that s
reaches, in finitely many steps, the quasi-sliding-mode band

    |s(k)| <= Delta = eps T / (1 - q T)

and stays in it; the steady zigzag of the nominal law is the 2-cycle s, -s with
|s| = eps T / (2 - q T) (from s = -((1 - q T) s - eps T)). With the sampled continuous plant
(zero-order hold) the band holds up to O(T^2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._law import require_model
from .base import Controller

__all__ = ["GaoReachingLaw", "GaoModel", "gao_band"]


class GaoModel(NamedTuple):
    """Compiled model of :class:`GaoReachingLaw` (per-joint arrays (n,))."""

    lam: np.ndarray
    q: np.ndarray
    eps: np.ndarray
    plant: tuple


def gao_band(q, eps, T):
    """The quasi-sliding-mode band Delta = eps T / (1 - q T) of Gao et al. (1995).

    Parameters
    ----------
    q, eps : float or ndarray, shape (n,)
    T : float
        Sample period [s], with q T < 1.
    """
    q = np.asarray(q, dtype=float)
    if np.any(q * T >= 1.0):
        raise ValueError(f"gao_band: T = {T!r} is invalid: must satisfy q T < 1 (q = {q.tolist()})")
    return np.asarray(eps, dtype=float) * T / (1.0 - q * T)


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    a = data[1]
    lam, qq, eps = model.lam, model.q, model.eps
    for i in range(q.size):
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s = ed + lam[i] * e
        sg = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
        a[i] = qdd_d[i] - lam[i] * ed - qq[i] * s - eps[i] * sg     # s' = -q s - eps sgn(s), Gao et al. (9)
        diag[0, i] = s
    plant_inverse_dynamics(model.plant, data[0], q, qd, qd, a, u)


@register("controller", "gao", model=GaoModel, state_size=0, make_data=_make_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class GaoReachingLaw(Controller):
    """Gao's discrete reaching law on s = e' + lam e with model-based equivalent control (Gao et al. 1995).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    lam : float or ndarray, shape (n,)
        Slope of the sliding variable [1/s], > 0.
    q : float or ndarray, shape (n,)
        Exponential reaching rate [1/s], > 0 (q Ts < 1 for the band of Gao et al.).
    eps : float or ndarray, shape (n,)
        Constant reaching rate [rad/s^2], > 0: the band is eps Ts / (1 - q Ts).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> GaoReachingLaw(TwoLinkArm(), eps=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: GaoReachingLaw: eps = [-1., -1.] is invalid: must be > 0 [rad/s^2]
    """

    model: Manipulator
    lam: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="slope of s = e' + lam e")
    q: np.ndarray = param(20.0, kind="joint", unit="1/s", lo=0, lo_open=True,
                          doc="exponential reaching rate q of s(k+1) - s(k) = -q T s - eps T sgn(s) (Gao et al. 1995)")
    eps: np.ndarray = param(5.0, kind="joint", unit="rad/s^2", lo=0, lo_open=True,
                            doc="constant reaching rate eps; quasi-sliding band eps T / (1 - q T)")
    _compiled_cache: GaoModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "GaoReachingLaw"
        plant = require_model(o, self.model)
        n = self.model.n
        vals = {"lam": per_joint(o, "lam", self.lam, n, lambda a: a > 0, "be > 0 [1/s]"),
                "q": per_joint(o, "q", self.q, n, lambda a: a > 0, "be > 0 [1/s]"),
                "eps": per_joint(o, "eps", self.eps, n, lambda a: a > 0, "be > 0 [rad/s^2]")}
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_compiled_cache", GaoModel(vals["lam"], vals["q"], vals["eps"], plant))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the sliding variable s = e' + lam e."""
        return ("s",)

    def compiled(self) -> GaoModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "lam": self.lam, "q": self.q, "eps": self.eps}

    __eq__ = params_eq
    __hash__ = params_hash
