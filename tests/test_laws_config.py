"""Every control law from a config file: [controller] type = ..., simulate and reproduce, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tvsmc import (ComputedTorque, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                   SlidingModeController, SuperTwistingSMC, TerminalSMC)
from tvsmc.cli import main
from tvsmc._registry import component_keys, components
from tvsmc.config_schema import schema_markdown
from tvsmc.experiment_config import parse_scenario
from tvsmc.reproduce import run_scenario

CLASSES = {"gsmc": SlidingModeController, "smc": ConventionalSMC, "terminal": TerminalSMC,
           "nonsingular_terminal": NonsingularTerminalSMC, "fast_terminal": FastTerminalSMC,
           "super_twisting": SuperTwistingSMC, "computed_torque": ComputedTorque, "pd_gravity": PDGravity}


def _doc(ctl: dict, T: float = 0.01) -> dict:
    return {"name": "x", "simulation": {"T": T}, "metrics": {"T": T}, "controller": ctl, "cases": [{"label": "a"}]}


def test_registry_covers_every_law():
    builtin = {k: c for k, c in components("controller").items() if c.__module__.startswith("tvsmc.")}
    assert set(CLASSES) <= set(builtin)
    for ctype, cls in CLASSES.items():
        assert builtin[ctype] is cls
    md = schema_markdown()
    for ctype, cls in CLASSES.items():
        assert f'### [controller] with type = "{ctype}"' in md
        for name in component_keys(cls):
            assert f"`controller.{name}`" in md


REQUIRED = {}


@pytest.mark.parametrize("ctype", list(CLASSES))
def test_each_type_builds_its_law_with_the_config_values(ctype):
    keys = component_keys(CLASSES[ctype])
    scn = parse_scenario(_doc({"type": ctype, **REQUIRED.get(ctype, {})}))
    ctl = scn.cases[0].experiment.controller
    assert type(ctl) is CLASSES[ctype]
    assert np.isclose(ctl.model.payload, 0.2)
    for name, key in keys.items():   # the schema's defaults reach the law
        if ctype == "gsmc" and name in ("forcing", "tn", "tn_ratio", "switching"):
            continue
        if key.kind in ("joint", "float", "int") and not key.required and key.default is not None:
            np.testing.assert_allclose(np.broadcast_to(getattr(ctl, name), (2,)),
                                       np.broadcast_to(np.asarray(key.default, dtype=float), (2,)), err_msg=name)
    gain = {"gsmc": ("c", 7.0), "smc": ("lam", 7.0), "terminal": ("beta", 7.0), "nonsingular_terminal": ("eta", 7.0),
            "fast_terminal": ("k1", 7.0), "super_twisting": ("k2", 7.0), "computed_torque": ("Kp", 7.0),
            "pd_gravity": ("Kd", 7.0)}[ctype]
    ctl = parse_scenario(_doc({"type": ctype, **REQUIRED.get(ctype, {}), gain[0]: [gain[1], 2 * gain[1]]}))
    ctl = ctl.cases[0].experiment.controller
    assert getattr(ctl, gain[0]).tolist() == [7.0, 14.0]


def test_every_law_runs_in_reproduce():
    doc = {"name": "laws", "simulation": {"T": 0.02}, "metrics": {"T": 0.02},
           "cases": [{"label": t, "controller": {"type": t, **REQUIRED.get(t, {})}} for t in CLASSES]}
    out = run_scenario(parse_scenario(doc), workers=1)
    for c in out.cases:
        assert c.status == "ok", c.label
        assert all(j["iae"] is not None and j["peak_torque"] > 0 for j in c.joints)
    by = {c.label: c for c in out.cases}
    assert by["gsmc"].joints[0]["sigma0"] is not None and by["smc"].joints[0]["sigma0"] is None


def test_simulate_cli_with_another_law_and_its_figure(tmp_path, capsys, monkeypatch):
    """The figure is decoded (a real image, both laws' curves drawn) and its panels hold the runs
    the table reports: per joint, the error line's trapezoidal int_0^T |e| dt is the reported IAE and
    the torque line's max |u| the reported peak torque."""
    from figure_checks import FigureSpy, check_png, data_lines

    spy = FigureSpy(monkeypatch)
    cfg = tmp_path / "mine.toml"
    cfg.write_text('name = "mine"\n[simulation]\nT = 0.05\n[metrics]\nT = 0.05\n'
                   '[[cases]]\nlabel = "NTSMC"\ncontroller = { type = "nonsingular_terminal", p = 7, q = 5 }\n'
                   '[[cases]]\nlabel = "CT"\ncontroller = { type = "computed_torque", Kp = 400.0, Kd = 40.0 }\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [c["label"] for c in data["scenarios"][0]["cases"]] == ["NTSMC", "CT"]
    png = tmp_path / "mine" / "mine.png"
    fig = spy.figure(png)
    check_png(png, fig, colours=("C0", "C1"))
    axes = np.array(fig.axes[:8]).reshape(4, 2)
    cases = data["scenarios"][0]["cases"]
    for j in range(2):
        e_lines, u_lines = data_lines(axes[0, j]), data_lines(axes[1, j])
        assert [ln.get_label() for ln in e_lines] == [ln.get_label() for ln in u_lines] == ["NTSMC", "CT"]
        for case, le, lu in zip(cases, e_lines, u_lines):
            t, e = np.asarray(le.get_xdata()), np.asarray(le.get_ydata())
            assert t[0] == 0.0 and t[-1] >= 0.05
            m = t < 0.05                      # int_0^T |e| dt, T = metrics.T, e interpolated at T
            iae = np.trapezoid(np.abs(np.append(e[m], np.interp(0.05, t, e))), np.append(t[m], 0.05))
            assert iae == pytest.approx(case["joints"][j]["iae"], rel=1e-9), case["label"]
            assert np.abs(lu.get_ydata()).max() == pytest.approx(case["joints"][j]["peak_torque"], rel=1e-9)


@pytest.mark.parametrize("ctl, field", [
    ({"type": "nope"}, "controller.type"),
    ({"type": "nonsingular_terminal", "p": 4}, "controller.p"),
    ({"type": "nonsingular_terminal", "p": 7, "q": 3}, "controller.p"),
    ({"type": "terminal", "p": 3, "q": 5}, "controller.p"),
    ({"type": "smc", "lam": 0.0}, "controller.lam"),
    ({"type": "super_twisting", "k1": -1.0}, "controller.k1"),
    ({"type": "computed_torque", "Kp": [1.0, 0.0]}, "controller.Kp"),
    ({"type": "smc", "forcing": "none"}, "controller.forcing"),
    ({"type": "smc", "P": {"zz": 1.0}}, "controller.P"),
    ({"type": "fast_terminal", "lam2": 2.5}, "controller.lam2"),
])
def test_bad_controller_config_exits_2(tmp_path, capsys, ctl, field):
    def val(v):
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        return json.dumps(v)
    cfg = tmp_path / "bad.toml"
    cfg.write_text('name = "bad"\n[controller]\n' + "".join(f"{k} = {val(v)}\n" for k, v in ctl.items())
                   + '[[cases]]\nlabel = "a"\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"tvsmc: error: {cfg}: {field}") and "\n" not in err, err
