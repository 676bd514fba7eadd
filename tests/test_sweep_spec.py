"""The [sweep] table, the samplers and the plan: distributions against closed forms, the LHS
stratification property, named errors, and content keys against an independent parse."""

import hashlib
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("pyarrow")

from tvsmc.experiment_config import parse_scenario  # noqa: E402
from tvsmc.sweep import make_plan, parse_sweep  # noqa: E402
from tvsmc.sweep.samplers import Distribution, unit_points  # noqa: E402
from tvsmc.sweep.spec import apply_overrides  # noqa: E402
from tvsmc.sweep.toml_out import dumps  # noqa: E402


def base(**sweep):
    return {"name": "t", "simulation": {"T": 0.05}, "metrics": {"T": 0.05},
            "cases": [{"label": "A"}, {"label": "B", "plant": {"payload": 0.3}, "controller": {"forcing": "exponential"}}],
            "sweep": {"params": [{"key": "plant.payload", "values": [0.0, 0.5]}], **sweep}}


# ------------------------------------------------------------------ distributions
def test_quantiles_match_closed_forms():
    # reference values: standard normal quantile z_0.975 = 1.959963984540054 (Abramowitz & Stegun
    # table 26.5); log-uniform median = geometric mean sqrt(lo hi); uniform is affine
    assert Distribution("normal", mean=1.0, std=2.0).ppf([0.975])[0] == pytest.approx(1 + 2 * 1.959963984540054, rel=1e-12)
    assert Distribution("loguniform", lo=1e-3, hi=10.0).ppf([0.5])[0] == pytest.approx(math.sqrt(1e-2), rel=1e-12)
    assert Distribution("uniform", lo=-1.0, hi=3.0).ppf([0.0, 0.25, 0.5]) == [-1.0, 0.0, 1.0]
    # a truncation symmetric about the mean keeps the median at the mean; the ends map to lo, hi
    tn = Distribution("truncnormal", mean=0.2, std=0.1, lo=0.0, hi=0.4)
    assert tn.ppf([0.5])[0] == pytest.approx(0.2, abs=1e-12)
    assert tn.ppf([0.0, 1.0]) == pytest.approx([0.0, 0.4], abs=1e-12)
    assert Distribution("choice", values=("a", "b", "c")).ppf([0.0, 0.34, 0.99]) == ["a", "b", "c"]


@settings(max_examples=50, deadline=None, derandomize=True)
@given(lo=st.floats(-1e3, 1e3), width=st.floats(1e-3, 1e3), u=st.lists(st.floats(0, 1, exclude_max=True), min_size=1, max_size=20))
def test_uniform_and_truncnormal_stay_in_support(lo, width, u):
    hi = lo + width
    for d in (Distribution("uniform", lo=lo, hi=hi), Distribution("truncnormal", mean=lo, std=width, lo=lo, hi=hi)):
        x = np.array(d.ppf(u))
        assert np.all((x >= lo) & (x <= hi))
        order = np.argsort(u, kind="stable")
        assert np.all(np.diff(x[order]) >= -1e-9 * max(1.0, abs(hi)))  # a quantile function is monotone


@pytest.mark.parametrize("n", [1, 7, 64])
def test_lhs_has_one_point_per_stratum(n):
    U = unit_points("lhs", n, 3, seed=5)
    for col in U.T:  # McKay, Beckman & Conover (1979): each of the n strata holds exactly one point
        assert sorted(np.floor(col * n).astype(int)) == list(range(n))


@pytest.mark.parametrize("sampler", ["random", "lhs", "sobol"])
def test_seeded_points_repeat_and_differ_by_seed(sampler):
    a, b, c = (unit_points(sampler, 16, 2, s) for s in (1, 1, 2))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.shape == (16, 2) and np.all((a >= 0) & (a < 1))


# ------------------------------------------------------------------ [sweep] errors
@pytest.mark.parametrize("params, field", [
    ([{"key": "plant.payload", "values": []}], "sweep.params[0].values"),
    ([{"key": "plant.payload", "lo": 0.5, "hi": 0.5, "num": 3}], "sweep.params[0].lo"),
    ([{"key": "plant.payload", "lo": 0.5, "hi": 0.1, "num": 3}], "sweep.params[0].lo"),
    ([{"key": "plant.payload", "dist": "uniform", "lo": 1.0, "hi": 0.0}], "sweep.params[0].lo"),
    ([{"key": "plant.payload", "dist": "normal", "mean": 0.2, "std": 0.0}], "sweep.params[0].std"),
    ([{"key": "plant.payload", "dist": "loguniform", "lo": 0.0, "hi": 1.0}], "sweep.params[0].lo"),
    ([{"key": "plant.payload", "dist": "gamma", "lo": 0.0, "hi": 1.0}], "sweep.params[0].dist"),
    ([{"key": "plant.payload", "values": [0.1], "colour": 1}], "sweep.params[0].colour"),
    ([{"key": "payload", "values": [0.1]}], "sweep.params[0].key"),
    ([{"key": "plant.payload", "values": [0.1]}, {"key": "plant.payload", "values": [0.2]}], "sweep.params[1].key"),
])
def test_bad_sweep_tables_name_the_field(params, field):
    samples = {"samples": 4} if any("dist" in p for p in params) else {}
    with pytest.raises(ValueError) as exc:
        parse_sweep({"params": params, **samples})
    assert str(exc.value).startswith(field)


def test_samples_required_with_a_dist_and_refused_without():
    with pytest.raises(ValueError, match=r"^sweep\.samples is required"):
        parse_sweep({"params": [{"key": "plant.payload", "dist": "uniform", "lo": 0, "hi": 1}]})
    with pytest.raises(ValueError, match=r"^sweep\.samples = 3 is not used"):
        parse_sweep({"params": [{"key": "plant.payload", "values": [0.1]}], "samples": 3})


def test_points_are_grid_times_common_draws():
    spec = parse_sweep({"samples": 3, "seed": 9, "params": [
        {"key": "controller.tf", "values": [0.6, 0.8]},
        {"key": "plant.payload", "dist": "uniform", "lo": 0.0, "hi": 0.5}]})
    pts = spec.points()
    assert len(pts) == 6 and [p["controller.tf"] for p in pts] == [0.6] * 3 + [0.8] * 3
    assert [p["plant.payload"] for p in pts[:3]] == [p["plant.payload"] for p in pts[3:]]  # common random numbers


# ------------------------------------------------------------------ plan
def _independent_key(doc, label, overrides):
    """The content key by another route: parse the document with the values set, hash its settings."""
    d = json.loads(json.dumps({k: v for k, v in doc.items() if k != "sweep"}))
    for key, v in overrides.items():
        sec, name = key.split(".")
        d.setdefault(sec, {})[name] = v
        for c in d["cases"]:
            if name in c.get(sec, {}):
                c[sec][name] = v
    settings_ = parse_scenario(d).case(label).settings
    text = json.dumps(settings_, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def test_plan_keys_equal_a_parse_of_each_run_and_swept_value_wins():
    doc = base()
    plan = make_plan(doc)
    assert [(r.case, r.overrides["plant.payload"]) for r in plan.runs] == [("A", 0.0), ("B", 0.0), ("A", 0.5), ("B", 0.5)]
    for r in plan.runs:
        assert r.key == _independent_key(doc, r.case, r.overrides)
    # case B sets payload = 0.3 itself; the swept value must win over it
    assert plan.runs[1].key != _independent_key(doc, "B", {})
    assert len({r.key for r in plan.runs}) == 4


def test_int_and_float_grid_values_give_the_same_key():
    k0 = make_plan(base(params=[{"key": "plant.payload", "values": [0]}])).runs[0].key
    k1 = make_plan(base(params=[{"key": "plant.payload", "values": [0.0]}])).runs[0].key
    assert k0 == k1


def test_duplicate_runs_are_planned_once():
    doc = base(params=[{"key": "plant.payload", "values": [0.1, 0.1]}], cases=["A"])
    plan = make_plan(doc)
    assert len(plan.runs) == 1 and plan.duplicates == 1


def test_indexed_key_replaces_one_joint():
    doc = base(params=[{"key": "controller.K[1]", "values": [0.05]}], cases=["A"])
    r = make_plan(doc).runs[0]
    assert r.applied == {"controller.K": [0.1, 0.05]}
    assert r.key == _independent_key(doc, "A", {"controller.K": [0.1, 0.05]})


@pytest.mark.parametrize("params, start", [
    ([{"key": "plant.colour", "values": [1.0]}], "sweep: plant.colour = 1.0: t.toml (sweep): plant.colour is not a known key"),
    ([{"key": "plant.payload", "values": [-1.0]}], "sweep: plant.payload = -1.0: t.toml (sweep): plant.payload = -1.0 is invalid"),
    ([{"key": "controller.forcing", "values": ["fast"]}], 'sweep: controller.forcing = "fast"'),
    ([{"key": "plant.payload", "dist": "uniform", "lo": -0.5, "hi": 0.5}], "sweep: plant.payload = -0.5"),
])
def test_schema_rejects_bad_keys_and_values_before_running(params, start):
    doc = base(params=params, **({"samples": 2} if "dist" in params[0] else {}))
    with pytest.raises(ValueError) as exc:
        make_plan(doc, "t.toml")
    assert str(exc.value).startswith(start)


def test_unknown_case_and_missing_sweep_are_named():
    with pytest.raises(ValueError, match=r"^t\.toml: sweep\.cases"):
        make_plan(base(cases=["Z"]), "t.toml")
    with pytest.raises(ValueError, match=r"^t\.toml: no \[sweep\] table"):
        make_plan({"name": "t", "cases": [{"label": "A"}]}, "t.toml")


def test_apply_overrides_leaves_the_input_alone():
    doc = base()
    before = json.dumps(doc, sort_keys=True)
    out = apply_overrides(doc, {"plant.payload": 0.4})
    assert json.dumps(doc, sort_keys=True) == before
    assert out["plant"]["payload"] == 0.4 and out["cases"][1]["plant"]["payload"] == 0.4


_toml_vals = st.recursive(st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=False, allow_infinity=False),
                                    st.text(max_size=8)), lambda c: st.lists(c, max_size=3), max_leaves=6)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(doc=st.dictionaries(st.text("abc_.", min_size=1, max_size=5), _toml_vals, max_size=4),
       sec=st.dictionaries(st.text("xyz", min_size=1, max_size=3), _toml_vals, max_size=3))
def test_toml_writer_round_trips(doc, sec):
    import tomllib

    full = {**doc, "section": sec, "cases": [{"label": "a", "plant": {"payload": 0.1}}]}
    assert tomllib.loads(dumps(full)) == full


def test_builtin_studies_are_valid_and_kept_out_of_reproduce(tmp_path, capsys):
    import tomllib

    from tvsmc import scenarios
    from tvsmc.cli import main
    from tvsmc.sweep.tune import parse_tune

    assert scenarios.studies() == ["tf_payload_sweep", "tf_payload_tune"]
    assert not set(scenarios.studies()) & set(scenarios.names())  # reproduce all runs names() only
    plan = make_plan(tomllib.loads(scenarios.text("tf_payload_sweep")), "tf_payload_sweep.toml")
    assert len(plan.runs) == 7 * 15 * 6 and plan.spec.question.minimise == "controller.tf"
    spec = parse_tune(tomllib.loads(scenarios.text("tf_payload_tune"))["tune"])
    assert [v[0] for v in spec.variants] == ["tn = tf/2", "best tn"]
    with pytest.raises(ValueError, match=r"^scenario 'tf_payload_sweep' is a sweep: run it with tvsmc sweep tf_payload_sweep"):
        scenarios.load("tf_payload_sweep")
    dest = tmp_path / "my.toml"
    assert main(["scenarios", "--write", "tf_payload_tune", str(dest)]) == 0
    assert dest.read_text() == scenarios.text("tf_payload_tune").replace('name = "tf_payload_tune"', 'name = "my"', 1)
    assert capsys.readouterr().out.strip().endswith(f"tvsmc tune {dest}")


@pytest.mark.parametrize("name", ["tvsmc.sweep", "tvsmc.scenarios"])
def test_docstring_examples(name):
    import doctest
    import importlib

    failed, attempted = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert failed == 0 and attempted > 0
