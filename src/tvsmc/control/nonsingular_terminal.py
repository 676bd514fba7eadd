"""Nonsingular terminal sliding-mode control (Feng, Yu and Man 2002).

Per joint i, with e = q - q_d and odd positive integers p, q with 1 < p/q < 2::

    s  = e + (1 / beta) sig(e')^(p/q)                                          (NTSM surface)
    a  = qdd_d - beta (q/p) sig(e')^(2 - p/q) - K s - eta sat(s / phi)
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q) - Gamma sat(s / phi),   gamma_i = D_i + sum_j |H_ij| P_j

sig(x)^r = sign(x) |x|^r. Y. Feng, X. Yu and Z. Man, "Non-singular terminal sliding mode
control of rigid manipulators", Automatica 38 (2002) 2159-2167, eqs. (8)-(12): the power
2 - p/q lies in (0, 1), so the command is bounded everywhere (no singularity at e = 0 with
e' != 0, unlike :mod:`tvsmc.control.terminal`).

With an exact model (e'' = a), for K = 0 and the sign function (their Theorem 1):

* reaching: s s' = -(p eta / (q beta)) |e'|^(p/q - 1) |s|, so s reaches 0 in finite time
  (:func:`ntsmc_reaching_bound` makes the bound explicit for a start at rest);
* sliding: on s = 0, e' = -beta^(q/p) sig(e)^(q/p) and e reaches 0 after
  t_s = p |e(t_r)|^(1 - q/p) / (beta^(q/p) (p - q)) (:func:`ntsmc_sliding_time`).

Units: s is in rad, K in 1/s^2, eta in rad/s^2, phi in rad. Stateless (state_size 0).

Robust terms (as in every sliding law of the package): eta sat(s / phi) at the acceleration level
(Feng et al. 2002's form, eta [rad/s^2]) and Gamma sat(s / phi) at the torque level with
gamma_i = D_i + sum_j |H_ij| P_j, H = H(q, q', q', a) the model's regressor (as GSMC (6)),
which covers the payload error and the disturbance bound of spec section 6.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint
from ..plants.base import Manipulator
from ._fracpow import spow
from ._law import (D_DOC, P_DOC, SWITCHING, odd_exponent, parameter_bounds, require_model, robust_law_data,
                   robust_model_torque, switch, uncertain_columns)
from .base import Controller

__all__ = ["NonsingularTerminalSMC", "NTSMCModel", "ntsmc_update", "ntsmc_sliding_time", "ntsmc_reaching_bound"]


class NTSMCModel(NamedTuple):
    """Compiled model of :class:`NonsingularTerminalSMC`."""

    sign_mode: bool
    r: float                 # p / q, in (1, 2)
    beta: np.ndarray
    K: np.ndarray
    eta: np.ndarray
    phi: np.ndarray
    D: np.ndarray
    P: np.ndarray            # (m,)
    plant: tuple
    cols: np.ndarray         # (k,) int64: the j with P_j > 0, the only columns of H that gamma weighs


@jit(inline="always")
def ntsmc_update(model, pdata, q, qd, q_d, qd_d, qdd_d, u, diag, a, H, gamma, HB):
    """One period of NTSMC (module docstring); diag row 0 is s."""
    n = q.size
    r, sign_mode = model.r, model.sign_mode
    beta_, K, eta, phi = model.beta, model.K, model.eta, model.phi
    for i in range(n):
        beta = beta_[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s = e + spow(ed, r) / beta
        diag[0, i] = s
        a[i] = qdd_d[i] - beta * spow(ed, 2.0 - r) / r - K[i] * s - eta[i] * switch(s, phi[i], sign_mode)
    robust_model_torque(model.plant, pdata, q, qd, a, model.P, model.cols, model.D, H, HB, u, gamma)
    for i in range(n):
        u[i] -= gamma[i] * switch(diag[0, i], phi[i], sign_mode)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    ntsmc_update(model, data[0], q, qd, q_d, qd_d, qdd_d, u, diag, data[1], data[2], data[3], data[4])


def ntsmc_sliding_time(e_r, beta: float, p: int, q: int):
    """Time from e(t_r) to e = 0 on s = 0: p |e_r|^(1 - q/p) / (beta^(q/p) (p - q)) (Feng et al. 2002)."""
    return p * np.abs(np.asarray(e_r, dtype=float)) ** (1.0 - q / p) / (beta ** (q / p) * (p - q))


def ntsmc_reaching_bound(s0: float, beta: float, p: int, q: int, eta: float, n_grid: int = 2000) -> float:
    """Upper bound on the reaching time of s = 0 from rest (e'(0) = 0), exact model, K = 0, sgn.

    From Feng et al.'s reaching inequality: while s > 0 and |e'| < v* = (eta p / (beta q))^(q/(2q - p)),
    e'' = beta (q/p) |e'|^(2 - p/q) - eta < 0, so |e'| grows monotonically; it passes any
    v1 < v* before v1 / (eta - beta (q/p) v1^(2 - p/q)), after which
    s' <= -(p eta / (q beta)) v1^(p/q - 1). Hence, minimised over v1 in (0, v*),

        t_r <= v1 / (eta - beta (q/p) v1^(2 - p/q)) + |s0| q beta / (p eta v1^(p/q - 1)).
    """
    r = p / q
    vstar = (eta * r / beta) ** (1.0 / (2.0 - r))
    v1 = vstar * np.linspace(1e-4, 1.0 - 1e-4, n_grid)
    t1 = v1 / (eta - beta / r * v1 ** (2.0 - r))
    t2 = abs(s0) * beta / (r * eta * v1 ** (r - 1.0))
    return float(np.min(t1 + t2))


@register("controller", "nonsingular_terminal", model=NTSMCModel, state_size=0, make_data=robust_law_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class NonsingularTerminalSMC(Controller):
    """Nonsingular terminal SMC, s = e + (1/beta) sig(e')^(p/q) (Feng, Yu and Man 2002).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    beta : float or ndarray, shape (n,)
        Gain of the surface [(rad/s)^(p/q) / rad], > 0.
    p, q : int
        Odd positive integers with 1 < p/q < 2 (default 5, 3).
    K : float or ndarray, shape (n,)
        Linear reaching gain [1/s^2], >= 0 (0: the published law).
    eta : float or ndarray, shape (n,)
        Switching gain [rad/s^2], > 0 (the main gain); must bound the acceleration-level
        uncertainty (Feng et al.: l_g + eta).
    phi : float or ndarray, shape (n,)
        Boundary layer [rad], >= 0 (0: sign function).
    D : float or ndarray, shape (n,)
        Disturbance bounds [N m], >= 0 (paper: (0.10, 0.02)).
    P : dict or ndarray, shape (m,)
        Bounds |p_hat_j - p_j| <= P_j by parameter name, >= 0 (paper: {"m_p": 0.1}).
    switching : {"sat", "sign"}

    Examples
    --------
    >>> import numpy as np
    >>> from tvsmc import NonsingularTerminalSMC, TwoLinkArm
    >>> ctl = NonsingularTerminalSMC(TwoLinkArm(payload=0.2), beta=10.0, p=5, q=3)
    >>> NonsingularTerminalSMC(TwoLinkArm(), p=7, q=3)
    Traceback (most recent call last):
    ...
    ValueError: NonsingularTerminalSMC: p/q = 7/3 = 2.33333 is invalid: must satisfy 1 < p/q < 2 (the power of e' is p/q)
    """

    model: Manipulator
    beta: np.ndarray = param(10.0, kind="joint", lo=0, lo_open=True, doc="gain of s = e + (1/beta) sig(e')^(p/q) (Feng, Yu and Man 2002)")
    p: int = param(5, kind="int", lo=1, doc="odd integer p, 1 < p/q < 2")
    q: int = param(3, kind="int", lo=1, doc="odd integer q")
    K: np.ndarray = param(0.0, kind="joint", unit="1/s^2", lo=0, doc="linear reaching gain (acceleration level; 0: the published law)")
    eta: np.ndarray = param(20.0, kind="joint", unit="rad/s^2", lo=0, lo_open=True, doc="switching gain (acceleration level)")
    phi: np.ndarray = param(0.03, kind="joint", unit="rad", lo=0, doc="boundary layer of sat(s / phi) (0: sign function)")
    D: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0, doc=D_DOC)
    P: object = param({}, kind="table", unit="SI", lo=0, doc=P_DOC)
    switching: str = param("sat", kind="str", choices=("sat", "sign"), doc="switching term: sat(s / phi) or sgn(s)")
    _compiled_cache: NTSMCModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "NonsingularTerminalSMC"
        plant = require_model(o, self.model, regressor=True)
        n = self.model.n
        odd_exponent(o, self.p, self.q, 1.0, 2.0, "the power of e' is p/q")
        if self.switching not in SWITCHING:
            raise ValueError(f"{o}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        vals = {"beta": per_joint(o, "beta", self.beta, n, lambda a: a > 0, "be > 0"),
                "K": per_joint(o, "K", self.K, n, lambda a: a >= 0, "be >= 0 [1/s^2]"),
                "eta": per_joint(o, "eta", self.eta, n, lambda a: a > 0, "be > 0 [rad/s^2]"),
                "phi": per_joint(o, "phi", self.phi, n, lambda a: a >= 0, "be >= 0 (0 = sign function) [rad]")}
        vals["D"] = per_joint(o, "D", self.D, n, lambda a: a >= 0, "be >= 0 [N m]")
        vals["P"] = parameter_bounds(o, self.P, self.model.parameter_names)
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_compiled_cache", NTSMCModel(
            SWITCHING[self.switching] == 1, self.p / self.q, vals["beta"], vals["K"], vals["eta"], vals["phi"], vals["D"], vals["P"], plant, uncertain_columns(vals["P"])))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the nonsingular terminal sliding variable [rad]."""
        return ("s",)

    def compiled(self) -> NTSMCModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "beta": self.beta, "p": self.p, "q": self.q, "K": self.K, "eta": self.eta,
                "phi": self.phi, "D": self.D, "P": dict(zip(self.model.parameter_names, self.P.tolist())), "switching": self.switching}

    __eq__ = params_eq
    __hash__ = params_hash
