"""Joint friction, part of the unknown disturbance d of (1).

tau_f = -(Fc tanh(qd / v_s) + Fv qd): a Coulomb term smoothed over the velocity v_s, plus
viscous friction; evaluated at every integrator stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, per_joint, require
from .base import Disturbance

__all__ = ["Friction", "FrictionModel", "fast_tanh"]


class FrictionModel(NamedTuple):
    """Compiled friction: Coulomb levels Fc (n,) [N m], viscous Fv (n,) [N m s/rad], v_s [rad/s]."""

    coulomb: np.ndarray
    viscous: np.ndarray
    velocity: float


@jit(inline="always")
def fast_tanh(x):
    """tanh(x) within 2 ulp from one exp: glibc's tanh goes through its older expm1 and costs
    three times as much, a fifth of the two-link loop's time (issue 19; ``benchmarks/bench_closed_loop.py``).

    tanh|x| = (1 - t) / (1 + t), t = exp(-2|x|), for |x| > 0.35 (t < 1/2: no cancellation);
    -m / (2 + m), m = expm1(-2|x|), below; exactly 1 above 19.1, where tanh rounds to 1
    (1 - tanh x = 2 exp(-2x) / (1 + exp(-2x)) is below half an ulp of 1 from x = 18.72 on).
    The sign is copied from x (odd, signed zeros kept); NaN stays NaN.
    """
    a = abs(x)
    if a > 19.1:
        r = 1.0
    elif a > 0.35:
        t = math.exp(-2.0 * a)
        r = (1.0 - t) / (1.0 + t)
    else:
        m = math.expm1(-2.0 * a)
        r = -m / (2.0 + m)
    return math.copysign(r, x)


@jit(inner=True)
def _add_friction(fc, fv, vs, qd, tau):
    for i in range(qd.size):
        # a joint without Coulomb friction skips its tanh (an exp): Hardware.ideal's zero friction
        # paid 4 n of them per RK4 period; adding the zero changed no torque
        coulomb = fc[i] * fast_tanh(qd[i] / vs) if fc[i] != 0.0 else 0.0
        tau[i] += -(coulomb + fv[i] * qd[i])


def _add(model, q, qd, tau):
    _add_friction(model.coulomb, model.viscous, model.velocity, qd, tau)


@register("disturbance", "friction", model=FrictionModel, add=_add)
@dataclass(frozen=True, slots=True, eq=False)
class Friction(Disturbance):
    """Joint friction tau_f = -(Fc tanh(qd / v_s) + Fv qd) (module notes).

    Parameters
    ----------
    coulomb : float or ndarray, shape (n,)
        Coulomb levels Fc [N m], >= 0 (default 0).
    viscous : float or ndarray, shape (n,)
        Viscous coefficients Fv [N m s/rad], >= 0 (default 0).
    friction_velocity : float
        Smoothing velocity v_s of the Coulomb term [rad/s], > 0 (default 0.01).
    """

    coulomb: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0,
                                doc="Coulomb friction levels (part of the disturbance d)")
    viscous: np.ndarray = param(0.0, kind="joint", unit="N m s/rad", lo=0, doc="viscous friction coefficients")
    friction_velocity: float = param(0.01, unit="rad/s", lo=0, lo_open=True, doc="smoothing velocity of the Coulomb term")

    def __post_init__(self) -> None:
        o = "Friction"
        for name, unit in (("coulomb", "N m"), ("viscous", "N m s/rad")):
            a = as_float_array(o, name, getattr(self, name))
            if a.ndim > 1:
                raise ValueError(f"{o}: {name} must be a number or an array of shape (n,), got shape {a.shape}")
            require(a >= 0, o, name, a, f"be >= 0 [{unit}]")
            object.__setattr__(self, name, a.copy() if a.ndim == 1 else float(a))
        v = float(as_float_array(o, "friction_velocity", self.friction_velocity))
        require(v > 0, o, "friction_velocity", v, "be > 0 [rad/s]")
        object.__setattr__(self, "friction_velocity", v)

    def compiled(self, n: int) -> FrictionModel:
        o = "Friction"
        return FrictionModel(per_joint(o, "coulomb", self.coulomb, n, lambda a: a >= 0, "be >= 0 [N m]"),
                             per_joint(o, "viscous", self.viscous, n, lambda a: a >= 0, "be >= 0 [N m s/rad]"),
                             self.friction_velocity)

    __eq__ = params_eq
    __hash__ = params_hash
