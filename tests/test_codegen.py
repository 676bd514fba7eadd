"""tvsmc codegen: the generated C, step for step against the compiled Python law; the CLI and bad input.

Reference values: the numba law (tvsmc.control.gsmc, an independent implementation of the same
equations) and, for alpha (14), a quadrature of the ideal sliding motion e' = -c e + f driven by
the C's own f(t). Builds use the system C compiler with -std=c99 -Wall -Wextra -Wpedantic -Werror.
"""

import ctypes
import dataclasses
import math
import pickle
import re

import numba
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import integrate

from tvsmc import SlidingModeController, TwoLinkArm
from tvsmc.cli import main
from tvsmc.codegen import (FILES, CompileError, CController, build_controller, build_shared, compile_c, generate,
                           write_code)
from tvsmc.codegen.ctext import CPrecision
from tvsmc.control.base import Controller, ctrl_update

ARM = TwoLinkArm(payload=0.2)
DESIGNS = {
    # the paper's TVSMC (spec section 6), boundary layer
    "tvsmc": SlidingModeController(ARM, "time_varying", tf=0.8, tn=0.4, K=[0.10, 0.02], D=[0.10, 0.02],
                                   P={"m_p": 0.1}),
    # REA-GSMC with the pure sign function
    "rea_sign": SlidingModeController(ARM, "exponential", c=[8.0, 15.0], K=[0.3, 0.05], switching="sign"),
    # conventional SMC, one joint with phi = 0 (sign), one with a boundary layer
    "none_mixed": SlidingModeController(ARM, "none", c=[3.0, 40.0], phi=[0.0, 0.5], D=[0.2, 0.0],
                                        P={"m_p": 0.1, "J1": 1e-4}),
    # c tn = 1e4: exp(c tn) alone overflows; (14) must be formed without it
    "tvsmc_stiff": SlidingModeController(ARM, "time_varying", c=2000.0, tf=[10.0, 3.0], tn=[5.0, 0.1]),
}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("codegen")
    return {name: build_controller(ctl, root / name) for name, ctl in DESIGNS.items()}


@pytest.fixture(scope="module")
def built_f32(tmp_path_factory):
    return build_controller(DESIGNS["tvsmc"], tmp_path_factory.mktemp("codegen_f32"), float32=True)


finite = dict(allow_nan=False, allow_infinity=False)
vec = st.lists(st.floats(-3.0, 3.0, **finite), min_size=2, max_size=2).map(np.array)


@given(name=st.sampled_from(sorted(DESIGNS)), q0=vec, qd0=vec, qdes=vec, q=vec, qd=vec, qd_d=vec, qdd_d=vec,
       t_frac=st.floats(0.0, 1.3), n_steps=st.integers(1, 3))
def test_c_step_equals_numba_step(built, name, q0, qd0, qdes, q, qd, qd_d, qdd_d, t_frac, n_steps):
    """init and a few steps of the C law equal the numba law (u, state, diag) on random inputs."""
    py, cc = DESIGNS[name], built[name]
    tend = float(np.max(py.tf)) if py.forcing == "time_varying" else 1.0
    ref0 = (qdes, np.zeros(2), np.zeros(2))
    s_py, s_c = py.init(0.0, q0, qd0, ref0), cc.init(0.0, q0, qd0, ref0)
    np.testing.assert_allclose(s_c, s_py, rtol=1e-13, atol=1e-13)
    assert np.all(np.isfinite(s_c))
    for k in range(n_steps):
        t = t_frac * tend * (k + 1) / n_steps
        ref = (qdes + 0.1 * k, qd_d, qdd_d)
        u_py, s_py, d_py = py.step(t, q + 0.01 * k, qd, ref, s_py)
        u_c, s_c, d_c = cc.step(t, q + 0.01 * k, qd, ref, s_c)
        scale = 1.0 + np.abs(u_py)
        np.testing.assert_allclose(u_c, u_py, rtol=1e-13, atol=1e-12 * scale.max())
        np.testing.assert_allclose(s_c, s_py, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(d_c, d_py, rtol=1e-13, atol=1e-12)


@given(q=vec, qd=vec, qdes=vec, t=st.floats(0.0, 1.2))
def test_float_build_step_close_to_double(built_f32, q, qd, qdes, t):
    """The float build's step stays within float rounding of the double law (smooth design: sat)."""
    py = DESIGNS["tvsmc"]
    ref = (qdes, np.zeros(2), np.zeros(2))
    s_py = py.init(0.0, q, qd, ref)
    s_c = built_f32.init(0.0, q, qd, ref)
    np.testing.assert_allclose(s_c, s_py, rtol=1e-5, atol=1e-5)
    u_py, _, d_py = py.step(t, q + 0.05, qd, ref, s_py)
    u_c, _, d_c = built_f32.step(t, q + 0.05, qd, ref, s_c)
    np.testing.assert_allclose(u_c, u_py, rtol=1e-4, atol=1e-4 * (1.0 + np.abs(u_py).max()))
    np.testing.assert_allclose(d_c, d_py, rtol=1e-4, atol=1e-4 * (1.0 + np.abs(d_py).max()))
    assert built_f32.float32


def _bridge(cc):
    lib = ctypes.CDLL(cc.library)
    dp = ctypes.POINTER(ctypes.c_double)
    lib.tvsmc_bridge_step.restype = ctypes.c_int
    lib.tvsmc_bridge_step.argtypes = [ctypes.c_double] + [dp] * 9
    return lib


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


@pytest.mark.parametrize("name", ["tvsmc", "tvsmc_stiff"])
def test_alpha_of_the_c_reaches_zero_error_at_tf(built, name):
    """With the C's alpha (14) and the C's f(t), the ideal motion e' = -c e + f has e(tf) = 0.

    e(tf) = e0 exp(-c tf) + int_0^tf exp(-c (tf - s)) f(s) ds by quadrature (scipy quad), f from
    the C step's diagnostics; independent of the closed forms (11), (12).
    """
    py, cc = DESIGNS[name], built[name]
    lib = _bridge(cc)
    q0, qdes = np.array([-math.pi / 2, 0.0]), np.array([-math.pi / 2 + 1.0, 1.0])
    z = np.zeros(2)
    state = cc.init(0.0, q0, z, (qdes, z, z))
    e0 = q0 - qdes
    new, u, diag = np.empty_like(state), np.empty(2), np.empty((3, 2))

    def f(s, i):
        assert lib.tvsmc_bridge_step(s, _ptr(q0), _ptr(z), _ptr(qdes), _ptr(z), _ptr(z), _ptr(state), _ptr(new),
                                     _ptr(u), _ptr(diag)) == 0
        return diag[2, i]

    for i in range(2):
        c, tf, tn = py.c[i], py.tf[i], py.tn[i]
        val, err = integrate.quad(lambda s, c=c, tf=tf, i=i: math.exp(-c * (tf - s)) * f(s, i), 0.0, tf,
                                  points=[tn, tf - 1e-3], epsabs=1e-13, epsrel=1e-13, limit=500)
        e_tf = e0[i] * math.exp(-c * tf) + val
        assert abs(e_tf) < 1e-9 * abs(e0[i]), (i, e_tf, err)
        assert f(tf + 1e-9, i) == 0.0  # (10): f = 0 after tf


def test_nonfinite_input_returns_an_error_code_and_writes_nothing(built):
    cc = built["tvsmc"]
    lib = _bridge(cc)
    z = np.zeros(2)
    state = cc.init(0.0, z, z, (z + 0.5, z, z))
    new, u, diag = np.full(12, 7.0), np.full(2, 7.0), np.full((3, 2), 7.0)
    q = np.array([np.nan, 0.0])
    assert lib.tvsmc_bridge_step(0.1, _ptr(q), _ptr(z), _ptr(z), _ptr(z), _ptr(z), _ptr(state), _ptr(new), _ptr(u),
                                 _ptr(diag)) == 1
    assert np.all(new == 7.0) and np.all(u == 7.0) and np.all(diag == 7.0)
    bad_state = state.copy()
    bad_state[3] = np.inf
    assert lib.tvsmc_bridge_step(0.1, _ptr(z), _ptr(z), _ptr(z), _ptr(z), _ptr(z), _ptr(bad_state), _ptr(new),
                                 _ptr(u), _ptr(diag)) == 1


def test_wrong_array_sizes_never_reach_the_c(built):
    """The compiled interface checks sizes before calling C (which would read past a short array)."""
    model = built["tvsmc"].compiled()
    one, state = np.zeros(1), np.zeros(12)
    for q, x, diag in ((one, state, np.zeros((3, 1))), (np.zeros(2), one, np.zeros((3, 2))),
                       (np.zeros(2), state, np.zeros((2, 2)))):
        u = np.full(q.size, 7.0)
        _update(model, q, x, u, diag)
        assert np.all(np.isnan(u)), (q.size, x.size, diag.shape)
    u = np.full(2, np.nan)
    _update(model, np.zeros(2), state, u, np.zeros((3, 2)))  # the right sizes: the C runs
    assert np.all(np.isfinite(u))


@numba.njit
def _update(model, q, state, u, diag):
    ctrl_update(model, np.empty(0), 0.1, q, q, q, q, q, state, state, u, diag)


def test_c_controller_contract(built):
    cc = built["tvsmc"]
    assert isinstance(cc, Controller)
    assert (cc.n, cc.state_size, cc.diag_names, cc.float32) == (2, 12, ("s", "sigma", "f"), False)
    copy = pickle.loads(pickle.dumps(cc))  # e.g. to a worker process: the library is loaded again by path
    assert copy.library == cc.library and copy.compiled() == cc.compiled()
    with pytest.raises(ValueError, match=r"^CController: library = .* no such file"):
        CController("/nonexistent/libx.so")


# ---------------------------------------------------------------------- the text of the C
def test_generated_c_is_self_contained_and_cites_equations():
    code = generate(DESIGNS["tvsmc"])
    src, hdr = code.files["tvsmc_controller.c"], code.files["tvsmc_controller.h"]
    assert re.findall(r"#include\s*(\S+)", src) == ["<math.h>", '"tvsmc_controller.h"']
    assert re.findall(r"#include", hdr) == []
    assert not re.search(r"\b(malloc|calloc|realloc|free)\b", src)
    body = re.sub(r"/\*.*?\*/", "", src, flags=re.S)
    file_scope = [ln for ln in body.splitlines() if ln[:1].isalpha() and ln.rstrip().endswith(";")]
    assert file_scope and all(ln.startswith("static const ") for ln in file_scope), file_scope  # no mutable globals
    consts = [line for line in src.splitlines() if line.startswith("static const")]
    assert len(consts) >= 15
    for line in consts:  # every constant names its equation (or the paper's section)
        assert re.search(r"/\*.*(\(\d+\)|section 5)", line), line
    # the design is in the constants: c, tf, tn, K, D, phi, P and p_hat
    text = "\n".join(consts)
    p = ARM.parameters
    for name, vals in (("C_SLOPE", [10.0, 10.0]), ("TF", [0.8, 0.8]), ("TN", [0.4, 0.4]), ("K_GAIN", [0.1, 0.02]),
                       ("D_BOUND", [0.1, 0.02]), ("PHI", [1.0, 1.0]), ("P_BOUND", [0, 0, 0, 0, 0.1]), ("P_HAT", p)):
        m = re.search(rf"{name}\[\d+\] = \{{([^}}]*)\}}", text)
        assert m, name
        np.testing.assert_array_equal([float(x) for x in m.group(1).split(",")], vals)
    assert "exp(c tn)" not in src.replace("never", "")
    assert "#define TVSMC_STATE_SIZE 12" in hdr


@given(x=st.floats(allow_nan=False, allow_infinity=False))
def test_literals_read_back_exactly(x):
    """Every baked-in number is the same double (double build) or the nearest float (float build)."""
    d = CPrecision(False).lit(x)
    assert float(d) == x and not d.endswith("f") and ("." in d or "e" in d)
    with np.errstate(over="ignore"):
        f32 = np.float32(x)
    if np.isfinite(f32):
        f = CPrecision(True).lit(x)
        assert f.endswith("f") and np.float32(f[:-1]) == f32 and ("." in f or "e" in f)
    else:
        with pytest.raises(ValueError, match=r"^constant = .* outside the range of float"):
            CPrecision(True).lit(x)


def test_float_build_uses_only_float_literals_and_functions():
    src = generate(DESIGNS["rea_sign"], float32=True).files["tvsmc_controller.c"]
    code = re.sub(r"/\*.*?\*/", "", src, flags=re.S)
    assert "typedef float tvsmc_real" in generate(DESIGNS["rea_sign"], float32=True).files["tvsmc_controller.h"]
    for lit in re.findall(r"(?<![\w.])\d+\.\d*(?:e[+-]?\d+)?f?", code):
        assert lit.endswith("f"), lit
    assert not re.search(r"\b(sin|cos|exp|fabs)\(", code)  # no double maths
    assert {"expf(", "fabsf(", "sinf(", "cosf("} <= set(re.findall(r"\b[a-z]+f\(", code))


def test_strict_flags_reject_a_warning(tmp_path):
    """The build helpers really compile with -Werror (an unused variable fails)."""
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void);\nint f(void) { int unused = 1; return 0; }\n")
    with pytest.raises(CompileError, match="unused"):
        compile_c([bad], tmp_path / "bad.so", flags=("-shared", "-fPIC"))


def test_changed_sources_give_a_new_library(tmp_path):
    write_code(generate(DESIGNS["tvsmc"]), tmp_path)
    a = build_shared(tmp_path)
    write_code(generate(dataclasses.replace(DESIGNS["tvsmc"], tf=0.9, tn=0.45)), tmp_path, force=True)
    b = build_shared(tmp_path)
    assert a != b and a.exists() and b.exists()


# ---------------------------------------------------------------------- unsupported input
def test_unsupported_controller_is_named():
    class Other(Controller):
        n, state_size, diag_names = 2, 0, ()

        def compiled(self):
            return None

        def to_dict(self):
            return {}

    with pytest.raises(ValueError, match=r"^controller = Other \(compiled model NoneType\) has no C emitter: codegen "
                                         r"writes C for the controllers 'gsmc', 'smc', "):
        generate(Other())


def test_unsupported_plant_model_is_named():
    @dataclasses.dataclass(frozen=True, slots=True)
    class OtherArm(TwoLinkArm):
        def compiled(self):
            return (self.parameters, self.consts)

    ctl = SlidingModeController(OtherArm(), "time_varying")
    with pytest.raises(ValueError, match=r"^controller.model = OtherArm \(compiled model tuple\) has no C emitter"):
        generate(ctl)


def test_float_constant_out_of_range_is_named():
    ctl = SlidingModeController(TwoLinkArm(payload=0.2, g=1e39), "exponential")
    with pytest.raises(ValueError, match=r"^g = 1e\+39 is invalid: outside the range of float"):
        generate(ctl, float32=True)
    assert "1e+39" in generate(ctl).files["tvsmc_controller.c"]


# ---------------------------------------------------------------------- the command line
@pytest.fixture
def step_toml():
    from tvsmc import scenarios

    return scenarios.text("step")


def test_cli_writes_the_files_and_refuses_to_overwrite(tmp_path, capsys, step_toml):
    cfg = tmp_path / "step.toml"
    cfg.write_text(step_toml)
    out = tmp_path / "c"
    assert main(["codegen", str(cfg), "--case", "TVSMC", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    assert "tvsmc_controller.c" in capsys.readouterr().out
    src = (out / "tvsmc_controller.c").read_text()
    assert "step.toml, case 'TVSMC'" in src and "TVSMC, time-varying forcing" in src
    (out / "Makefile").write_text("mine")
    assert main(["codegen", str(cfg), "--case", "REA-GSMC", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tvsmc: error: codegen: out = ") and "--force" in err and len(err.splitlines()) == 1
    assert (out / "Makefile").read_text() == "mine"
    assert "TVSMC, time-varying" in (out / "tvsmc_controller.c").read_text()
    assert main(["codegen", str(cfg), "--case", "REA-GSMC", "--out", str(out), "--force", "--float32"]) == 0
    assert "typedef float tvsmc_real" in (out / "tvsmc_controller.h").read_text()
    assert "exponential forcing (7)" in (out / "tvsmc_controller.c").read_text()


@pytest.mark.parametrize("args,start", [
    (["--case", "PID"], "tvsmc: error: codegen: --case 'PID' is not a case of"),
    ([], "tvsmc: error: codegen: --case is required"),
])
def test_cli_bad_case(tmp_path, capsys, step_toml, args, start):
    cfg = tmp_path / "step.toml"
    cfg.write_text(step_toml)
    assert main(["codegen", str(cfg), *args, "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(start) and "'REA-GSMC', 'TVSMC'" in err
    assert not (tmp_path / "c").exists()


def test_cli_scenario_without_controller(tmp_path, capsys):
    from tvsmc import scenarios

    cfg = tmp_path / "fig1.toml"
    cfg.write_text(scenarios.text("fig1"))
    assert main(["codegen", str(cfg), "--out", str(tmp_path / "c")]) == 2
    assert capsys.readouterr().err.startswith("tvsmc: error: codegen: ")


@pytest.mark.parametrize("where", ["file", "under_file"])
def test_cli_unwritable_output(tmp_path, capsys, step_toml, where):
    cfg = tmp_path / "step.toml"
    cfg.write_text(step_toml)
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    out = blocker if where == "file" else blocker / "sub"
    assert main(["codegen", str(cfg), "--case", "TVSMC", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    # the command line checks --out before any work (tvsmc.cli.common.check_out), naming the option and the path
    assert err.startswith(f"tvsmc: error: codegen: --out {out}") and "Traceback" not in err, err
    assert len(err.splitlines()) == 1
    assert blocker.read_text() == "a file, not a folder"


def test_cli_unsupported_plant_exit_2(tmp_path, capsys, monkeypatch, step_toml):
    """A case whose controller model codegen does not know stops with a named error."""
    import tvsmc.experiment_config as ec

    @dataclasses.dataclass(frozen=True, slots=True)
    class OtherArm(TwoLinkArm):
        def compiled(self):
            return (self.parameters, self.consts)

    real = ec.load_scenario

    def load(path):
        scn = real(path)
        case = scn.cases[0]
        ctl = dataclasses.replace(case.experiment.controller, model=OtherArm())
        case = dataclasses.replace(case, experiment=dataclasses.replace(case.experiment, controller=ctl))
        return dataclasses.replace(scn, cases=(case,))

    monkeypatch.setattr(ec, "load_scenario", load)
    cfg = tmp_path / "step.toml"
    cfg.write_text(step_toml)
    assert main(["codegen", str(cfg), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tvsmc: error: codegen: controller.model = OtherArm") and len(err.splitlines()) == 1
    assert not (tmp_path / "c").exists()
