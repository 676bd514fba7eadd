"""tvsmc.compare: metrics against closed forms, the tuning hits its target, the built-in comparison, CLI."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from tvsmc import metrics as mt
from tvsmc import scenarios, simulate
from tvsmc.cli import main
from tvsmc.compare import (COMPARE_METRICS, control_energy, has_reaching_phase, load_comparison, reaching_time, rms,
                           time_at_limit, with_gain)
from tvsmc.experiment_config import parse_scenario


# --------------------------------------------------------------------------- metrics: closed forms
def test_energy_and_rms_closed_forms():
    N, h = 1001, 1e-3
    t = np.arange(N) * h
    u = np.column_stack([np.full(N, 2.0), t])
    E = control_energy(t, u)
    assert E[0] == pytest.approx(4.0 * (N - 1) * h, rel=1e-12)                        # c^2 T
    assert E[1] == pytest.approx(h ** 3 * (N - 2) * (N - 1) * (2 * N - 3) / 6, rel=1e-12)  # sum_{k<N-1} (k h)^2 h
    assert rms(t, u)[0] == pytest.approx(2.0, rel=1e-12)
    ts = np.linspace(0.0, 2.0, 200001)
    assert rms(ts, np.sin(2 * np.pi * ts)) == pytest.approx(1 / math.sqrt(2), abs=1e-4)


# one worker runs the module: its fixture tunes the built-in comparison once, not once per worker
pytestmark = pytest.mark.xdist_group("compare")


def test_time_at_limit_closed_form():
    t = np.linspace(0.0, 1.0, 100001)
    u = np.column_stack([2.0 * np.sin(2 * np.pi * t), 0.5 * np.ones_like(t)])
    tal = time_at_limit(t, u, [1.0, 1.0])
    assert tal[0] == pytest.approx(2.0 / 3.0, abs=1e-4)      # |sin| >= 1/2 two thirds of the time
    assert tal[1] == 0.0
    np.testing.assert_array_equal(time_at_limit(t, u, None), [0.0, 0.0])


def test_reaching_time_closed_form():
    t = np.linspace(0.0, 1.0, 10001)
    tau = 0.1
    s = np.column_stack([3.0 * np.exp(-t / tau), -np.exp(-t / (2 * tau)), np.zeros_like(t)])
    tr = reaching_time(t, s)
    assert tr[0] == pytest.approx(tau * math.log(20), abs=1e-6)
    assert tr[1] == pytest.approx(2 * tau * math.log(20), abs=1e-6)
    assert tr[2] == 0.0                                      # starts on the surface: no reaching phase
    assert reaching_time(t, np.ones((t.size, 1)))[0] == math.inf
    np.testing.assert_array_equal(has_reaching_phase([0.0, 1e-9, 0.5]), [False, False, True])


# --------------------------------------------------------------------------- the built-in comparison
_FIGURES: dict = {}


@pytest.fixture(scope="module")
def builtin(tmp_path_factory):
    from figure_checks import FigureSpy

    out = tmp_path_factory.mktemp("cmp")
    with pytest.MonkeyPatch.context() as mp:          # the saved Figure, for the figure test
        _FIGURES[out] = FigureSpy(mp)
        code = main(["reproduce", "compare", "--out", str(out), "--json"])
    data = json.loads((out / "compare" / "metrics.json").read_text())
    return code, out, data


def test_builtin_tuning_hits_the_target(builtin):
    code, out, data = builtin
    target = data["target_settling_time"]
    assert 0.3 < target < 0.8                                # TVSMC, tf = 0.8 s
    tuned = [law for law in data["laws"] if law["tuned"]]
    assert len(tuned) >= 6
    for law in tuned:
        assert abs(law["settling_time"] / target - 1) <= 0.01, law["label"]
        ts = max(j["settling_time"] for j in law["joints"])
        assert ts == pytest.approx(law["settling_time"], rel=1e-12)
    # independently: rebuild two tuned laws from the TOML with the reported gain and re-run
    doc = tomllib.loads(scenarios.text("compare"))
    doc.pop("compare")
    for label, key in (("REA-GSMC", "c"), ("NTSMC", "eta")):
        law = next(x for x in data["laws"] if x["label"] == label)
        case = next(c for c in doc["cases"] if c["label"] == label)
        one = {**doc, "cases": [{**case, "controller": {**case["controller"], key: law["gain"]}}]}
        res = simulate(parse_scenario(one).cases[0].experiment)
        ts = float(np.max(mt.settling_time(res.t, res.e, fraction=0.05)))
        assert abs(ts / target - 1) <= 0.01, (label, ts, target)


def test_builtin_outputs_and_claims(builtin):
    from figure_checks import check_comparison_figure

    code, out, data = builtin
    d = out / "compare"
    for f in ("metrics.csv", "metrics.json", "report.md"):
        assert (d / f).stat().st_size > 0
    check_comparison_figure(d, "compare", _FIGURES[out], data, n_joints=2)
    labels = [law["label"] for law in data["laws"]]
    assert labels[0] == "TVSMC" and {"SMC", "NTSMC", "STA", "CT", "PD+g"} <= set(labels)
    for law in data["laws"]:
        assert len(law["joints"]) == 2 and set(law["joints"][0]) == set(COMPARE_METRICS)
    claims = {c["claim"]: c for c in data["claims"]}
    assert code == (0 if all(c["passed"] for c in data["claims"]) else 1)
    # computed torque has no integral action: with the payload error its joint-2 steady error
    # sits at the 5 % band, so t_s jumps from "never" to about 0.27 s; no gain settles at the
    # target, which the claim reports instead of failing
    tuning = claims["every tuned law settles at the target within 1 % (where some gain can)"]
    assert tuning["passed"] and "no gain settles at the target: CT (t_s jumps from" in tuning["evidence"]
    assert code == 0
    nrp = claims["TVSMC has no reaching phase (|s(0)| <= 1e-06)"]
    assert nrp["passed"] and "reaching phase: SMC" in nrp["evidence"]
    by = {law["label"]: law for law in data["laws"]}
    assert all(j["s0"] < 1e-6 for j in by["TVSMC"]["joints"]) and all(j["s0"] > 1e-3 for j in by["SMC"]["joints"])
    assert all(j["s0"] is None for j in by["CT"]["joints"])
    # the peak-torque claims are the table's numbers
    for lab in ("REA-GSMC", "NTSMC"):
        c = claims[f"TVSMC needs less peak torque than {lab} at equal settling time"]
        pa = [j["peak_torque"] for j in by["TVSMC"]["joints"]]
        pb = [j["peak_torque"] for j in by[lab]["joints"]]
        assert c["passed"] == all(a < b for a, b in zip(pa, pb))
    csv_rows = (d / "metrics.csv").read_text().strip().splitlines()
    assert len(csv_rows) == 1 + 2 * len(labels)


# --------------------------------------------------------------------------- files and CLI
SMALL = """
name = "small"
[simulation]
T = 0.7
[metrics]
T = 0.7
[plant]
payload = 0.3
[compare]
target = "TVSMC"
[compare.tune]
REA = { gain = "c", lo = 6.0, hi = 15.0 }
[[cases]]
label = "TVSMC"
controller = { type = "gsmc", forcing = "time_varying" }
[[cases]]
label = "REA"
controller = { type = "gsmc", forcing = "exponential" }
"""


def test_cli_compare_small(tmp_path, capsys):
    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL)
    code = main(["compare", str(cfg), "--out", str(tmp_path), "--json", "--no-figures"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    rea = data["laws"][1]
    assert rea["tuned"] and abs(rea["settling_time"] / data["target_settling_time"] - 1) <= 0.01
    assert 6.0 < rea["gain"] < 15.0 and rea["evaluations"] <= 32
    assert not (tmp_path / "small" / "small.png").exists()


@pytest.mark.parametrize("edit, field", [
    (("target = \"TVSMC\"", "target = \"nope\""), "compare.target"),
    (("REA = {", "XYZ = {"), "compare.tune.XYZ"),
    (("lo = 6.0, hi = 15.0", "lo = 16.0, hi = 15.0"), "compare.tune.REA.lo"),
    (("gain = \"c\"", "gain = \"wn\""), "compare.tune.REA.gain"),
    (("gain = \"c\"", "gain = \"zeta\""), "compare.tune.REA.gain"),
    (("[compare.tune]", "xtol = 2.0\n[compare.tune]"), "compare.xtol"),
    (("type = \"gsmc\", forcing = \"exponential\"", "type = \"nope\""), "cases[1].controller.type"),
])
def test_cli_compare_bad_input(tmp_path, capsys, edit, field):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(SMALL.replace(*edit))
    assert main(["compare", str(cfg), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"tvsmc: error: {cfg}: {field}") and "\n" not in err, err


def test_compare_needs_a_compare_table(tmp_path):
    cfg = tmp_path / "plain.toml"
    cfg.write_text(SMALL.split("[compare]")[0] + SMALL.split("[compare.tune]\nREA = { gain = \"c\", lo = 6.0, hi = 15.0 }")[1])
    with pytest.raises(ValueError, match="plain.toml: compare is required"):
        load_comparison(cfg)


def test_tune_gain_reports_a_bad_bracket():
    scn, cfg = load_comparison(SMALL.replace("lo = 6.0, hi = 15.0", "lo = 6.0, hi = 7.0"))
    from tvsmc.compare import run_comparison

    with pytest.raises(ValueError, match="^compare.tune.REA: c in \\[6, 7\\] does not bracket the target"):
        run_comparison(scn, cfg)


THREE = SMALL + """[[cases]]
label = "REA-K"
controller = { type = "gsmc", forcing = "exponential", K = [0.3, 0.06] }
"""
THREE = THREE.replace('REA = { gain = "c", lo = 6.0, hi = 15.0 }',
                      'REA = { gain = "c", lo = 6.0, hi = 15.0 }\n"REA-K" = { gain = "c", lo = 6.0, hi = 15.0 }')


def test_laws_tuned_side_by_side_equal_one_after_the_other():
    """run_comparison tunes the laws on threads: the same gains, evaluations, settling times and
    metrics, bit for bit, as one law after the other, and one progress call per law."""
    from tvsmc.compare import run_comparison

    scn, cfg = load_comparison(THREE)
    outs = {}
    for w in (1, 3):
        calls = []
        comp = run_comparison(scn, cfg, progress=calls.append, workers=w)
        assert calls == [1, 1]
        outs[w] = [(law.label, law.gain, law.evaluations, law.settling_time, law.joints) for law in comp.laws]
    assert outs[1] == outs[3]
    assert [o[0] for o in outs[3]] == ["TVSMC", "REA", "REA-K"] and outs[3][1][1] != outs[3][2][1]


def test_side_by_side_tuning_names_the_first_failing_law():
    from tvsmc.compare import run_comparison

    bad = THREE.replace("lo = 6.0, hi = 15.0", "lo = 6.0, hi = 7.0")
    scn, cfg = load_comparison(bad)
    for w in (1, 2):
        with pytest.raises(ValueError, match="^compare.tune.REA: c in \\[6, 7\\] does not bracket the target"):
            run_comparison(scn, cfg, workers=w)
    with pytest.raises(ValueError, match="run_comparison: workers = 0 is invalid"):
        run_comparison(scn, cfg, workers=0)


def test_with_gain_names():
    scn, _ = load_comparison(SMALL)
    ex = scn.case("REA").experiment
    assert with_gain(ex, "c", 12.0).controller.c.tolist() == [12.0, 12.0]
    with pytest.raises(ValueError, match="^compare: SlidingModeController: gain = 'L' is invalid"):
        with_gain(ex, "L", 1.0)


def test_builtin_can_be_written_out_and_loaded(tmp_path, capsys):
    dest = tmp_path / "my.toml"
    assert main(["scenarios", "--write", "compare", str(dest)]) == 0
    scn, cfg = load_comparison(dest)
    assert cfg["target"] == "TVSMC" and set(cfg["tune"]) == {c.label for c in scn.cases} - {"TVSMC"}
    assert "compare" not in scenarios.names()          # not one of the paper's scenarios (reproduce all)
