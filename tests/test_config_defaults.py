"""Scenario keys that used to be silently accepted or wrongly blamed (issue 18, items 13, 14, 21)."""

from __future__ import annotations

import dataclasses

import pytest

from tvsmc import CircleReference, SlidingModeController, TwoLinkArm
from tvsmc.experiment_config import parse_scenario


def _doc(**sections) -> dict:
    return {"name": "x", "simulation": {"T": 0.01}, "metrics": {"T": 0.01}, **sections, "cases": [{"label": "a"}]}


def test_tn_and_tn_ratio_together_are_an_error_naming_both():
    with pytest.raises(ValueError, match=r"controller\.tn and tn_ratio are both given"):
        parse_scenario(_doc(controller={"tn": 0.3, "tn_ratio": 0.5}))
    # one shared, one in a case: still both given
    doc = _doc(controller={"tn_ratio": 0.5})
    doc["cases"] = [{"label": "a", "controller": {"tn": 0.3}}]
    with pytest.raises(ValueError, match=r"cases\[0\]\.controller\.tn and tn_ratio are both given"):
        parse_scenario(doc)
    # each alone is fine, and means what it says
    assert parse_scenario(_doc(controller={"tn": 0.3})).cases[0].experiment.controller.tn.tolist() == [0.3, 0.3]
    assert parse_scenario(_doc(controller={"tn_ratio": 0.25})).cases[0].experiment.controller.tn.tolist() == [0.2, 0.2]


def test_a_terminal_time_outside_floating_point_range_names_tf():
    """tf = 1e300: alpha (14) overflows; the error names controller.tf, not a non-finite torque later."""
    with pytest.raises(ValueError, match=r"^<dict>: controller\.tf = 1e\+300 is invalid: alpha \(14\) is not finite"):
        parse_scenario(_doc(controller={"tf": 1e300}))
    with pytest.raises(ValueError, match=r"^SlidingModeController: tf = .* is invalid: alpha \(14\)"):
        SlidingModeController(TwoLinkArm(), "time_varying", tf=1e300)
    SlidingModeController(TwoLinkArm(), "exponential", tf=1e300)   # unused by REA-GSMC: no error


def test_circle_blend_has_one_default_in_python_and_toml():
    ref = parse_scenario(_doc(reference={"type": "circle"})).cases[0].experiment.reference
    python_default = next(f.default for f in dataclasses.fields(CircleReference) if f.name == "t_blend")
    assert ref.t_blend == python_default == CircleReference(0.117, 0.105).t_blend == 0.0
