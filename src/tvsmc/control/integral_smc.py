"""Integral sliding-mode control (Utkin and Shi 1996) around a computed-torque nominal law.

V. Utkin and J. Shi, "Integral sliding mode in systems operating under uncertainty
conditions", Proc. 35th IEEE Conf. Decision and Control (1996) 4591-4596: the control is a
nominal law u0 plus a discontinuous part u1, on a sliding variable that contains the integral
of the nominal closed loop, s = G (x - x(0) - int_0^t (f + B u0) dt), so that **s(0) = 0: there is
no reaching phase**, and in the sliding mode the motion is that of the nominal closed loop,
whatever the matched perturbation, from t = 0. Per joint i, with e = q - q_d::

    a0 = qdd_d - Kd e' - Kp e                               (nominal law: computed torque)   (1)
    s  = e' - z,      z' = a0 - qdd_d = -Kd e' - Kp e,   z(0) = e'(0)                         (2)
    a  = a0 - eta sat(s / phi)                                                               (3)
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q) - Gamma sat(s / phi)                           (4)
    gamma_i = D_i + sum_j |H_ij| P_j,   H = H(q, q', q', a)                                    (5)

(2) is Utkin and Shi's s for x = (e, e'), G = (0, 1), f + B u0 the nominal error dynamics
e'' = -Kd e' - Kp e. With an exact model and a perturbation rho (e'' = a - qdd_d + rho),
s' = -eta sat(s / phi) + rho: for eta > |rho| (acceleration level) or Gamma covering the
torque-level error (5), s stays in the layer |s| <= phi from t = 0 and e follows the
nominal e'' + Kd e' + Kp e = 0 up to O(phi).

**Discretisation**: z advances by forward Euler over the elapsed time with the previous
period's e and e' (z_k = z_(k-1) + (t_k - t_(k-1)) (-Kd e'_(k-1) - Kp e_(k-1))).

State layout (length 1 + 2 n): ``[t_prev, z (n), w_prev (n)]`` with w = -Kd e' - Kp e. Units:
Kp in 1/s^2, Kd in 1/s, eta in rad/s^2, phi in rad/s, D in N m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint
from ..plants.base import Manipulator
from ._law import (SWITCHING, parameter_bounds, require_model, robust_law_data, robust_model_torque, switch,
                   uncertain_columns)
from .base import Controller

__all__ = ["IntegralSMC", "ISMCModel", "ismc_update"]


class ISMCModel(NamedTuple):
    """Compiled model of :class:`IntegralSMC`."""

    sign_mode: bool
    Kp: np.ndarray
    Kd: np.ndarray
    eta: np.ndarray
    phi: np.ndarray
    D: np.ndarray
    P: np.ndarray            # (m,)
    plant: tuple
    cols: np.ndarray         # (k,) int64: the j with P_j > 0, the only columns of H that gamma weighs


@jit(inline="always")
def ismc_init(model, t0, q, qd, q_d, qd_d, state):
    n = q.size
    state[0] = t0
    for i in range(n):
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        state[1 + i] = ed                                               # z(0) = e'(0): s(0) = 0
        state[1 + n + i] = -model.Kd[i] * ed - model.Kp[i] * e


@jit(inline="always")
def ismc_update(model, pdata, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, a, H, gamma, HB):
    """One period of integral SMC, (1)-(5) of the module; diag rows s, z."""
    n = q.size
    dt = t - state[0]
    for i in range(n):
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        z = state[1 + i] + dt * state[1 + n + i]                        # (2), forward Euler
        w = -model.Kd[i] * ed - model.Kp[i] * e
        s = ed - z
        diag[0, i] = s
        diag[1, i] = z
        a[i] = qdd_d[i] + w - model.eta[i] * switch(s, model.phi[i], model.sign_mode)      # (1), (3)
        new_state[1 + i] = z
        new_state[1 + n + i] = w
    new_state[0] = t
    robust_model_torque(model.plant, pdata, q, qd, a, model.P, model.cols, model.D, H, HB, u, gamma)     # (4)-(5)
    for i in range(n):
        u[i] -= gamma[i] * switch(diag[0, i], model.phi[i], model.sign_mode)


def _state_size(model, n):
    return 1 + 2 * n


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    ismc_init(model, t0, q, qd, q_d, qd_d, state)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    ismc_update(model, data[0], t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, data[1], data[2], data[3], data[4])


@register("controller", "integral_smc", model=ISMCModel, state_size=_state_size, make_data=robust_law_data, init=_init, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class IntegralSMC(Controller):
    """Integral SMC around computed torque: no reaching phase (Utkin and Shi 1996).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    Kp, Kd : float or ndarray, shape (n,)
        Nominal gains of (1) [1/s^2], [1/s], > 0 (default 100, 20: wn = 10 rad/s, zeta = 1).
    eta : float or ndarray, shape (n,)
        Acceleration-level switching gain [rad/s^2], >= 0 (default 5).
    phi : float or ndarray, shape (n,)
        Boundary layer [rad/s], >= 0 (0: sign function; default 0.05).
    D : float or ndarray, shape (n,)
        Torque-level disturbance bounds [N m], >= 0 (default 0).
    P : dict or ndarray, shape (m,)
        Bounds |p_hat_j - p_j| <= P_j by parameter name (default {}: none).
    switching : {"sat", "sign"}

    Examples
    --------
    >>> import numpy as np
    >>> from tvsmc import TwoLinkArm
    >>> from tvsmc.control.integral_smc import IntegralSMC
    >>> ctl = IntegralSMC(TwoLinkArm())
    >>> q0, z = np.array([-np.pi / 2, 0.0]), np.zeros(2)
    >>> ref = (q0 + 1.0, z, z)
    >>> u, st, diag = ctl.step(0.0, q0, z, ref, ctl.init(0.0, q0, z, ref))
    >>> diag[0].tolist()                      # s(0) = 0: no reaching phase
    [0.0, 0.0]
    """

    model: Manipulator
    Kp: np.ndarray = param(100.0, kind="joint", unit="1/s^2", lo=0, lo_open=True, doc="nominal proportional gain")
    Kd: np.ndarray = param(20.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="nominal derivative gain")
    eta: np.ndarray = param(5.0, kind="joint", unit="rad/s^2", lo=0, doc="acceleration-level switching gain")
    phi: np.ndarray = param(0.05, kind="joint", unit="rad/s", lo=0, doc="boundary layer of sat(s / phi) (0: sign)")
    D: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0, doc="torque-level disturbance bound")
    P: object = param({}, kind="table", unit="SI", lo=0, doc="bounds |p_hat_j - p_j| <= P_j by parameter name")
    switching: str = param("sat", kind="str", choices=("sat", "sign"), doc="switching term: sat(s / phi) or sgn(s)")
    _compiled_cache: ISMCModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "IntegralSMC"
        plant = require_model(o, self.model, regressor=True)
        n = self.model.n
        if self.switching not in SWITCHING:
            raise ValueError(f"{o}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        vals = {"Kp": per_joint(o, "Kp", self.Kp, n, lambda x: x > 0, "be > 0 [1/s^2]"),
                "Kd": per_joint(o, "Kd", self.Kd, n, lambda x: x > 0, "be > 0 [1/s]"),
                "eta": per_joint(o, "eta", self.eta, n, lambda x: x >= 0, "be >= 0 [rad/s^2]"),
                "phi": per_joint(o, "phi", self.phi, n, lambda x: x >= 0, "be >= 0 (0 = sign function) [rad/s]"),
                "D": per_joint(o, "D", self.D, n, lambda x: x >= 0, "be >= 0 [N m]"),
                "P": parameter_bounds(o, self.P, self.model.parameter_names)}
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_compiled_cache", ISMCModel(
            SWITCHING[self.switching] == 1, vals["Kp"], vals["Kd"], vals["eta"], vals["phi"], vals["D"], vals["P"],
            plant, uncertain_columns(vals["P"])))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 1 + 2 * self.n

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s", "z")``: the integral sliding variable (2) and its integral state."""
        return ("s", "z")

    def compiled(self) -> ISMCModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "Kp": self.Kp, "Kd": self.Kd, "eta": self.eta, "phi": self.phi, "D": self.D,
                "P": dict(zip(self.model.parameter_names, self.P.tolist())), "switching": self.switching}

    def with_gain(self, name: str, value: float, q_ref=None) -> "IntegralSMC":
        """``name = "wn"``: the nominal bandwidth, Kp = wn^2, Kd = 2 wn (critically damped); otherwise a
        field (:meth:`Controller.with_gain`)."""
        if name == "wn":
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"IntegralSMC: wn = {value!r} is invalid: must be > 0 [rad/s]")
            return dataclasses.replace(self, Kp=float(value) ** 2, Kd=2.0 * float(value))
        return Controller.with_gain(self, name, value, q_ref)

    __eq__ = params_eq
    __hash__ = params_hash
