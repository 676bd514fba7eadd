"""The component seam: cache keyed to all sources, cache across processes, delay, value semantics.

References: the delay is checked against its definition (u applied at k = command of k - d);
the cache tests run fresh Python processes on a copy of the package and observe numba's own
cache statistics; content keys are compared across processes.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import tvsmc
from tvsmc import (Experiment, Hardware, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm,
                   simulate)
from tvsmc._params import content_key
from tvsmc.sim import Status

SRC = Path(tvsmc.__file__).resolve().parent


def _run(code: str, pythonpath: Path, env_extra: dict | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(pythonpath)
    env.update(env_extra or {})
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


_RK4 = """
import json, numpy as np, tvsmc
from tvsmc import Hardware, TwoLinkArm
from tvsmc.sim.integrators import rk4_integrate
assert tvsmc.__file__.startswith({root!r}), tvsmc.__file__
fr = Hardware.paper(coulomb=np.array([0.03, 0.006]), viscous=np.array([0.5, 0.2])).compiled(2)[3]
q, qd = rk4_integrate(TwoLinkArm().compiled(), fr, np.array([-1.2, 0.4]), np.array([1.0, -2.0]),
                      np.zeros(2), 1e-3, 50)
st = rk4_integrate.stats
print(json.dumps({{"q": q.tolist(), "qd": qd.tolist(), "hits": sum(st.cache_hits.values()),
                  "misses": sum(st.cache_misses.values())}}))
"""


def test_cache_is_invalidated_by_an_edit_of_a_helper_in_another_file(tmp_path):
    # a copy of the package: the caller (sim/integrators.py) is cached, then a helper it
    # inlines from another file (hardware/friction.py) is edited; the caller must not load
    # its stale machine code
    root = tmp_path / "pkg"
    shutil.copytree(SRC, root / "tvsmc", ignore=shutil.ignore_patterns("__pycache__"))
    code = _RK4.format(root=str(root))
    first = _run(code, root)
    again = _run(code, root)
    assert again["hits"] >= 1 and again["misses"] == 0          # a second process loads from the cache
    assert again["q"] == first["q"]
    fric = root / "tvsmc" / "hardware" / "friction.py"
    text = fric.read_text()
    assert text.count("+ fv[i] * qd[i]") == 1
    fric.write_text(text.replace("+ fv[i] * qd[i]", "+ 3.0 * fv[i] * qd[i]"))  # triple the viscous term
    edited = _run(code, root)
    assert edited["misses"] >= 1                                 # recompiled, not loaded
    assert not np.allclose(edited["qd"], first["qd"], rtol=0, atol=1e-9)


def test_second_process_loads_the_closed_loop_from_the_cache():
    code = """
    import json, math, numpy as np
    from tvsmc import Experiment, SimulationConfig, SlidingModeController, StepReference, TwoLinkArm, simulate
    from tvsmc.sim.kernel import COMPILED
    ctl = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4)
    res = simulate(Experiment(TwoLinkArm(payload=0.3), ctl, StepReference([-math.pi / 2 + 1, 1.0]),
                              config=SimulationConfig(T=0.01)))
    sts = [f.stats for f in COMPILED.values()]
    print(json.dumps({"ok": bool(res.ok), "hits": [sum(st.cache_hits.values()) for st in sts],
                      "misses": sum(sum(st.cache_misses.values()) for st in sts)}))
    """
    _run(code, SRC.parent)                  # compiles if this source tree has no cache yet
    second = _run(code, SRC.parent)
    assert second["ok"] and min(second["hits"]) >= 1 and second["misses"] == 0


def _step_experiment(hardware, T=0.05, **ctl):
    c = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4, **ctl)
    return Experiment(TwoLinkArm(payload=0.3), c, StepReference([-math.pi / 2 + 1, 1.0]), hardware,
                      SimulationConfig(T=T))


@pytest.mark.parametrize("d", [1, 3])
def test_delay_applies_the_command_of_d_periods_ago(d):
    hw = Hardware.paper(counts_per_rev=None, velocity="ideal", torque_limit=None, delay_periods=d)
    res = simulate(_step_experiment(hw))
    assert res.ok
    np.testing.assert_array_equal(res.u[:d], 0.0)               # nothing has arrived yet
    np.testing.assert_array_equal(res.u[d:], res.u_cmd[:-d])    # the definition, exactly
    undelayed = simulate(_step_experiment(Hardware.paper(counts_per_rev=None, velocity="ideal", torque_limit=None)))
    assert np.max(np.abs(res.q - undelayed.q)) > 1e-9           # and it changes the motion


def test_delay_goes_through_the_limits_and_dac():
    hw = Hardware.paper(delay_periods=1)
    res = simulate(_step_experiment(hw, T=0.02))
    lim = hw.torque_limit
    lsb = lim / 2 ** 11
    expected = np.clip(np.floor(np.clip(res.u_cmd[:-1], -lim, lim) / lsb + 0.5), -2 ** 11, 2 ** 11 - 1) * lsb
    np.testing.assert_allclose(res.u[1:], expected, rtol=0, atol=1e-15)


def test_delay_periods_validated():
    with pytest.raises(ValueError, match="Hardware.paper: delay_periods = -1 is invalid"):
        Hardware.paper(delay_periods=-1)
    with pytest.raises(ValueError, match="Hardware.paper: delay_periods = 0.5 is invalid"):
        Hardware.paper(delay_periods=0.5)


def test_torque_limit_none_means_no_limits_and_no_dac():
    hw = Hardware.paper(torque_limit=None)          # dac_bits keeps its default of 12: ignored, as documented
    assert hw.torque_limit is None and hw.actuator.compiled(2).limits_on is False
    res = simulate(_step_experiment(hw, T=0.01))
    np.testing.assert_array_equal(res.u, res.u_cmd)


def test_status_is_an_enum_and_reads_as_text():
    res = simulate(_step_experiment(Hardware.ideal(), T=0.3, K=1e5))
    assert res.status is Status.STATE_BOUND and res.status == "state bound exceeded"
    assert res.message.startswith("state bound exceeded at step ")
    with pytest.raises(ValueError, match="SimulationResult.metrics: the run did not finish"):
        res.metrics()


def test_diagnostics_by_name():
    res = simulate(_step_experiment(Hardware.ideal(), T=0.01))
    assert set(res.diagnostics) == {"s", "sigma", "f"}
    # (3): sigma = s + c int s, and int s starts at 0: sigma(0) = s(0)
    np.testing.assert_array_equal(res.sigma[0], res.s[0])
    with pytest.raises(AttributeError, match="no 'rho'"):
        res._diag("rho")


def test_content_keys_equal_for_equal_parameters_and_stable_across_processes():
    a = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying", K=[0.1, 0.02])
    b = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying", K=np.array([0.1, 0.02]))
    c = SlidingModeController(TwoLinkArm(payload=0.25), "time_varying", K=[0.1, 0.02])
    assert a == b and hash(a) == hash(b) and content_key(a) == content_key(b)
    assert a != c and content_key(a) != content_key(c)
    assert Hardware.paper() == Hardware.paper() and Hardware.paper() != Hardware.paper(delay_periods=1)
    assert SimulationConfig() == SimulationConfig() and SimulationConfig() != SimulationConfig(T=2.0)
    other = _run("""
    import json
    from tvsmc import SlidingModeController, TwoLinkArm
    from tvsmc._params import content_key
    print(json.dumps({"key": content_key(SlidingModeController(TwoLinkArm(payload=0.2), "time_varying", K=[0.1, 0.02]))}))
    """, SRC.parent)
    assert other["key"] == content_key(a)


def test_only_a_scalar_broadcasts_to_every_joint():
    with pytest.raises(ValueError, match=r"SlidingModeController: K = \[0.1\] is invalid: must be a scalar or have one"):
        SlidingModeController(TwoLinkArm(), "time_varying", K=[0.1])


def test_step_accepts_lists_and_gives_what_arrays_give():
    ctl = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying")
    q, qd, ref = np.array([-1.4, 0.1]), np.array([0.2, -0.1]), (np.array([-0.57, 1.0]), np.zeros(2), np.zeros(2))
    st = ctl.init(0.0, q, qd, ref)
    u1, s1, d1 = ctl.step(1e-3, q, qd, ref, st)
    u2, s2, d2 = ctl.step(1e-3, q.tolist(), qd.tolist(), tuple(r.tolist() for r in ref), st.tolist())
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(s1, s2)
    with pytest.raises(ValueError, match=r"SlidingModeController: q_meas must have shape \(2,\)"):
        ctl.step(1e-3, [1.0, 2.0, 3.0], qd, ref, st)


def test_simulate_rejects_what_is_not_an_experiment():
    with pytest.raises(ValueError, match="simulate: ex = None is invalid"):
        simulate(None)


def test_external_torque_nan_is_named_as_not_finite():
    ex = _step_experiment(Hardware.ideal(), T=0.01)
    bad = Experiment(ex.plant, ex.controller, ex.reference, ex.hardware, ex.config,
                     external_torque=lambda t: np.where(t[:, None] > 0.005, np.nan, 0.0) * np.ones((t.size, 2)))
    with pytest.raises(ValueError, match=r"external_torque\(t\) is not finite: nan at t = 0.00507"):
        simulate(bad)


def test_joint_count_mismatch_names_the_part():
    ctl = SlidingModeController(TwoLinkArm(), "time_varying")
    with pytest.raises(ValueError, match="Experiment: hardware has 3 joints but the plant has 2"):
        Experiment(TwoLinkArm(), ctl, StepReference([0.0, 0.0]), Hardware.ideal(coulomb=np.zeros(3)))
    # components without per-joint arrays fit any arm
    Experiment(TwoLinkArm(), ctl, StepReference([0.0, 0.0]), Hardware.ideal(3))
    with pytest.raises(ValueError, match="Experiment: reference has 3 joints but the plant has 2"):
        Experiment(TwoLinkArm(), ctl, StepReference([0.0, 0.0, 0.0]))


def test_long_horizon_error_blames_T():
    with pytest.raises(ValueError, match="SimulationConfig: T = 1000000.0 is invalid"):
        SimulationConfig(T=1e6)


def test_a_run_whose_error_grows_far_beyond_its_start_is_flagged():
    # c = 1e5 with the paper's K: the arm spins (issue 9 item 2); the same run with c = 10 settles
    bad = simulate(_step_experiment(Hardware.paper(), T=1.0, c=1e5))
    good = simulate(_step_experiment(Hardware.paper(), T=1.0))
    assert bad.ok and bad.runaway and np.max(bad.error_growth()) > 5.0
    assert good.ok and not good.runaway and np.max(good.error_growth()) <= 1.0 + 1e-9


def test_results_to_pandas():
    pytest.importorskip("pandas")
    res = simulate(_step_experiment(Hardware.ideal(), T=0.01))
    df = res.to_pandas()
    np.testing.assert_array_equal(df["t"].to_numpy(), res.t)
    np.testing.assert_array_equal(df["q_2"].to_numpy(), res.q[:, 1])
    np.testing.assert_array_equal(df["sigma_1"].to_numpy(), res.sigma[:, 0])
    (b,) = tvsmc.simulate_batch([_step_experiment(Hardware.ideal(), T=0.01)], workers=1)
    row = b.to_pandas()
    assert len(row) == 1 and row["iae_1"].iloc[0] == pytest.approx(float(b.metrics["iae"][0]), rel=0, abs=0)


def test_reproduce_all_skips_a_builtin_whose_extra_is_missing(monkeypatch, capsys):
    import importlib.util

    from tvsmc import scenarios
    from tvsmc.cli.reproduce import names

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pinocchio" else real(name, *a))
    assert scenarios.missing("ur5") == 'needs pinocchio: pip install "tvsmc[urdf]"'
    assert scenarios.missing("step") is None
    assert names([]) == [n for n in scenarios.names() if n != "ur5"]
    assert "skipped ur5: it needs pinocchio" in capsys.readouterr().err
    with pytest.raises(ValueError, match="reproduce: scenario 'ur5' needs pinocchio"):
        names(["ur5"])


def test_batch_horizon_must_be_positive():
    with pytest.raises(ValueError, match="simulate_batch: T = 0.0 is invalid"):
        tvsmc.simulate_batch([], T=0.0)


def test_parameters_do_not_share_the_callers_arrays_and_controllers_pickle_after_a_step():
    import pickle

    q0 = np.array([-1.0, 0.5])
    cfg = SimulationConfig(T=0.01, q0=q0)
    q0[0] = 99.0
    assert cfg.q0[0] == -1.0
    ctl = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying")
    ref = (np.array([-0.57, 1.0]), np.zeros(2), np.zeros(2))
    st = ctl.init(0.0, np.array([-1.5, 0.0]), np.zeros(2), ref)
    u, _, _ = ctl.step(1e-3, np.array([-1.5, 0.0]), np.zeros(2), ref, st)
    back = pickle.loads(pickle.dumps(ctl))
    assert back == ctl
    np.testing.assert_array_equal(back.step(1e-3, np.array([-1.5, 0.0]), np.zeros(2), ref, st)[0], u)
