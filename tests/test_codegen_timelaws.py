"""The laws of the time-laws and remedies round in generated C, on the two-link arm and on the UR5.

Laws: fixed-time (FxTSMC), predefined-time (PdTSMC), prescribed-time (PTC), adaptive
super-twisting (ASTA), integral SMC (ISMC), Slotine-Li adaptive (SL-A) -- the cases of the
built-in ``compare`` / ``compare_ur5`` scenarios -- and Gao's reaching law (not in those
scenarios: its defaults, on the CT case's experiment). Verified as the first eight laws are
(tests/test_codegen_laws.py, whose machinery this file reuses):

* in the loop: the double C law is the controller of the compiled simulator over the run; the
  numba law (``ctrl_init`` / ``ctrl_update``, compiled loop) is then stepped through the same
  measured inputs and its torque and diagnostics compared period by period: bit for bit on the
  two-link arm (no libm call differs: the same glibc exp / log / sqrt), to 1e-12 relative on the
  UR5 (numba's tree kernels are compiled with contraction and reassociation; the C takes H p_hat
  by the RNEA);
* the float build in the loop within FLOAT_MAX_DQ of the double C loop;
* ASan/UBSan replay of the whole run, outputs equal to the loop's torques;
* Cortex-M4F size (two-link <= 8 KB .text) and single precision only; QEMU mps2-an386 replay
  equal to the host float build within M4_RTOL.

Cost: one double and one float build per case (module-scoped), UR5 runs cut to 0.3 s.
"""

import dataclasses
import os
import shutil
import subprocess
import tempfile
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tvsmc
from test_codegen_laws import (ARM_GCC, FLOAT_MAX_DQ, M4_RTOL, TREE_RTOL, _inputs, _m4_rows, _numba_replay,
                               _robot_data)
from tvsmc.codegen import arm_object_size, build_controller, compile_c, generate, write_code
from tvsmc.control.gao import GaoReachingLaw
from tvsmc.experiment_config import load_scenario

LABELS = ("FxTSMC", "PdTSMC", "PTC", "ASTA", "ISMC", "SL-A", "Gao")
ARMS = {"two_link": "compare", "ur5": "compare_ur5"}
#: one xdist worker per arm (``--dist loadgroup``): each arm's builds and runs (module-scoped) are made once, the
#: compiled loop with a C law on that arm is compiled by one worker only, and the two arms run side by side
CASES = [pytest.param(arm, label, marks=pytest.mark.xdist_group(f"codegen_timelaws_{arm}"))
         for arm in ARMS for label in LABELS]
TWO_LINK = pytest.mark.xdist_group("codegen_timelaws_two_link")
_SCN = {}


def _experiment(arm: str, label: str):
    if arm not in _SCN:
        if arm == "ur5":
            _robot_data()
        _SCN[arm] = load_scenario(str(resources.files("tvsmc.scenarios") / f"{ARMS[arm]}.toml"))
    if label == "Gao":
        ex = _SCN[arm].case("CT").experiment
        ex = dataclasses.replace(ex, controller=GaoReachingLaw(ex.controller.model))
    else:
        ex = _SCN[arm].case(label).experiment
    # the UR5 runs are cut to 0.3 s (3,660 periods) to keep the suite short, as in test_codegen_laws
    T = ex.config.T if arm == "two_link" else 0.3
    return dataclasses.replace(ex, config=dataclasses.replace(ex.config, record_every=1, T=T))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``runs(arm, label, float32)``: (experiment, C controller, closed-loop result with the C law), memoised."""
    root = tmp_path_factory.mktemp("timelaws")
    memo = {}

    def get(arm, label, float32=False):
        key = arm, label, float32
        if key not in memo:
            ex = _experiment(arm, label)
            cc = build_controller(ex.controller, root / f"{arm}_{LABELS.index(label)}_{int(float32)}", float32=float32)
            memo[key] = ex, cc, tvsmc.simulate(dataclasses.replace(ex, controller=cc))
        return memo[key]

    return get


# ---------------------------------------------------------------------- in the loop
@pytest.mark.parametrize("arm,label", CASES)
def test_double_c_in_the_loop_equals_the_numba_law(runs, arm, label):
    ex, cc, res = runs(arm, label)
    assert res.ok and res.t.size >= int(ex.config.T / ex.config.Ts)  # the whole run, every period
    ctl = ex.controller
    U, D = _numba_replay(ctl.compiled(), *_inputs(ex, res), len(ctl.diag_names))
    assert cc.diag_names == ctl.diag_names and cc.state_size == ctl.state_size
    diag_c = np.stack([res.diagnostics[name] for name in ctl.diag_names], axis=1)
    if arm == "two_link":  # same operations in the same order: the same bits
        assert np.array_equal(U, res.u_cmd), np.abs(U - res.u_cmd).max()
        assert np.array_equal(D, diag_c), np.abs(D - diag_c).max()
    else:
        scale = np.abs(U).max(axis=0)
        assert np.all(np.abs(U - res.u_cmd) <= TREE_RTOL * scale), (np.abs(U - res.u_cmd) / scale).max()
        np.testing.assert_allclose(diag_c, D, rtol=0, atol=TREE_RTOL * max(1.0, np.abs(D).max()))


@TWO_LINK
def test_the_runs_cover_every_branch_of_the_time_laws(runs):
    """The two-link runs pass through each branch the C mirrors: the fixed-time law's continuation |e| < eps
    (2)-(3) and the outer surface (1), the prescribed-time gain before and after its saturation, the adaptive
    super-twisting gain growing (|s| > mu) and shrinking (|s| <= mu)."""
    ex, _, res = runs("two_link", "FxTSMC")
    e = np.abs(res.q_meas - ex.reference.sample(res.t)[0])
    eps = ex.controller.eps
    assert np.any(e < eps) and np.any(e >= eps)
    ex, _, res = runs("two_link", "PTC")
    mu = res.diagnostics["mu"][:, 0]
    assert np.any(mu == ex.controller.mu_max) and np.any(mu < ex.controller.mu_max)
    _, _, res = runs("two_link", "ASTA")
    dalpha = np.diff(res.diagnostics["alpha"], axis=0)
    assert np.any(dalpha > 0) and np.any(dalpha < 0)


@TWO_LINK
def test_the_comparison_sees_a_changed_law(runs):
    """Another design of the same law stepped through the run does not give the recorded torques (one case per
    emitter file)."""
    for label, field, factor in (("PdTSMC", "Tc", 1.001), ("SL-A", "Gamma", 1.5)):
        ex, _, res = runs("two_link", label)
        ctl = ex.controller
        other = dataclasses.replace(ctl, **{field: np.asarray(getattr(ctl, field)) * factor})
        U, _ = _numba_replay(other.compiled(), *_inputs(ex, res), len(ctl.diag_names))
        assert np.abs(U - res.u_cmd).max() > 1e-9, label


def _guard_rows(n: int, seed: int) -> np.ndarray:
    """40 periods 25 ms apart (t up to 1 s: past every design time) whose errors sit on the laws' guards: e = 0
    exactly (with e' = 0 in the first four: s = 0), |e| = 1e-9 (below e_min), |e| = 1e-3 (the fixed-time eps), and
    random errors and rates."""
    rng = np.random.default_rng(seed)
    K = 40
    t = 0.025 * np.arange(K)
    q = rng.uniform(-2.0, 2.0, (K, n))
    e = rng.choice([0.0, 1e-9, -1e-9, 1e-3, -1e-3, 0.3, -0.7], size=(K, n))
    e[::3] = rng.normal(0.0, 0.5, (len(e[::3]), n))
    qd = rng.choice([0.0, 1.0], size=(K, n)) * rng.normal(0.0, 2.0, (K, n))
    qd_d = rng.choice([0.0, 1.0], size=(K, n)) * rng.normal(0.0, 1.0, (K, n))
    qdd_d = rng.normal(0.0, 3.0, (K, n))
    e[:4] = qd[:4] = qd_d[:4] = 0.0  # s = 0 exactly: the adaptive gain shrinks from the start
    return np.column_stack([t, q, qd, q - e, qd_d, qdd_d])


@TWO_LINK
@pytest.mark.parametrize("label", LABELS)
def test_double_c_equals_the_numba_law_on_the_guards(runs, label, tmp_path):
    """Inputs the closed loop does not produce: e = 0 and |e| < e_min (predefined time's max(|e|, e_min)), the
    fixed-time switch at |e| = eps, periods of 25 ms (the adaptive gain of super-twisting hits its floor alpha_m / 2
    in one period; the prescribed-time gain saturates), random rates: the C replay (example_main, 17 digits) and
    the numba law give the same bits."""
    ex, cc, _ = runs("two_link", label)
    n = ex.controller.n
    rows = _guard_rows(n, 16 + LABELS.index(label))
    src = os.path.dirname(cc.library)
    np.savetxt(tmp_path / "rows.txt", rows, fmt="%.17g")
    exe = compile_c([os.path.join(src, "example_main.c"), os.path.join(src, "tvsmc_controller.c")], tmp_path / "ex")
    out = np.loadtxt(subprocess.run([str(exe), str(tmp_path / "rows.txt")], capture_output=True, text=True,
                                    check=True).stdout.splitlines(), ndmin=2)
    cols = [np.ascontiguousarray(rows[:, 1 + k * n:1 + (k + 1) * n]) for k in range(5)]
    U, D = _numba_replay(ex.controller.compiled(), np.ascontiguousarray(rows[:, 0]), *cols, len(cc.diag_names))
    assert np.all(np.isfinite(U))
    np.testing.assert_array_equal(out[:, :n], U)
    np.testing.assert_array_equal(out[:, n + cc.state_size:], D.reshape(len(rows), -1))
    if label == "ASTA":  # the floor was reached
        assert np.any(D[:, 2] == 0.5 * ex.controller.alpha_m)
    if label == "PTC":
        assert np.any(D[:, 1] == ex.controller.mu_max)


_pos = st.floats(0.5, 30.0)
#: valid designs of each law on the two-link arm (per-joint values as scalars or pairs)
DESIGN_SPACE = {
    "FxTSMC": st.fixed_dictionaries({"a1": st.floats(0.1, 0.9), "b1": st.floats(1.1, 2.5), "alpha1": _pos,
                                     "beta1": _pos, "a2": st.floats(0.1, 0.9), "b2": st.floats(1.1, 2.5),
                                     "alpha2": _pos, "beta2": _pos, "eps": st.floats(1e-4, 1e-2)}),
    "PdTSMC": st.fixed_dictionaries({"Tc": st.floats(0.2, 2.0), "rho": st.floats(0.1, 0.9), "p": st.floats(0.1, 0.9),
                                     "e_min": st.floats(1e-8, 1e-4)}),
    "PTC": st.fixed_dictionaries({"T": st.floats(0.2, 2.0), "k": st.floats(2.0, 5.0), "k2": st.floats(1.0, 5.0),
                                  "mu_max": st.floats(2.0, 200.0)}),
    "ASTA": st.fixed_dictionaries({"c": _pos, "alpha0": st.floats(0.5, 10.0), "alpha_m": st.floats(0.1, 1.0),
                                   "omega1": st.floats(10.0, 300.0), "gamma1": st.floats(0.5, 4.0),
                                   "eta_a": st.floats(1.0, 20.0), "eps": st.floats(0.1, 2.0),
                                   "beta0": st.floats(0.0, 5.0), "mu": st.floats(1e-3, 0.1)}),
    "ISMC": st.fixed_dictionaries({"Kp": st.tuples(st.floats(10.0, 200.0), st.floats(10.0, 200.0)),
                                   "Kd": st.floats(2.0, 30.0), "eta": st.floats(0.0, 10.0),
                                   "phi": st.sampled_from([0.0, 0.01, 0.05]), "D": st.floats(0.0, 0.5),
                                   "P": st.fixed_dictionaries({"m_p": st.floats(0.0, 0.2)}),
                                   "switching": st.sampled_from(["sat", "sign"])}),
    "SL-A": st.fixed_dictionaries({"lam": st.tuples(_pos, _pos), "K": st.floats(0.1, 5.0),
                                   "Gamma": st.floats(0.1, 10.0)}),
    "Gao": st.fixed_dictionaries({"lam": _pos, "q": _pos, "eps": st.floats(0.1, 10.0)}),
}


@TWO_LINK
@pytest.mark.parametrize("label", LABELS)
@settings(max_examples=5, deadline=None)
@given(data=st.data())
def test_double_c_equals_the_numba_law_for_any_valid_design(runs, label, data):
    """Any valid design of the law (drawn; 5 examples per law: each is a C build), stepped on the guard rows: the C
    and the numba law give the same bits (the constants the emitter bakes in from the design are the numbers the
    compiled law computes)."""
    ex, _, _ = runs("two_link", label)  # the numba replay of this law is compiled there
    arm = ex.controller.model
    kwargs = data.draw(DESIGN_SPACE[label], label="design")
    ctl = type(ex.controller)(arm, **{k: (np.asarray(v) if isinstance(v, tuple) else v) for k, v in kwargs.items()})
    n = arm.n
    rows = _guard_rows(n, data.draw(st.integers(0, 2**16), label="seed"))
    with tempfile.TemporaryDirectory(prefix="tvsmc_design_") as tmp:
        write_code(generate(ctl), tmp)
        np.savetxt(os.path.join(tmp, "rows.txt"), rows, fmt="%.17g")
        exe = compile_c([os.path.join(tmp, "example_main.c"), os.path.join(tmp, "tvsmc_controller.c")],
                        os.path.join(tmp, "ex"))
        out = np.loadtxt(subprocess.run([str(exe), os.path.join(tmp, "rows.txt")], capture_output=True, text=True,
                                        check=True).stdout.splitlines(), ndmin=2)
    cols = [np.ascontiguousarray(rows[:, 1 + k * n:1 + (k + 1) * n]) for k in range(5)]
    U, D = _numba_replay(ctl.compiled(), np.ascontiguousarray(rows[:, 0]), *cols, len(ctl.diag_names))
    np.testing.assert_array_equal(out[:, :n], U)
    np.testing.assert_array_equal(out[:, n + ctl.state_size:], D.reshape(len(rows), -1))


@pytest.mark.parametrize("arm,label", CASES)
def test_float_c_loop_within_the_stated_bound(runs, arm, label):
    _, cf, rf = runs(arm, label, True)
    _, _, rd = runs(arm, label)
    assert cf.float32 and rf.ok
    dq = np.abs(rf.q - rd.q).max()
    assert dq <= FLOAT_MAX_DQ, dq
    assert np.abs(rf.u_cmd - rd.u_cmd).max() > 0  # it is a float build


# ---------------------------------------------------------------------- sanitizers
@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
@pytest.mark.parametrize("arm,label", CASES)
def test_sanitizers_report_nothing_over_the_whole_run(runs, arm, label, tmp_path):
    """-O0 (the sanitizers' usual level: no access optimised away; and a third of -O2's build time)."""
    ex, cc, res = runs(arm, label)
    src = os.path.dirname(cc.library)
    path = tmp_path / "inputs.txt"
    np.savetxt(path, np.column_stack(_inputs(ex, res)), fmt="%.17g")
    exe = compile_c([os.path.join(src, "example_main.c"), os.path.join(src, "tvsmc_controller.c")], tmp_path / "san",
                    flags=("-O0", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                           "-fno-omit-frame-pointer"),
                    cc="gcc")
    proc = subprocess.run([str(exe), str(path)], capture_output=True, text=True,
                          env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1"})
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[:2000]
    out = np.loadtxt(proc.stdout.splitlines())
    n = ex.controller.n
    assert out.shape == (res.t.size, n + cc.state_size + len(cc.diag_names) * n)
    np.testing.assert_array_equal(out[:, :n], res.u_cmd)  # the same C on the same inputs


# ---------------------------------------------------------------------- Cortex-M4F
@pytest.mark.skipif(not ARM_GCC, reason="arm-none-eabi-gcc is not installed (Debian: gcc-arm-none-eabi, "
                                        "libnewlib-arm-none-eabi; .ci/run installs them)")
@pytest.mark.parametrize("arm,label", CASES)
def test_cortex_m4f_size_and_single_precision(arm, label, tmp_path):
    ex = _experiment(arm, label)
    write_code(generate(ex.controller, float32=True), tmp_path)
    size = arm_object_size(tmp_path, tmp_path / "m4.o")
    limit = 8192 if arm == "two_link" else 32768
    assert 0 < size.text <= limit, size
    assert set(size.undefined) <= {"sinf", "cosf", "expf", "logf", "memcpy", "memset"}, size.undefined
    assert not any(s.startswith("__aeabi_d") for s in size.undefined)


from tvsmc.codegen.m4 import build_m4_replay, qemu_available, run_m4  # noqa: E402


@pytest.mark.skipif(not qemu_available(), reason="qemu-system-arm or arm-none-eabi-gcc is not installed (Debian: "
                                                 "qemu-system-arm, gcc-arm-none-eabi; .ci/run installs them)")
@pytest.mark.parametrize("arm,label", CASES)
def test_float_build_on_qemu_cortex_m4_equals_host_float_build(runs, arm, label, tmp_path):
    ex, cf, rf = runs(arm, label, True)
    src = os.path.dirname(cf.library)
    rows = _m4_rows(ex, rf)
    m4 = run_m4(build_m4_replay(src, rows, tmp_path / "m4", ex.controller.n))
    path = tmp_path / "inputs.txt"
    np.savetxt(path, rows, fmt="%.9g")
    exe = compile_c([os.path.join(src, "example_main.c"), os.path.join(src, "tvsmc_controller.c")], tmp_path / "host")
    host = np.loadtxt(subprocess.run([str(exe), str(path)], capture_output=True, text=True, check=True).stdout
                      .splitlines(), ndmin=2)
    assert m4.out.shape == host.shape == (rows.shape[0], host.shape[1])
    scale = np.maximum(np.abs(host).max(axis=0), 1e-30)
    rel = np.abs(m4.out.astype(float) - host) / scale
    assert rel.max() <= M4_RTOL, rel.max()
