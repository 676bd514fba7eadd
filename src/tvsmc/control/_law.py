"""Pieces shared by the model-based control laws (one law per module beside this one).

* :func:`require_model`: the controller's model must be a :class:`~tvsmc.plants.Manipulator`
  with a compiled model and a symmetric positive definite mass matrix (and, for the laws that
  use it, a regressor);
* :func:`parameter_bounds`: bounds P on |p_hat - p| by parameter name or as an array;
* :func:`uncertain_columns`: the j with P_j > 0, the columns of H that gamma weighs;
* :func:`odd_exponent`: p, q odd positive integers with a ratio in a given interval;
* :func:`switch` (compiled): sgn(s) or sat(s / phi), the switching term of every sliding law;
* :func:`robust_model_torque` (compiled): M_hat a + C_hat q' + g_hat and the torque bound gamma;
  :func:`robust_law_data`: the law data of the laws built on it (their ``make_data``).
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._validation import as_float_array, require
from ..plants.base import Manipulator, check_mass_matrix, plant_make_data, plant_regressor_terms

__all__ = ["require_model", "parameter_bounds", "uncertain_columns", "odd_exponent", "switch", "robust_model_torque", "robust_law_data", "SWITCHING", "D_DOC", "P_DOC"]

SWITCHING = {"sat": 0, "sign": 1}
#: Meaning of the robust-term keys shared by the model-based laws (their ``param`` docs).
D_DOC = "disturbance bounds of the torque-level robust term, gamma_i = D_i + sum_j |H_ij| P_j"
P_DOC = ("bounds |p_hat_j - p_j| <= P_j by parameter name of the model (e.g. m_p for the two-link arm, payload.m "
         "for a URDF arm); others 0")


def require_model(owner: str, model, *, regressor: bool = False):
    """Check the controller's model; return its compiled model.

    Raises
    ------
    ValueError
        ``"{owner}: model ..."`` if ``model`` is missing, not a Manipulator, has no compiled
        model (or no regressor when ``regressor``), or its mass matrix is not SPD.
    """
    if model is None:
        raise ValueError(f"{owner}: model is required: this law uses the dynamic model of the arm "
                         "(a tvsmc.plants.Manipulator, e.g. TwoLinkArm(payload=0.2))")
    if not isinstance(model, Manipulator):
        raise ValueError(f"{owner}: model = {model!r} is invalid: must be a tvsmc.plants.Manipulator")
    try:
        compiled = model.compiled()
    except NotImplementedError:
        raise ValueError(f"{owner}: model = {type(model).__name__} is invalid: it has no compiled model, which this "
                         "law needs") from None
    if regressor:
        z = np.zeros(model.n)
        try:
            H = np.asarray(model.regressor(z, z, z, z))
        except NotImplementedError:
            raise ValueError(f"{owner}: model = {type(model).__name__} is invalid: it has no regressor H(q, qd, v, vd), "
                             "which this law needs") from None
        if H.shape != (model.n, len(model.parameter_names)):
            raise ValueError(f"{owner}: model's regressor has shape {H.shape}, expected ({model.n}, "
                             f"{len(model.parameter_names)})")
    check_mass_matrix(owner, model)
    return compiled


def parameter_bounds(owner: str, P, names) -> np.ndarray:
    """Bounds |p_hat_j - p_j| <= P_j as an array in the order of ``names``.

    ``P`` is a dict name -> bound (others 0) or an array of shape (m,); every bound >= 0.
    """
    names = tuple(names)
    if isinstance(P, dict):
        unknown = sorted(set(P) - set(names))
        if unknown:
            raise ValueError(f"{owner}: P names unknown parameter(s) {unknown}; allowed: {list(names)}")
        arr = np.array([float(as_float_array(owner, f"P[{k!r}]", P.get(k, 0.0))) for k in names])
    else:
        arr = as_float_array(owner, "P", P)
        if arr.shape != (len(names),):
            raise ValueError(f"{owner}: P has shape {arr.shape}, expected ({len(names)},) for parameters {list(names)}")
    require(arr >= 0, owner, "P", arr, "be >= 0")
    return arr.astype(float)


def uncertain_columns(P: np.ndarray) -> np.ndarray:
    """The j with P_j > 0 (int64): the only columns of the regressor that gamma = D + |H| P weighs."""
    return np.flatnonzero(np.asarray(P) > 0).astype(np.int64)


def odd_exponent(owner: str, p, q, lo: float, hi: float, what: str) -> tuple[int, int]:
    """Check that p and q are odd positive integers with lo < p / q < hi; return (p, q)."""
    for name, v in (("p", p), ("q", q)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1 or v % 2 == 0:
            raise ValueError(f"{owner}: {name} = {v!r} is invalid: must be an odd positive integer ({what})")
    if not lo < p / q < hi:
        raise ValueError(f"{owner}: p/q = {p}/{q} = {p / q:.6g} is invalid: must satisfy {lo:g} < p/q < {hi:g} ({what})")
    return int(p), int(q)


@jit
def switch(s, phi, sign_mode):
    """sgn(s) (``sign_mode`` or phi = 0) or the boundary layer sat(s / phi)."""
    if sign_mode or phi == 0.0:
        return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    return min(1.0, max(-1.0, s / phi))


@jit
def robust_model_torque(plant, pdata, q, qd, a, P, cols, D, H, HB, u, gamma):
    """u = H(q, q', q', a) p_hat = M_hat a + C_hat q' + g_hat and gamma = D + |H| P, per joint.

    The model-based part of the terminal laws: the commanded acceleration ``a`` through the
    model (eq. (4) of Lu, Chiu and Chen 2010 with v = q'), and the torque-level bound
    gamma_i = D_i + sum_j |H_ij| P_j on the model error and the disturbance (as in GSMC (6)).
    Only the columns ``cols`` of H, the j with P_j > 0, are formed (the others add nothing
    to gamma): :func:`~tvsmc.plants.base.plant_regressor_terms`, which on a tree takes
    H p_hat from the RNEA. ``H``: its (n, m) scratch; ``HB``: (n, cols.size).
    """
    plant_regressor_terms(plant, pdata, q, qd, qd, a, cols, H, u, HB)
    for i in range(q.size):
        g = D[i]
        for b in range(cols.size):
            g += abs(HB[i, b]) * P[cols[b]]
        gamma[i] = g


def robust_law_data(model, n):
    """``make_data`` of the laws built on :func:`robust_model_torque` (terminal, nonsingular terminal,
    fast terminal, integral SMC): (the model plant's data, a (n), H (n, m), gamma (n), HB (n, cols))."""
    return (plant_make_data(model.plant), np.empty(n), np.empty((n, model.P.size)), np.empty(n),
            np.empty((n, model.cols.size)))
