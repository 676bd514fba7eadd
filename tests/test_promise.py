"""Equal promised time (tvsmc.promise, `tvsmc reproduce compare_promise`): checks, numbers, claims.

Reference values and their provenance:
* the Monte Carlo's kept fractions (through the sweep engine) against direct runs of
  tvsmc.simulate at the same payload draws, settling time from tvsmc.metrics (an independent route);
* the nominal table's settling time and peak torque against tvsmc.metrics on the same run;
* the claims against those numbers (a claim is PASS exactly when its inequality holds).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from tvsmc import metrics as mt
from tvsmc import scenarios, simulate
from tvsmc.cli import main
from tvsmc.promise import load_promise, run_promise, write_promise

SMALL = scenarios.text("compare_promise").replace("samples = 32", "samples = 3")
# one worker runs the module: its fixture runs the comparison once (35 s), not once per worker
pytestmark = pytest.mark.xdist_group("promise")


def test_builtin_is_listed_and_readable():
    assert "compare_promise" in scenarios.PROMISES and "compare_promise" not in scenarios.names()
    scn, cfg, doc = load_promise(scenarios.text("compare_promise"), "compare_promise.toml")
    assert cfg["time"] == 0.8 and cfg["samples"] == 32 and "promise" not in doc
    assert [c.label for c in scn.cases] == ["TVSMC", "PdTSMC", "PTC", "FxTSMC"]
    assert scn.case("FxTSMC").experiment.controller.T_max == pytest.approx(0.8, rel=1e-12)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    scn, cfg, doc = load_promise(SMALL, "small.toml")
    p = run_promise(scn, cfg, doc)
    out = tmp_path_factory.mktemp("promise")
    return p, write_promise(p, out, figures=True)


def test_monte_carlo_matches_direct_runs(small):
    p, _ = small
    assert len(p.payloads) == 3 and all(0.1 <= x <= 0.5 for x in p.payloads)
    for law in p.laws:
        case = p.scenario.case(law.label)
        direct = []
        for m in p.payloads:
            ex = case.experiment
            res = simulate(dataclasses.replace(ex, plant=ex.plant.with_payload(m)))
            ts = float(np.max(mt.settling_time(res.t, res.e, fraction=0.05))) if res.ok else math.inf
            direct.append(ts)
        assert sorted(law.mc_settling) == pytest.approx(sorted(direct), rel=1e-9, abs=1e-12), law.label
        assert law.mc_kept == sum(ts <= 0.8 for ts in direct)


def test_nominal_numbers_and_claims(small):
    p, paths = small
    by = {law.label: law for law in p.laws}
    for law in p.laws:
        r = law.result
        ts = float(np.max(mt.settling_time(r.t, r.e, fraction=0.05)))
        assert law.settling_time == pytest.approx(ts, rel=1e-12)
        assert law.kept == (ts <= 0.8)
        np.testing.assert_allclose([j["peak_torque"] for j in law.joints], np.abs(r.u).max(axis=0), rtol=1e-12)
    a = by["TVSMC"]
    for c in p.claims:
        if "at least as often as" in c["claim"]:
            other = by[c["claim"].rsplit(" ", 1)[-1]]
            assert c["passed"] == (a.mc_fraction >= other.mc_fraction)
        elif "less peak torque than" in c["claim"]:
            other = by[c["claim"].split(" than ")[1].split(" at ")[0]]
            assert c["passed"] == bool(np.all([x["peak_torque"] for x in a.joints] <
                                              np.array([x["peak_torque"] for x in other.joints])))
    data = json.loads(paths["json"].read_text())
    assert [law["label"] for law in data["laws"]] == ["TVSMC", "PdTSMC", "PTC", "FxTSMC"]
    assert paths["png"].stat().st_size > 1000 and "## Claims (computed)" in paths["md"].read_text()


@pytest.mark.parametrize("edit,match", [
    (("time = 0.8 ", "time = 0.0 "), r"promise\.time = 0\.0 is invalid: must be > 0"),
    (("time = 0.8 ", "time = 0.7 "), r"cases\[0\] \('TVSMC'\)\.controller: promises 0\.8 s, not promise\.time = 0\.7"),
    (("samples = 32", "samples = 0"), r"promise\.samples = 0 is invalid"),
    (("payload = [0.1, 0.5]", "payload = [0.5, 0.1]"), r"promise\.payload = \[0\.5, 0\.1\] is invalid"),
    (("[simulation]\nT = 1.0", "[metrics]\nT = 0.5\n[simulation]\nT = 0.5"), r"controller\.tf|promise\.time|must be <= simulation\.T"),
    (('controller = { type = "predefined_time", Tc = 0.8 }', 'controller = { type = "smc" }'),
     r"cases\[1\] \('PdTSMC'\)\.controller: type = 'smc' is invalid here"),
])
def test_bad_promise_file_is_a_named_error(edit, match):
    text = scenarios.text("compare_promise").replace(*edit)
    assert text != scenarios.text("compare_promise")
    with pytest.raises(ValueError, match=match):
        load_promise(text, "bad.toml")


def test_cli_json(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(scenarios, "text", lambda name, _t=scenarios.text: SMALL if name == "compare_promise" else _t(name))
    code = main(["reproduce", "compare_promise", "--out", str(tmp_path), "--json", "--no-figures"])
    data = json.loads(capsys.readouterr().out)
    assert code == (0 if all(c["passed"] for c in data["claims"]) else 1)
    assert (tmp_path / "compare_promise" / "report.md").is_file()


def test_a_written_promise_file_runs_with_compare(tmp_path, capsys):
    """A [promise] file is run by ``tvsmc compare FILE`` (JSON: its record); ``simulate`` refuses it
    naming that command; ``scenarios --write`` of the built-in says so too."""
    f = tmp_path / "p.toml"
    f.write_text(SMALL.replace('name = "compare_promise"', 'name = "p"'))
    assert main(["simulate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "[promise] table" in err and f"tvsmc compare {f}" in err
    rc = main(["compare", str(f), "--out", str(tmp_path), "--no-figures", "--json"])
    rec = json.loads(capsys.readouterr().out)
    assert rc == (0 if all(c["passed"] for c in rec["claims"]) else 1)
    assert rec["name"] == "p" and (tmp_path / "p").is_dir()
    assert main(["scenarios", "--write", "compare_promise", str(tmp_path / "w.toml")]) == 0
    assert f"tvsmc compare {tmp_path / 'w.toml'}" in capsys.readouterr().out
