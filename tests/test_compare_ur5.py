"""The built-in UR5 comparison (``tvsmc reproduce compare_ur5``): tuning hits the target, 6 joints, claims = table."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from tvsmc import metrics as mt
from tvsmc import scenarios, simulate
from tvsmc.cli import main
from tvsmc.compare import COMPARE_METRICS
from tvsmc.experiment_config import parse_scenario

# one worker runs the module: its fixture tunes the comparison once, not once per worker
pytestmark = pytest.mark.xdist_group("compare_ur5")

MISSING = scenarios.missing("compare_ur5")
needs_urdf = pytest.mark.skipif(MISSING is not None, reason=f"compare_ur5 {MISSING}")


def test_missing_extra_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setattr(scenarios, "missing", lambda name: 'needs pinocchio: pip install "tvsmc[urdf]"')
    assert main(["reproduce", "compare_ur5", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tvsmc: error: reproduce: scenario 'compare_ur5' needs pinocchio") and "\n" not in err


def test_is_a_comparison_not_a_scenario_of_reproduce_all():
    assert "compare_ur5" in scenarios.COMPARISONS
    assert "compare_ur5" not in scenarios.names() and "compare" not in scenarios.names()


_FIGURES: dict = {}


@pytest.fixture(scope="module")
def builtin(tmp_path_factory):
    from figure_checks import FigureSpy

    out = tmp_path_factory.mktemp("cmp_ur5")
    with pytest.MonkeyPatch.context() as mp:          # the saved Figure, for the figure test
        _FIGURES[out] = FigureSpy(mp)
        code = main(["reproduce", "compare_ur5", "--out", str(out), "--json"])
    data = json.loads((out / "compare_ur5" / "metrics.json").read_text())
    return code, out, data


@needs_urdf
def test_tuning_hits_the_target(builtin):
    code, out, data = builtin
    target = data["target_settling_time"]
    assert 0.3 < target < 0.8                                # TVSMC, tf = 0.8 s
    laws = data["laws"]
    assert laws[0]["label"] == "TVSMC" and laws[0]["tuned"] is None
    assert {"REA-GSMC", "SMC", "NTSMC", "STA", "CT", "PD+g"} <= {law["label"] for law in laws}
    tuned = [law for law in laws if law["tuned"] is not None]
    assert len(tuned) == len(laws) - 1
    for law in tuned:                                        # every law of this file can be tuned
        assert law["tuned"] and abs(law["settling_time"] / target - 1) <= 0.01, law["label"]
        assert max(j["settling_time"] for j in law["joints"]) == pytest.approx(law["settling_time"], rel=1e-12)
    # independently: rebuild one tuned law from the TOML with the reported gain and re-run
    doc = tomllib.loads(scenarios.text("compare_ur5"))
    doc.pop("compare")
    law = next(x for x in laws if x["label"] == "NTSMC")
    case = next(c for c in doc["cases"] if c["label"] == "NTSMC")
    one = {**doc, "cases": [{**case, "controller": {**case["controller"], "eta": law["gain"]}}]}
    res = simulate(parse_scenario(one).cases[0].experiment)
    ts = float(np.max(mt.settling_time(res.t, res.e, fraction=0.05)))
    assert abs(ts / target - 1) <= 0.01, (ts, target)


@needs_urdf
def test_outputs_and_claims_are_the_table(builtin):
    code, out, data = builtin
    d = out / "compare_ur5"
    for f in ("metrics.csv", "metrics.json", "report.md"):
        assert (d / f).stat().st_size > 0
    from figure_checks import check_comparison_figure

    check_comparison_figure(d, "compare_ur5", _FIGURES[out], data, n_joints=6)
    for law in data["laws"]:
        assert len(law["joints"]) == 6 and set(law["joints"][0]) == set(COMPARE_METRICS)
    assert len((d / "metrics.csv").read_text().strip().splitlines()) == 1 + 6 * len(data["laws"])
    claims = {c["claim"]: c for c in data["claims"]}
    assert code == (0 if all(c["passed"] for c in data["claims"]) else 1)
    assert claims["every tuned law settles at the target within 1 % (where some gain can)"]["passed"]
    by = {law["label"]: law for law in data["laws"]}
    pa = [j["peak_torque"] for j in by["TVSMC"]["joints"]]
    for lab in by:
        if lab == "TVSMC":
            continue
        pb = [j["peak_torque"] for j in by[lab]["joints"]]
        c = claims[f"TVSMC needs less peak torque than {lab} at equal settling time"]
        assert c["passed"] == all(a < b for a, b in zip(pa, pb)), lab
    # TVSMC starts on its surface; the laws with a reaching phase are those with |s(0)| > 1e-6
    nrp = claims["TVSMC has no reaching phase (|s(0)| <= 1e-06)"]
    assert nrp["passed"] and all(j["s0"] < 1e-6 for j in by["TVSMC"]["joints"])
    reach = [lab for lab, law in by.items() if any(j["s0"] is not None and j["s0"] > 1e-6 for j in law["joints"])]
    assert nrp["evidence"].startswith(f"reaching phase: {', '.join(reach)};") and "SMC" in reach
    at = [lab for lab, law in by.items() if any(j["time_at_limit"] > 0 for j in law["joints"])]
    lim = claims["TVSMC stays within the torque limits"]
    assert lim["passed"] == ("TVSMC" not in at)
    assert lim["evidence"].startswith("laws that reach the limits: " + (", ".join(at) or "none").split(",")[0])
