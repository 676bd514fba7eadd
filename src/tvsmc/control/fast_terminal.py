"""Nonsingular fast terminal sliding-mode control (Yang and Yang 2011).

Per joint i, with e = q - q_d, 1 < lam2 < 2 and lam1 > lam2::

    s  = e + k1 sig(e)^lam1 + k2 sig(e')^lam2                                    (NFTSM surface)
    a  = qdd_d - (1 + k1 lam1 |e|^(lam1 - 1)) sig(e')^(2 - lam2) / (k2 lam2) - K s - eta sat(s / phi)
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q) - Gamma sat(s / phi),   gamma_i = D_i + sum_j |H_ij| P_j

sig(x)^r = sign(x) |x|^r. L. Yang and J. Yang, "Nonsingular fast terminal sliding-mode
control for nonlinear dynamical systems", Int. J. Robust Nonlinear Control 21 (2011)
1865-1879: the k1 sig(e)^lam1 term speeds up the motion far from the origin (fast terminal),
the k2 sig(e')^lam2 term keeps it nonsingular (2 - lam2 and lam1 - 1 are positive, so the
command is bounded wherever e and e' are). With an exact model, e'' = a and

    s' = -k2 lam2 |e'|^(lam2 - 1) (K s + eta sat(s / phi)),

so s s' <= 0 with equality only at e' = 0, which is not an attractor (as for NTSMC).

Units: s in rad, k1 in rad^(1 - lam1), k2 in rad^(1 - lam2) s^lam2, K in 1/s^2, eta in
rad/s^2, phi in rad. Stateless (state_size 0).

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
from ._law import (D_DOC, P_DOC, SWITCHING, parameter_bounds, require_model, robust_law_data, robust_model_torque,
                   switch, uncertain_columns)
from .base import Controller

__all__ = ["FastTerminalSMC", "FTSMCModel", "ftsmc_update"]


class FTSMCModel(NamedTuple):
    """Compiled model of :class:`FastTerminalSMC`."""

    sign_mode: bool
    lam1: float
    lam2: float
    k1: np.ndarray
    k2: np.ndarray
    K: np.ndarray
    eta: np.ndarray
    phi: np.ndarray
    D: np.ndarray
    P: np.ndarray            # (m,)
    plant: tuple
    cols: np.ndarray         # (k,) int64: the j with P_j > 0, the only columns of H that gamma weighs


@jit(inline="always")
def ftsmc_update(model, pdata, q, qd, q_d, qd_d, qdd_d, u, diag, a, H, gamma, HB):
    """One period of the nonsingular fast terminal SMC (module docstring); diag row 0 is s."""
    n = q.size
    l1, l2, sign_mode = model.lam1, model.lam2, model.sign_mode
    k1_, k2_, K, eta, phi = model.k1, model.k2, model.K, model.eta, model.phi
    for i in range(n):
        k1 = k1_[i]
        k2 = k2_[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s = e + k1 * spow(e, l1) + k2 * spow(ed, l2)
        diag[0, i] = s
        a[i] = qdd_d[i] - (1.0 + k1 * l1 * apow(e, l1 - 1.0)) * spow(ed, 2.0 - l2) / (k2 * l2) \
            - K[i] * s - eta[i] * switch(s, phi[i], sign_mode)
    robust_model_torque(model.plant, pdata, q, qd, a, model.P, model.cols, model.D, H, HB, u, gamma)
    for i in range(n):
        u[i] -= gamma[i] * switch(diag[0, i], phi[i], sign_mode)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    ftsmc_update(model, data[0], q, qd, q_d, qd_d, qdd_d, u, diag, data[1], data[2], data[3], data[4])


@register("controller", "fast_terminal", model=FTSMCModel, state_size=0, make_data=robust_law_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class FastTerminalSMC(Controller):
    """Nonsingular fast terminal SMC, s = e + k1 sig(e)^lam1 + k2 sig(e')^lam2 (Yang and Yang 2011).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    k1, k2 : float or ndarray, shape (n,)
        Gains of the surface, > 0.
    lam1, lam2 : float
        Powers with 1 < lam2 < 2 and lam1 > lam2 (default 2.0, 5/3).
    K : float or ndarray, shape (n,)
        Linear reaching gain [1/s^2], >= 0.
    eta : float or ndarray, shape (n,)
        Switching gain [rad/s^2], > 0 (the main gain).
    phi : float or ndarray, shape (n,)
        Boundary layer [rad], >= 0 (0: sign function).
    D : float or ndarray, shape (n,)
        Disturbance bounds [N m], >= 0 (paper: (0.10, 0.02)).
    P : dict or ndarray, shape (m,)
        Bounds |p_hat_j - p_j| <= P_j by parameter name, >= 0 (paper: {"m_p": 0.1}).
    switching : {"sat", "sign"}
    """

    model: Manipulator
    k1: np.ndarray = param(1.0, kind="joint", lo=0, lo_open=True,
                           doc="gain k1 of s = e + k1 sig(e)^lam1 + k2 sig(e')^lam2 (Yang and Yang 2011)")
    k2: np.ndarray = param(0.1, kind="joint", lo=0, lo_open=True, doc="gain k2 of the nonsingular term")
    lam1: float = param(2.0, lo=1, lo_open=True, doc="power lam1 > lam2")
    lam2: float = param(5.0 / 3.0, lo=1, hi=2, lo_open=True, hi_open=True, doc="power lam2, 1 < lam2 < 2")
    K: np.ndarray = param(0.0, kind="joint", unit="1/s^2", lo=0, doc="linear reaching gain (acceleration level)")
    eta: np.ndarray = param(20.0, kind="joint", unit="rad/s^2", lo=0, lo_open=True, doc="switching gain (acceleration level)")
    phi: np.ndarray = param(0.03, kind="joint", unit="rad", lo=0, doc="boundary layer of sat(s / phi) (0: sign function)")
    D: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0, doc=D_DOC)
    P: object = param({}, kind="table", unit="SI", lo=0, doc=P_DOC)
    switching: str = param("sat", kind="str", choices=("sat", "sign"), doc="switching term: sat(s / phi) or sgn(s)")
    _compiled_cache: FTSMCModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "FastTerminalSMC"
        plant = require_model(o, self.model, regressor=True)
        n = self.model.n
        lam2 = float(per_joint(o, "lam2", self.lam2, 1, lambda a: (a > 1) & (a < 2), "satisfy 1 < lam2 < 2")[0])
        lam1 = float(per_joint(o, "lam1", self.lam1, 1, lambda a: a > lam2, f"be > lam2 = {lam2:g}")[0])
        if self.switching not in SWITCHING:
            raise ValueError(f"{o}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        vals = {"k1": per_joint(o, "k1", self.k1, n, lambda a: a > 0, "be > 0"),
                "k2": per_joint(o, "k2", self.k2, n, lambda a: a > 0, "be > 0"),
                "K": per_joint(o, "K", self.K, n, lambda a: a >= 0, "be >= 0 [1/s^2]"),
                "eta": per_joint(o, "eta", self.eta, n, lambda a: a > 0, "be > 0 [rad/s^2]"),
                "phi": per_joint(o, "phi", self.phi, n, lambda a: a >= 0, "be >= 0 (0 = sign function) [rad]")}
        vals["D"] = per_joint(o, "D", self.D, n, lambda a: a >= 0, "be >= 0 [N m]")
        vals["P"] = parameter_bounds(o, self.P, self.model.parameter_names)
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "lam1", lam1)
        object.__setattr__(self, "lam2", lam2)
        object.__setattr__(self, "_compiled_cache", FTSMCModel(
            SWITCHING[self.switching] == 1, lam1, lam2, vals["k1"], vals["k2"], vals["K"], vals["eta"], vals["phi"],
            vals["D"], vals["P"], plant, uncertain_columns(vals["P"])))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the fast terminal sliding variable [rad]."""
        return ("s",)

    def compiled(self) -> FTSMCModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "k1": self.k1, "k2": self.k2, "lam1": self.lam1, "lam2": self.lam2, "K": self.K,
                "eta": self.eta, "phi": self.phi, "D": self.D, "P": dict(zip(self.model.parameter_names, self.P.tolist())), "switching": self.switching}

    __eq__ = params_eq
    __hash__ = params_hash
