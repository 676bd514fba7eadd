"""Model-based joint-velocity observer: a high-gain observer on the arm's dynamics.

**Observer** (H. K. Khalil and L. Praly, "High-gain observers in nonlinear feedback control",
Int. J. Robust Nonlinear Control 24 (2014) 993-1015; H. K. Khalil, *Nonlinear Systems*, 3rd ed.,
Prentice Hall 2002, section 14.5). Per joint, with x1 = q, x2 = q', the measured angle y and
the model's acceleration phi = M_hat(q_hat)^-1 (u - C_hat(q_hat, qd_hat) qd_hat - g_hat(q_hat))
for the applied torque u::

    q_hat'  = qd_hat + (a1 / eps) (y - q_hat)
    qd_hat' = phi(q_hat, qd_hat, u) + (a2 / eps^2) (y - q_hat)

with a1 = 2, a2 = 1: the error dynamics of the linear part have the double pole -1/eps
(s^2 + a1 s + a2 Hurwitz, Khalil and Praly 2014). With an exact model the velocity error
decays like exp(-t / eps); a model error of size delta leaves O(eps delta), a measurement
noise of size mu leaves O(mu / eps) in qd_hat (Khalil and Praly 2014, the error bound of the
high-gain observer; rho = 2): eps trades noise against model error.

**Discretisation** (:func:`hgo_step`), stated: over each period [t_(k-1), t_k] of length T the
observer's linear ODE is solved exactly, with y interpolated linearly between the samples
y_(k-1) and y_k (first-order hold: exact on a constant-velocity motion) and phi held at its
value at t_(k-1) (computed from the estimate at t_(k-1) and the torque applied over the
period). With F = [[-2a, 1], [-a^2, 0]], a = 1/eps, Gy = (2a, a^2), Gphi = (0, 1) and
N = F + a I (N^2 = 0, so exp(F s) = exp(-a s) (I + N s))::

    x_k = exp(F T) x_(k-1) + G0 (Gy y_(k-1) + Gphi phi) + G1 Gy (y_k - y_(k-1))
    G0  = int_0^T exp(F s) ds = g0 I + g1 N,      G1 = int_0^T exp(F (T - s)) s / T ds = G0 - (g1 I + g2 N) / T
    gm  = int_0^T s^m exp(-a s) ds

(:func:`hgo_coefficients`; gm by its series for a T < 1, which avoids the cancellation of the
closed forms). Stable for every T > 0.

**As a sensor** (:func:`observer_measure`): y is the quantised encoder angle
(:func:`tvsmc.hardware.encoder.encoder_angle`); phi comes from the controller-side model of the
arm (``plant_accel`` of its compiled model) at the estimate, for the torque applied over the
period that just ended (the sensor role's ``u``). The estimate starts at (q(0), 0): at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, require
from ..plants.base import Manipulator, plant_accel, plant_make_data
from .base import Sensor
from .differentiator import _encoder_step
from .encoder import encoder_angle

__all__ = ["N_COEF", "hgo_coefficients", "hgo_step", "ObserverSensorModel", "observer_make_data", "observer_measure",
           "VelocityObserver"]

#: Coefficients per joint: exp(F T) (4, row major), G0 Gy (2), G0 Gphi (2), G1 Gy (2).
N_COEF = 10


@jit(inner=True)
def _gm(m, a, T):
    """int_0^T s^m exp(-a s) ds for m in 0, 1, 2."""
    x = a * T
    if x < 1.0:
        acc = 0.0
        term = 1.0                      # (-x)^j / j!
        for j in range(30):
            acc += term / (m + j + 1)
            term *= -x / (j + 1)
        return T ** (m + 1) * acc
    ex = math.exp(-x)
    if m == 0:
        return -math.expm1(-x) / a
    if m == 1:
        return (1.0 - ex * (1.0 + x)) / (a * a)
    return (2.0 - ex * (x * x + 2.0 * x + 2.0)) / (a * a * a)


@jit
def hgo_coefficients(eps, T, coef):
    """Fill ``coef`` (N_COEF,) with the exact-discretisation coefficients of one joint (module notes).

    Parameters
    ----------
    eps : float
        Observer time constant [s] (> 0).
    T : float
        Period [s] (> 0).
    coef : ndarray, shape (N_COEF,)
    """
    a = 1.0 / eps
    ex = math.exp(-a * T)
    # N = F + a I = [[-a, 1], [-a^2, a]]
    n00, n01, n10, n11 = -a, 1.0, -a * a, a
    coef[0] = ex * (1.0 + n00 * T)
    coef[1] = ex * n01 * T
    coef[2] = ex * n10 * T
    coef[3] = ex * (1.0 + n11 * T)
    g0 = _gm(0, a, T)
    g1 = _gm(1, a, T)
    g2 = _gm(2, a, T)
    G0 = (g0 + g1 * n00, g1 * n01, g1 * n10, g0 + g1 * n11)
    G1 = (G0[0] - (g1 + g2 * n00) / T, G0[1] - g2 * n01 / T, G0[2] - g2 * n10 / T, G0[3] - (g1 + g2 * n11) / T)
    gy0, gy1 = 2.0 * a, a * a
    coef[4] = G0[0] * gy0 + G0[1] * gy1
    coef[5] = G0[2] * gy0 + G0[3] * gy1
    coef[6] = G0[1]
    coef[7] = G0[3]
    coef[8] = G1[0] * gy0 + G1[1] * gy1
    coef[9] = G1[2] * gy0 + G1[3] * gy1


@jit(inner=True)
def hgo_step(coef, q_hat, qd_hat, y_prev, y, phi):
    """One joint's estimate (q_hat, qd_hat) advanced over one period (module notes).

    Parameters
    ----------
    coef : ndarray, shape (N_COEF,)
        From :func:`hgo_coefficients` for this period.
    q_hat, qd_hat : float
        The estimate at t_(k-1).
    y_prev, y : float
        Measured angles at t_(k-1) and t_k.
    phi : float
        Model acceleration at t_(k-1) for the torque applied over the period.

    Returns
    -------
    (float, float)
        (q_hat, qd_hat) at t_k.
    """
    dy = y - y_prev
    return (coef[0] * q_hat + coef[1] * qd_hat + coef[4] * y_prev + coef[6] * phi + coef[8] * dy,
            coef[2] * q_hat + coef[3] * qd_hat + coef[5] * y_prev + coef[7] * phi + coef[9] * dy)


# ------------------------------------------------------------------------------ sensor component
class ObserverSensorModel(NamedTuple):
    """Compiled observer sensor: encoder step delta [rad], eps (n,) [s], the model's compiled plant."""

    delta: float
    eps: np.ndarray
    plant: tuple


def observer_make_data(model, q0):
    """(state (6, n), coefficients (n, N_COEF), the model plant's scratch).

    State rows: 0 encoder zero q(0), 1 q_hat, 2 qd_hat, 3 previous angle sample, 4 phi,
    5 (column 0) the period the coefficients were computed for (0: not yet).
    """
    n = q0.size
    st = np.zeros((6, n))
    for i in range(n):
        st[0, i] = q0[i]
        st[1, i] = q0[i]
        st[3, i] = q0[i]
    return st, np.zeros((n, N_COEF)), plant_make_data(model.plant)


def observer_measure(model, data, k, t, Ts, q, qd, u, qm, qdm):
    """The encoder angle and qd_hat(t_k): the estimate advanced over the period that just ended.

    ``u`` is the torque applied over [t_(k-1), t_k] (zeros at k = 0, when nothing is advanced).
    """
    st, coef, pdata = data
    n = q.size
    for i in range(n):
        qm[i] = encoder_angle(q[i], st[0, i], model.delta)
    if k > 0:
        if st[5, 0] != Ts:
            for i in range(n):
                hgo_coefficients(model.eps[i], Ts, coef[i])
            st[5, 0] = Ts
        plant_accel(model.plant, pdata, st[1], st[2], u, st[4])     # phi at t_(k-1) for the applied u
        for i in range(n):
            st[1, i], st[2, i] = hgo_step(coef[i], st[1, i], st[2, i], st[3, i], qm[i], st[4, i])
    for i in range(n):
        st[3, i] = qm[i]
        qdm[i] = st[2, i]


@register("sensor", "observer", model=ObserverSensorModel, make_data=observer_make_data, measure=observer_measure)
@dataclass(frozen=True, slots=True, eq=False)
class VelocityObserver(Sensor):
    """Encoders, and joint rates from a high-gain observer on the arm's model (module notes).

    Parameters
    ----------
    model : Manipulator
        The arm's model the observer integrates (in a scenario: the controller's model, at
        ``controller.model_payload``); it must have a compiled model.
    counts_per_rev : int or None
        Encoder counts per revolution after quadrature (default 8192); None: exact angles.
    eps : float or ndarray, shape (n,)
        Observer time constant per joint [s], > 0 (default 0.005: the error poles at -1/eps).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> VelocityObserver(TwoLinkArm(), eps=0.0)
    Traceback (most recent call last):
    ...
    ValueError: VelocityObserver: eps = 0.0 is invalid: must be > 0 [s]
    """

    model: Manipulator
    counts_per_rev: int | None = param(8192, kind="int", lo=1, allow_false=True,
                                       doc="encoder counts per revolution after quadrature (false: exact angles)")
    eps: np.ndarray = param(0.005, kind="joint", unit="s", lo=0, lo_open=True,
                            doc="observer time constant: error poles at -1/eps (Khalil and Praly 2014)")

    def __post_init__(self) -> None:
        o = "VelocityObserver"
        if not isinstance(self.model, Manipulator):
            raise ValueError(f"{o}: model = {self.model!r} is invalid: must be a tvsmc.plants.Manipulator (the arm's "
                             "model the observer integrates)")
        try:
            self.model.compiled()
        except NotImplementedError:
            raise ValueError(f"{o}: model = {type(self.model).__name__} is invalid: it has no compiled model") from None
        _encoder_step(o, self.counts_per_rev)
        arr = as_float_array(o, "eps", self.eps)
        require(arr > 0, o, "eps", arr, "be > 0 [s]")
        object.__setattr__(self, "eps", float(arr) if arr.ndim == 0 else arr)   # a scalar: every joint

    @property
    def n(self) -> int | None:
        return self.model.n

    def compiled(self, n: int) -> ObserverSensorModel:
        o = "VelocityObserver"
        if n != self.model.n:
            raise ValueError(f"{o}: the model has {self.model.n} joints, the arm {n}")
        eps = np.full(n, self.eps) if isinstance(self.eps, float) else self.eps
        if eps.shape != (n,):
            raise ValueError(f"{o}: eps has shape {eps.shape}, expected a scalar or ({n},) for {n} joints")
        return ObserverSensorModel(_encoder_step(o, self.counts_per_rev), eps, self.model.compiled())

    __eq__ = params_eq
    __hash__ = params_hash
