"""Conventional sliding-mode control with regressor-based equivalent control (Slotine and Li 1991).

Per joint i, with e = q - q_d::

    s     = e' + lam e                                   (linear sliding variable)
    qr'   = qd_d - lam e,        qr'' = qdd_d - lam e'    (reference velocity and acceleration)
    u     = H(q, q', qr', qr'') p_hat - K s - k sat(s / phi)
    k_i   = D_i + sum_j |H_ij| P_j + eta_i

J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*, Prentice Hall 1991, section 9.4
(the robust/adaptive manipulator controller, eqs. (9.44)-(9.48) in the robot chapter: s,
q_r, tau = Y a_hat - K_D s - k sgn(s), with k from the parameter bounds); H p_hat =
M_hat qr'' + C_hat(q, q') qr' + g_hat is the linear-in-parameters model (eq. (4) of Lu, Chiu
and Chen 2010). With V = s^T M s / 2 and M' - 2C skew, V' <= -s^T K s - sum_i eta_i |s_i|
outside the boundary layer: s reaches the layer in finite time, then e -> 0 like exp(-lam t).

Unlike GSMC, s(0) = e'(0) + lam e(0) is not 0 for a step: there is a *reaching phase*.
The explicit law has no state (state_size 0): it is a static function of the measurement and
the reference. ``discretisation = "implicit"`` replaces sat(s / phi) (or sgn) by the implicit
switch xi_i = proj_[-1,1](((M_hat(q) - h K) s)_i / (h k_i)) over the period h since the
previous step (Acary and Brogliato 2010; :mod:`tvsmc.control._implicit`); its state is then
``[t_prev]`` (state_size 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint
from ..plants.base import Manipulator, plant_make_data, plant_mass, plant_regressor
from ._implicit import DISCRETISATIONS, check_discretisation, implicit_switch_i
from ._law import D_DOC as _D_DOC, P_DOC as _P_DOC, SWITCHING, parameter_bounds, require_model, switch
from .base import Controller

__all__ = ["ConventionalSMC", "SMCModel", "smc_update"]


class SMCModel(NamedTuple):
    """Compiled model of :class:`ConventionalSMC` (per-joint arrays of shape (n,))."""

    sign_mode: bool
    implicit: bool           # the implicit switch (tvsmc.control._implicit)
    lam: np.ndarray
    K: np.ndarray
    D: np.ndarray
    eta: np.ndarray
    phi: np.ndarray
    P: np.ndarray            # (m,)
    plant: tuple


@jit(inline="always")
def smc_update(model, pdata, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, v, vd, H, Mw):
    """One period of the conventional SMC law (module docstring); diag row 0 is s.

    ``state``/``new_state`` (length 1: t_prev) and ``Mw`` (n, n) are used by the implicit form only.
    """
    n = q.size
    implicit = model.implicit
    h = 0.0
    if implicit:
        h = t - state[0]
        new_state[0] = t
    lam_, K, D, eta, phi, P, sign_mode = model.lam, model.K, model.D, model.eta, model.phi, model.P, model.sign_mode
    m = P.size
    for i in range(n):
        lam = lam_[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        diag[0, i] = ed + lam * e
        v[i] = qd_d[i] - lam * e
        vd[i] = qdd_d[i] - lam * ed
    plant_regressor(model.plant, pdata, q, qd, v, vd, H)
    if implicit:
        plant_mass(model.plant, pdata, q, Mw)
    p_hat = model.plant.p
    for i in range(n):
        est = 0.0
        k = D[i] + eta[i]
        for j in range(m):
            est += H[i, j] * p_hat[j]
            k += abs(H[i, j]) * P[j]
        s = diag[0, i]
        sw = implicit_switch_i(Mw, K[i], k, h, diag[0], i) if implicit else switch(s, phi[i], sign_mode)
        u[i] = est - K[i] * s - k * sw


def _state_size(model, n):
    return 1 if model.implicit else 0


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n), np.empty(n), np.empty((n, model.P.size)), np.zeros((n, n)))


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    if model.implicit:
        state[0] = t0


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    smc_update(model, data[0], t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, data[1], data[2], data[3],
               data[4])


@register("controller", "smc", model=SMCModel, state_size=_state_size, make_data=_make_data, init=_init,
          update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class ConventionalSMC(Controller):
    """Conventional SMC, s = e' + lam e, regressor-based equivalent control (Slotine and Li 1991).

    Parameters
    ----------
    model : Manipulator
        The controller's model at its parameters p_hat (e.g. ``TwoLinkArm(payload=0.2)``);
        it must provide the regressor H.
    lam : float or ndarray, shape (n,)
        Slope Lambda of the sliding variable [1/s], > 0 (the main gain).
    K : float or ndarray, shape (n,)
        Linear gain K_D [N m s/rad], > 0.
    D : float or ndarray, shape (n,)
        Disturbance bounds [N m], >= 0.
    P : dict or ndarray, shape (m,)
        Bounds |p_hat_j - p_j| <= P_j by parameter name (others 0), >= 0.
    eta : float or ndarray, shape (n,)
        Reaching margin eta of s s' <= -eta |s| [N m], > 0.
    phi : float or ndarray, shape (n,)
        Boundary-layer thickness [rad/s], >= 0 (0: sign function).
    switching : {"sat", "sign"}
    discretisation : {"explicit", "implicit"}
        The switch at the current sample (default) or solved at the next one (module notes;
        phi and switching then unused).

    Examples
    --------
    >>> import numpy as np
    >>> from tvsmc import ConventionalSMC, TwoLinkArm
    >>> ctl = ConventionalSMC(TwoLinkArm(payload=0.2), lam=10.0)
    >>> q0 = np.array([-np.pi / 2, 0.0])
    >>> ref = (q0 + 1.0, np.zeros(2), np.zeros(2))
    >>> u, state, diag = ctl.step(0.0, q0, np.zeros(2), ref, ctl.init(0.0, q0, np.zeros(2), ref))
    >>> diag[0].round(6).tolist()            # s(0) = lam e(0): a reaching phase
    [-10.0, -10.0]
    """

    model: Manipulator
    lam: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True,
                            doc="slope Lambda of s = e' + Lambda e (Slotine and Li 1991)")
    K: np.ndarray = param(0.1, kind="joint", unit="N m s/rad", lo=0, lo_open=True, doc="linear gain K_D of -K_D s")
    D: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0, doc=_D_DOC)
    P: object = param({}, kind="table", unit="SI", lo=0, doc=_P_DOC)
    eta: np.ndarray = param(0.01, kind="joint", unit="N m", lo=0, lo_open=True,
                            doc="reaching margin eta of s s' <= -eta |s|")
    phi: np.ndarray = param(1.0, kind="joint", unit="rad/s", lo=0, doc="boundary layer of sat(s / phi) (0: sign function)")
    switching: str = param("sat", kind="str", choices=("sat", "sign"), doc="switching term: sat(s / phi) or sgn(s)")
    discretisation: str = param("explicit", kind="str", choices=DISCRETISATIONS,
                                doc="switch at the current sample (explicit) or solved at the next one "
                                    "(implicit: Acary and Brogliato 2010; phi and switching then unused)")
    _compiled_cache: SMCModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "ConventionalSMC"
        plant = require_model(o, self.model, regressor=True)
        n = self.model.n
        if self.switching not in SWITCHING:
            raise ValueError(f"{o}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        check_discretisation(o, self.discretisation)
        vals = {"lam": per_joint(o, "lam", self.lam, n, lambda a: a > 0, "be > 0 [1/s]"),
                "K": per_joint(o, "K", self.K, n, lambda a: a > 0, "be > 0 [N m s/rad]"),
                "D": per_joint(o, "D", self.D, n, lambda a: a >= 0, "be >= 0 [N m]"),
                "eta": per_joint(o, "eta", self.eta, n, lambda a: a > 0, "be > 0 [N m]"),
                "phi": per_joint(o, "phi", self.phi, n, lambda a: a >= 0, "be >= 0 (0 = sign function) [rad/s]"),
                "P": parameter_bounds(o, self.P, self.model.parameter_names)}
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_compiled_cache", SMCModel(
            SWITCHING[self.switching] == 1, self.discretisation == "implicit", vals["lam"], vals["K"], vals["D"], vals["eta"], vals["phi"], vals["P"],
            plant))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 1 if self.discretisation == "implicit" else 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s",)``: the sliding variable s = e' + lam e."""
        return ("s",)

    def compiled(self) -> SMCModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "lam": self.lam, "K": self.K, "D": self.D,
                "P": dict(zip(self.model.parameter_names, self.P.tolist())), "eta": self.eta, "phi": self.phi,
                "switching": self.switching, "discretisation": self.discretisation}

    __eq__ = params_eq
    __hash__ = params_hash
