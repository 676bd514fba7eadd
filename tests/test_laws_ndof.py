"""The laws for n != 2: each law's step on 3- and 5-joint arms against its equations in NumPy.

The test plant is a chain with a constant, coupled mass matrix M = diag(J) + b 1 1^T, a
velocity term C(q, q')_ij = d sin(q_i - q_j) q'_j (nonzero, so the laws' choice of velocity
in C_hat(q, q') v is checked) and gravity w_i cos q_i; its parameters (J (n), b, w (n), d)
enter linearly, H(q, q', v, v') p = M v' + C(q, q') v + g (checked below). It is defined in the
child process only, with its own numba cache directory, so its types never enter the
package's cache. Its compiled overloads and its NumPy methods are written separately here.

For each law, at random states (Hypothesis, in the child), the torque and the diagnostics of
``ctl.step`` (after ``ctl.init``) are compared with the equations of the law's module docstring
computed in NumPy from the plant's NumPy methods ``inertia``, ``coriolis``, ``gravload`` and
``regressor`` and the parameter bounds, never from the law's compiled code. GSMC runs three
steps (the integral of s by the documented forward rule) with each forcing function; the
forcing is the paper's (spec section 4) with the TVSMC alpha found by numerical quadrature of
e(tf) = e0 exp(-c tf) + int_0^tf exp(-c (tf - t)) f(t) dt = 0 (affine in alpha), not by (14).
Tolerance: |u - u_ref| <= 1e-9 (1 + |u_ref|) (1e-8 for GSMC, whose alpha comes from quadrature
with relative accuracy ~1e-13).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap

CHILD = textwrap.dedent('''
    import json, math
    from typing import NamedTuple
    import numpy as np
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    from numba.extending import overload
    from scipy.integrate import quad
    from tvsmc._jit import OVERLOAD, is_model
    from tvsmc.plants.base import Manipulator, plant_gravity, plant_inverse_dynamics, plant_make_data, plant_regressor
    from tvsmc import (ComputedTorque, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                       SlidingModeController, SuperTwistingSMC, TerminalSMC)

    class ChainModel(NamedTuple):
        p: np.ndarray          # J (n), b, w (n), d

    @overload(plant_make_data, **OVERLOAD)
    def _md(model):
        if is_model(model, ChainModel):
            return lambda model: np.empty(0)

    @overload(plant_regressor, **OVERLOAD)
    def _reg(model, data, q, qd, v, vd, H):
        if is_model(model, ChainModel):
            def impl(model, data, q, qd, v, vd, H):
                n = q.size
                tot = 0.0
                for j in range(n):
                    tot += vd[j]
                for i in range(n):
                    for j in range(2 * n + 2):
                        H[i, j] = 0.0
                    H[i, i] = vd[i]
                    H[i, n] = tot
                    H[i, n + 1 + i] = math.cos(q[i])
                    c = 0.0
                    for j in range(n):
                        c += math.sin(q[i] - q[j]) * qd[j] * v[j]
                    H[i, 2 * n + 1] = c
            return impl

    @overload(plant_inverse_dynamics, **OVERLOAD)
    def _id(model, data, q, qd, v, vd, out):
        if is_model(model, ChainModel):
            def impl(model, data, q, qd, v, vd, out):
                n = q.size
                tot = 0.0
                for j in range(n):
                    tot += vd[j]
                for i in range(n):
                    c = 0.0
                    for j in range(n):
                        c += math.sin(q[i] - q[j]) * qd[j] * v[j]
                    out[i] = (model.p[i] * vd[i] + model.p[n] * tot + model.p[n + 1 + i] * math.cos(q[i])
                              + model.p[2 * n + 1] * c)
            return impl

    @overload(plant_gravity, **OVERLOAD)
    def _g(model, data, q, out):
        if is_model(model, ChainModel):
            def impl(model, data, q, out):
                n = q.size
                for i in range(n):
                    out[i] = model.p[n + 1 + i] * math.cos(q[i])
            return impl

    class Chain(Manipulator):
        def __init__(self, n, b=0.05, d=0.04):
            self.J, self.b, self.w, self.d = np.linspace(0.3, 0.1, n), b, np.linspace(2.0, 0.5, n), d
        n = property(lambda self: self.J.size)
        parameter_names = property(lambda self: tuple(f"J{i + 1}" for i in range(self.n)) + ("m_p",)
                                   + tuple(f"w{i + 1}" for i in range(self.n)) + ("d",))
        parameters = property(lambda self: np.concatenate([self.J, [self.b], self.w, [self.d]]))
        def inertia(self, q): return np.diag(self.J) + self.b * np.ones((self.n, self.n))
        def coriolis(self, q, qd): return self.d * np.sin(q[:, None] - q[None, :]) * qd[None, :]
        def gravload(self, q): return self.w * np.cos(q)
        def accel(self, q, qd, tau):
            return np.linalg.solve(self.inertia(q), tau - self.coriolis(q, qd) @ qd - self.gravload(q))
        def regressor(self, q, qd, v, vd):
            n = self.n
            H = np.zeros((n, 2 * n + 2)); H[:, :n] = np.diag(vd); H[:, n] = vd.sum()
            H[:, n + 1:2 * n + 1] = np.diag(np.cos(q))
            H[:, 2 * n + 1] = (np.sin(q[:, None] - q[None, :]) * qd[None, :] * v[None, :]).sum(axis=1)
            return H
        def energy(self, q, qd): return 0.5 * qd @ self.inertia(q) @ qd + self.w @ np.sin(q)
        def with_payload(self, payload): return Chain(self.n, payload, self.d)
        def compiled(self): return ChainModel(self.parameters)

    P = {"m_p": 0.02, "d": 0.01}
    def sig(x, a): return np.sign(x) * np.abs(x) ** a
    def sat(s, phi): return np.clip(s / phi, -1, 1)
    def lin(lo, hi, n): return np.linspace(lo, hi, n)       # per-joint gains: an index mix-up shows

    def laws_and_refs(n):
        arm = Chain(n)
        Pv = np.array([P.get(k, 0.0) for k in arm.parameter_names])
        M, C, g = arm.inertia, arm.coriolis, arm.gravload
        def gam(q, qd, v, vd, D): return D + np.abs(arm.regressor(q, qd, v, vd)) @ Pv
        def model(q, qd, a): return M(q) @ a + C(q, qd) @ qd + g(q)        # M a + C q' + g

        def smc(q, qd, q_d, qd_d, qdd_d, lam=lin(4, 6, n), K=lin(0.1, 0.3, n), D=lin(0.05, 0.01, n), eta=0.01,
                phi=lin(0.5, 0.3, n)):
            e, ed = q - q_d, qd - qd_d
            s, v, vd = ed + lam * e, qd_d - lam * e, qdd_d - lam * ed
            return M(q) @ vd + C(q, qd) @ v + g(q) - K * s - (gam(q, qd, v, vd, D) + eta) * sat(s, phi), None

        def tsmc(q, qd, q_d, qd_d, qdd_d, beta=lin(2, 4, n), r=3 / 5, K=lin(0.5, 1.5, n), eta=lin(5, 8, n),
                 phi=lin(0.4, 0.2, n), e_min=1e-3, D=lin(0.05, 0.02, n)):
            e, ed = q - q_d, qd - qd_d
            s = ed + beta * sig(e, r)
            a = qdd_d - beta * r * np.maximum(np.abs(e), e_min) ** (r - 1) * ed - K * s - eta * sat(s, phi)
            return model(q, qd, a) - gam(q, qd, qd, a, D) * sat(s, phi), s

        def ntsmc(q, qd, q_d, qd_d, qdd_d, beta=6.0, r=5 / 3, eta=9.0, phi=0.05, D=0.05):
            e, ed = q - q_d, qd - qd_d
            s = e + sig(ed, r) / beta
            a = qdd_d - beta / r * sig(ed, 2 - r) - eta * sat(s, phi)
            return model(q, qd, a) - gam(q, qd, qd, a, D) * sat(s, phi), s

        def ftsmc(q, qd, q_d, qd_d, qdd_d, k1=lin(1.0, 2.0, n), k2=lin(0.1, 0.3, n), l1=2.5, l2=1.4,
                  K=lin(0.5, 1.0, n), eta=lin(9.0, 12.0, n), phi=lin(0.03, 0.05, n), D=lin(0.05, 0.02, n)):
            e, ed = q - q_d, qd - qd_d
            s = e + k1 * sig(e, l1) + k2 * sig(ed, l2)
            a = qdd_d - (1 + k1 * l1 * np.abs(e) ** (l1 - 1)) * sig(ed, 2 - l2) / (k2 * l2) - K * s - eta * sat(s, phi)
            return model(q, qd, a) - gam(q, qd, qd, a, D) * sat(s, phi), s

        def sta(q, qd, q_d, qd_d, qdd_d, c=4.0, k1=3.0):                  # first step: z = 0
            e, ed = q - q_d, qd - qd_d
            s = ed + c * e
            return model(q, qd, qdd_d - c * ed - k1 * np.sqrt(np.abs(s)) * np.sign(s)), s

        def ct(q, qd, q_d, qd_d, qdd_d):
            return model(q, qd, qdd_d - 8.0 * (qd - qd_d) - 16.0 * (q - q_d)), None

        def pdg(q, qd, q_d, qd_d, qdd_d):
            return -2.0 * (q - q_d) - 0.5 * (qd - qd_d) + g(q), None

        laws = {
            "smc": (ConventionalSMC(arm, lam=lin(4, 6, n), K=lin(0.1, 0.3, n), D=lin(0.05, 0.01, n), P=P, eta=0.01,
                                    phi=lin(0.5, 0.3, n)), smc),
            "terminal": (TerminalSMC(arm, beta=lin(2, 4, n), p=5, q=3, K=lin(0.5, 1.5, n), eta=lin(5, 8, n),
                                     phi=lin(0.4, 0.2, n), e_min=1e-3, D=lin(0.05, 0.02, n), P=P), tsmc),
            "nonsingular_terminal": (NonsingularTerminalSMC(arm, beta=6.0, K=0.0, eta=9.0, phi=0.05, D=0.05, P=P), ntsmc),
            "fast_terminal": (FastTerminalSMC(arm, k1=lin(1.0, 2.0, n), k2=lin(0.1, 0.3, n), lam1=2.5, lam2=1.4,
                                              K=lin(0.5, 1.0, n), eta=lin(9.0, 12.0, n), phi=lin(0.03, 0.05, n),
                                              D=lin(0.05, 0.02, n), P=P), ftsmc),
            "super_twisting": (SuperTwistingSMC(arm, c=4.0, k1=3.0, k2=7.0), sta),
            "computed_torque": (ComputedTorque(arm, Kp=16.0, Kd=8.0), ct),
            "pd_gravity": (PDGravity(arm, Kp=2.0, Kd=0.5), pdg),
        }
        return arm, Pv, laws

    # ---------------------------------------------------------------- GSMC, spec sections 2-4
    GS = dict(c=lambda n: lin(4.0, 12.0, n), K=lambda n: lin(0.1, 0.3, n), D=lambda n: lin(0.05, 0.02, n),
              phi=lambda n: lin(1.0, 0.5, n), tf=lambda n: lin(0.8, 0.6, n), tn=lambda n: lin(0.3, 0.4, n))

    def tv_alpha_by_quadrature(c, e0, de0, tf, tn):
        """alpha with e(tf) = 0 for e' = -c e + f(t; alpha), f of (10) (affine in alpha)."""
        k = de0 + c * e0
        W = math.pi / (tf - tn)
        f0 = lambda t: k if t <= tn else k * (1 + math.cos(W * (t - tn))) / 2
        f1 = lambda t: -math.sin(math.pi * t / (2 * tn)) if t <= tn else -(1 + math.cos(W * (t - tn))) / 2
        kern = lambda t: math.exp(-c * (tf - t))
        opts = dict(points=[tn], epsabs=0.0, epsrel=1e-13, limit=200)
        i0 = quad(lambda t: kern(t) * f0(t), 0.0, tf, **opts)[0]
        i1 = quad(lambda t: kern(t) * f1(t), 0.0, tf, **opts)[0]
        return -(e0 * math.exp(-c * tf) + i0) / i1

    def forcing(kind, t, c, e0, de0, alpha, tf, tn):
        """(f, f') of spec section 4, one joint."""
        k = de0 + c * e0
        if kind == "none":
            return 0.0, 0.0
        if kind == "exponential":                                            # (7)
            return k * math.exp(-c * t), -c * k * math.exp(-c * t)
        w, W = math.pi / (2 * tn), math.pi / (tf - tn)                       # (10)
        if t <= tn:
            return k - alpha * math.sin(w * t), -alpha * w * math.cos(w * t)
        if t <= tf:
            return (k - alpha) * (1 + math.cos(W * (t - tn))) / 2, -(k - alpha) * W * math.sin(W * (t - tn)) / 2
        return 0.0, 0.0

    def gsmc_ref(arm, Pv, kind, t0, x0, steps):
        """(u, s, sigma, f) of (2), (3), (6) at each step; int s by the forward rule."""
        n = arm.n
        c, K, D, phi, tf, tn = (GS[k](n) for k in ("c", "K", "D", "phi", "tf", "tn"))
        q0, qd0, q_d0, qd_d0, _ = x0
        e0, de0 = q0 - q_d0, qd0 - qd_d0
        alpha = [tv_alpha_by_quadrature(c[i], e0[i], de0[i], tf[i], tn[i]) if kind == "time_varying" else 0.0
                 for i in range(n)]
        integ, s_prev, t_prev, out = np.zeros(n), np.zeros(n), t0, []
        for t, q, qd, q_d, qd_d, qdd_d in steps:
            integ = integ + (t - t_prev) * s_prev
            ff = np.array([forcing(kind, t - t0, c[i], e0[i], de0[i], alpha[i], tf[i], tn[i]) for i in range(n)])
            f, fd = ff[:, 0], ff[:, 1]
            e, ed = q - q_d, qd - qd_d
            s = ed + c * e - f                                                # (2)
            sigma = s + c * integ                                             # (3)
            v, vd = qd_d - c * e + f - c * integ, qdd_d - c * ed + fd - c * s
            gamma = D + np.abs(arm.regressor(q, qd, v, vd)) @ Pv
            u = arm.inertia(q) @ vd + arm.coriolis(q, qd) @ v + arm.gravload(q) - K * sigma - gamma * sat(sigma, phi)
            out.append((u, s, sigma, f))                                      # (6)
            s_prev, t_prev = s, t
        return out

    def close(a, b, tol, what):
        a, b = np.asarray(a), np.asarray(b)
        err = np.abs(a - b) / (1 + np.abs(b))
        assert np.all(err <= tol), (what, a, b, float(err.max()))

    num = st.floats(-2.0, 2.0)
    small = st.floats(-2e-3, 2e-3)                     # |e| < e_min of the terminal law sometimes
    checked = {}

    for n in (3, 5):
        arm, Pv, laws = laws_and_refs(n)
        # the plant's NumPy methods agree with each other: H p = M v' + C v + g, C = 0 at q' = 0 ...
        rng = np.random.default_rng(n)
        q, qd, v, vd = rng.uniform(-1, 1, (4, n))
        close(arm.regressor(q, qd, v, vd) @ arm.parameters,
              arm.inertia(q) @ vd + arm.coriolis(q, qd) @ v + arm.gravload(q), 1e-14, "H p")
        assert np.abs(arm.coriolis(q, qd)).max() > 1e-3
        vec = st.lists(num, min_size=n, max_size=n).map(np.array)
        err = st.lists(st.one_of(num, small), min_size=n, max_size=n).map(np.array)

        @settings(max_examples=25, deadline=None, database=None, suppress_health_check=list(HealthCheck))
        @given(q=vec, qd=vec, e=err, qd_d=vec, qdd_d=vec)
        def stateless(q, qd, e, qd_d, qdd_d):
            q_d = q - e
            for name, (ctl, ref) in laws.items():
                st0 = ctl.init(0.0, q, qd, (q_d, qd_d, qdd_d))
                u, _, diag = ctl.step(0.0, q, qd, (q_d, qd_d, qdd_d), st0)
                assert u.shape == (n,) and diag.shape == (len(ctl.diag_names), n)
                u_ref, s_ref = ref(q, qd, q_d, qd_d, qdd_d)
                close(u, u_ref, 1e-9, (name, n, "u"))
                if s_ref is not None:
                    close(diag[0], s_ref, 1e-9, (name, n, "s"))
                checked[f"{name}/{n}"] = checked.get(f"{name}/{n}", 0) + 1

        def gsmc_check(kind):
            ctl = SlidingModeController(arm, kind, P=P, **{k: f(n) for k, f in GS.items()})

            @settings(max_examples=12, deadline=None, database=None, suppress_health_check=list(HealthCheck))
            @given(t0=st.floats(0.0, 5.0), h=st.lists(st.floats(1e-3, 0.6), min_size=2, max_size=2),
                   x=st.lists(st.tuples(vec, vec, err, vec, vec), min_size=3, max_size=3))
            def three_steps(t0, h, x):
                states = [(q, qd, q - e, qd_d, qdd_d) for q, qd, e, qd_d, qdd_d in x]
                times = [t0, t0 + h[0], t0 + h[0] + h[1]]
                q, qd, q_d, qd_d, qdd_d = states[0]
                state = ctl.init(t0, q, qd, (q_d, qd_d, qdd_d))
                ref = gsmc_ref(arm, Pv, kind, t0, states[0], [(t, *x_) for t, x_ in zip(times, states)])
                for k, (t, (q, qd, q_d, qd_d, qdd_d)) in enumerate(zip(times, states)):
                    u, state, diag = ctl.step(t, q, qd, (q_d, qd_d, qdd_d), state)
                    u_ref, s, sigma, f = ref[k]
                    close(u, u_ref, 1e-8, (kind, n, k, "u"))
                    close(diag, np.stack([s, sigma, f]), 1e-8, (kind, n, k, "s, sigma, f"))
                checked[f"gsmc-{kind}/{n}"] = checked.get(f"gsmc-{kind}/{n}", 0) + 1
            three_steps()

        stateless()
        for kind in ("none", "exponential", "time_varying"):
            gsmc_check(kind)
    print(json.dumps(checked))
''')

LAWS = {"smc", "terminal", "nonsingular_terminal", "fast_terminal", "super_twisting", "computed_torque",
        "pd_gravity", "gsmc-none", "gsmc-exponential", "gsmc-time_varying"}


def test_every_law_on_three_and_five_joint_arms():
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        env["NUMBA_CACHE_DIR"] = cache
        proc = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=1200,
                              cwd=cache)
    assert proc.returncode == 0, proc.stderr[-4000:]
    checked = json.loads(proc.stdout.strip().splitlines()[-1])
    # every law's equations were checked on both arms (Hypothesis examples that passed)
    assert set(checked) == {f"{law}/{n}" for law in LAWS for n in (3, 5)}, sorted(checked)
    assert all(v >= 1 for v in checked.values()), checked
