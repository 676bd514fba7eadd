"""Implicit (backward-Euler) discretisation of the set-valued switching terms of sliding laws.

A sampled sliding law that evaluates sgn(sigma_k) at the current sample chatters: sigma jumps
across 0 by O(Ts) at every sample. The implicit discretisation (V. Acary and B. Brogliato,
"Implicit Euler numerical scheme and chattering-free implementation of sliding mode systems",
Systems & Control Letters 59 (2010) 284-293; O. Huber, V. Acary and B. Brogliato, "Lyapunov
stability and performance analysis of the implicit discrete sliding mode control", IEEE TAC 61
(2016) 3016-3030) solves the switch at the *next* sample instead: xi_(k+1) in Sgn(sigma_(k+1)),
with sigma_(k+1) predicted by the nominal discrete sliding dynamics. The solution is a
projection onto [-1, 1]; on the sliding surface xi is strictly inside (no switching) and the
nominal sigma is 0 after finitely many samples.

**GSMC (unforced, REA-GSMC, TVSMC) and conventional SMC (Slotine-Li)** (:func:`implicit_switch`): with an exact model,
the laws u = H p_hat - K sigma - Gamma sgn(sigma) give M sigma' + C sigma = -K sigma -
Gamma sgn(sigma). Over one sample h, with the linear term at sigma_k (explicit) and the switch
at sigma_(k+1) (implicit), and C sigma (O(|sigma|), zero on the surface) left out::

    M (sigma_(k+1) - sigma_k) = -h K sigma_k - h Gamma xi,        xi_i in Sgn(sigma_(k+1), i)

Putting sigma_(k+1) = 0 gives xi = Gamma^-1 (M - h K) sigma_k / h; projected per joint,

    xi_i = proj_[-1, 1]( ((M - h K) sigma_k)_i / (h gamma_i) ).

This is the exact solution of the inclusion when it lies inside the box (on and near the
surface: the case that chatters) or when M is diagonal (then, outside the box, xi_i =
sign(sigma_(k+1), i) with sigma_(k+1), i = ((m_ii - h K_i) sigma_k,i - h gamma_i xi_i) / m_ii);
for a coupled M outside the box it is the per-joint projection of the unconstrained solution,
not the solution of the coupled inclusion (Huber et al. 2016 solve that as a complementarity
problem). As h -> 0, xi -> sgn(((M - h K) sigma)_i) = sgn((M sigma)_i): at h = 0 (the first
sample, no period elapsed yet) the switch is that sign.

**Super-twisting** (:func:`implicit_super_twisting`; B. Brogliato, A. Polyakov and D. Efimov,
"The implicit discretization of the super-twisting sliding-mode control algorithm", IEEE TAC 65
(2020) 3707-3713): the nominal s' = -k1 sig(s)^(1/2) + z, z' = -k2 sgn(s) (exact model,
computed torque) discretised with s and the switch at the next sample::

    s_(k+1) = s_k + h (-k1 sig(s_(k+1))^(1/2) + z_(k+1)),   z_(k+1) = z_k - h k2 xi,   xi in Sgn(s_(k+1))

With r = s_k + h z_k: if |r| <= h^2 k2 then s_(k+1) = 0 and xi = r / (h^2 k2); otherwise
s_(k+1) = sign(r) x^2 with x = (-h k1 + sqrt(h^2 k1^2 + 4 (|r| - h^2 k2))) / 2 and xi = sign(r).
The rate command is w = -k1 sig(s_(k+1))^(1/2) + z_(k+1) = (s_(k+1) - s_k) / h. Unperturbed,
the discrete system reaches s = z = 0 in finitely many steps (one step after s = 0: then r =
h z_k and z_(k+1) = 0).
"""

from __future__ import annotations

import math

from .._jit import jit

__all__ = ["DISCRETISATIONS", "check_discretisation", "proj_box", "implicit_switch", "implicit_switch_i", "implicit_super_twisting"]

#: Values of the ``discretisation`` field of the laws that have an implicit form.
DISCRETISATIONS = ("explicit", "implicit")


def check_discretisation(owner: str, value) -> None:
    """Raise ``ValueError`` naming ``discretisation`` unless value is one of :data:`DISCRETISATIONS`."""
    if value not in DISCRETISATIONS:
        raise ValueError(f"{owner}: discretisation = {value!r} is invalid: must be one of "
                         + ", ".join(repr(d) for d in DISCRETISATIONS))


@jit(inner=True)
def proj_box(x):
    """The projection of x onto [-1, 1]."""
    return min(1.0, max(-1.0, x))


@jit(inner=True)
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit(inner=True)
def implicit_switch_i(M, K_i, gamma_i, h, sigma, i):
    """The implicit switch of joint i: proj(((M - h K) sigma)_i / (h gamma_i)) (module notes).

    Parameters
    ----------
    M : ndarray, shape (n, n)
        The model's mass matrix M_hat(q_k).
    K_i : float
        Linear gain of joint i.
    gamma_i : float
        Switching gain of joint i (>= 0; 0 gives the sign, which the law multiplies by 0).
    h : float
        The sample period (>= 0; 0: the limit sgn((M sigma)_i)).
    sigma : ndarray, shape (n,)
        The sliding variable at t_k.
    i : int

    Returns
    -------
    float
        xi_i in [-1, 1].
    """
    w = -h * K_i * sigma[i]
    for j in range(sigma.size):
        w += M[i, j] * sigma[j]
    hg = h * gamma_i
    return proj_box(w / hg) if hg > 0.0 else _sgn(w)


@jit(inner=True)
def implicit_switch(M, K, gamma, h, sigma, xi):
    """:func:`implicit_switch_i` for every joint into ``xi`` (n,); K, gamma (n,)."""
    for i in range(sigma.size):
        xi[i] = implicit_switch_i(M, K[i], gamma[i], h, sigma, i)


@jit(inner=True)
def implicit_super_twisting(s, z, h, k1, k2):
    """One implicit super-twisting step (Brogliato, Polyakov and Efimov 2020; module notes).

    Parameters
    ----------
    s, z : float
        Sliding variable and integral state at t_k.
    h : float
        Sample period (>= 0; 0 returns the explicit values (s, z, sign(s))).
    k1, k2 : float
        Gains (> 0).

    Returns
    -------
    (float, float, float)
        (s_(k+1), z_(k+1), xi): the predicted sliding variable, the integral state to use now
        and keep, and the switch in [-1, 1].
    """
    if h <= 0.0:
        return s, z, _sgn(s)
    r = s + h * z
    thr = h * h * k2
    if abs(r) <= thr:
        return 0.0, z - r / h, r / thr
    sg = _sgn(r)
    b = h * k1
    c = abs(r) - thr
    x = 2.0 * c / (b + math.sqrt(b * b + 4.0 * c))   # the positive root of x^2 + b x = c, without cancellation
    return sg * x * x, z - h * k2 * sg, sg
