"""Integrators of the plant between control instants: a role like the others.

On x = (q, q'), x' = (q', q''(q, q', tau)) with tau = u + external + disturbance(q, q')
evaluated at every stage and u held (zero-order hold), one step of size h:

* :class:`RK4` (``"rk4"``, the default): classical fourth-order Runge-Kutta (Kutta 1901);
* :class:`SemiImplicitEuler` (``"semi_implicit_euler"``): q'_(k+1) = q'_k + h q''(q_k, q'_k),
  q_(k+1) = q_k + h q'_(k+1) (symplectic Euler, first order; Hairer, Lubich and Wanner,
  *Geometric Numerical Integration*, 2006, section I.1.2).

Generic over the plant and the disturbance: they enter only through
:func:`tvsmc.plants.base.plant_accel` and :func:`tvsmc.hardware.base.disturbance_add`. A new
integrator registers with ``tvsmc.register("integrator", name, model=..., step=...)``, ``step``
with the signature of :func:`integrator_step`, and is chosen by ``[simulation] integrator``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._registry import define_role, register
from ..hardware.base import disturbance_add
from ..plants.base import plant_accel, plant_make_data

__all__ = ["Integrator", "RK4", "SemiImplicitEuler", "integrator_step", "rk4_step", "rk4_integrate", "integrate"]


class Integrator(ABC):
    """Base of the integrators (role ``integrator``).

    Contract of a subclass:

    1. A frozen dataclass (its :func:`tvsmc.param` fields are its configuration keys).
    2. ``order`` : int, its order of accuracy (tested by fitting error against h).
    3. ``compiled()`` : its compiled model, a NamedTuple of its own class, for which it is
       registered with ``step`` (:func:`integrator_step`).
    4. ``to_dict()``.
    """

    __slots__ = ()

    @property
    @abstractmethod
    def order(self) -> int:
        """Order of accuracy."""

    @abstractmethod
    def compiled(self):
        """The compiled model."""

    def to_dict(self) -> dict:
        return {"type": type(self).registered_name}

    def __eq__(self, other):
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    def __hash__(self):
        return hash((type(self).__name__, tuple(sorted(self.to_dict().items()))))


def integrator_step(model, pm, pd, dm, q, qd, u, ext, h, w):
    """One step of size h in place on (q, qd); ``w`` a (10, n) work array (compiled only)."""
    raise TypeError("integrator_step runs inside compiled code only: it dispatches on the integrator's compiled "
                    "model (Integrator.compiled())")


define_role("integrator", Integrator, {"step": (integrator_step, None)},
            doc="advances the plant over one sub-step with the torque held")


# IR-inlined into each RK4 stage: a call passes every array as seven words, which cost 60 ns per control
# period of the two-link loop (benchmarks/bench_closed_loop.py), and compiling it inline costs no more
@jit(inline="always")
def _deriv(pm, pd, dm, q, qd, u, ext, tau, out_qdd):
    n = q.size
    for i in range(n):
        tau[i] = u[i] + ext[i]
    disturbance_add(dm, q, qd, tau)
    plant_accel(pm, pd, q, qd, tau, out_qdd)


@jit(inner=True, forceinline=True)   # LLVM inlines the step into the loop: a call took ~74 words of arguments every period
def rk4_step(pm, pd, dm, q, qd, u, ext, h, w):
    """One RK4 step of size h, in place on (q, qd); ``w`` is a (10, n) work array."""
    n = q.size
    k1v, k2v, k3v, k4v, qs, vs, tau = w[0], w[1], w[2], w[3], w[4], w[5], w[6]
    _deriv(pm, pd, dm, q, qd, u, ext, tau, k1v)
    for i in range(n):
        qs[i] = q[i] + 0.5 * h * qd[i]
        vs[i] = qd[i] + 0.5 * h * k1v[i]
    _deriv(pm, pd, dm, qs, vs, u, ext, tau, k2v)       # k2q = vs
    for i in range(n):
        w[7, i] = vs[i]
        qs[i] = q[i] + 0.5 * h * vs[i]
        vs[i] = qd[i] + 0.5 * h * k2v[i]
    _deriv(pm, pd, dm, qs, vs, u, ext, tau, k3v)       # k3q = vs
    for i in range(n):
        w[8, i] = vs[i]
        qs[i] = q[i] + h * vs[i]
        vs[i] = qd[i] + h * k3v[i]
    _deriv(pm, pd, dm, qs, vs, u, ext, tau, k4v)       # k4q = vs
    for i in range(n):
        q[i] += h / 6.0 * (qd[i] + 2.0 * w[7, i] + 2.0 * w[8, i] + vs[i])
        qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])


@jit(inner=True)
def semi_implicit_euler_step(pm, pd, dm, q, qd, u, ext, h, w):
    """One semi-implicit (symplectic) Euler step of size h, in place on (q, qd)."""
    n = q.size
    a, tau = w[0], w[6]
    _deriv(pm, pd, dm, q, qd, u, ext, tau, a)
    for i in range(n):
        qd[i] += h * a[i]
        q[i] += h * qd[i]


class RK4Model(NamedTuple):
    """Compiled model of :class:`RK4` (nothing to read)."""

    order: int


class SemiImplicitEulerModel(NamedTuple):
    """Compiled model of :class:`SemiImplicitEuler` (nothing to read)."""

    order: int


def _rk4(model, pm, pd, dm, q, qd, u, ext, h, w):
    rk4_step(pm, pd, dm, q, qd, u, ext, h, w)


def _sie(model, pm, pd, dm, q, qd, u, ext, h, w):
    semi_implicit_euler_step(pm, pd, dm, q, qd, u, ext, h, w)


@register("integrator", "rk4", model=RK4Model, step=_rk4)
@dataclass(frozen=True, slots=True, eq=False)
class RK4(Integrator):
    """Classical fourth-order Runge-Kutta (Kutta 1901): the default."""

    @property
    def order(self) -> int:
        return 4

    def compiled(self) -> RK4Model:
        return RK4Model(4)


@register("integrator", "semi_implicit_euler", model=SemiImplicitEulerModel, step=_sie)
@dataclass(frozen=True, slots=True, eq=False)
class SemiImplicitEuler(Integrator):
    """Semi-implicit (symplectic) Euler, first order (module notes)."""

    @property
    def order(self) -> int:
        return 1

    def compiled(self) -> SemiImplicitEulerModel:
        return SemiImplicitEulerModel(1)


@jit
def integrate(im, pm, dm, q0, qd0, u, h, n_steps):
    """Integrate the plant under a constant torque u for n_steps steps of size h with integrator ``im``.

    ``im`` is an integrator's compiled model. Returns (q, qd) at the end. Used to test the
    integrators' convergence orders.
    """
    n = q0.size
    q = q0.copy()
    qd = qd0.copy()
    ext = np.zeros(n)
    w = np.empty((10, n))
    pd = plant_make_data(pm)
    for _ in range(n_steps):
        integrator_step(im, pm, pd, dm, q, qd, u, ext, h, w)
    return q, qd


@jit
def rk4_integrate(pm, dm, q0, qd0, u, h, n_steps):
    """:func:`integrate` with :class:`RK4` (kept for the tests of the RK4 order)."""
    return integrate(RK4Model(4), pm, dm, q0, qd0, u, h, n_steps)
