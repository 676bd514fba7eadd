"""The chattering study (tvsmc.chattering, scenarios/chattering.toml): its cases, metrics and claims.

The metrics are recomputed here from each run's record by their definitions (module notes of
tvsmc.chattering); the claims are checked both ways on metrics built here. The full study
(18 one-and-a-half-second runs) is run by ``tvsmc reproduce chattering``, not here: the CLI
test runs a two-case version of it.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from tvsmc import scenarios
from tvsmc.chattering import _check, claims_text, load_chattering, run_chattering
from tvsmc.cli import main
from tvsmc.hardware import LevantDifferentiator, VelocityObserver

SMALL = """name = "chattering"
title = "small"
[simulation]
T = 0.9
q0 = [-1.5707963267948966, 0.0]
[metrics]
T = 0.85
[hardware]
delay_periods = 1
[controller]
D = [0.10, 0.02]
P = { m_p = 0.1 }
K = [0.10, 0.02]
switching = "sign"
tf = 0.8
[[cases]]
label = "1k/explicit/tachometer"
simulation = { Ts = 0.001 }
[[cases]]
label = "1k/implicit/tachometer"
simulation = { Ts = 0.001 }
controller = { discretisation = "implicit" }
[[chattering.claims]]
type = "less_chattering"
case = "1k/implicit/tachometer"
baseline = "1k/explicit/tachometer"
tv_ratio = 1.0
iae_increase = 0.5
[[chattering.claims]]
type = "velocity_error"
case = "1k/implicit/tachometer"
baseline = "1k/explicit/tachometer"
ratio = 1e-6
"""


def test_the_builtin_study_has_its_cases():
    assert "chattering" not in scenarios.names() and "chattering" in scenarios.RUNNERS
    scn, claims = load_chattering(scenarios.text("chattering"))
    labels = [c.label for c in scn.cases]
    assert len(labels) == 18 and len(set(labels)) == 18
    for c in scn.cases:
        ex = c.experiment
        rate = c.label.split("/")[0]
        assert ex.config.Ts == (8.192e-5 if rate == "12k" else 1e-3)
        assert ex.hardware.delay.periods == 1 and ex.hardware.torque_limit.tolist() == [3.82, 0.955]
        disc = c.label.split("/")[1]
        assert ex.controller.discretisation == ("implicit" if disc == "implicit" else "explicit")
        assert ex.controller.switching == ("sat" if disc == "paper-sat" else "sign")
        src = c.label.split("/")[2]
        sensor = ex.hardware.sensor
        if src == "differentiator":
            assert isinstance(sensor, LevantDifferentiator)
        elif src == "observer":
            assert isinstance(sensor, VelocityObserver)
        else:
            assert sensor.velocity == src
    assert {cl["type"] for cl in claims} == {"less_chattering", "velocity_error"}


def test_metrics_by_their_definitions():
    scn, claims = load_chattering(SMALL)
    out = run_chattering(scn, claims)
    for label, res in out.results.items():
        m = out.metrics[label]
        after = res.t >= 0.8
        tv = np.abs(np.diff(res.u[after], axis=0)).sum(axis=0) / (res.t[-1] - 0.8)
        np.testing.assert_allclose(m["tv_per_s"], tv, rtol=1e-12)
        np.testing.assert_allclose(m["sigma_amp"], np.abs(res.sigma[after]).max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(m["vel_rms"], np.sqrt(np.mean((res.qd_meas - res.qd) ** 2, axis=0)), rtol=1e-12)
        iae = np.trapezoid(np.abs(res.e[res.t <= 0.85 + 1e-12]), res.t[res.t <= 0.85 + 1e-12], axis=0)
        np.testing.assert_allclose(m["iae"], iae, rtol=0.02)     # rectangle sum vs trapezoid: within 2 %
        np.testing.assert_allclose(m["final_error"], np.abs(res.e[-1]), rtol=1e-12)
    assert [ok for _, ok, _ in out.claims][1] is False           # ratio 1e-6 cannot hold
    assert "FAIL" in claims_text(out) and "RMS velocity error" in claims_text(out)


def _m(tv, iae, vel):
    return {"tv_per_s": np.array(tv), "iae": np.array(iae), "vel_rms": np.array(vel)}


def test_claims_both_ways():
    m = {"a": _m([1.0, 2.0], [1.05, 1.0], [0.1, 0.1]), "b": _m([5.0, 10.0], [1.0, 1.0], [0.1, 0.04])}
    cl = {"type": "less_chattering", "case": "a", "baseline": "b", "tv_ratio": 5.0, "iae_increase": 0.1}
    assert _check(cl, m)[0] is True
    assert _check({**cl, "tv_ratio": 5.1}, m)[0] is False         # joint 1 cut only 5x
    assert _check({**cl, "iae_increase": 0.04}, m)[0] is False    # joint 1's IAE grew 5 %
    vel = {"type": "velocity_error", "case": "a", "baseline": "b", "ratio": 2.5}
    assert _check(vel, m)[0] is True and _check({**vel, "ratio": 2.4}, m)[0] is False


def test_bad_claims_name_the_key():
    with pytest.raises(ValueError, match=r"chattering.claims\[0\].type = 'magic' is invalid"):
        load_chattering(SMALL.replace('type = "less_chattering"', 'type = "magic"'))
    with pytest.raises(ValueError, match=r"chattering.claims\[0\].baseline = 'zz' is invalid: must be a case label"):
        load_chattering(SMALL.replace('baseline = "1k/explicit/tachometer"\ntv_ratio', 'baseline = "zz"\ntv_ratio'))
    with pytest.raises(ValueError, match=r"chattering.claims\[1\].ratio = -1 is invalid"):
        load_chattering(SMALL.replace("ratio = 1e-6", "ratio = -1"))


def test_reproduce_chattering_writes_its_files(tmp_path, monkeypatch, capsys):
    real = scenarios.text
    monkeypatch.setattr(scenarios, "text", lambda name: SMALL if name == "chattering" else real(name))
    rc = main(["reproduce", "chattering", "--out", str(tmp_path)])
    assert rc == 1                                          # one claim fails, so the exit status says so
    out = capsys.readouterr().out
    assert "PASS" in out and "FAIL" in out
    for f in ("metrics.csv", "claims.txt", "chattering.png"):
        assert (tmp_path / "chattering" / f).stat().st_size > 0
    assert (tmp_path / "chattering" / "metrics.csv").read_text().count("\n") == 1 + 2 * 2


def test_a_written_study_file_runs_with_compare(tmp_path, capsys):
    """A user's chattering file (a [chattering] table) is run by ``tvsmc compare FILE``; ``simulate``
    refuses it and names that command; ``scenarios --write`` of the built-in says so too."""
    f = tmp_path / "mine.toml"
    f.write_text(SMALL.replace('name = "chattering"', 'name = "mine"'))
    assert main(["simulate", str(f), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "[chattering] table" in err and f"tvsmc compare {f}" in err
    assert main(["compare", str(f), "--out", str(tmp_path), "--no-figures"]) == 1   # one claim of SMALL fails
    out = capsys.readouterr().out
    assert "PASS" in out and "FAIL" in out
    assert (tmp_path / "mine" / "metrics.csv").read_text().count("\n") == 1 + 2 * 2   # under its own name
    assert main(["scenarios", "--write", "chattering", str(tmp_path / "w.toml")]) == 0
    assert f"tvsmc compare {tmp_path / 'w.toml'}" in capsys.readouterr().out


@pytest.mark.parametrize("case,Ts", [("12k/implicit/differentiator", 8.192e-5), ("1k/explicit/difference", 1e-3)])
def test_codegen_takes_a_case_of_the_study(tmp_path, capsys, case, Ts):
    """``tvsmc codegen chattering --case ... --pipeline``: the study's cases carry their gains as
    written, so any of them can be deployed; the pipeline bakes in that case's period."""
    assert main(["codegen", "chattering", "--case", case, "--pipeline", "--out", str(tmp_path)]) == 0
    head = (tmp_path / "tvsmc_pipeline.h").read_text()
    ts = float(re.search(r"#define TVSMC_TS \(?([0-9.eE+-]+)", head)[1])
    assert ts == pytest.approx(Ts, rel=1e-12)
    capsys.readouterr()
    # the tachometer is a timer device, not code on the target: refused by name, exit 2
    assert main(["codegen", "chattering", "--case", "12k/explicit/tachometer", "--pipeline",
                 "--out", str(tmp_path / "t")]) == 2
    assert "tachometer" in capsys.readouterr().err
