"""Scenario files: the schema's defaults, strict validation naming the key, docs in sync, CLI exit 2."""

import doctest
import importlib
import json
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from tvsmc import scenarios
from tvsmc.cli import main
from tvsmc.experiment_config import CLAIM_SCHEMA, SCHEMA, load_scenario, parse_scenario, schema_markdown
from tvsmc.trajectories import CircleReference, StepReference

DOCS = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def minimal(**extra):
    doc = {"name": "t", "cases": [{"label": "a"}]}
    doc.update(extra)
    return doc


@pytest.mark.parametrize("name", ["tvsmc.experiment_config", "tvsmc.scenarios"])
def test_docstring_examples(name):
    failed, attempted = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert failed == 0 and attempted > 0


def test_builtins_listed_in_paper_order_and_valid():
    # the paper's experiments in its order (spec section 7), then the other built-ins alphabetically
    assert scenarios.names() == ["fig1", "step", "payload", "tf", "tn", "circle", "ur5"]
    for name in scenarios.names():
        scn = scenarios.load(name)
        assert scn.name == name and scn.cases and scn.claims and scn.title


def test_generic_defaults_and_the_papers_design_in_the_builtin():
    """The law's defaults fit any arm (K = 0.1, D = 0, no bounds: issue 14, item 5); the built-in
    step scenario carries the paper's design, spec sections 6 and 7: c = 10, K = D = (0.10, 0.02),
    phi = 1, P m_p = 0.1, model 0.2 kg, tn = tf/2."""
    generic = parse_scenario(minimal()).cases[0].experiment.controller
    np.testing.assert_array_equal(generic.K, [0.1, 0.1])
    np.testing.assert_array_equal(generic.D, [0.0, 0.0])
    assert not np.any(generic.P)
    from tvsmc.scenarios import load as load_builtin

    case = load_builtin("step").case("TVSMC")
    ctl, ex = case.experiment.controller, case.experiment
    np.testing.assert_array_equal(ctl.c, [10.0, 10.0])
    np.testing.assert_array_equal(ctl.K, [0.10, 0.02])
    np.testing.assert_array_equal(ctl.D, [0.10, 0.02])
    np.testing.assert_array_equal(ctl.phi, [1.0, 1.0])
    np.testing.assert_array_equal(ctl.tn, ctl.tf / 2)
    assert ctl.model.payload == 0.2 and ex.plant.payload == 0.2
    assert ctl.P[ctl.model.parameter_names.index("m_p")] == 0.1
    np.testing.assert_allclose(ex.config.q0, [-math.pi / 2, 0.0])
    assert ex.config.Ts == pytest.approx(0.08192e-3)
    assert isinstance(ex.reference, StepReference)
    np.testing.assert_allclose(ex.reference.q_d, [-math.pi / 2 + 1.0, 1.0])


def test_case_overrides_only_its_keys():
    doc = minimal(controller={"tf": 0.6, "c": 8.0},
                  cases=[{"label": "a"}, {"label": "b", "controller": {"tf": 1.0}}])
    a, b = (c.experiment.controller for c in parse_scenario(doc).cases)
    assert a.tf[0] == 0.6 and b.tf[0] == 1.0 and b.tn[0] == 0.5 and a.c[0] == b.c[0] == 8.0


def test_circle_reference_built_from_plant():
    doc = minimal(reference={"type": "circle", "radius": 0.04}, plant={"l1": 0.12})
    ref = parse_scenario(doc).cases[0].experiment.reference
    assert isinstance(ref, CircleReference) and ref.l1 == 0.12 and ref.radius == 0.04 and ref.t_blend == 0.0
    assert ref.q_start == pytest.approx((-math.pi / 2, 0.0))


@pytest.mark.parametrize("doc,needles", [
    (minimal(colour="red"), ["colour is not a known key", "allowed at the top level"]),
    (minimal(controller={"tff": 0.8}), ["controller.tff is not a known key", "tf"]),
    (minimal(controller={"tf": -1.0}), ["controller.tf = -1.0", "> 0 [s]"]),
    (minimal(controller={"tf": "fast"}), ["controller.tf = 'fast'", "a number"]),
    (minimal(controller={"tf": 0.8, "tn": 0.9}), ["controller.tn = 0.9", "0 < tn < tf"]),
    (minimal(controller={"K": [0.1, 0.2, 0.3]}), ["controller.K = [0.1, 0.2, 0.3]", "list of 2 numbers"]),
    (minimal(controller={"forcing": "tv"}), ["controller.forcing = 'tv'", "'time_varying'"]),
    (minimal(controller={"P": {"mass": 0.1}}), ["controller.P.mass is not a parameter", "m_p"]),
    (minimal(controller={"P": {"m_p": -0.1}}), ["controller.P.m_p = -0.1", ">= 0"]),
    (minimal(simulation={"substeps": 1.5}), ["simulation.substeps = 1.5", "an integer"]),
    (minimal(simulation={"record_every": True}), ["simulation.record_every = true", "an integer"]),
    (minimal(simulation={"T": 0.5}), ["metrics.T = 1.0", "simulation.T = 0.5"]),
    (minimal(plant={"payload": -0.2}), ["plant.payload = -0.2", ">= 0 [kg]"]),
    (minimal(hardware={"velocity": "radar"}), ["hardware.velocity = 'radar'", "'tachometer'"]),
    (minimal(hardware={"dac_bits": 40}), ["hardware.dac_bits = 40", "<= 32"]),
    (minimal(hardware={"counts_per_rev": False}), ["hardware", "velocity"]),
    (minimal(reference={"type": "step", "radius": 0.1}), ["reference.radius is not a known key"]),
    (minimal(reference={"q_d": [0.0, 0.0], "delta": [1.0, 1.0]}), ["reference.q_d", "reference.delta", "both"]),
    (minimal(reference={"type": "circle", "center": [0.5, 0.0]}), ["reference:", "outside the workspace"]),
    (minimal(metrics={"settling_fraction": 1.5}), ["metrics.settling_fraction = 1.5", "< 1"]),
    (minimal(name="My Scenario"), ["name = 'My Scenario'", "lower-case"]),
    ({"name": "t"}, ["cases", "non-empty array"]),
    ({"name": "t", "cases": [{"label": "a"}, {"label": "a"}]}, ["cases[1].label = 'a'", "unique"]),
    ({"name": "t", "cases": [{}]}, ["cases[0].label is required"]),
    ({"name": "t", "cases": [{"label": "a", "controler": {}}]}, ["cases[0].controler is not a known key"]),
    ({"name": "t", "cases": [{"label": "a", "controller": {"tf": 0.0}}]}, ["cases[0].controller.tf = 0.0"]),
    ({"name": "t", "cases": [{"label": "a", "plant": {"payload": 0.1, "m9": 1.0}}]}, ["cases[0].plant.m9 is not"]),
    (minimal(claims=[{"type": "magic"}]), ["claims[0].type = 'magic'", "'monotone'"]),
    (minimal(claims=[{"type": "monotone", "cases": ["a", "b"], "metric": "iae", "order": "increasing"}]),
     ["claims[0].cases", "name cases of this scenario"]),
    (minimal(claims=[{"type": "monotone", "cases": ["a"], "metric": "iae", "order": "up"}]), ["claims[0].order = 'up'"]),
    (minimal(claims=[{"type": "robust", "cases": ["a"]}]), ["claims[0].reference is required"]),
    (minimal(claims=[{"type": "robust", "cases": ["a"], "reference": "a", "tolerance": 0}]),
     ["claims[0].tolerance = 0", "> 0"]),
    (minimal(claims=[{"type": "finite_time", "cases": ["a"]}]), ["claims[0].type = 'finite_time'", "kind = 'ideal'"]),
    (minimal(claims=[{"type": "contour_error", "cases": ["a"]}]), ["claims[0].cases", "circle"]),
    ({"name": "t", "kind": "ideal", "controller": {}, "cases": [{"label": "a"}]}, ["controller is not a known key"]),
    ({"name": "t", "kind": "ideal", "ideal": {"tn": 0.9}, "cases": [{"label": "a"}]}, ["ideal.tn = 0.9", "tf = 0.8"]),
    ({"name": "t", "kind": "batch", "cases": [{"label": "a"}]}, ["kind = 'batch'", "'ideal'"]),
])
def test_bad_config_names_key_value_and_allowed(doc, needles):
    with pytest.raises(ValueError) as info:
        parse_scenario(doc, "my.toml")
    msg = str(info.value)
    assert msg.startswith("my.toml: ")
    for needle in needles:
        assert needle in msg, (needle, msg)
    assert "\n" not in msg


def test_shared_key_error_not_blamed_on_case():
    doc = {"name": "t", "controller": {"tf": -1.0}, "cases": [{"label": "a", "controller": {"forcing": "exponential"}}]}
    with pytest.raises(ValueError, match=r"^<dict>: controller\.tf = -1\.0"):
        parse_scenario(doc)


@given(st.floats(allow_nan=True, allow_infinity=True, width=64))
def test_tf_accepted_iff_positive_finite(tf):
    doc = minimal(controller={"tf": tf, "forcing": "exponential"})
    if math.isfinite(tf) and tf > 0:
        assert parse_scenario(doc).cases[0].experiment.controller.tf[0] == tf
    else:
        with pytest.raises(ValueError, match=r"controller\.tf = "):
            parse_scenario(doc)


def test_invalid_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ValueError, match="bad.toml: invalid TOML"):
        load_scenario(bad)
    with pytest.raises(ValueError, match="cannot read the file"):
        load_scenario(tmp_path / "missing.toml")


def test_docs_list_every_key_with_default():
    text = DOCS.read_text(encoding="utf-8")
    assert schema_markdown() in text  # the reference tables are the schema's own (defaults, units)
    for sec, keys in SCHEMA.items():
        for name in keys:
            assert f"`{sec + '.' if sec else ''}{name}`" in text, (sec, name)
    for ctype, keys in CLAIM_SCHEMA.items():
        assert f"`{ctype}`" in text
        for name in keys:
            assert re.search(rf"\| `{ctype}` \| `{name}` \|", text), (ctype, name)


def _flat(value):
    """A TOML value as the schema normalises it (numbers to float)."""
    if isinstance(value, list):
        return [_flat(v) for v in value]
    if isinstance(value, dict):
        return {k: _flat(v) for k, v in value.items()}
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value


@pytest.mark.parametrize("name", scenarios.names())
def test_builtin_values_reach_every_case(name):
    """Every key a built-in sets (shared, then per case) is what each case's settings hold:
    the parser neither drops nor alters a value it accepts."""
    data = tomllib.loads(scenarios.text(name))
    scn = scenarios.load(name)
    for spec, raw_case in zip(scn.cases, data["cases"]):
        for sec, table in data.items():
            if sec in ("cases", "claims") or not isinstance(table, dict):
                continue
            for key, value in table.items():
                if key not in raw_case.get(sec, {}):
                    assert _flat(spec.settings[sec][key]) == _flat(value), (name, sec, key)
        for sec, table in raw_case.items():
            if isinstance(table, dict):
                for key, value in table.items():
                    assert _flat(spec.settings[sec][key]) == _flat(value), (name, spec.label, sec, key)


def test_scenarios_write_roundtrip_and_simulate(tmp_path, capsys):
    dest = tmp_path / "mine.toml"
    assert main(["scenarios", "--write", "step", str(dest)]) == 0
    # the copy is the built-in renamed after its file, so that it does not write over <out>/step (item 5)
    assert dest.read_text() == scenarios.text("step").replace('name = "step"', 'name = "mine"', 1)
    assert f"wrote {dest}\n" in capsys.readouterr().out
    assert main(["scenarios", "--write", "step", str(dest)]) == 2  # refuses to overwrite
    assert "exists" in capsys.readouterr().err
    dest.write_text(dest.read_text().replace("T = 1.0 ", "T = 0.2 ").replace("[simulation]", "[metrics]\nT = 0.2\n\n[simulation]"))
    # at 0.2 s neither law is within 5 % of the step (ideal REA-GSMC: |e(0.2)| = 3 exp(-2) = 0.41 rad),
    # so both settling-time claims fail and the exit status is 1; sigma(0) = 0 still holds
    assert main(["simulate", str(dest), "--out", str(tmp_path / "out"), "--no-figures", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    (scn,) = out["scenarios"]
    assert scn["name"] == "mine"
    assert [c["passed"] for c in scn["claims"]] == [True, False, False]
    assert all(j["settling_time"] is None for c in scn["cases"] for j in c["joints"])
    assert (tmp_path / "out" / "mine" / "metrics.csv").exists() and not (tmp_path / "out" / "step").exists()


def test_scenarios_list_and_show(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    listed = [line.split()[0] for line in out.strip().splitlines() if line.startswith("  ")]
    assert listed == scenarios.every_name()  # each built-in once, grouped by the command that runs it
    assert main(["scenarios", "--show", "circle"]) == 0
    assert capsys.readouterr().out == scenarios.text("circle")
    assert main(["scenarios", "--show", "nope"]) == 2


@pytest.mark.parametrize("body,needle", [
    ('name = "x"\n[controller]\ntf = -0.8\n[[cases]]\nlabel = "a"\n', "controller.tf = -0.8"),
    ('name = "x"\n[[cases]]\nlabel = "a"\nplant = { payload = "heavy" }\n', "cases[0].plant.payload = 'heavy'"),
    ('name = "x"\nspeed = 3\n[[cases]]\nlabel = "a"\n', "speed is not a known key"),
])
def test_cli_simulate_bad_config_exit_2_one_line(tmp_path, body, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(body)
    proc = subprocess.run([sys.executable, "-m", "tvsmc.cli", "simulate", str(cfg), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.startswith("tvsmc: error: ") and needle in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()
