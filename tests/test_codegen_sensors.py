"""The on-target pipeline in generated C (encoder counts in, DAC codes out) against the numba hardware.

Designs: the built-in ``chattering`` study (the paper's arm and hardware, one period of
computation delay, TVSMC with the sign switch; its difference, differentiator and observer
cases; the filtering differentiator on the differentiator case) and ``compare_ur5`` (UR5,
16-bit encoders and DAC; TVSMC with the difference velocity, the differentiator and the observer).

* In the loop: the numba simulator runs the case (every period recorded); the raw encoder
  counts of the recorded true angles (round((q - q(0)) / delta), tvsmc.hardware.encoder) and the
  reference are replayed through the generated ``tvsmc_step`` (``pipeline_main``); its measured
  angle and rate, command, diagnostics and DAC torque equal the loop's ``q_meas``, ``qd_meas``,
  ``u_cmd``, diagnostics and applied ``u`` (d periods later, the delay) bit for bit on the
  two-link arm; on the UR5 the angles and the difference / differentiator rates are bitwise,
  the observer's rate and the law's command to 1e-12 relative (the numba tree kernels
  reassociate, tests/test_codegen_laws.py; the observer's M(q) is the RNEA's columns in C, the
  CRBA in numba).
* Float build on the same counts within the stated bounds; strict warnings; ASan/UBSan replay;
  the Cortex-M4F build on QEMU against the host float build.
* Refusals by name: the tachometer, the true rate, exact angles, a law without DAC limits.
"""

import dataclasses
import re
import shutil
import subprocess
from importlib import resources

import numpy as np
import pytest

import tvsmc
from tvsmc.codegen import compile_c, write_code
from tvsmc.codegen.pipeline import generate_pipeline, pipeline_rows

#: the sensor cases of the chattering study used here (two-link), and the filtering differentiator on the last
TWO_LINK = {"difference": "12k/explicit/difference", "differentiator": "12k/explicit/differentiator",
            "observer": "12k/explicit/observer", "filtering": "12k/explicit/differentiator",
            # the implicit (chattering-free) laws of issue 15: TVSMC with the differentiator (the study's case);
            # conventional SMC and super-twisting (the designs of tests/test_implicit_loop.py) with the difference
            "implicit-tvsmc": "12k/implicit/differentiator", "implicit-smc": "12k/explicit/difference",
            "implicit-st": "12k/explicit/difference"}
UR5 = ("difference", "differentiator", "observer", "implicit-tvsmc")
T_TWO_LINK = 0.3   # s: 3,663 periods at 12.2 kHz
T_UR5 = 0.05       # s (the UR5 loop at its 12.2 kHz: 611 periods)
LAW_RTOL_UR5 = 1e-12
RATE_RTOL_UR5_OBSERVER = 1e-12   # measured 1.1e-15 relative
ARM_GCC = shutil.which("arm-none-eabi-gcc") is not None


def _two_link_experiment(kind: str):
    from tvsmc.chattering import load_chattering
    from tvsmc.hardware import Hardware
    from tvsmc.hardware.filtering_differentiator import FilteringDifferentiator

    scn, _ = load_chattering((resources.files("tvsmc.scenarios") / "chattering.toml").read_text())
    ex = scn.case(TWO_LINK[kind]).experiment
    if kind in ("implicit-smc", "implicit-st"):
        from tvsmc import ConventionalSMC, SuperTwistingSMC

        arm = ex.controller.model
        ctl = (ConventionalSMC(arm, lam=10.0, K=[0.1, 0.02], D=[0.1, 0.02], P={"m_p": 0.1}, switching="sign",
                               discretisation="implicit") if kind == "implicit-smc" else
               SuperTwistingSMC(arm, c=10.0, k1=15.0, k2=150.0, discretisation="implicit"))
        ex = dataclasses.replace(ex, controller=ctl)
    if kind == "filtering":
        hw = ex.hardware
        ex = dataclasses.replace(ex, hardware=Hardware(FilteringDifferentiator(order=2, filtering_order=1, L=1e4),
                                                       hw.actuator, hw.delay, hw.disturbance))
    return dataclasses.replace(ex, config=dataclasses.replace(ex.config, record_every=1, T=T_TWO_LINK))


def _ur5_experiment(kind: str):
    from importlib import metadata

    from tvsmc.experiment_config import load_scenario
    from tvsmc.hardware import Hardware
    from tvsmc.hardware.differentiator import LevantDifferentiator
    from tvsmc.hardware.sensor import EncoderSensor

    pytest.importorskip("pinocchio")
    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install tvsmc[urdf])")
    ex = load_scenario(str(resources.files("tvsmc.scenarios") / "compare_ur5.toml")).case("TVSMC").experiment
    from tvsmc.hardware.observer import VelocityObserver

    sensor = {"difference": lambda: EncoderSensor(65536, "difference"),
              "differentiator": lambda: LevantDifferentiator(65536, order=2, L=1e3),
              "observer": lambda: VelocityObserver(ex.controller.model, 65536),
              "implicit-tvsmc": lambda: EncoderSensor(65536, "difference")}[kind]()
    if kind == "implicit-tvsmc":   # M_hat(q) of the implicit switch: the tree's M in C (c_implicit.tree_mass_c)
        ex = dataclasses.replace(ex, controller=dataclasses.replace(ex.controller, discretisation="implicit"))
    hw = ex.hardware
    return dataclasses.replace(ex, hardware=Hardware(sensor, hw.actuator, hw.delay, hw.disturbance),
                               config=dataclasses.replace(ex.config, record_every=1, T=T_UR5))


def counts_of(ex, res) -> np.ndarray:
    """Raw encoder counts of the loop's true angles: floor((q - q(0)) / delta + 1/2) (tvsmc.hardware.encoder)."""
    delta = ex.hardware.sensor.compiled(res.q.shape[1]).delta
    return np.floor((res.q - ex.config.q0) / delta + 0.5).astype(np.int64)


def parse(out: str, n: int, n_diag: int) -> dict:
    a = np.array([[float(w) for w in ln.split()] for ln in out.splitlines() if ln.strip()])
    names = ("qm", "qdm", "u_cmd", "code", "u_dac")
    got = {name: a[:, i * n:(i + 1) * n] for i, name in enumerate(names)}
    got["diag"] = a[:, 5 * n:].reshape(a.shape[0], n_diag, n)
    return got


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    """``cases(arm, kind, float32=False, flags=())``: (experiment, loop result, code, replay outputs), memoised."""
    root = tmp_path_factory.mktemp("pipeline")
    runs, memo = {}, {}

    def get(arm, kind, float32=False, flags=()):
        key = arm, kind, float32, tuple(flags)
        if key not in memo:
            if (arm, kind) not in runs:
                ex = _two_link_experiment(kind) if arm == "two_link" else _ur5_experiment(kind)
                runs[arm, kind] = ex, tvsmc.simulate(ex)
            ex, res = runs[arm, kind]
            assert res.ok, res.message
            code = generate_pipeline(ex.controller, ex.hardware, ex.config.Ts, float32=float32)
            d = root / f"{arm}_{kind}_{int(float32)}_{len(memo)}"
            write_code(code, d)
            exe = compile_c([d / "pipeline_main.c", d / "tvsmc_pipeline.c", d / "tvsmc_controller.c"],
                            d / "pipeline_main", flags=(f"-I{d}", *flags))
            q_d, qd_d, qdd_d = ex.reference.sample(res.t)
            (d / "rows.txt").write_text(pipeline_rows(ex.config.q0, counts_of(ex, res), q_d, qd_d, qdd_d))
            proc = subprocess.run([str(exe), str(d / "rows.txt")], capture_output=True, text=True, check=False)
            assert proc.returncode == 0, proc.stderr
            memo[key] = ex, res, code, parse(proc.stdout, code.n, len(code.diag_names)), proc.stderr
        return memo[key]

    return get


def _delay(ex) -> int:
    return int(ex.hardware.delay.periods)


def _lsb(ex, res):
    m = ex.hardware.actuator.compiled(res.q.shape[1])
    return m.limit * m.dac


def _check_bitwise(ex, res, got, law_rtol=0.0, rate_rtol=0.0):
    K = res.t.size
    assert got["qm"].shape[0] == K
    assert np.array_equal(got["qm"], res.q_meas)
    if rate_rtol == 0.0:
        assert np.array_equal(got["qdm"], res.qd_meas), np.abs(got["qdm"] - res.qd_meas).max()
    else:
        err = np.abs(got["qdm"] - res.qd_meas) / np.abs(res.qd_meas).max(axis=0)
        assert err.max() <= rate_rtol
    diag = np.stack([res.diagnostics[name] for name in ex.controller.diag_names], axis=1)
    d = _delay(ex)
    if law_rtol == 0.0:
        assert np.array_equal(got["u_cmd"], res.u_cmd), np.abs(got["u_cmd"] - res.u_cmd).max()
        assert np.array_equal(got["diag"], diag)
        # the code computed at t_k reaches the arm at t_(k+d): the loop's applied u, d periods later
        assert np.array_equal(got["u_dac"][:K - d], res.u[d:])
    else:
        scale = np.abs(res.u_cmd).max(axis=0)
        assert np.all(np.abs(got["u_cmd"] - res.u_cmd) <= law_rtol * scale)
        # a DAC code may differ only where the command sits within rounding of a code boundary
        lsb = _lsb(ex, res)
        moved = got["u_dac"][:K - d] != res.u[d:]
        assert np.all(np.abs(got["u_dac"][:K - d] - res.u[d:]) <= lsb * 1.000001)
        assert moved.mean() < 1e-3
    # the code and its torque: u = code lsb
    assert np.array_equal(got["code"] * _lsb(ex, res), got["u_dac"])


# ---------------------------------------------------------------------- double build in the loop
@pytest.mark.parametrize("kind", list(TWO_LINK))
def test_two_link_pipeline_equals_the_loop_bit_for_bit(cases, kind):
    ex, res, code, got, _ = cases("two_link", kind)
    assert res.t.size >= int(T_TWO_LINK / ex.config.Ts)   # the whole run, every period
    # the estimators do move: the rates are not the trivial zero of a sensor that never updates
    assert np.abs(res.qd_meas).max() > 0.5
    _check_bitwise(ex, res, got)


@pytest.mark.parametrize("kind", UR5)
def test_ur5_pipeline_equals_the_loop(cases, kind):
    ex, res, code, got, _ = cases("ur5", kind)
    assert np.abs(res.qd_meas).max() > 0.05
    # the observer's M(q): the RNEA's columns in C, the CRBA in numba (both Cholesky): equal to rounding
    _check_bitwise(ex, res, got, law_rtol=LAW_RTOL_UR5, rate_rtol=RATE_RTOL_UR5_OBSERVER if kind == "observer" else 0.0)


# ---------------------------------------------------------------------- float build
#: float pipeline against the double pipeline on the same counts: max |sigma_float - sigma_double| per sensor [rad/s]
#: (measured 1.4e-3 difference: one float ulp of the angle over Ts; 3.3e-4 differentiator; 6.0e-3 filtering; 6.3e-2
#: observer, which integrates the torque of its own float pipeline's codes, so the sign switch's flips feed back)
FLOAT_SIGMA = {"difference": 2e-3, "differentiator": 2e-3, "filtering": 1e-2, "observer": 0.1,
               "implicit-tvsmc": 2e-2, "implicit-smc": 2e-3, "implicit-st": 2e-3}
#: implicit laws: float against double applied torque, max per joint [N m] (measured 0.48 / 0.25 TVSMC with the
#: differentiator: within its switching amplitude 2 gamma; SMC and super-twisting with the difference velocity:
#: at most 1 DAC step, 1.9e-3 / 1.4e-3 and 1.9e-3 / 4.7e-4)
FLOAT_IMPLICIT_DU = {"implicit-tvsmc": (1.0, 0.5), "implicit-smc": (4e-3, 3e-3), "implicit-st": (4e-3, 1e-3)}


@pytest.mark.parametrize("kind", list(TWO_LINK))
def test_float_pipeline_within_the_stated_bound(cases, kind):
    ex, res, code, gd, _ = cases("two_link", kind)
    _, _, _, gf, _ = cases("two_link", kind, float32=True)
    # the angle q(0) + count delta rounded to float: within one float ulp of pi/2 (|q| < 2 here)
    assert np.abs(gf["qm"] - gd["qm"]).max() <= 2.0 ** -23 * 2
    names = list(ex.controller.diag_names)
    si = names.index("sigma") if "sigma" in names else names.index("s")
    sd, sf = gd["diag"][:, si, :], gf["diag"][:, si, :]
    assert np.abs(sf - sd).max() <= FLOAT_SIGMA[kind]
    # a DAC code moves by more than its rounding (one code, plus one for the float command's rounding) only where
    # the sign switch flipped: the two builds' sigma on either side of 0 (sign law of the chattering study); the
    # observer's rate also differs by up to FLOAT_SIGMA, which moves H p_hat by a few codes (measured 4)
    dc = np.abs(gf["code"] - gd["code"])
    if kind.startswith("implicit"):
        # the implicit switch is a projection with the slope M_hat / (h gamma) inside [-1, 1] (h = Ts: ~1e4 N m per
        # rad/s of sigma), so a float rounding of sigma moves the code anywhere within the switching amplitude
        # 2 gamma; stated: the applied torques differ by at most that amplitude, measured below
        du = np.abs(gf["u_dac"] - gd["u_dac"]).max(axis=0)
        assert np.all(du <= FLOAT_IMPLICIT_DU[kind]), du
        return
    flipped = np.sign(sf) != np.sign(sd)
    assert np.all(dc[~flipped] <= (8 if kind == "observer" else 2)), dc[~flipped].max()
    assert (dc > 0).mean() < (0.6 if kind == "observer" else 0.06)


def test_ur5_float_pipeline_within_the_stated_bound(cases):
    """UR5 differentiator pipeline, float against double on the same counts: the rate within 1e-2 and the applied
    torque within 2e-2 of each joint's largest value (measured 2.5e-3 and 4.8e-3), angles within a float ulp."""
    ex, res, code, gd, _ = cases("ur5", "differentiator")
    _, _, _, gf, _ = cases("ur5", "differentiator", float32=True)
    dq = np.abs(gf["qm"] - gd["qm"]).max()
    dqd = (np.abs(gf["qdm"] - gd["qdm"]) / np.abs(gd["qdm"]).max(axis=0)).max()
    du = (np.abs(gf["u_dac"] - gd["u_dac"]) / np.abs(gd["u_dac"]).max(axis=0)).max()
    assert dq <= 2.0 ** -23 * 2 and dqd <= 1e-2 and du <= 2e-2


# ---------------------------------------------------------------------- sanitizers, warnings
@pytest.mark.parametrize("arm,kind", [("two_link", k) for k in TWO_LINK] + [("ur5", "differentiator"),
                                                                              ("ur5", "observer")])
def test_sanitizer_replay_of_the_whole_run(cases, arm, kind):
    """ASan + UBSan (no recovery) build of pipeline_main over the recorded run: no report, the loop's outputs."""
    ex, res, code, got, err = cases(arm, kind, flags=("-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"))
    assert "runtime error" not in err and "AddressSanitizer" not in err
    if arm == "two_link":
        _check_bitwise(ex, res, got)
    else:
        _check_bitwise(ex, res, got, LAW_RTOL_UR5, RATE_RTOL_UR5_OBSERVER if kind == "observer" else 0.0)


def test_strict_warnings_and_only_freestanding_headers(cases):
    """-std=c99 -Wall -Wextra -Wpedantic -Werror passed above (compile_c); the pipeline includes <math.h>, <stdint.h>."""
    for kind in TWO_LINK:
        _, _, code, _, _ = cases("two_link", kind)
        inc = [ln for ln in (code.files["tvsmc_pipeline.c"] + code.files["tvsmc_pipeline.h"]).splitlines()
               if ln.startswith("#include")]
        assert sorted(inc) == sorted(["#include <math.h>", '#include "tvsmc_pipeline.h"', "#include <stdint.h>",
                                      '#include "tvsmc_controller.h"'])
        text = code.files["tvsmc_pipeline.c"]
        assert "malloc" not in text
        # no mutable global state: every file-scope object is const (functions are followed by "(")
        assert not re.findall(r"^(?:static )?(?!const)\w+ \**\w+\s*(?:\[|=|;)", text, flags=re.M)
        assert re.findall(r"^static const tvsmc_real \w+\[", text, flags=re.M)   # the check sees the tables


# ---------------------------------------------------------------------- refusals by name
def _paper_controller():
    from tvsmc import SlidingModeController, TwoLinkArm

    return SlidingModeController(TwoLinkArm(payload=0.2))


@pytest.mark.parametrize("sensor,match", [
    ("tachometer", r"hardware.sensor = 'encoder' \(EncoderSensor\) with velocity = 'tachometer' has no on-target "
                   r"code: the pulse-timing tachometer is an analogue/timer device"),
    ("ideal", r"hardware.sensor = 'encoder' \(EncoderSensor\) with velocity = 'ideal' has no on-target code"),
    ("exact", r"hardware.sensor = 'differentiator' \(LevantDifferentiator\) has counts_per_rev = false"),
    ("custom", r"hardware.sensor = 'Custom' \(Custom\) \(compiled model JointSensorModel\) has no on-target C "
               r"emitter; codegen writes on-target C for the sensors 'encoder' \(velocity = 'difference'\)"),
])
def test_sensors_without_on_target_code_are_refused_by_name(sensor, match):
    from tvsmc.hardware import Hardware
    from tvsmc.hardware.base import Sensor
    from tvsmc.hardware.differentiator import LevantDifferentiator
    from tvsmc.hardware.sensor import EncoderSensor

    @dataclasses.dataclass(frozen=True)
    class Custom(Sensor):
        def compiled(self, n):
            return EncoderSensor(8192, "difference").compiled(n)

    s = {"tachometer": EncoderSensor(), "ideal": EncoderSensor(velocity="ideal"),
         "exact": LevantDifferentiator(counts_per_rev=None), "custom": Custom()}[sensor]
    with pytest.raises(ValueError, match="^" + match):
        generate_pipeline(_paper_controller(), Hardware.paper(sensor=s), 1e-3)


def test_every_registered_sensor_has_an_emitter_entry():
    """A sensor that lands in the registry must get an on-target emitter or an explicit refusal in c_sensors."""
    from tvsmc._registry import components
    from tvsmc.codegen.c_sensors import SENSOR_EMITTERS

    assert set(components("sensor")) == set(SENSOR_EMITTERS), set(components("sensor")) ^ set(SENSOR_EMITTERS)


def test_actuator_without_dac_and_bad_period_are_refused():
    from tvsmc.hardware import Hardware
    from tvsmc.hardware.sensor import EncoderSensor

    sensor = EncoderSensor(velocity="difference")
    with pytest.raises(ValueError, match=r"^hardware.actuator has torque_limit = None, dac_bits = 12: the pipeline "
                                         r"writes DAC codes"):
        generate_pipeline(_paper_controller(), Hardware(sensor=sensor), 1e-3)
    with pytest.raises(ValueError, match=r"^hardware.actuator has torque_limit = .*dac_bits = None"):
        generate_pipeline(_paper_controller(), Hardware.paper(sensor=sensor, dac_bits=None), 1e-3)
    with pytest.raises(ValueError, match=r"^Ts = 0.0 is invalid"):
        generate_pipeline(_paper_controller(), Hardware.paper(sensor=sensor), 0.0)


# ---------------------------------------------------------------------- command line
def _toml(tmp_path, sensor: str):
    text = (resources.files("tvsmc.scenarios") / "step.toml").read_text()
    cfg = tmp_path / "step_pipe.toml"
    cfg.write_text(text + f"\n[hardware.sensor]\n{sensor}\n")
    return cfg


def test_cli_pipeline_writes_the_files(tmp_path, capsys):
    from tvsmc.cli import main

    cfg, out = _toml(tmp_path, 'type = "differentiator"\norder = 2\nL = 1e4'), tmp_path / "c"
    assert main(["codegen", str(cfg), "--case", "TVSMC", "--out", str(out), "--pipeline"]) == 0
    assert "pipeline: Levant's robust exact differentiator of order 2" in capsys.readouterr().out
    for name in ("tvsmc_pipeline.h", "tvsmc_pipeline.c", "pipeline_main.c", "tvsmc_controller.c", "Makefile"):
        assert (out / name).is_file()
    assert "#define TVSMC_TS 8.192e-05" in (out / "tvsmc_pipeline.h").read_text()
    assert main(["codegen", str(cfg), "--case", "TVSMC", "--out", str(tmp_path / "plain")]) == 0
    assert not (tmp_path / "plain" / "tvsmc_pipeline.c").exists()   # without --pipeline: the controller only


def test_cli_pipeline_refuses_the_tachometer(tmp_path, capsys):
    from tvsmc.cli import main

    cfg = _toml(tmp_path, 'type = "encoder"\nvelocity = "tachometer"')
    assert main(["codegen", str(cfg), "--case", "TVSMC", "--out", str(tmp_path / "c"), "--pipeline"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tvsmc: error: codegen: hardware.sensor = 'encoder' (EncoderSensor) "
                                               "with velocity = 'tachometer' has no on-target code")


# ---------------------------------------------------------------------- Cortex-M4F on QEMU
M4_ROWS = 400      # periods replayed on the emulated board
#: QEMU's float pipeline against the host float pipeline, relative to each output's largest value (see the test)
M4_RTOL = 1e-5


def _m4_parse(out, n):
    words = out.view(np.uint32)
    got = {name: words[:, i * n:(i + 1) * n].view(np.float32).astype(float) for i, name in
           enumerate(("qm", "qdm", "u_cmd", "code", "u_dac"))}
    got["code"] = words[:, 3 * n:4 * n].view(np.int32).astype(float)
    return got


@pytest.mark.skipif(not ARM_GCC, reason="arm-none-eabi-gcc is not installed")
@pytest.mark.parametrize("arm,kind", [("two_link", "differentiator"), ("two_link", "observer"), ("ur5", "differentiator")])
def test_m4_pipeline_on_qemu_equals_the_host_float_build(cases, arm, kind, tmp_path):
    from tvsmc.codegen.m4 import qemu_available, run_m4
    from tvsmc.codegen.pipeline import build_m4_pipeline_replay, pipeline_arm_size

    ex, res, code, host, _ = cases(arm, kind, float32=True)
    src = tmp_path / "src"
    write_code(code, src)
    size = pipeline_arm_size(src, tmp_path / "obj")
    assert size["total"] <= (8192 if arm == "two_link" else 32768) and not [s for s in size["undefined"] if s.startswith("__aeabi_d")]
    if not qemu_available():
        pytest.skip("qemu-system-arm is not installed (Debian: qemu-system-arm; .ci/run installs it)")
    q_d, qd_d, qdd_d = (a[:M4_ROWS] for a in ex.reference.sample(res.t))
    elf = build_m4_pipeline_replay(src, ex.config.q0, counts_of(ex, res)[:M4_ROWS], q_d, qd_d, qdd_d, tmp_path / "m4")
    got = _m4_parse(run_m4(elf).out, code.n)
    # both builds -ffp-contract=off: they differ only where newlib's sinf / cosf / expf / logf round differently
    # from glibc's (an ulp each; the differentiators' signed powers are expf(a logf|e|)), which the estimator's
    # state carries on. Measured over these 400 periods: angles and DAC codes identical, rate 6e-8 rad/s, command
    # 5e-7 N m (a few float ulps). A code may move where the sign switch sees sigma within those ulps of 0.
    assert np.array_equal(got["qm"], host["qm"][:M4_ROWS])
    same = np.all(got["code"] == host["code"][:M4_ROWS], axis=1)
    assert same.mean() >= 0.99
    for name in ("qdm", "u_cmd", "u_dac"):
        a, b = got[name][same], host[name][:M4_ROWS][same]
        assert np.all(np.abs(a - b) <= M4_RTOL * np.abs(b).max(axis=0)), name
