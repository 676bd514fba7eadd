"""TVSMC: the paper's time-varying forcing function, equations (10)-(14).

Terminal time tf > 0 and switching time 0 < tn < tf are design parameters; alpha is set by
the closed form (14) so that the ideal error reaches zero exactly at tf and stays there.

Numerics: the paper's (12) writes the homogeneous part as A8 exp(-c t) with
A8 = (...) exp(c tn) + A4; exp(c tn) alone overflows for large c tn. Here it is always
combined with the exponential it multiplies, B exp(-c (t - tn)) with
B = A8 exp(-c tn) = A1 + A2 + A4 exp(-c tn) - A5 - A7, which is the same number and never
overflows. The differences 1/(2c) - c A9/2 and c A0 - 1/c, which cancel badly for large c,
are written in their cancellation-free forms W^2 A9 / (2c) and -w^2 A0 / c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .._jit import jit
from .._validation import as_float_array, require
from .base import ForcingFunction, broadcast_eval

__all__ = ["TimeVaryingForcing", "tv_alpha", "tv_state"]


@jit(inner=True)
def tv_alpha(c, e0, de0, tn, tf):
    """alpha of (14): the amplitude that makes e(tf) = 0.

    L1 = 1/(2c) - c A9/2 = W^2 A9/(2c), L2 = -1/(2c) + c A0 - c A9/2 = L1 - w^2 A0/c,
    L3 = w A0, alpha = [L1 k (1 + exp(-c(tf-tn))) - (de0/c) exp(-c tf)]
                        / [L1 + L2 exp(-c(tf-tn)) + L3 exp(-c tf)].
    """
    k = de0 + c * e0
    w = math.pi / (2.0 * tn)
    W = math.pi / (tf - tn)
    A0 = 1.0 / (c * c + w * w)
    A9 = 1.0 / (c * c + W * W)
    L1 = W * W * A9 / (2.0 * c)
    L2 = L1 - w * w * A0 / c
    L3 = w * A0
    E2 = math.exp(-c * (tf - tn))
    Ef = math.exp(-c * tf)
    return (L1 * k * (1.0 + E2) - (de0 / c) * Ef) / (L1 + L2 * E2 + L3 * Ef)


# inlined: the GSMC law reads (f, f') only, and the compiler then drops e, e', e'' (issue 19)
@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def tv_state(t, c, e0, de0, alpha, tn, tf):
    """(f, f', e, e', e'') of TVSMC at time t >= 0 for one joint, equations (10)-(12).

    Returns a tuple of five floats. f is (10); e is (11) on [0, tn] and (12) on (tn, tf];
    after tf everything is zero (finite-time convergence, given alpha from (14)).
    """
    if t > tf:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    k = de0 + c * e0
    w = math.pi / (2.0 * tn)
    A0 = 1.0 / (c * c + w * w)
    A1 = e0 + de0 / c
    A2 = -c * alpha * A0
    A3 = w * alpha * A0
    A4 = -(de0 / c + A3)
    if t <= tn:
        sw = math.sin(w * t)
        cw = math.cos(w * t)
        ex = math.exp(-c * t)
        f = k - alpha * sw
        fd = -alpha * w * cw
        e = A1 + A2 * sw + A3 * cw + A4 * ex
        ed = w * (A2 * cw - A3 * sw) - c * A4 * ex
        edd = -w * w * (A2 * sw + A3 * cw) + c * c * A4 * ex
        return f, fd, e, ed, edd
    W = math.pi / (tf - tn)
    A9 = 1.0 / (c * c + W * W)
    Kp = k - alpha
    A5 = Kp / (2.0 * c)
    A6 = W * Kp * A9 / 2.0
    A7 = c * Kp * A9 / 2.0
    # B = A8 exp(-c tn): continuity of e at tn (12), with e(tn) = A1 + A2 + A4 exp(-c tn)
    B = A1 + A2 + A4 * math.exp(-c * tn) - A5 - A7
    tau = t - tn
    sW = math.sin(W * tau)
    cW = math.cos(W * tau)
    ex = math.exp(-c * tau)
    f = 0.5 * Kp * (1.0 + cW)
    fd = -0.5 * Kp * W * sW
    e = A5 + A6 * sW + A7 * cW + B * ex
    ed = W * (A6 * cW - A7 * sW) - c * B * ex
    edd = -W * W * (A6 * sW + A7 * cW) + c * c * B * ex
    return f, fd, e, ed, edd


@jit
def _tv_eval(which, t, c, e0, de0, alpha, tn, tf, out):
    """out[i] = component ``which`` of :func:`tv_state` at element i (flat arrays)."""
    for i in range(out.size):
        out[i] = tv_state(t[i], c[i], e0[i], de0[i], alpha[i], tn[i], tf[i])[which]


@jit
def _tv_alpha_eval(which, c, e0, de0, tn, tf, out):
    """out[i] = :func:`tv_alpha` at element i (flat arrays; ``which`` unused)."""
    for i in range(out.size):
        out[i] = tv_alpha(c[i], e0[i], de0[i], tn[i], tf[i])


@dataclass(frozen=True, slots=True)
class TimeVaryingForcing(ForcingFunction):
    """The paper's TVSMC forcing function with explicit terminal time, (10)-(14).

    Parameters
    ----------
    c : float or ndarray, shape (n,)
        Slope of the switching function (2), c > 0 [1/s].
    e0, de0 : float or ndarray, shape (n,)
        Error and error rate at t = 0 [rad, rad/s].
    tf : float or ndarray, shape (n,)
        Terminal time, tf > 0 [s]: the ideal error is exactly zero for t >= tf.
    tn : float or ndarray, shape (n,)
        Switching time between the sine and the raised-cosine pieces, 0 < tn < tf [s].
        The paper uses tn = tf / 2 unless it varies it.

    Attributes
    ----------
    alpha : ndarray
        Amplitude from the closed form (14).

    Notes
    -----
    With k = de0 + c e0 (Lu, Chiu and Chen 2010, eq. (10))::

        f(t) = k - alpha sin(pi t / (2 tn))                        0 <= t <= tn
        f(t) = (k - alpha) (1 + cos(pi (t - tn)/(tf - tn))) / 2    tn < t <= tf
        f(t) = 0                                                    t > tf

    f is C^1 for every alpha; alpha from (14) makes e(tf) = 0, hence e'(tf) = 0 and
    e(t) = 0 for all t >= tf. The closed-form error is (11) on [0, tn] and (12) on (tn, tf].

    Examples
    --------
    >>> from tvsmc import TimeVaryingForcing
    >>> fn = TimeVaryingForcing(c=10.0, e0=-1.0, de0=0.0, tf=0.8, tn=0.4)
    >>> float(fn.value(0.0))   # f(0) = de0 + c e0, so s(0) = 0
    -10.0
    >>> abs(float(fn.error(0.8))) < 1e-12
    True
    """

    c: np.ndarray
    e0: np.ndarray
    de0: np.ndarray
    tf: np.ndarray
    tn: np.ndarray
    alpha: np.ndarray = field(init=False, repr=False)

    kind = "time_varying"

    def __post_init__(self) -> None:
        self._check_common()
        owner = type(self).__name__
        tf = as_float_array(owner, "tf", self.tf)
        tn = as_float_array(owner, "tn", self.tn)
        require(tf > 0, owner, "tf", tf, "be > 0 (terminal time in s)")
        require(tn > 0, owner, "tn", tn, "be > 0 (switching time in s)")
        require(tn < tf, owner, "tn", tn, f"satisfy 0 < tn < tf (tf = {tf.tolist()})")
        try:
            tf, tn = np.broadcast_to(tf, self.c.shape), np.broadcast_to(tn, self.c.shape)
        except ValueError:
            raise ValueError(
                f"{owner}: tf and tn have shapes {tf.shape}, {tn.shape}, which do not match the joints' shape {self.c.shape}"
            ) from None
        object.__setattr__(self, "tf", np.array(tf, dtype=float))
        object.__setattr__(self, "tn", np.array(tn, dtype=float))
        with np.errstate(all="ignore"):
            alpha = broadcast_eval(_tv_alpha_eval, 0, self.c, self.e0, self.de0, self.tn, self.tf)
        if not np.all(np.isfinite(alpha)):
            raise ValueError(f"{owner}: alpha (14) is not finite for c = {self.c.tolist()}, tn = {self.tn.tolist()}, "
                             f"tf = {self.tf.tolist()}: the design is outside floating-point range")
        object.__setattr__(self, "alpha", alpha)

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted(set(self.tn.ravel().tolist()) | set(self.tf.ravel().tolist())))

    def _evaluate(self, which: int, t: np.ndarray) -> np.ndarray:
        return broadcast_eval(_tv_eval, which, t, self.c, self.e0, self.de0, self.alpha, self.tn, self.tf)
