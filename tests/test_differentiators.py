"""Levant's discrete differentiator and the filtering differentiator against their published properties.

References (module docstrings of tvsmc.hardware.differentiator / filtering_differentiator):
Levant 2003 (recursive differentiator and gains 1.1, 1.5, 2, 3, 5, 8), Levant 2005 (the
non-recursive form and its printed gains), Livne and Levant 2014 (homogeneous discretisation,
accuracy mu_i L rho^(n-i+1), rho = max(tau, (eps/L)^(1/(n+1)))), Levant and Livne 2020 (filtering).

What is checked, and how (independently of the code under test):

* the non-recursive gains equal the expansion of Levant's recursive form (a NumPy route written
  here from the recursive equations) and the values Levant (2005) prints for n = 2, 3;
* the discrete schemes are homogeneous (an identity of the equations, checked by scaling the
  samples and the step), and their Taylor terms are exact on a polynomial of degree <= n;
* without noise the error after the transient is O(tau^(n-i+1)) (the discrete scheme is only
  asymptotically exact, see the module notes): fitted log-log slopes within 0.1 of n - i + 1;
* with a bounded noise of size eps the error is O(eps^((n-i+1)/(n+1))): fitted slopes within
  0.06 for a noise held over the differentiator's own time scale rho = (eps/L)^(1/(n+1)) (the
  homogeneous worst case the bound is about), within 0.1 for i.i.d. uniform noise (standard
  differentiator only: the filtering one averages i.i.d. noise, its point: checked separately).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tvsmc.hardware.differentiator import LAM_RECURSIVE, effective_gains, hd_run, levant_gains
from tvsmc.hardware.filtering_differentiator import fd_run, filtering_gains

T_END = 20.0


def _derivs(t, n):
    """f = sin t + 0.5 cos 2t and its derivatives 0..n (closed forms); |f^(k)| <= 1 + 0.5 2^k."""
    out = []
    for k in range(n + 1):
        out.append(np.sin(t + k * math.pi / 2) + 0.5 * 2.0 ** k * np.cos(2 * t + k * math.pi / 2))
    return out


def _L(n):
    return 2.0 * (1.0 + 0.5 * 2.0 ** (n + 1))   # twice the bound on |f^(n+1)|


def _estimates(samples, tau, n, nf, L):
    """Estimates z_0..z_n at every t_k (the state before f_k is used)."""
    if nf == 0:
        g = effective_gains(n, [L])[0]
        x0 = np.zeros(n + 1)
        x0[0] = samples[0]
        out = np.empty((samples.size, n + 1))
        hd_run(samples, tau, g, x0, out)
        return out
    g = filtering_gains(n, nf, [L])[0]
    x0 = np.zeros(n + nf + 1)
    x0[nf] = samples[0]
    out = np.empty((samples.size, n + nf + 1))
    fd_run(samples, nf, tau, g, x0, out)
    return out[:, nf:]


def _errors(tau, n, nf, noise=None):
    """max |z_i - f^(i)| over the second half of [0, T_END], i = 0..n."""
    t = np.arange(0.0, T_END, tau)
    D = _derivs(t, n)
    f = D[0] if noise is None else D[0] + noise(t)
    z = _estimates(f, tau, n, nf, _L(n))
    m = t > T_END / 2
    return np.array([np.abs(z[m, i] - D[i][m]).max() for i in range(n + 1)])


def _slopes(xs, errs):
    return np.array([np.polyfit(np.log(xs), np.log(errs[:, i]), 1)[0] for i in range(errs.shape[1])])


# ---------------------------------------------------------------------------------------- gains
def test_gains_are_the_values_printed_by_levant_2005():
    # Levant (2005), non-recursive differentiators: n = 2: 2, 2.12, 1.1; n = 3: 3, 4.16, 3.06, 1.1
    np.testing.assert_allclose(levant_gains(2), [2.0, 2.12, 1.1], atol=0.005)
    np.testing.assert_allclose(levant_gains(3), [3.0, 4.16, 3.06, 1.1], atol=0.005)


def _recursive_rhs(z, f, L, n):
    """Right-hand side of Levant's (2003) recursive differentiator, written from its equations."""
    lam = LAM_RECURSIVE
    dz = np.empty(n + 1)
    v_prev = None
    for i in range(n + 1):
        arg = z[0] - f if i == 0 else z[i] - v_prev
        p = (n - i) / (n - i + 1)
        corr = -lam[n - i] * L ** (1.0 / (n - i + 1)) * abs(arg) ** p * np.sign(arg)
        v = corr + (z[i + 1] if i < n else 0.0)
        dz[i] = v
        v_prev = v
    return dz


@given(n=st.integers(1, 5), L=st.floats(0.1, 100.0),
       z=st.lists(st.floats(-10, 10), min_size=6, max_size=6), e=st.floats(1e-3, 10.0), neg=st.booleans())
def test_non_recursive_gains_expand_the_recursive_form(n, L, z, e, neg):
    # (|e| >= 1e-3: for a tiny e the recursive form's z_1 - v_0 rounds to 0 and the forms differ by rounding)
    z = np.array(z[: n + 1])
    f = z[0] - (-e if neg else e)
    g = effective_gains(n, [L])[0]
    e = z[0] - f
    nonrec = np.array([-g[j] * abs(e) ** ((n - j) / (n + 1)) * np.sign(e) + (z[j + 1] if j < n else 0.0)
                       for j in range(n + 1)])
    np.testing.assert_allclose(nonrec, _recursive_rhs(z, f, L, n), rtol=1e-9, atol=1e-9)


def test_gains_reject_orders_without_published_gains():
    with pytest.raises(ValueError, match="order = 6"):
        levant_gains(6)
    with pytest.raises(ValueError, match="filtering_order = 0"):
        filtering_gains(2, 0, [1.0])
    with pytest.raises(ValueError, match="filtering_order = 4"):
        filtering_gains(2, 4, [1.0])


# ----------------------------------------------------------------------- structural identities
@given(n=st.integers(1, 4), nf=st.integers(0, 1), kappa=st.floats(0.2, 5.0), tau=st.floats(1e-3, 2e-2),
       seed=st.integers(0, 2 ** 16))
def test_discrete_schemes_are_homogeneous(n, nf, kappa, tau, seed):
    # f -> kappa^(n+1) f(t / kappa), tau -> kappa tau maps the state as z_i -> kappa^(n+1-i) z_i
    # (w_m -> kappa^(N+2-m) w_m): Livne and Levant's condition for keeping the accuracy orders
    if n + nf > 5:
        return
    rng = np.random.default_rng(seed)
    f = np.cumsum(rng.normal(size=300)) * 0.1
    L = 3.0
    N = n + nf
    za = np.empty((f.size, N + 1))
    zb = np.empty((f.size, N + 1))
    x0 = rng.normal(size=N + 1)
    w = np.array([N + 1.0 - m for m in range(N + 1)])        # weights of w_1..w_nf, z_0..z_n
    if nf == 0:
        g = effective_gains(n, [L])[0]
        hd_run(f, tau, g, x0, za)
        hd_run(kappa ** (n + 1) * f, kappa * tau, g, kappa ** w * x0, zb)
    else:
        g = filtering_gains(n, nf, [L])[0]
        fd_run(f, nf, tau, g, x0, za)
        fd_run(kappa ** (n + 1) * f, nf, kappa * tau, g, kappa ** w * x0, zb)
    np.testing.assert_allclose(zb, kappa ** w * za, rtol=1e-8, atol=1e-10 * np.abs(kappa ** w * za).max())


@given(n=st.integers(1, 5), coef=st.lists(st.floats(-3, 3), min_size=6, max_size=6), tau=st.floats(1e-4, 1e-1),
       nf=st.integers(0, 2))
def test_taylor_terms_are_exact_on_a_polynomial(n, coef, tau, nf):
    # with L = 0 the corrections vanish and the step is the Taylor predictor, exact on a
    # polynomial of degree n (with L > 0 round-off of e_k sets the sign term off: module notes)
    if n + nf > 5:
        return
    p = np.polynomial.Polynomial(coef[: n + 1])
    t = np.arange(400) * tau
    ders = [p.deriv(i)(t) for i in range(n + 1)]
    N = n + nf
    x0 = np.zeros(N + 1)
    x0[nf:] = [d[0] for d in ders]
    out = np.empty((t.size, N + 1))
    if nf == 0:
        hd_run(ders[0], tau, effective_gains(n, [0.0])[0], x0, out)
    else:
        fd_run(ders[0], nf, tau, filtering_gains(n, nf, [0.0])[0], x0, out)
    for i in range(n + 1):
        scale = 1.0 + np.abs(ders[i]).max()
        np.testing.assert_allclose(out[:, nf + i], ders[i], atol=1e-9 * scale)
    np.testing.assert_allclose(out[:, :nf], 0.0, atol=1e-9 * (1.0 + np.abs(ders[0]).max()))


# ----------------------------------------------------------------------- accuracy (published)
@pytest.mark.parametrize("n, nf", [(2, 0), (3, 0), (2, 1), (1, 2)])
def test_noise_free_error_is_of_order_tau_to_the_n_minus_i_plus_1(n, nf):
    # Livne and Levant (2014): |z_i - f^(i)| <= mu_i L tau^(n-i+1) after the finite transient
    taus = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    errs = np.array([_errors(tau, n, nf) for tau in taus])
    slopes = _slopes(taus, errs)
    np.testing.assert_allclose(slopes, [n - i + 1 for i in range(n + 1)], atol=0.1)


def _held_noise(eps, n, seed=1):
    """Noise of size eps held over rho = (eps/L)^(1/(n+1)): the homogeneous scale of the bound."""
    rho = (eps / _L(n)) ** (1.0 / (n + 1))
    nu = np.random.default_rng(seed).uniform(-1.0, 1.0, int(T_END / rho) + 2)
    return lambda t: eps * nu[(t / rho).astype(int)]


@pytest.mark.parametrize("n, nf", [(2, 0), (3, 0), (2, 1), (2, 2)])
def test_noisy_error_is_of_order_eps_to_the_n_minus_i_plus_1_over_n_plus_1(n, nf):
    # Levant (2003), Livne and Levant (2014), Levant and Livne (2020): mu_i L^(i/(n+1)) eps^((n-i+1)/(n+1))
    epss = np.array([1e-7, 1e-6, 1e-5, 1e-4, 1e-3])
    errs = np.array([_errors(1e-4, n, nf, _held_noise(eps, n)) for eps in epss])
    slopes = _slopes(epss, errs)
    np.testing.assert_allclose(slopes, [(n - i + 1) / (n + 1) for i in range(n + 1)], atol=0.06)


def test_noisy_error_order_with_iid_uniform_noise():
    n = 2
    epss = np.array([1e-7, 1e-6, 1e-5, 1e-4, 1e-3])

    def iid(eps):
        return lambda t: eps * np.random.default_rng(0).uniform(-1.0, 1.0, t.size)

    errs = np.array([_errors(1e-4, n, 0, iid(eps)) for eps in epss])
    np.testing.assert_allclose(_slopes(epss, errs), [1.0, 2 / 3, 1 / 3], atol=0.1)


def test_filtering_differentiator_averages_iid_noise():
    # Levant and Livne (2020): the filtering differentiator also rejects noise of small
    # average; on i.i.d. uniform noise its velocity error is well below the standard one's
    def iid(t):
        return 1e-2 * np.random.default_rng(0).uniform(-1.0, 1.0, t.size)

    std = _errors(1e-4, 2, 0, iid)
    filt = _errors(1e-4, 2, 1, iid)
    assert filt[1] < 0.7 * std[1], (filt, std)
