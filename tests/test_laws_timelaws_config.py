"""The issue-16 laws from a scenario file: [controller] type = ..., their keys, bad input (exit 2)."""

from __future__ import annotations

import numpy as np
import pytest

from tvsmc import (AdaptiveSuperTwistingSMC, FixedTimeSMC, IntegralSMC, PredefinedTimeSMC, PrescribedTimeControl,
                   SlotineLiAdaptive)
from tvsmc._registry import component_keys, components
from tvsmc.cli import main
from tvsmc.experiment_config import parse_scenario

CLASSES = {"fixed_time": FixedTimeSMC, "predefined_time": PredefinedTimeSMC, "prescribed_time": PrescribedTimeControl,
           "adaptive_super_twisting": AdaptiveSuperTwistingSMC, "integral_smc": IntegralSMC,
           "slotine_li": SlotineLiAdaptive}


def _doc(ctl: dict, T: float = 1.0) -> dict:
    return {"name": "x", "simulation": {"T": T}, "metrics": {"T": T}, "controller": ctl, "cases": [{"label": "a"}]}


def test_registered_with_scalar_defaults():
    reg = components("controller")
    for name, cls in CLASSES.items():
        assert reg[name] is cls
        for key in component_keys(cls).values():   # a per-joint default fits any arm
            assert key.kind != "joint" or key.default is None or np.ndim(key.default) == 0


@pytest.mark.parametrize("ctype", list(CLASSES))
def test_each_type_builds_its_law(ctype):
    ctl = parse_scenario(_doc({"type": ctype})).cases[0].experiment.controller
    assert type(ctl) is CLASSES[ctype]
    for name, key in component_keys(CLASSES[ctype]).items():
        if key.kind in ("joint", "float") and key.default is not None:
            np.testing.assert_allclose(np.broadcast_to(getattr(ctl, name), (np.size(getattr(ctl, name)),)),
                                       float(key.default), err_msg=name)


@pytest.mark.parametrize("ctype,key,value", [
    ("fixed_time", "a1", 1.0), ("fixed_time", "b2", 0.5), ("fixed_time", "alpha1", 0.0),
    ("predefined_time", "p", 1.0), ("predefined_time", "Tc", 0.0),
    ("prescribed_time", "T", 0.0), ("prescribed_time", "k", 1.0), ("prescribed_time", "k2", 0.5),
    ("adaptive_super_twisting", "omega1", 0.0), ("adaptive_super_twisting", "gamma1", -1.0),
    ("slotine_li", "Gamma", 0.0), ("integral_smc", "Kp", 0.0)])
def test_bad_value_is_a_named_error_with_exit_2(tmp_path, capsys, ctype, key, value):
    f = tmp_path / "bad.toml"
    f.write_text(f'name = "x"\n[controller]\ntype = "{ctype}"\n{key} = {value}\n[[cases]]\nlabel = "a"\n')
    assert main(["simulate", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert f"controller.{key} = " in err and "is invalid" in err and "\n" not in err


@pytest.mark.parametrize("ctype,key", [("prescribed_time", "T"), ("predefined_time", "Tc")])
def test_promise_beyond_the_run_is_a_named_error(tmp_path, capsys, ctype, key):
    f = tmp_path / "late.toml"
    f.write_text(f'name = "x"\n[metrics]\nT = 0.5\n[simulation]\nT = 0.5\n[controller]\ntype = "{ctype}"\n'
                 f'{key} = 0.8\n[[cases]]\nlabel = "a"\n')
    assert main(["simulate", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert f"controller.{key} = 0.8 is invalid: must be <= simulation.T = 0.5" in err and "\n" not in err


def test_slotine_li_adapt_from_toml_and_on_a_urdf_arm_defaults_to_its_payload():
    ctl = parse_scenario(_doc({"type": "slotine_li", "adapt": ["m_p", "J1"], "Gamma": 2.0})).cases[0]
    assert ctl.experiment.controller.adapt == ("m_p", "J1")
    pytest.importorskip("pinocchio")
    doc = _doc({"type": "slotine_li", "model_payload": 1.0})
    doc["plant"] = {"type": "urdf", "robot": "ur5", "payload": 2.0}
    doc["simulation"]["q0"] = [0.0] * 6
    doc["reference"] = {"type": "step", "delta": 0.1}
    law = parse_scenario(doc).cases[0].experiment.controller
    assert law.adapt == ("payload.m",) and law.n == 6
