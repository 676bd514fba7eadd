"""A user's own control law, defined outside the package (the registry's plug-in test).

u = GAIN * (-Kp e - Kd e') + g_hat(q): a PD with gravity compensation whose output is scaled by
the module constant GAIN, so that a test can edit this file (GAIN = 1.0 -> 100.0) and check that
the loop runs the edited code, never a stale cached one.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from tvsmc import Controller, Manipulator, param, register
from tvsmc.plants.base import plant_gravity, plant_make_data

GAIN = 1.0


class ScaledPDModel(NamedTuple):
    Kp: np.ndarray
    Kd: np.ndarray
    plant: tuple


def _make_data(model, n):
    return plant_make_data(model.plant)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    plant_gravity(model.plant, data, q, u)
    for i in range(q.size):
        u[i] += GAIN * (-model.Kp[i] * (q[i] - q_d[i]) - model.Kd[i] * (qd[i] - qd_d[i]))


@register("controller", "scaled_pd", model=ScaledPDModel, state_size=0, make_data=_make_data, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class ScaledPD(Controller):
    """PD + gravity scaled by the module's GAIN (a test plug-in)."""

    model: Manipulator
    Kp: float = param(2.0, kind="joint", unit="N m/rad", lo=0, lo_open=True, doc="proportional gain")
    Kd: float = param(0.3, kind="joint", unit="N m s/rad", lo=0, lo_open=True, doc="derivative gain")
    _compiled: ScaledPDModel = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        n = self.model.n
        Kp = np.broadcast_to(np.asarray(self.Kp, dtype=float), (n,)).copy()
        Kd = np.broadcast_to(np.asarray(self.Kd, dtype=float), (n,)).copy()
        if not (np.all(Kp > 0) and np.all(Kd > 0)):
            raise ValueError(f"ScaledPD: Kp = {Kp}, Kd = {Kd} are invalid: must be > 0")
        object.__setattr__(self, "_compiled", ScaledPDModel(Kp, Kd, self.model.compiled()))

    n = property(lambda self: self.model.n)
    state_size = property(lambda self: 0)
    diag_names = property(lambda self: ())

    def compiled(self):
        return self._compiled

    def to_dict(self):
        return {"model": self.model, "Kp": self._compiled.Kp, "Kd": self._compiled.Kd}
