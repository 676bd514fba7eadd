"""Terminal sliding-mode control (Man, Paplinski and Wu 1994).

Per joint i, with e = q - q_d and odd positive integers q < p::

    s  = e' + beta sig(e)^(q/p)                                        (terminal sliding variable)
    a  = qdd_d - beta (q/p) max(|e|, e_min)^(q/p - 1) e' - K s - eta sat(s / phi)
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q) - Gamma sat(s / phi),   gamma_i = D_i + sum_j |H_ij| P_j

sig(x)^r = sign(x) |x|^r (:func:`tvsmc.control._fracpow.spow`). Z. Man, A. P. Paplinski and
H. R. Wu, "A robust MIMO terminal sliding mode control scheme for rigid robotic manipulators",
IEEE Trans. Automatic Control 39(12) (1994) 2464-2469: on s = 0, e' = -beta sig(e)^(q/p) and
e reaches 0 in the finite time |e(t_r)|^(1 - q/p) / (beta (1 - q/p)).

With an exact model, u gives e'' = a, so s' = -K s - eta sat(s / phi): s reaches the boundary
layer in finite time (s(0) != 0 for a step: a reaching phase).

**The singularity.** The equivalent control contains |e|^(q/p - 1) e', which is unbounded as
e -> 0 with e' != 0 (the defect that Feng, Yu and Man 2002 removed with the nonsingular
surface, :mod:`tvsmc.control.nonsingular_terminal`). Man et al. do not treat it; here, as
documented, the factor is evaluated at max(|e|, e_min) (``e_min`` > 0, default 1e-3 rad,
about one count of the paper's 8192-count encoder), so the command is bounded by
beta (q/p) e_min^(q/p - 1) |e'| and exact wherever |e| >= e_min.

The switching term is at the acceleration level, multiplied by M_hat (as in Feng et al.
2002): eta [rad/s^2] must bound the acceleration-level uncertainty M^-1 (model error + d).
Stateless (state_size 0).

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
from ._fracpow import apow, spow
from ._law import (D_DOC, P_DOC, SWITCHING, odd_exponent, parameter_bounds, require_model, robust_law_data,
                   robust_model_torque, switch, uncertain_columns)
from .base import Controller

__all__ = ["TerminalSMC", "TSMCModel", "tsmc_update"]


class TSMCModel(NamedTuple):
    """Compiled model of :class:`TerminalSMC`."""

    sign_mode: bool
    r: float                 # q / p, in (0, 1)
    beta: np.ndarray
    K: np.ndarray
    eta: np.ndarray
    phi: np.ndarray
    D: np.ndarray
    P: np.ndarray            # (m,)
    e_min: float
    plant: tuple
    cols: np.ndarray         # (k,) int64: the j with P_j > 0, the only columns of H that gamma weighs


@jit(inline="always")
def tsmc_update(model, pdata, q, qd, q_d, qd_d, qdd_d, u, diag, a, H, gamma, HB):
    """One period of terminal SMC (module docstring); diag row 0 is s."""
    n = q.size
    r, e_min, sign_mode = model.r, model.e_min, model.sign_mode
    beta_, K, eta, phi = model.beta, model.K, model.eta, model.phi
    for i in range(n):
        beta = beta_[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s = ed + beta * spow(e, r)
        diag[0, i] = s
        factor = apow(max(abs(e), e_min), r - 1.0)
        a[i] = qdd_d[i] - beta * r * factor * ed - K[i] * s - eta[i] * switch(s, phi[i], sign_mode)
    robust_model_torque(model.plant, pdata, q, qd, a, model.P, model.cols, model.D, H, HB, u, gamma)
    for i in range(n):
        u[i] -= gamma[i] * switch(diag[0, i], phi[i], sign_mode)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    tsmc_update(model, data[0], q, qd, q_d, qd_d, qdd_d, u, diag, data[1], data[2], data[3], data[4])


@register("controller", "terminal", model=TSMCModel, state_size=0, make_data=robust_law_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class TerminalSMC(Controller):
    """Terminal SMC, s = e' + beta sig(e)^(q/p) (Man, Paplinski and Wu 1994).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    beta : float or ndarray, shape (n,)
        Gain of the terminal term [rad^(1 - q/p) / s], > 0.
    p, q : int
        Odd positive integers with 0 < q/p < 1 (default 5, 3).
    K : float or ndarray, shape (n,)
        Linear reaching gain [1/s], >= 0.
    eta : float or ndarray, shape (n,)
        Switching gain [rad/s^2], > 0 (the main gain).
    phi : float or ndarray, shape (n,)
        Boundary layer [rad/s], >= 0 (0: sign function).
    e_min : float
        Regularisation of the singular factor |e|^(q/p - 1) [rad], > 0 (default 1e-3).
    D : float or ndarray, shape (n,)
        Disturbance bounds [N m], >= 0 (paper: (0.10, 0.02)).
    P : dict or ndarray, shape (m,)
        Bounds |p_hat_j - p_j| <= P_j by parameter name, >= 0 (paper: {"m_p": 0.1}).
    switching : {"sat", "sign"}
    """

    model: Manipulator
    beta: np.ndarray = param(5.0, kind="joint", lo=0, lo_open=True, doc="gain of s = e' + beta sig(e)^(q/p) (Man, Paplinski and Wu 1994)")
    p: int = param(5, kind="int", lo=1, doc="odd integer p of the power q/p < 1")
    q: int = param(3, kind="int", lo=1, doc="odd integer q < p")
    K: np.ndarray = param(5.0, kind="joint", unit="1/s", lo=0, doc="linear reaching gain (acceleration level)")
    eta: np.ndarray = param(20.0, kind="joint", unit="rad/s^2", lo=0, lo_open=True, doc="switching gain (acceleration level)")
    phi: np.ndarray = param(0.2, kind="joint", unit="rad/s", lo=0, doc="boundary layer of sat(s / phi) (0: sign function)")
    e_min: float = param(1e-3, unit="rad", lo=0, lo_open=True, doc="the singular factor |e|^(q/p - 1) is evaluated at max(|e|, e_min)")
    D: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0, doc=D_DOC)
    P: object = param({}, kind="table", unit="SI", lo=0, doc=P_DOC)
    switching: str = param("sat", kind="str", choices=("sat", "sign"), doc="switching term: sat(s / phi) or sgn(s)")
    _compiled_cache: TSMCModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "TerminalSMC"
        plant = require_model(o, self.model, regressor=True)
        n = self.model.n
        odd_exponent(o, self.p, self.q, 1.0, float("inf"), "the power of e is q/p with q < p")
        if self.switching not in SWITCHING:
            raise ValueError(f"{o}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        vals = {"beta": per_joint(o, "beta", self.beta, n, lambda a: a > 0, "be > 0"),
                "K": per_joint(o, "K", self.K, n, lambda a: a >= 0, "be >= 0 [1/s]"),
                "eta": per_joint(o, "eta", self.eta, n, lambda a: a > 0, "be > 0 [rad/s^2]"),
                "phi": per_joint(o, "phi", self.phi, n, lambda a: a >= 0, "be >= 0 (0 = sign function) [rad/s]")}
        e_min = float(per_joint(o, "e_min", self.e_min, 1, lambda a: a > 0, "be > 0 [rad]")[0])
        vals["D"] = per_joint(o, "D", self.D, n, lambda a: a >= 0, "be >= 0 [N m]")
        vals["P"] = parameter_bounds(o, self.P, self.model.parameter_names)
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "e_min", e_min)
        object.__setattr__(self, "_compiled_cache", TSMCModel(
            SWITCHING[self.switching] == 1, self.q / self.p, vals["beta"], vals["K"], vals["eta"], vals["phi"], vals["D"], vals["P"], e_min,
            plant, uncertain_columns(vals["P"])))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the terminal sliding variable."""
        return ("s",)

    def compiled(self) -> TSMCModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "beta": self.beta, "p": self.p, "q": self.q, "K": self.K, "eta": self.eta,
                "phi": self.phi, "D": self.D, "P": dict(zip(self.model.parameter_names, self.P.tolist())), "e_min": self.e_min, "switching": self.switching}

    __eq__ = params_eq
    __hash__ = params_hash
