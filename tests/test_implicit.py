"""The implicit switching terms (tvsmc.control._implicit) against the properties of their papers.

Acary and Brogliato (2010), Huber, Acary and Brogliato (2016): the implicit switch solves the
inclusion xi in Sgn(sigma_(k+1)) of the nominal discrete sliding dynamics; the discrete
nominal system reaches sigma = 0 in finitely many steps and stays there, xi strictly inside
[-1, 1] (no switching), while the explicit sgn(sigma_k) chatters with an amplitude O(h).
Brogliato, Polyakov and Efimov (2020): the implicit super-twisting step solves its inclusion
and the unperturbed discrete system reaches s = z = 0 in finitely many steps.
Independent routes: the soft-threshold (proximal map of |.|) closed form, scipy's brentq root
of the monotone scalar equation, and the discrete systems iterated here in NumPy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.optimize import brentq

from tvsmc.control._implicit import implicit_super_twisting, implicit_switch

pos = st.floats(1e-2, 10.0)


def _soft(x, thr):
    return math.copysign(max(abs(x) - thr, 0.0), x)


@given(m=pos, K=pos, gamma=pos, h=st.floats(1e-5, 1e-2), sigma=st.floats(-10, 10))
def test_diagonal_case_solves_the_inclusion(m, K, gamma, h, sigma):
    assume(h * K < m)
    xi = np.empty(1)
    implicit_switch(np.array([[m]]), np.array([K]), np.array([gamma]), h, np.array([sigma]), xi)
    nxt = ((m - h * K) * sigma - h * gamma * xi[0]) / m        # m (s+ - s) = -h K s - h gamma xi
    assert -1.0 <= xi[0] <= 1.0
    # the inclusion's unique solution: s+ = soft((m - h K) s, h gamma) / m (prox of h gamma |.|)
    assert nxt == pytest.approx(_soft((m - h * K) * sigma, h * gamma) / m, abs=1e-12 * (1 + abs(sigma)))
    if abs(nxt) > 1e-12 * (1 + abs(sigma)):
        assert xi[0] == math.copysign(1.0, nxt)


@given(a=st.floats(0.5, 3.0), b=st.floats(-0.4, 0.4), c=st.floats(0.5, 3.0), h=st.floats(1e-5, 1e-3),
       s=st.lists(st.floats(-1e-3, 1e-3), min_size=2, max_size=2))
def test_coupled_case_puts_sigma_on_the_surface_inside_the_box(a, b, c, h, s):
    M = np.array([[a, b], [b, c]])
    assume(np.linalg.eigvalsh(M).min() > 0.1)
    K = np.array([0.1, 0.02])
    gamma = np.array([5.0, 5.0])
    sig = np.array(s)
    xi = np.empty(2)
    implicit_switch(M, K, gamma, h, sig, xi)
    unconstrained = ((M - h * np.diag(K)) @ sig) / (h * gamma)
    if np.all(np.abs(unconstrained) < 1.0):
        nxt = sig - h * np.linalg.solve(M, K * sig + gamma * xi)
        np.testing.assert_allclose(nxt, 0.0, atol=1e-12)
    else:
        np.testing.assert_allclose(xi, np.clip(unconstrained, -1, 1), rtol=1e-12, atol=1e-15)


def test_h_zero_is_the_sign_of_M_sigma():
    xi = np.empty(2)
    M = np.array([[1.0, 0.5], [0.5, 1.0]])
    implicit_switch(M, np.ones(2), np.ones(2), 0.0, np.array([1.0, -3.0]), xi)
    np.testing.assert_array_equal(xi, np.sign(M @ [1.0, -3.0]))


def _scalar_loop(h, implicit, steps=400, m=0.5, K=0.1, gamma=2.0, sigma0=0.3):
    """The nominal discrete sliding dynamics m (s+ - s) = -h (K s + gamma xi), iterated in NumPy."""
    s = sigma0
    out, xis = [], []
    xi = np.empty(1)
    for _ in range(steps):
        if implicit:
            implicit_switch(np.array([[m]]), np.array([K]), np.array([gamma]), h, np.array([s]), xi)
            x = xi[0]
        else:
            x = math.copysign(1.0, s) if s != 0 else 0.0
        s = s - h * (K * s + gamma * x) / m
        out.append(s)
        xis.append(x)
    return np.array(out), np.array(xis)


@pytest.mark.parametrize("h", [1e-3, 2e-3, 5e-3, 1e-2])
def test_implicit_reaches_zero_in_finitely_many_steps_and_holds_it(h):
    m, gamma, sigma0 = 0.5, 2.0, 0.3
    s, xi = _scalar_loop(h, True)
    # reaching: |s| drops by at least h gamma / m per step while xi = +-1
    bound = math.ceil(sigma0 * m / (h * gamma)) + 1
    hit = int(np.argmax(np.abs(s) <= 1e-15))
    assert np.abs(s[hit]) <= 1e-15 and hit <= bound
    assert np.all(np.abs(s[hit:]) <= 1e-15)
    assert np.all(np.abs(xi[hit + 1:]) < 1.0)            # on the surface: no switching


def test_explicit_chatters_with_an_amplitude_of_order_h():
    hs = np.array([1e-3, 2e-3, 5e-3, 1e-2])
    amp = np.array([np.abs(_scalar_loop(h, False, steps=2000)[0][-200:]).max() for h in hs])
    m, gamma = 0.5, 2.0
    assert np.all(amp > 0.4 * hs * gamma / m) and np.all(amp <= 1.01 * hs * gamma / m)
    assert np.polyfit(np.log(hs), np.log(amp), 1)[0] == pytest.approx(1.0, abs=0.1)
    xi = _scalar_loop(1e-3, False, steps=2000)[1][-200:]
    assert np.all(np.abs(xi) == 1.0) and np.any(xi > 0) and np.any(xi < 0)


@given(s=st.floats(-5, 5), z=st.floats(-5, 5), h=st.floats(1e-5, 1e-2), k1=pos, k2=st.floats(1.0, 500.0))
def test_super_twisting_step_solves_its_inclusion(s, z, h, k1, k2):
    s1, z1, xi = implicit_super_twisting(s, z, h, k1, k2)
    r = s + h * z
    assert -1.0 <= xi <= 1.0
    assert z1 == pytest.approx(z - h * k2 * xi, abs=1e-12 * (1 + abs(z)))

    def g(x):          # x + h k1 sig(x)^(1/2) + h^2 k2 sgn(x) = r, monotone: its root by bisection
        return x + h * k1 * math.copysign(math.sqrt(abs(x)), x) + h * h * k2 * math.copysign(1.0, x) - r

    if abs(r) <= h * h * k2:
        assert s1 == 0.0
    else:
        lo, hi = (1e-300, abs(r)) if r > 0 else (-abs(r), -1e-300)
        assert s1 == pytest.approx(brentq(g, lo, hi, xtol=1e-15, rtol=1e-13), rel=1e-9, abs=1e-14)
        assert xi == math.copysign(1.0, r)
    # the rate command reproduces the prediction: s + h w = s1
    w = -k1 * math.copysign(math.sqrt(abs(s1)), s1) + z1
    assert s + h * w == pytest.approx(s1, abs=1e-9 * (1 + abs(s) + h * abs(z)))


@given(s0=st.floats(-2, 2), z0=st.floats(-2, 2), h=st.floats(1e-3, 1e-2))
def test_super_twisting_reaches_the_origin_in_finitely_many_steps(s0, z0, h):
    k1, k2 = 1.5 * math.sqrt(10.0), 11.0
    s, z = s0, z0
    for k in range(20000):
        s1, z1, _ = implicit_super_twisting(s, z, h, k1, k2)
        s = s + h * (-k1 * math.copysign(math.sqrt(abs(s1)), s1) + z1)
        z = z1
        if s == 0.0 and z == 0.0:
            break
    assert abs(s) < 1e-12 and abs(z) < 1e-9, (k, s, z)
    for _ in range(50):                          # and stays there
        s1, z1, _ = implicit_super_twisting(s, z, h, k1, k2)
        s, z = s1, z1
        assert abs(s) < 1e-12 and abs(z) < 1e-9
