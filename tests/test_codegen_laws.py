"""Every law of the package in generated C, on the two-link arm and on the UR5 (a URDF tree).

Designs: the nine cases of the built-in ``compare`` (two-link) and ``compare_ur5`` (UR5 from
example-robot-data, hardware models on) scenarios: GSMC (TVSMC and REA-GSMC), conventional,
terminal, nonsingular terminal, fast terminal and super-twisting SMC, computed torque, PD +
gravity.

* In the loop: the double C law runs as the controller of the compiled simulator over the whole
  run (every period recorded); the numba law (``ctrl_init`` / ``ctrl_update`` of its compiled
  model, in a compiled loop) is then stepped through the same measured inputs and reference and
  its torque and diagnostics compared period by period: bit for bit on the two-link arm, to
  1e-12 relative on the UR5 (the numba tree kernels are compiled with contraction and
  reassociation, the C with neither).
* The float build in the loop stays within FLOAT_MAX_DQ of the double C loop.
* ASan/UBSan replay of the whole run through ``example_main``; strict warnings throughout.
* The tree functions (RNEA, gravity, regressor) against the numba tree to 1e-12.
* Cortex-M4F object sizes; the float build on QEMU's mps2-an386 against the host float build.
"""

import dataclasses
import os
import re
import shutil
import subprocess
from importlib import resources

import numpy as np
import pytest

import tvsmc
from tvsmc._jit import jit
from tvsmc.codegen import arm_object_size, build_controller, compile_c, generate, write_code
from tvsmc.control.base import ctrl_init, ctrl_make_data, ctrl_state_size, ctrl_update
from tvsmc.experiment_config import load_scenario

LABELS = ("TVSMC", "REA-GSMC", "SMC", "TSMC", "NTSMC", "NFTSMC", "STA", "CT", "PD+g")
ARMS = {"two_link": "compare", "ur5": "compare_ur5"}
CASES = [(arm, label) for arm in ARMS for label in LABELS]
#: the float C loop against the double C loop, max |q_float - q_double| [rad]; measured at most 3.6e-3 (UR5 PD+g,
#: a law that barely damps: one float rounding that moves a DAC code changes the rest of its run), 0 for several
#: laws (the same DAC codes every period); docs/codegen.md
FLOAT_MAX_DQ = 5e-3
#: the tree in C against the numba tree, relative to the largest entry
TREE_RTOL = 1e-12
ARM_GCC = shutil.which("arm-none-eabi-gcc") is not None
_SCN = {}


def _experiment(arm: str, label: str):
    if arm not in _SCN:
        if arm == "ur5":
            _robot_data()
        _SCN[arm] = load_scenario(str(resources.files("tvsmc.scenarios") / f"{ARMS[arm]}.toml"))
    ex = _SCN[arm].case(label).experiment
    # the UR5 runs are cut to 0.3 s (3,660 periods: the reaching and most of the convergence) to keep the suite short
    T = ex.config.T if arm == "two_link" else 0.3
    return dataclasses.replace(ex, config=dataclasses.replace(ex.config, record_every=1, T=T))


def _robot_data():
    """The example-robot-data distribution (skips when it or Pinocchio is missing: the urdf extra)."""
    from importlib import metadata

    pytest.importorskip("pinocchio")
    try:
        return metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install tvsmc[urdf])")


@jit
def _numba_replay(model, t, Q, QD, QR, QRD, QRDD, n_diag):
    n = Q.shape[1]
    data = ctrl_make_data(model, n)
    size = ctrl_state_size(model, n)
    st = np.empty(size)
    new = np.empty(size)
    U = np.empty(Q.shape)
    D = np.empty((t.size, n_diag, n))
    ctrl_init(model, data, t[0], Q[0], QD[0], QR[0], QRD[0], QRDD[0], st)
    for k in range(t.size):
        ctrl_update(model, data, t[k], Q[k], QD[k], QR[k], QRD[k], QRDD[k], st, new, U[k], D[k])
        st, new = new, st
    return U, D


def _inputs(ex, res):
    q_d, qd_d, qdd_d = (np.ascontiguousarray(a) for a in ex.reference.sample(res.t))
    return res.t, np.ascontiguousarray(res.q_meas), np.ascontiguousarray(res.qd_meas), q_d, qd_d, qdd_d


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``runs(arm, label, float32)``: (experiment, C controller, closed-loop result with the C law), memoised;
    each C variant is generated and compiled once per session."""
    root = tmp_path_factory.mktemp("laws")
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
    diag_c = np.stack([res.diagnostics[name] for name in ctl.diag_names], axis=1) if ctl.diag_names else D
    if arm == "two_link":  # same operations in the same order: the same bits
        assert np.array_equal(U, res.u_cmd), np.abs(U - res.u_cmd).max()
        assert np.array_equal(D, diag_c)
    else:
        scale = np.abs(U).max(axis=0)
        assert np.all(np.abs(U - res.u_cmd) <= TREE_RTOL * scale), (np.abs(U - res.u_cmd) / scale).max()
        if D.size:
            np.testing.assert_allclose(diag_c, D, rtol=0, atol=TREE_RTOL * max(1.0, np.abs(D).max()))


def test_the_comparison_sees_a_changed_law(runs):
    """Stepping another design of the same law through the run does not give the recorded torques."""
    ex, _, res = runs("two_link", "SMC")
    other = dataclasses.replace(ex.controller, lam=float(ex.controller.lam[0]) * 1.001)
    U, _ = _numba_replay(other.compiled(), *_inputs(ex, res), 1)
    assert np.abs(U - res.u_cmd).max() > 1e-9


@pytest.mark.parametrize("arm,label", CASES)
def test_float_c_loop_within_the_stated_bound(runs, arm, label):
    _, cf, rf = runs(arm, label, True)
    _, _, rd = runs(arm, label)
    assert cf.float32 and rf.ok
    dq = np.abs(rf.q - rd.q).max()
    assert dq <= FLOAT_MAX_DQ, dq
    # it is a float build: the commands differ (the trajectories may not: a float rounding rarely moves the DAC code)
    assert np.abs(rf.u_cmd - rd.u_cmd).max() > 0


# ---------------------------------------------------------------------- sanitizers
@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
@pytest.mark.parametrize("arm,label", CASES)
def test_sanitizers_report_nothing_over_the_whole_run(runs, arm, label, tmp_path):
    ex, cc, res = runs(arm, label)
    src = os.path.dirname(cc.library)
    path = tmp_path / "inputs.txt"
    np.savetxt(path, np.column_stack(_inputs(ex, res)), fmt="%.17g")
    exe = compile_c([os.path.join(src, "example_main.c"), os.path.join(src, "tvsmc_controller.c")], tmp_path / "san",
                    flags=("-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"),
                    cc="gcc")
    proc = subprocess.run([str(exe), str(path)], capture_output=True, text=True,
                          env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1"})
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[:2000]
    out = np.loadtxt(proc.stdout.splitlines())
    n = ex.controller.n
    assert out.shape[0] == res.t.size
    np.testing.assert_array_equal(out[:, :n], res.u_cmd)  # the same C on the same inputs


# ---------------------------------------------------------------------- the tree in C
WRAP = r"""
int h_call(const double *q, const double *qd, const double *v, const double *vd, double *out, double *out2);
int h_call(const double *q, const double *qd, const double *v, const double *vd, double *out, double *out2)
{
    (void)out2;
    CALL;
    return 0;
}
"""
CALLS = {"regressor": "plant_regressor(q, qd, v, vd, (tvsmc_real (*)[TVSMC_M])out)",
         "inverse_dynamics": "plant_inverse_dynamics(q, qd, v, vd, out)",
         "gravity": "plant_gravity(q, out); (void)qd; (void)v; (void)vd",
         "regressor_terms": "plant_regressor_terms(q, qd, v, vd, out, (tvsmc_real (*)[NB])out2)"}
#: columns of H for regressor_terms: a body's mass and inertia entries, and payload columns (m, h, I)
TERM_COLS = (0, 14, 27, 39, -10, -8, -3)


def _trees():
    from tvsmc.plants.urdf import from_urdf

    dist = _robot_data()
    base = "cmeel.prefix/share/example-robot-data/robots/"
    ur5 = str(dist.locate_file(base + "ur_description/urdf/ur5_robot.urdf"))
    panda = str(dist.locate_file(base + "panda_description/urdf/panda.urdf"))
    return {"ur5": from_urdf(ur5, payload_frame="tool0", payload=1.0, payload_com=(0.01, -0.02, 0.05)),
            "panda-full": from_urdf(panda)}  # 9 joints, two prismatic fingers


@pytest.mark.parametrize("robot", ["ur5", "panda-full"])
@pytest.mark.parametrize("what", sorted(CALLS))
def test_tree_c_equals_numba_tree(robot, what, tmp_path):
    """The tree's C functions (double) against the numba tree kernels, 40 random states."""
    import ctypes

    from tvsmc.codegen.c_tree import rigid_tree_c
    from tvsmc.codegen.ctext import CPrecision

    tree = _trees()[robot]
    n, m = tree.n, len(tree.parameter_names)
    cols = tuple(c % m for c in TERM_COLS)
    plant = rigid_tree_c(tree.compiled(), tree, CPrecision(False))
    text = (f"#include <math.h>\n#define TVSMC_N {n}\n#define TVSMC_M {m}\n#define NB {len(cols)}\n"
            f"typedef double tvsmc_real;\n{plant.constants}\n{plant.code((what,), cols)}\n"
            + WRAP.replace("CALL", CALLS[what]))
    (tmp_path / "h.c").write_text(text)
    lib = ctypes.CDLL(str(compile_c([tmp_path / "h.c"], tmp_path / "h.so", flags=("-fPIC", "-shared"))))
    dp = ctypes.POINTER(ctypes.c_double)
    rng = np.random.default_rng(17)
    p_hat = tree.parameters
    for _ in range(40):
        q, qd, v, vd = (rng.uniform(-2.0, 2.0, n) for _ in range(4))
        H = np.asarray(tree.regressor(q, qd, v, vd))
        refs = {"regressor": [H], "inverse_dynamics": [tree.inverse_dynamics(q, qd, v, vd)],
                "gravity": [tree.gravload(q)], "regressor_terms": [H @ p_hat, H[:, list(cols)]]}[what]
        out = [np.zeros((n, m) if what == "regressor" else n), np.zeros((n, len(cols)))]
        lib.h_call(*(a.ctypes.data_as(dp) for a in (q, qd, v, vd, *out)))
        for got, ref in zip(out, refs):
            ref = np.asarray(ref)
            assert np.abs(got - ref).max() <= TREE_RTOL * np.abs(ref).max(), (np.abs(got - ref).max(), np.abs(ref).max())
            assert np.abs(ref).max() > 1e-3


def test_tree_too_large_is_refused_by_name():
    from tvsmc import ComputedTorque
    from tvsmc.codegen.c_tree import MAX_TREE_JOINTS
    from tvsmc.plants.rigid_tree import RigidTree

    def chain(n):
        body = np.array([1.0, 0.1, 0.0, 0.0, 0.02, 0.0, 0.02, 0.0, 0.0, 0.02])
        return RigidTree(tuple(f"j{i}" for i in range(n)), tuple(f"link{i}" for i in range(n)), tuple(range(-1, n - 1)),
                         ("revolute",) * n, np.tile([0.0, 0.0, 1.0], (n, 1)), np.tile(np.eye(3), (n, 1, 1)),
                         np.tile([0.2, 0.0, 0.0], (n, 1)), np.tile(body, (n, 1)))

    n = MAX_TREE_JOINTS + 1
    with pytest.raises(ValueError, match=rf"^controller.model = RigidTree with n = {n} joints is too large for "
                                         rf"codegen: at most {MAX_TREE_JOINTS} joints"):
        generate(ComputedTorque(chain(n)))
    small = chain(3)
    assert "TREE_PARENT[TVSMC_N] = {-1, 0, 1}" in generate(ComputedTorque(small)).files["tvsmc_controller.c"]


def test_generated_tree_names_its_links_and_allocates_nothing(runs):
    ex, cc, _ = runs("ur5", "TVSMC")
    text = generate(ex.controller).files["tvsmc_controller.c"]
    for link in ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"):
        assert f"/* {link} */" in text
    assert [ln for ln in text.splitlines() if ln.startswith("#include")] == ["#include <math.h>",
                                                                              '#include "tvsmc_controller.h"']
    assert "malloc" not in text
    body = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    file_scope = [ln for ln in body.splitlines() if ln[:1].isalpha() and ln.rstrip().endswith(";")]
    assert file_scope and all(ln.startswith("static const ") for ln in file_scope), file_scope  # no mutable globals
    assert "plant_regressor_terms" in text  # GSMC on a tree: H p_hat by the RNEA, the bounded columns of H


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


# ---------------------------------------------------------------------- on an emulated Cortex-M4F (QEMU)
from tvsmc.codegen.m4 import build_m4_replay, qemu_available, run_m4  # noqa: E402

#: host float32 build against the same build on QEMU's Cortex-M4F, relative to each output's largest value over
#: the replay: both builds are -ffp-contract=off (no fused multiply-add on either), so they differ only where
#: newlib's sinf / cosf / expf / logf round differently from glibc's (<= 1 ulp each); that difference is then
#: carried by the law's state (GSMC's integral, super-twisting's z) and amplified by the sat / sign terms near
#: s = 0. Measured (docs/codegen.md): at most 2e-6.
M4_RTOL = 1e-4
M4_ROWS = 120


def test_step_instructions_counts_the_blocks_between_marks():
    """Counted by hand: a step is the instructions of the blocks run from one mark up to the next.

    A block's size is its translation's instruction lines; a block is known by its host code
    address when it runs again; a second translation at the same pc (other flags, whose value is
    the mark's) is a block of its own and no mark; an unpaired mark at the end gives no count; a
    block that runs with no translation logged is a named error.
    """
    from tvsmc.codegen.m4 import step_instructions

    def translation(symbol, pcs):
        return ["----------------", f"IN: {symbol}", *(f"0x{pc:08x}:  4770       nop" for pc in pcs), ""]

    def run(host, pc, flags="00000110"):
        return f"Trace 0: 0x{host:x} [00800408/{pc:08x}/{flags}/ff000200] fn"

    mark, step, step2 = (0x7f0000000100, 0x4a0), (0x7f0000000200, 0x500), (0x7f0000000300, 0x500)
    lines = [*translation("tvsmc_mark", [0x4a0]), run(*mark),         # step 1: the mark's block, 1
             *translation("step", [0x500, 0x502, 0x504]), run(*step),  # + 3
             run(*step),                                                # + 3 (known by its host address)
             run(*mark),                                                # = 7
             run(*step),
             *translation("step", [0x500, 0x502]), run(*step2, flags="000004a0"),
             run(*mark),                                                # step 2: 1
             run(*step2, flags="000004a0"),                             # + 2
             run(*step),                                                # + 3
             run(*mark),                                                # = 6
             run(*mark)]                                                # unpaired
    log = ("\n".join(lines) + "\n").encode()
    assert step_instructions(log, 0x4a0).tolist() == [7, 6]
    assert step_instructions(log, 0x504).tolist() == []    # inside a block: never a block's entry
    assert step_instructions(b"", 0x4a0).tolist() == []
    with pytest.raises(ValueError, match="host address 0x7f0000000300"):
        step_instructions(("\n".join(lines[:5] + [run(*step2)]) + "\n").encode(), 0x4a0)


def _m4_rows(ex, res):
    rows = np.column_stack(_inputs(ex, res))
    step = max(1, rows.shape[0] // M4_ROWS)
    return rows[::step][:M4_ROWS].astype(np.float32).astype(float)  # the floats both builds read


@pytest.mark.skipif(not qemu_available(), reason="qemu-system-arm or arm-none-eabi-gcc is not installed (Debian: "
                                                 "qemu-system-arm, gcc-arm-none-eabi; .ci/run installs them)")
@pytest.mark.parametrize("arm,label", CASES)
def test_float_build_on_qemu_cortex_m4_equals_host_float_build(runs, arm, label, tmp_path):
    ex, cf, rf = runs(arm, label, True)
    src = os.path.dirname(cf.library)
    rows = _m4_rows(ex, rf)
    m4 = run_m4(build_m4_replay(src, rows, tmp_path / "m4", ex.controller.n), count=True)
    path = tmp_path / "inputs.txt"
    np.savetxt(path, rows, fmt="%.9g")
    exe = compile_c([os.path.join(src, "example_main.c"), os.path.join(src, "tvsmc_controller.c")], tmp_path / "host")
    host = np.loadtxt(subprocess.run([str(exe), str(path)], capture_output=True, text=True, check=True).stdout
                      .splitlines(), ndmin=2)
    assert m4.out.shape == host.shape == (rows.shape[0], host.shape[1])
    scale = np.maximum(np.abs(host).max(axis=0), 1e-30)
    rel = np.abs(m4.out.astype(float) - host) / scale
    assert rel.max() <= M4_RTOL, rel.max()
    # every step was counted; a step is hundreds (two-link) to tens of thousands (UR5) of instructions
    assert m4.instructions.shape == (rows.shape[0],) and m4.instructions.min() > 100


def test_cli_controller_without_emitter_exit_2(tmp_path, capsys, monkeypatch):
    """A case whose law has no C emitter stops with one line naming it, exit 2, nothing written."""
    import tvsmc.experiment_config as ec
    from tvsmc import scenarios
    from tvsmc.cli import main
    from tvsmc.control.base import Controller

    class Unknown(Controller):
        n, state_size, diag_names = 2, 0, ()

        def compiled(self):
            return ()

        def to_dict(self):
            return {}

    real = ec.load_scenario

    def load(path):
        scn = real(path)
        case = scn.cases[0]
        case = dataclasses.replace(case, experiment=dataclasses.replace(case.experiment, controller=Unknown()))
        return dataclasses.replace(scn, cases=(case,))

    monkeypatch.setattr(ec, "load_scenario", load)
    cfg = tmp_path / "step.toml"
    cfg.write_text(scenarios.text("step"))
    assert main(["codegen", str(cfg), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tvsmc: error: codegen: controller = Unknown (compiled model tuple) has no C emitter: "
                          "codegen writes C for the controllers 'gsmc', ") and len(err.splitlines()) == 1
    assert not (tmp_path / "c").exists()


def test_every_law_of_the_package_has_c_and_a_plug_in_law_without_emitter_is_refused_by_name(monkeypatch):
    """Every law the package registers has a C emitter (the first eight here, this round's seven in
    tests/test_codegen_timelaws.py); a law from outside the package (the registry's test plug-in, tests/plugins/)
    has none and is refused, naming its registered name, class and compiled model."""
    from pathlib import Path

    from tvsmc import TwoLinkArm
    from tvsmc._registry import components
    from tvsmc.codegen import supported

    with_c = set(supported()["controllers"])
    ours = {name for name, cls in components("controller").items() if cls.__module__.startswith("tvsmc.")}
    assert len(ours) >= 15 and ours == with_c
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent / "plugins"))
    import scaled_pd

    ctl = scaled_pd.ScaledPD(TwoLinkArm(payload=0.2))
    assert "scaled_pd" in components("controller") and "scaled_pd" not in supported()["controllers"]
    pattern = (r"^controller = 'scaled_pd' \(ScaledPD\) \(compiled model ScaledPDModel\) has no C emitter: codegen "
               r"writes C for the controllers 'gsmc', ")
    with pytest.raises(ValueError, match=pattern):
        generate(ctl)
