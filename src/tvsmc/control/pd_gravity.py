"""PD control with gravity compensation: the simplest model-based baseline.

    u = -Kp e - Kd e' + g_hat(q),       e = q - q_d

M. Takegaki and S. Arimoto, "A new feedback method for dynamic control of manipulators",
J. Dyn. Syst. Meas. Control 103 (1981) 119-125: for a constant q_d and an exact g, the
equilibrium e = 0 is globally asymptotically stable for any Kp, Kd > 0 (energy-shaping
Lyapunov function qd^T M qd / 2 + e^T Kp e / 2). For a moving reference it only tracks with an
error; it uses the model's gravity only (plant_gravity). No sliding variable, no state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import per_joint
from ..plants.base import Manipulator, plant_gravity, plant_make_data
from ._law import require_model
from .base import Controller

__all__ = ["PDGravity", "PDGModel", "pdg_update"]


class PDGModel(NamedTuple):
    """Compiled model of :class:`PDGravity`."""

    Kp: np.ndarray
    Kd: np.ndarray
    plant: tuple


@jit(inline="always")
def pdg_update(model, pdata, q, qd, q_d, qd_d, u):
    """One period of PD + gravity compensation (module docstring)."""
    plant_gravity(model.plant, pdata, q, u)
    Kp, Kd = model.Kp, model.Kd
    for i in range(q.size):
        u[i] += -Kp[i] * (q[i] - q_d[i]) - Kd[i] * (qd[i] - qd_d[i])


def _make_data(model, n):
    return plant_make_data(model.plant)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    pdg_update(model, data, q, qd, q_d, qd_d, u)


#: Bandwidth of the default gains [rad/s].
DEFAULT_WN = 10.0


@register("controller", "pd_gravity", model=PDGModel, state_size=0, make_data=_make_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class PDGravity(Controller):
    """PD with gravity compensation, u = -Kp e - Kd e' + g_hat(q) (Takegaki and Arimoto 1981).

    Parameters
    ----------
    model : Manipulator
        The controller's model at p_hat (only its gravity is used).
    Kp : float or ndarray, shape (n,), optional
        Proportional gain [N m/rad], > 0 (default wn^2 M_ii(0), wn = 10 rad/s: it scales with the arm).
    Kd : float or ndarray, shape (n,), optional
        Derivative gain [N m s/rad], > 0 (default 2 wn M_ii(0)).
    """

    model: Manipulator
    Kp: np.ndarray = param(None, kind="joint", unit="N m/rad", lo=0, lo_open=True,
                           doc="proportional gain of -Kp e - Kd e' + g_hat(q); default wn^2 M_ii(0) with "
                               "wn = 10 rad/s, scaled by the model's inertia (PDGravity.from_bandwidth)")
    Kd: np.ndarray = param(None, kind="joint", unit="N m s/rad", lo=0, lo_open=True,
                           doc="derivative gain; default 2 wn M_ii(0), critically damped with the default Kp")
    _compiled_cache: PDGModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "PDGravity"
        plant = require_model(o, self.model)
        n = self.model.n
        if self.Kp is None or self.Kd is None:   # sized by the arm: the defaults fit any model
            Mii = np.diag(self.model.inertia(np.zeros(n)))
        Kp = (DEFAULT_WN ** 2 * Mii if self.Kp is None
              else per_joint(o, "Kp", self.Kp, n, lambda a: a > 0, "be > 0 [N m/rad]"))
        Kd = (2.0 * DEFAULT_WN * Mii if self.Kd is None
              else per_joint(o, "Kd", self.Kd, n, lambda a: a > 0, "be > 0 [N m s/rad]"))
        object.__setattr__(self, "Kp", Kp)
        object.__setattr__(self, "Kd", Kd)
        object.__setattr__(self, "_compiled_cache", PDGModel(Kp, Kd, plant))

    @classmethod
    def from_bandwidth(cls, model: Manipulator, wn, q_ref, zeta=1.0) -> "PDGravity":
        """Gains scaled by the model's inertia at ``q_ref``: Kp = wn^2 M_ii, Kd = 2 zeta wn M_ii.

        The linearisation about q_ref with the diagonal of M then has a double pole at -wn per
        joint (zeta = 1), which makes wn [rad/s] comparable with computed torque's.
        """
        wn = per_joint("PDGravity", "wn", wn, model.n, lambda a: a > 0, "be > 0 [rad/s]")
        zeta = per_joint("PDGravity", "zeta", zeta, model.n, lambda a: a > 0, "be > 0")
        Mii = np.diag(model.inertia(np.asarray(q_ref, dtype=float)))
        return cls(model, Kp=wn ** 2 * Mii, Kd=2.0 * zeta * wn * Mii)

    def with_gain(self, name: str, value: float, q_ref=None) -> "PDGravity":
        """``name = "wn"``: the bandwidth about ``q_ref`` (:meth:`from_bandwidth`; default q = 0);
        otherwise a field (:meth:`Controller.with_gain`)."""
        if name == "wn":
            return type(self).from_bandwidth(self.model, value, np.zeros(self.n) if q_ref is None else q_ref)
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

    def compiled(self) -> PDGModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "Kp": self.Kp, "Kd": self.Kd}

    __eq__ = params_eq
    __hash__ = params_hash
