"""The compiled batch metrics (tvsmc.metrics.run_metrics) against the NumPy ones on the same signals.

Reference: :func:`tvsmc.sim.result.result_metrics`, built on scipy.integrate.trapezoid,
np.interp, np.diff and np.max: an independent implementation of the same definitions. The
signals are recorded closed-loop runs (a law with sigma and one without, horizons inside and
beyond the run) and random signals (Hypothesis). Tolerance: rtol 1e-12 (the sums run in
another order than NumPy's pairwise summation), exact for the order statistics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tvsmc import (ComputedTorque, Experiment, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm,
                   simulate, simulate_batch)
from tvsmc.metrics import RUN_METRIC_ROWS, run_metrics
from tvsmc.sim.result import METRIC_NAMES, result_metrics

ARM = TwoLinkArm(payload=0.2)
Q0 = np.array([-math.pi / 2, 0.0])
EXACT = ("settling_time", "peak_torque", "sigma0", "final_error")


def _compiled(t, q, q_d, u, diag, sigma_row, T, fraction=0.05):
    out = np.full((len(RUN_METRIC_ROWS), q.shape[1]), -123.0)
    run_metrics(t, q, q_d, u, diag, sigma_row, T, fraction, out)
    return dict(zip(RUN_METRIC_ROWS, out))


def _check(got, ref):
    assert set(got) == set(ref)
    for k in ref:
        if k in EXACT:
            np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
        else:
            np.testing.assert_allclose(got[k], ref[k], rtol=1e-12, atol=1e-300, err_msg=k)


def test_rows_are_the_result_metric_names():
    assert RUN_METRIC_ROWS == METRIC_NAMES


@pytest.mark.parametrize("T", [1.0, 0.3, 0.30001, 5.0])
@pytest.mark.parametrize("law", ["gsmc", "computed_torque"])
def test_recorded_runs(law, T):
    ctl = SlidingModeController(ARM, "time_varying", tf=0.8, tn=0.4) if law == "gsmc" else \
        ComputedTorque.from_bandwidth(ARM, 20.0)
    res = simulate(Experiment(TwoLinkArm(payload=0.3), ctl, StepReference(tuple(Q0 + 1.0)),
                              config=SimulationConfig(T=1.0, q0=Q0)))
    assert res.ok
    names = ctl.diag_names
    diag = np.ascontiguousarray(np.stack([res.diagnostics[n] for n in names], axis=1)) if names else \
        np.zeros((res.t.size, 0, 2))
    row = names.index("sigma") if "sigma" in names else -1
    got = _compiled(res.t, res.q, res.q_d, res.u, diag, row, T)
    ref = result_metrics(res.t, res.e, res.u, res.diagnostics.get("sigma"), T)
    _check(got, ref)
    assert np.all(np.isfinite(got["iae"])) and np.all(got["iae"] > 0)
    assert (law == "gsmc") == bool(np.all(np.isfinite(got["sigma0"])))


@st.composite
def signals(draw):
    R = draw(st.integers(2, 40))
    n = draw(st.integers(1, 3))
    steps = draw(st.lists(st.floats(1e-3, 1.0), min_size=R - 1, max_size=R - 1))
    t0 = draw(st.floats(0.0, 1.0))
    t = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    fl = st.floats(-10.0, 10.0)
    q = np.array(draw(st.lists(fl, min_size=R * n, max_size=R * n))).reshape(R, n)
    q_d = np.array(draw(st.lists(fl, min_size=R * n, max_size=R * n))).reshape(R, n)
    u = np.array(draw(st.lists(fl, min_size=R * n, max_size=R * n))).reshape(R, n)
    if draw(st.booleans()):   # a tail inside the band, so the settling time is interpolated
        q[-draw(st.integers(1, R - 1)):] = q_d[-1]
    frac = draw(st.floats(0.0, 1.0))
    T = t[0] + frac * (t[-1] - t[0]) if frac > 0 else t[-1] + 1.0
    if draw(st.booleans()):   # T on a sample
        T = float(t[draw(st.integers(1, R - 1))])
    return t, q, q_d, u, T


@given(signals())
def test_random_signals(sig):
    t, q, q_d, u, T = sig
    diag = np.ascontiguousarray(np.stack([q, u], axis=1))   # sigma := row 1 (u's numbers)
    got = _compiled(t, q, q_d, u, diag, 1, T)
    ref = result_metrics(t, q - q_d, u, u, T)
    _check(got, ref)


def test_settling_edge_cases():
    t = np.linspace(0.0, 1.0, 11)
    z = np.zeros((11, 1))
    e_in = np.full((11, 1), 0.0)          # never leaves a zero band: t[0]
    e_out = np.linspace(1.0, 0.5, 11)[:, None]   # still outside at the end: inf
    for e in (e_in, e_out):
        got = _compiled(t, e, z, z, np.zeros((11, 1, 1)), -1, 1.0)
        ref = result_metrics(t, e, z, None, 1.0)
        _check(got, ref)
    assert _compiled(t, e_in, z, z, np.zeros((11, 1, 1)), -1, 1.0)["settling_time"][0] == 0.0
    assert _compiled(t, e_out, z, z, np.zeros((11, 1, 1)), -1, 1.0)["settling_time"][0] == np.inf


def test_batch_metrics_equal_the_results_metrics():
    """simulate_batch's compiled metrics = the full result's NumPy metrics, member by member."""
    exps = [Experiment(TwoLinkArm(payload=p), SlidingModeController(ARM, "time_varying", tf=tf, tn=tf / 2),
                       StepReference(tuple(Q0 + 1.0)), config=SimulationConfig(T=0.5, q0=Q0), label=f"{p} {tf}")
            for p in (0.1, 0.3) for tf in (0.3, 0.4)]
    batch = simulate_batch(exps, workers=2, T=0.4)
    for ex, b in zip(exps, batch):
        assert b.ok and b.label == ex.label
        _check(b.metrics, simulate(ex).metrics(T=0.4))
