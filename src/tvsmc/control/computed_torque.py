"""Computed torque (inverse dynamics) with PD feedback: the model-based linearising baseline.

Per joint, with e = q - q_d::

    a  = qdd_d - Kd e' - Kp e
    u  = M_hat(q) a + C_hat(q, q') q' + g_hat(q)

M. W. Spong, S. Hutchinson and M. Vidyasagar, *Robot Modeling and Control*, Wiley 2006,
section 8.3 (inverse dynamics): with an exact model the closed loop is e'' + Kd e' + Kp e = 0,
decoupled and linear; Kp = wn^2, Kd = 2 zeta wn place both poles (zeta = 1: critically damped,
a double pole at -wn). No sliding variable, no switching, no state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint
from ..plants.base import Manipulator, plant_inverse_dynamics, plant_make_data
from ._law import require_model
from .base import Controller

__all__ = ["ComputedTorque", "CTModel", "ct_update"]


class CTModel(NamedTuple):
    """Compiled model of :class:`ComputedTorque`."""

    Kp: np.ndarray
    Kd: np.ndarray
    plant: tuple


@jit(inline="always")
def ct_update(model, pdata, q, qd, q_d, qd_d, qdd_d, u, a):
    """One period of computed torque (module docstring)."""
    Kp, Kd = model.Kp, model.Kd
    for i in range(q.size):
        a[i] = qdd_d[i] - Kd[i] * (qd[i] - qd_d[i]) - Kp[i] * (q[i] - q_d[i])
    plant_inverse_dynamics(model.plant, pdata, q, qd, qd, a, u)


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n))


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    ct_update(model, data[0], q, qd, q_d, qd_d, qdd_d, u, data[1])


@register("controller", "computed_torque", model=CTModel, state_size=0, make_data=_make_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class ComputedTorque(Controller):
    """Computed torque with PD feedback, u = M_hat (qdd_d - Kd e' - Kp e) + C_hat q' + g_hat.

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat.
    Kp : float or ndarray, shape (n,)
        Proportional gain [1/s^2], > 0 (wn^2).
    Kd : float or ndarray, shape (n,)
        Derivative gain [1/s], > 0 (2 zeta wn).

    Examples
    --------
    >>> from tvsmc import ComputedTorque, TwoLinkArm
    >>> ctl = ComputedTorque.from_bandwidth(TwoLinkArm(payload=0.2), wn=10.0)
    >>> ctl.Kp.tolist(), ctl.Kd.tolist()
    ([100.0, 100.0], [20.0, 20.0])
    """

    model: Manipulator
    Kp: np.ndarray = param(100.0, kind="joint", unit="1/s^2", lo=0, lo_open=True, doc="proportional gain of qdd_d - Kd e' - Kp e (wn^2)")
    Kd: np.ndarray = param(20.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="derivative gain (2 zeta wn)")
    _compiled_cache: CTModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "ComputedTorque"
        plant = require_model(o, self.model)
        n = self.model.n
        Kp = per_joint(o, "Kp", self.Kp, n, lambda a: a > 0, "be > 0 [1/s^2]")
        Kd = per_joint(o, "Kd", self.Kd, n, lambda a: a > 0, "be > 0 [1/s]")
        object.__setattr__(self, "Kp", Kp)
        object.__setattr__(self, "Kd", Kd)
        object.__setattr__(self, "_compiled_cache", CTModel(Kp, Kd, plant))

    @classmethod
    def from_bandwidth(cls, model: Manipulator, wn, zeta=1.0) -> "ComputedTorque":
        """Kp = wn^2, Kd = 2 zeta wn (wn [rad/s] > 0, zeta > 0; default critically damped)."""
        wn = per_joint("ComputedTorque", "wn", wn, model.n, lambda a: a > 0, "be > 0 [rad/s]")
        zeta = per_joint("ComputedTorque", "zeta", zeta, model.n, lambda a: a > 0, "be > 0")
        return cls(model, Kp=wn ** 2, Kd=2.0 * zeta * wn)

    def with_gain(self, name: str, value: float, q_ref=None) -> "ComputedTorque":
        """``name = "wn"``: the bandwidth, critically damped (:meth:`from_bandwidth`); otherwise a
        field (:meth:`Controller.with_gain`)."""
        if name == "wn":
            return type(self).from_bandwidth(self.model, value)
        return Controller.with_gain(self, name, value, q_ref)

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 0

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``()``: no sliding variable."""
        return ()

    def compiled(self) -> CTModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "Kp": self.Kp, "Kd": self.Kd}

    __eq__ = params_eq
    __hash__ = params_hash
