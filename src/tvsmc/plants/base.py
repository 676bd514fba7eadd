"""Abstract interface of an n-link rigid manipulator.

The plant of the paper (Lu, Chiu, Chen 2010, eq. (1)) is

    M(q) q'' + C(q, q') q' + g(q) = tau,

with a model that is linear in a parameter vector p (eq. (4)). Every concrete
manipulator in :mod:`tvsmc.plants` derives from :class:`Manipulator`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from .._registry import define_role
from .._validation import fmt

__all__ = ["Manipulator", "as_joint_array", "check_mass_matrix", "plant_make_data", "plant_accel", "plant_mass", "plant_gravity",
           "plant_inverse_dynamics", "plant_regressor", "plant_regressor_terms"]


def as_joint_array(x, name: str, n: int) -> np.ndarray:
    """Convert a joint-space argument to a finite float array, shape ``(n,)`` or ``(B, n)``.

    Parameters
    ----------
    x : array_like, shape (n,) or (B, n)
        Joint-space quantity (angles, rates, torques, ...).
    name : str
        Name of the argument, used in the error message.
    n : int
        Number of joints.

    Returns
    -------
    ndarray, shape (n,) or (B, n)
        ``x`` as a float64 array.

    Raises
    ------
    ValueError
        If ``x`` has another shape or contains a NaN or an infinity.
    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim not in (1, 2) or a.shape[-1] != n:
        raise ValueError(
            f"{name} must have shape ({n},) or (B, {n}), got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a!r}")
    return a


class Manipulator(ABC):
    """Rigid n-link manipulator ``M(q) q'' + C(q, q') q' + g(q) = tau``.

    Contract of a subclass:

    1. ``n`` : int, the number of joints.
    2. ``parameter_names`` : tuple of str, length m, the names of the entries of p.
    3. ``parameters`` : ndarray, shape (m,), the parameter vector p of eq. (4).
    4. ``inertia(q)`` : ndarray, shape (n, n), the mass matrix M(q), symmetric
       positive definite.
    5. ``coriolis(q, qd)`` : ndarray, shape (n, n), the Coriolis/centrifugal matrix
       C(q, q') in Christoffel form, so that ``dM/dt - 2 C`` is skew-symmetric.
    6. ``gravload(q)`` : ndarray, shape (n,), the gravity torque g(q).
    7. ``accel(q, qd, tau)`` : ndarray, shape (n,), the forward dynamics
       ``q'' = M^-1 (tau - C q' - g)``.
    8. ``regressor(q, qd, v, vd)`` : ndarray, shape (n, m), the regressor H with
       ``H @ p == M(q) vd + C(q, qd) v + g(q)`` (eq. (4)).
    9. ``energy(q, qd)`` : float, kinetic plus potential energy; it is constant
       along unforced motion (tau = 0).
    10. ``with_payload(payload)`` : the same arm carrying another tip payload
        (a new, immutable object; the original is unchanged).
    11. ``compiled()`` : the compiled model, an instance of a :class:`typing.NamedTuple`
        class of the plant's own, holding what its kernels read (the parameter vector p
        first as field ``p``). The plant's module registers, with
        ``numba.extending.overload`` and :func:`tvsmc._jit.is_model`, implementations of the
        compiled interface below for that class; the simulator and the controllers call
        only that interface, never a specific plant.

    Compiled interface (called from compiled code only; ``model`` is ``compiled()``,
    ``data`` what :func:`plant_make_data` returned; outputs are written, nothing is
    allocated):

    * ``plant_make_data(model)`` -> scratch arrays of the plant (any numba value);
    * ``plant_accel(model, data, q, qd, tau, out)``: forward dynamics into ``out`` (n,);
    * ``plant_mass(model, data, q, M)``: M(q) into ``M`` (n, n);
    * ``plant_gravity(model, data, q, out)``: g(q) into ``out`` (n,);
    * ``plant_inverse_dynamics(model, data, q, qd, v, vd, out)``:
      ``M(q) vd + C(q, qd) v + g(q)`` into ``out`` (n,), C in Christoffel form;
    * ``plant_regressor(model, data, q, qd, v, vd, H)``: H of (4) into ``H`` (n, m),
      so that ``H @ model.p`` equals ``plant_inverse_dynamics``.

    Arguments may be batched, ``(B, n)`` instead of ``(n,)``; the batching rule is
    ``f(X)[b] == f(X[b])``. Wrong shapes or non-finite values raise ``ValueError``
    naming the argument.

    Notes
    -----
    Implementations are immutable: the model holds parameters only; per-run state
    belongs to the simulator.
    """

    __slots__ = ()

    @property
    @abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @property
    @abstractmethod
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the entries of the parameter vector p, length m."""

    @property
    @abstractmethod
    def parameters(self) -> np.ndarray:
        """Parameter vector p, shape (m,), such that ``regressor(...) @ p`` is the model."""

    @abstractmethod
    def inertia(self, q) -> np.ndarray:
        """Mass matrix M(q).

        Parameters
        ----------
        q : array_like, shape (n,) or (B, n)
            Joint angles [rad].

        Returns
        -------
        ndarray, shape (n, n) or (B, n, n)
        """

    @abstractmethod
    def coriolis(self, q, qd) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, q') in Christoffel form.

        Parameters
        ----------
        q, qd : array_like, shape (n,) or (B, n)
            Joint angles [rad] and rates [rad/s].

        Returns
        -------
        ndarray, shape (n, n) or (B, n, n)
        """

    @abstractmethod
    def gravload(self, q) -> np.ndarray:
        """Gravity torque g(q).

        Parameters
        ----------
        q : array_like, shape (n,) or (B, n)

        Returns
        -------
        ndarray, shape (n,) or (B, n)
        """

    @abstractmethod
    def accel(self, q, qd, tau) -> np.ndarray:
        """Forward dynamics ``q'' = M(q)^-1 (tau - C(q, q') q' - g(q))``.

        Parameters
        ----------
        q, qd, tau : array_like, shape (n,) or (B, n)
            Joint angles [rad], rates [rad/s] and torques [N m].

        Returns
        -------
        ndarray, shape (n,) or (B, n)
            Joint accelerations [rad/s^2].
        """

    @abstractmethod
    def regressor(self, q, qd, v, vd) -> np.ndarray:
        """Regressor H(q, q', v, v') of eq. (4).

        Parameters
        ----------
        q, qd, v, vd : array_like, shape (n,) or (B, n)

        Returns
        -------
        ndarray, shape (n, m) or (B, n, m)
            ``H @ parameters == inertia(q) @ vd + coriolis(q, qd) @ v + gravload(q)``.
        """

    @abstractmethod
    def energy(self, q, qd):
        """Total mechanical energy, kinetic plus potential.

        Parameters
        ----------
        q, qd : array_like, shape (n,) or (B, n)

        Returns
        -------
        float or ndarray, shape (B,)
            Energy [J].
        """

    @abstractmethod
    def with_payload(self, payload: float) -> "Manipulator":
        """Return the same arm carrying a tip payload of mass ``payload`` [kg]."""

    @abstractmethod
    def compiled(self):
        """The compiled model (a NamedTuple of the plant's own class; contract item 11)."""

    def inverse_dynamics(self, q, qd, v, vd) -> np.ndarray:
        """``M(q) vd + C(q, qd) v + g(q)``, the left-hand side of eq. (4).

        Parameters
        ----------
        q, qd, v, vd : array_like, shape (n,) or (B, n)

        Returns
        -------
        ndarray, shape (n,) or (B, n)
            Joint torques [N m].
        """
        q = as_joint_array(q, "q", self.n)
        v = as_joint_array(v, "v", self.n)
        vd = as_joint_array(vd, "vd", self.n)
        m = self.inertia(q)
        c = self.coriolis(q, qd)
        return (
            np.einsum("...ij,...j->...i", m, vd)
            + np.einsum("...ij,...j->...i", c, v)
            + self.gravload(q)
        )


def check_mass_matrix(owner: str, model: Manipulator) -> None:
    """Raise unless M(q) is symmetric positive definite on a sample of configurations."""
    rng = np.random.default_rng(0)
    for q in [np.zeros(model.n), *rng.uniform(-math.pi, math.pi, size=(8, model.n))]:
        M = model.inertia(q)
        if not np.all(np.isfinite(M)) or not np.allclose(M, M.T, rtol=1e-12, atol=0.0):
            raise ValueError(f"{owner}: the model's mass matrix at q = {fmt(q)} is not symmetric: {fmt(M)}")
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise ValueError(f"{owner}: the model's mass matrix at q = {fmt(q)} is not positive definite: {fmt(M)}") from None


# ---------------------------------------------------------------------- compiled interface
# Python stand-ins: each plant module registers ``@overload`` implementations for its model
# class. Called from Python they explain where the implementation lives.
def _compiled_only(name):
    raise TypeError(f"{name} runs inside compiled code only: it dispatches on the plant's compiled model "
                    "(Manipulator.compiled()); call the plant's NumPy methods from Python")


def plant_make_data(model):
    """Scratch arrays of a plant's kernels (compiled only)."""
    _compiled_only("plant_make_data")


def plant_accel(model, data, q, qd, tau, out):
    """Forward dynamics ``q'' = M^-1 (tau - C q' - g)`` into ``out`` (compiled only)."""
    _compiled_only("plant_accel")


def plant_mass(model, data, q, M):
    """Mass matrix M(q) into ``M`` (compiled only)."""
    _compiled_only("plant_mass")


def plant_gravity(model, data, q, out):
    """Gravity torque g(q) into ``out`` (compiled only)."""
    _compiled_only("plant_gravity")


def plant_inverse_dynamics(model, data, q, qd, v, vd, out):
    """``M(q) vd + C(q, qd) v + g(q)`` into ``out`` (compiled only)."""
    _compiled_only("plant_inverse_dynamics")


def plant_regressor(model, data, q, qd, v, vd, H):
    """Regressor H(q, qd, v, vd) of (4) into ``H``, shape (n, m) (compiled only)."""
    _compiled_only("plant_regressor")


def plant_regressor_terms(model, data, q, qd, v, vd, cols, work, est, HB):
    """What a robust law needs of (4): ``est = H p`` (p the model's own) and ``HB[:, b] = H[:, cols[b]]``.

    ``work``: an (n, m) scratch (the default forms H there; a tree needs no H: it takes ``est``
    from the RNEA and only the asked-for columns). Compiled only.
    """
    _compiled_only("plant_regressor_terms")


def _no_data(model):
    return 0


def _regressor_terms_from_h(model, data, q, qd, v, vd, cols, work, est, HB):
    # the default: the whole regressor, then its product with p and the asked-for columns
    plant_regressor(model, data, q, qd, v, vd, work)
    p = model.p
    n, m = work.shape
    for i in range(n):
        acc = 0.0
        for j in range(m):
            acc += work[i, j] * p[j]
        est[i] = acc
        for b in range(cols.size):
            HB[i, b] = work[i, cols[b]]


def _regressor_terms_fallback(model, data, q, qd, v, vd, cols, work, est, HB):
    # a plant written with raw @overload templates (not registered) forms H p_hat from its regressor
    from numba.core import types

    from .._registry import has_registered_model

    if isinstance(model, types.BaseNamedTuple) and not has_registered_model("plant", model.instance_class):
        return _regressor_terms_from_h


def _install_regressor_terms_fallback():
    from .._jit import overload_inline

    overload_inline(plant_regressor_terms, _regressor_terms_fallback)


_install_regressor_terms_fallback()

define_role("plant", Manipulator, {
    "make_data": (plant_make_data, _no_data),
    "accel": (plant_accel, None),
    "mass": (plant_mass, None),
    "gravity": (plant_gravity, None),
    "inverse_dynamics": (plant_inverse_dynamics, None),
    "regressor": (plant_regressor, None),
    "regressor_terms": (plant_regressor_terms, _regressor_terms_from_h),
}, doc="the arm: M(q) q'' + C(q, q') q' + g(q) = tau (1), linear in its parameters (4)")
