"""Accuracy and speed figures of the core (forcing functions, alpha (14), design).

Prints: the worst relative error of alpha (14) against a numerical root of e(tf; alpha) = 0
(scipy brentq on the closed form with alpha free) over a grid of c*tf up to 2e4 and tn/tf in
(1e-6, 1 - 1e-6); the worst continuity jump of e and f at tn and tf (one ulp apart); and
timing of vectorised evaluation and of the forward and inverse designs.

    python benchmarks/bench_core.py
"""

import itertools
import time

import numpy as np
from scipy import optimize

from tvsmc import TimeVaryingForcing
from tvsmc.design import design, min_terminal_time
from tvsmc.forcing.time_varying import tv_state


def main() -> None:
    worst_alpha = worst_e = worst_f = 0.0
    ctf = []
    cases = 0
    for c, tf, r, (e0, de0) in itertools.product([0.01, 1.0, 10.0, 100.0, 1000.0, 2000.0], [0.05, 0.8, 10.0],
                                                 [1e-6, 1e-3, 0.25, 0.5, 0.75, 1 - 1e-3, 1 - 1e-6],
                                                 [(-1.0, 0.0), (0.5, 3.0), (2.0, -7.0)]):
        tn = r * tf
        fn = TimeVaryingForcing(c, e0, de0, tf, tn)
        k = de0 + c * e0
        span = 10 * (abs(k) + 1)
        g = lambda a: tv_state(tf, c, e0, de0, a, tn, tf)[2]  # noqa: E731
        while np.sign(g(-span)) == np.sign(g(span)):
            span *= 10
        root = optimize.brentq(lambda a: tv_state(tf, c, e0, de0, a, tn, tf)[2], -span, span, xtol=1e-15,
                               rtol=1e-15, maxiter=500)
        worst_alpha = max(worst_alpha, abs(float(fn.alpha) - root) / max(abs(root), 1e-300))
        alpha = float(fn.alpha)
        scale_e = abs(e0) + abs(de0) / c + abs(k) / c
        for tb in (tn, tf):
            a = tv_state(tb, c, e0, de0, alpha, tn, tf)
            b = tv_state(np.nextafter(tb, np.inf), c, e0, de0, alpha, tn, tf)
            worst_e = max(worst_e, abs(a[2] - b[2]) / scale_e)
            worst_f = max(worst_f, abs(a[0] - b[0]) / (abs(k) + abs(alpha)))
        ctf.append(c * tf)
        cases += 1
    print(f"cases: {cases}, c*tf in [{min(ctf):.3g}, {max(ctf):.3g}]")
    print(f"worst relative alpha error vs numerical root : {worst_alpha:.3e}  (target 1e-10)")
    print(f"worst continuity jump of e (rel. to |e| scale): {worst_e:.3e}  (target 1e-12)")
    print(f"worst continuity jump of f (rel. to |k|+|alpha|): {worst_f:.3e}")

    fn = TimeVaryingForcing(np.full(2, 10.0), np.array([-1.0, 1.0]), np.zeros(2), 0.8, 0.4)
    t = np.linspace(0, 1, 100_000)
    fn.error(t)
    t0 = time.perf_counter()
    for _ in range(10):
        fn.error(t)
    dt = (time.perf_counter() - t0) / 10
    print(f"error(t) for 100,000 times x 2 joints: {dt * 1e3:.2f} ms ({dt / 2e5 * 1e9:.1f} ns per value)")
    t0 = time.perf_counter()
    for tn in (0.2, 0.4, 0.6):
        design(10, -1, 0, 0.8, tn)
    print(f"forward design (3 tn): {(time.perf_counter() - t0) * 1e3:.1f} ms")
    t0 = time.perf_counter()
    d = min_terminal_time(10, -1, 0, 30.0)
    print(f"inverse design min tf for peak |e''| <= 30: tf = {d.tf:.7f} s in {(time.perf_counter() - t0):.2f} s")


if __name__ == "__main__":
    main()
