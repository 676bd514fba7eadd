"""The issue-16 laws for n = 3: the first step on a coupled three-joint arm against the laws' equations.

The test plant (constant coupled mass matrix M = diag(J) + b 1 1^T, gravity w_i cos q_i, C = 0) is
that of tests/test_laws_ndof.py, defined in a child process with its own numba cache directory so
its types never enter the package's cache. Each law's first period (from init at t0 = 0) is
compared with the law's equations written here in NumPy (default gains; relative tolerance 1e-10).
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
    from numba.extending import overload
    from tvsmc._jit import OVERLOAD, is_model
    from tvsmc.plants.base import (Manipulator, plant_accel, plant_gravity, plant_inverse_dynamics, plant_make_data,
                                   plant_mass, plant_regressor)
    from tvsmc import (AdaptiveSuperTwistingSMC, FixedTimeSMC, IntegralSMC, PredefinedTimeSMC, PrescribedTimeControl,
                       SlotineLiAdaptive)

    N = 3

    class ChainModel(NamedTuple):
        p: np.ndarray          # J (N), b, w (N)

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
                    for j in range(2 * n + 1):
                        H[i, j] = 0.0
                    H[i, i] = vd[i]
                    H[i, n] = tot
                    H[i, n + 1 + i] = math.cos(q[i])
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
                    out[i] = model.p[i] * vd[i] + model.p[n] * tot + model.p[n + 1 + i] * math.cos(q[i])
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
        def __init__(self, b):
            self.J, self.b, self.w = np.array([0.3, 0.2, 0.1]), b, np.array([2.0, 1.0, 0.5])
        n = property(lambda self: N)
        parameter_names = property(lambda self: ("J1", "J2", "J3", "m_p", "w1", "w2", "w3"))
        parameters = property(lambda self: np.concatenate([self.J, [self.b], self.w]))
        def inertia(self, q): return np.diag(self.J) + self.b * np.ones((N, N))
        def coriolis(self, q, qd): return np.zeros((N, N))
        def gravload(self, q): return self.w * np.cos(q)
        def accel(self, q, qd, tau): return np.linalg.solve(self.inertia(q), tau - self.gravload(q))
        def regressor(self, q, qd, v, vd):
            H = np.zeros((N, 2 * N + 1)); H[:, :N] = np.diag(vd); H[:, N] = vd.sum(); H[:, N + 1:] = np.diag(np.cos(q))
            return H
        def energy(self, q, qd): return 0.5 * qd @ self.inertia(q) @ qd + self.w @ np.sin(q)
        def with_payload(self, payload): return Chain(payload)
        def compiled(self): return ChainModel(self.parameters)

    arm = Chain(0.05)
    M, grav = arm.inertia(None), arm.gravload
    def sig(x, a): return np.sign(x) * np.abs(x) ** a
    def fxt(q, qd, e, ed):
        phi = 10 * sig(e, 0.5) + 10 * sig(e, 1.5)
        dphi = 10 * 0.5 * np.abs(e) ** -0.5 + 10 * 1.5 * np.abs(e) ** 0.5
        s = ed + phi
        return M @ (-dphi * ed - 10 * sig(s, 0.5) - 10 * sig(s, 1.5)) + grav(q)
    def pdt(q, qd, e, ed):
        P1 = lambda x: np.exp(np.abs(x) ** 0.5) * sig(x, 0.5) / (0.5 * 0.4)
        dP1 = np.exp(np.abs(e) ** 0.5) * (0.5 + 0.5 * np.abs(e) ** -0.5) / (0.5 * 0.4)
        s = ed + P1(e)
        return M @ (-dP1 * ed - P1(s)) + grav(q)
    def ptc(q, qd, e, ed):
        lam, dlam, rho = 3 / 0.8, 3 / 0.8 ** 2, 3 / 0.8
        return M @ (-lam * ed - dlam * e - rho * (ed + lam * e)) + grav(q)
    def ast(q, qd, e, ed):
        s = ed + 10 * e
        return M @ (-10 * ed - 5 * np.sqrt(np.abs(s)) * np.sign(s)) + grav(q)
    def ismc(q, qd, e, ed):
        return M @ (-20 * ed - 100 * e) + grav(q)
    def sl(q, qd, e, ed):
        return M @ (-10 * ed) + grav(q) - 1.0 * (ed + 10 * e)
    laws = {
        "fixed_time": (FixedTimeSMC(arm), fxt),
        "predefined_time": (PredefinedTimeSMC(arm, Tc=0.8), pdt),
        "prescribed_time": (PrescribedTimeControl(arm, T=0.8), ptc),
        "adaptive_super_twisting": (AdaptiveSuperTwistingSMC(arm), ast),
        "integral_smc": (IntegralSMC(arm, P={"m_p": 0.02}), ismc),
        "slotine_li": (SlotineLiAdaptive(arm), sl),
    }
    rng = np.random.default_rng(1)
    out = {}
    for name, (ctl, ref) in laws.items():
        worst = 0.0
        for _ in range(5):
            q, qd, q_d = rng.uniform(-1, 1, (3, N))
            z = np.zeros(N)
            st = ctl.init(0.0, q, qd, (q_d, z, z))
            u, st, diag = ctl.step(0.0, q, qd, (q_d, z, z), st)
            assert u.shape == (N,) and diag.shape == (len(ctl.diag_names), N)
            worst = max(worst, float(np.max(np.abs(u - ref(q, qd, q - q_d, qd)) / (1 + np.abs(u)))))
        out[name] = worst
    print(json.dumps(out))
''')


def test_each_new_law_on_a_three_joint_arm():
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        env["NUMBA_CACHE_DIR"] = cache
        proc = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-3000:]
    worst = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(worst) == {"fixed_time", "predefined_time", "prescribed_time", "adaptive_super_twisting",
                          "integral_smc", "slotine_li"}
    for name, err in worst.items():
        assert err < 1e-10, (name, err)
