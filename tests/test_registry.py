"""The component registry: every component describes its keys, registers once, and is usable from TOML.

* a TOML table holding only ``type = X`` builds X's own class defaults, for every registered
  component of every role (the schema is the class's, not a copy);
* a law defined in a file under ``tests/plugins/`` registers the same way and runs from Python
  and from TOML; after its file is edited the loop runs the edited code (a cache keyed to the
  package alone served the old machine code: issue 14, item 9);
* unknown types are a named error; docs/config.md is the registry's own output.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import tvsmc
from tvsmc import Experiment, Hardware, SimulationConfig, StepReference, TwoLinkArm, simulate
from tvsmc._params import params_eq
from tvsmc._registry import component_keys, components, lookup
from tvsmc.config_schema import schema_markdown
from tvsmc.experiment_config import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = Path(__file__).resolve().parent / "plugins"
T = 0.01


def _doc(horizon: float = T, **sections) -> dict:
    return {"name": "x", "simulation": {"T": horizon}, "metrics": {"T": horizon}, **sections, "cases": [{"label": "a"}]}


# the keys a law needs where its class has no default (they scale with the arm)
REQUIRED = {}


@pytest.mark.parametrize("ctype", sorted(components("controller")))
def test_a_controller_table_with_only_its_type_builds_the_class_defaults(ctype):
    cls = components("controller")[ctype]
    # a 1 s horizon: the laws with a promised time check it lies within the run (nothing is simulated)
    ctl = parse_scenario(_doc(1.0, controller={"type": ctype, **REQUIRED.get(ctype, {})})).cases[0].experiment.controller
    expected = cls(model=TwoLinkArm(payload=0.2), **REQUIRED.get(ctype, {}))
    assert type(ctl) is cls
    assert params_eq(ctl, expected), (ctl.to_dict(), expected.to_dict())
    # and each key reaches the class: a changed value of every numeric key changes the law
    for name, key in component_keys(cls).items():
        if key.kind in ("joint", "float") and key.default not in (None, 0.0) and not key.required:
            val = float(key.default) * 1.25 if key.hi is None or float(key.default) * 1.25 < key.hi else \
                (float(key.default) + key.lo) / 2
            try:
                other = parse_scenario(_doc(1.0, controller={"type": ctype, name: val, **REQUIRED.get(ctype, {})}))
            except ValueError:
                continue  # a combination the law rejects (e.g. lam2 >= lam1): its own rule
            assert not params_eq(other.cases[0].experiment.controller, expected), name


def test_default_pd_gains_are_sized_by_the_arm():
    arm = TwoLinkArm(payload=0.2)
    ctl = parse_scenario(_doc(controller={"type": "pd_gravity"})).cases[0].experiment.controller
    Mii = np.diag(arm.inertia(np.zeros(2)))
    np.testing.assert_allclose(ctl.Kp, 100.0 * Mii, rtol=1e-14)
    np.testing.assert_allclose(ctl.Kd, 20.0 * Mii, rtol=1e-14)


@pytest.mark.parametrize("role", ["sensor", "actuator", "delay", "disturbance"])
def test_a_hardware_table_with_only_its_type_builds_the_class_defaults(role):
    for name, cls in components(role).items():
        required = {k: 1.0 for k, key in component_keys(cls).items() if key.required}
        needs_model = any(f.name == "model" for f in dataclasses.fields(cls))
        if needs_model:
            continue  # a model-based component (e.g. an observer) is built with the case's model: its own tests
        hw = parse_scenario(_doc(hardware={role: {"type": name, **required}})).cases[0].experiment.hardware
        comp = getattr(hw, role)
        assert type(comp) is cls and params_eq(comp, cls(**required)), (role, name)


def test_flat_hardware_keys_and_component_tables_are_one_thing():
    flat = parse_scenario(_doc(hardware={"counts_per_rev": 4096, "velocity": "difference", "delay_periods": 2,
                                         "dac_bits": 10})).cases[0].experiment.hardware
    tables = parse_scenario(_doc(hardware={"sensor": {"type": "encoder", "counts_per_rev": 4096,
                                                      "velocity": "difference"},
                                           "delay": {"periods": 2},
                                           "actuator": {"dac_bits": 10, "torque_limit": [3.82, 0.955]}})).cases[0]
    assert params_eq(flat, tables.experiment.hardware)
    paper = Hardware.paper(counts_per_rev=4096, velocity="difference", delay_periods=2, dac_bits=10)
    assert params_eq(flat, paper)
    assert flat.torque_limit.tolist() == [3.82, 0.955]     # the paper's limits stay on the two-link arm
    # a component table starts from its class's defaults: a DAC table without limits has none
    bare = parse_scenario(_doc(hardware={"actuator": {"dac_bits": 10}})).cases[0].experiment.hardware
    assert bare.torque_limit is None and bare.disturbance.coulomb.tolist() == [0.03, 0.006]


@pytest.mark.parametrize("hardware, path", [
    ({"sensor": {"type": "radar"}}, "hardware.sensor.type = 'radar' is invalid"),
    ({"sensor": {"type": "encoder", "bogus": 1}}, "hardware.sensor.bogus is not a known key"),
    ({"velocity": "difference", "sensor": {"type": "encoder"}}, "hardware.sensor and hardware.velocity are both given"),
    ({"delay": {"periods": -1}}, "hardware.delay.periods = -1 is invalid"),
    ({"actuator": 3}, "hardware.actuator = 3 is invalid"),
])
def test_bad_hardware_tables_are_named(hardware, path):
    with pytest.raises(ValueError, match=path.replace(".", r"\.").replace("(", r"\(")):
        parse_scenario(_doc(hardware=hardware))


def test_unknown_types_are_named_for_every_role():
    for sec, doc in (("controller.type", {"controller": {"type": "nope"}}),
                     ("plant.type", {"plant": {"type": "nope"}}),
                     ("simulation.integrator", {"simulation": {"T": T, "integrator": "nope"}})):
        with pytest.raises(ValueError, match=rf"{sec.replace('.', chr(92) + '.')} = 'nope' is invalid: must be one of"):
            parse_scenario({**_doc(), **doc})


def test_integrator_from_toml_changes_the_run():
    rk4 = parse_scenario(_doc()).cases[0].experiment
    sie = parse_scenario(_doc(simulation={"T": T, "integrator": "semi_implicit_euler"})).cases[0].experiment
    assert type(sie.config.integrator).__name__ == "SemiImplicitEuler"
    a, b = simulate(rk4), simulate(sie)
    d = np.max(np.abs(a.q - b.q))
    # different methods, same physics: they differ, by far less than the motion itself
    assert 0 < d < 0.02 * np.max(np.abs(a.q - a.q[0]))


def test_semi_implicit_euler_is_first_order_and_rk4_fourth():
    """Error against a fine RK4 solution, fitted against h: slopes 1 and 4 (diffrax-style order test)."""
    from tvsmc.sim.integrators import RK4, SemiImplicitEuler, integrate

    arm = TwoLinkArm().compiled()
    no_friction = Hardware.ideal().compiled(2)[3]
    q0, qd0, u, T = np.array([-1.2, 0.4]), np.array([1.0, -2.0]), np.array([0.3, -0.1]), 0.2
    ref = integrate(RK4().compiled(), arm, no_friction, q0, qd0, u, T / 4096, 4096)[0]
    for integ, order, steps in ((SemiImplicitEuler(), 1, (64, 128, 256, 512)), (RK4(), 4, (8, 16, 32, 64))):
        errs = [np.max(np.abs(integrate(integ.compiled(), arm, no_friction, q0, qd0, u, T / k, k)[0] - ref))
                for k in steps]
        slope = -np.polyfit(np.log(steps), np.log(errs), 1)[0]
        assert abs(slope - order) < 0.5, (type(integ).__name__, slope, errs)


def test_docs_config_is_the_registry_output():
    text = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    assert schema_markdown() in text, "docs/config.md is out of date: run python tools/gen_config_docs.py"
    for role in ("controller", "sensor", "actuator", "delay", "disturbance", "plant"):
        for name, cls in components(role).items():
            if cls.__module__.startswith("tvsmc."):
                assert f'type = "{name}"' in text, (role, name)


def test_laws_default_to_values_that_fit_any_arm():
    """No law defaults to the two-link arm's D, P or K: a 6-joint model works with defaults, or
    the error names the field that has no default (issue 14, item 5)."""
    from tvsmc.plants.urdf import robot_urdf, from_urdf

    pytest.importorskip("pinocchio")
    ur5 = from_urdf(robot_urdf("ur5"), payload=1.0)
    for name, cls in components("controller").items():
        required = {k for k, key in component_keys(cls).items() if key.required}
        if required:
            with pytest.raises(TypeError, match="|".join(sorted(required))):
                cls(model=ur5)
            continue
        ctl = cls(model=ur5)
        assert ctl.n == 6, name


# --------------------------------------------------------------------------- plug-ins
def test_a_plugin_law_registers_and_runs_from_python_and_toml(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))
    import scaled_pd

    assert lookup("controller", "scaled_pd") is scaled_pd.ScaledPD
    assert lookup("controller", "scaled_pd:ScaledPD") is scaled_pd.ScaledPD
    for ctype in ("scaled_pd", "scaled_pd:ScaledPD"):
        ex = parse_scenario(_doc(controller={"type": ctype, "Kp": 3.0})).cases[0].experiment
        assert type(ex.controller) is scaled_pd.ScaledPD
        res = simulate(ex)
        q0, qd = ex.config.q0, np.zeros(2)
        expected = TwoLinkArm(payload=0.2).gravload(q0) + 3.0 * (ex.reference.sample(np.zeros(1))[0][0] - q0)
        np.testing.assert_allclose(res.u_cmd[0], expected, rtol=1e-12, atol=1e-12)
        state = ex.controller.init(0.0, q0, qd, (q0 + 1.0, qd, qd))
        u, _, _ = ex.controller.step(0.0, q0, qd, (q0 + 1.0, qd, qd), state)
        np.testing.assert_allclose(u, TwoLinkArm(payload=0.2).gravload(q0) + 3.0, rtol=1e-12)


def test_a_scenario_never_imports_the_module_it_names():
    with pytest.raises(ValueError, match=r"controller\.type = 'os_path_plugin:Law' is invalid: module "
                                         r"'os_path_plugin' is not imported"):
        parse_scenario(_doc(controller={"type": "os_path_plugin:Law"}))
    assert "os_path_plugin" not in sys.modules


_RUN = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[1])
    import numpy as np
    import scaled_pd
    from tvsmc import Experiment, Hardware, SimulationConfig, StepReference, TwoLinkArm, simulate
    arm = TwoLinkArm(payload=0.2)
    ctl = scaled_pd.ScaledPD(arm, Kp=2.0, Kd=0.3)
    q0 = np.array([-np.pi / 2, 0.0])
    ex = Experiment(arm, ctl, StepReference(q0 + 0.5), Hardware.ideal(), SimulationConfig(T=0.002, q0=q0))
    print(repr(float((simulate(ex).u_cmd[0] - arm.gravload(q0))[0])))
""")


def test_an_edited_plugin_never_runs_stale_machine_code(tmp_path):
    """Edit the plug-in's file between two processes sharing one cache: the second runs the edit."""
    mod = tmp_path / "mods"
    mod.mkdir()
    shutil.copy(PLUGINS / "scaled_pd.py", mod / "scaled_pd.py")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": os.pathsep.join(sys.path)}

    def run() -> float:
        out = subprocess.run([sys.executable, "-c", _RUN, str(mod)], env=env, capture_output=True, text=True,
                             timeout=600)
        assert out.returncode == 0, out.stderr
        return float(out.stdout.strip().splitlines()[-1])

    first = run()
    assert first == pytest.approx(2.0 * 0.5, rel=1e-12)          # GAIN = 1: Kp e
    src = (mod / "scaled_pd.py").read_text()
    (mod / "scaled_pd.py").write_text(src.replace("GAIN = 1.0", "GAIN = 100.0"))
    assert run() == pytest.approx(100.0 * 2.0 * 0.5, rel=1e-12)  # the edit, not the cached x1


# --------------------------------------------------------------------------- one loader
_REL = """name = "rel"
[simulation]
T = 0.01
[metrics]
T = 0.01
[plant]
type = "urdf"
urdf = "arms/arm.urdf"
payload = 0.2
[controller]
P = { "payload.m" = 0.1 }
[[cases]]
label = "a"
[sweep]
[[sweep.params]]
key = "controller.tf"
values = [0.6, 0.8]
"""


def test_relative_urdf_resolves_against_the_file_for_every_command(tmp_path, monkeypatch):
    """plant.urdf relative to the scenario's folder works in simulate, compare, sweep and tune run
    from another folder (issue 14, item 6: only simulate resolved it before)."""
    pytest.importorskip("pinocchio")
    from tvsmc.cli.common import load_document
    from tvsmc.compare import load_comparison
    from tvsmc.experiment_config import load_scenario
    from tvsmc.plants.urdf import TWO_LINK_URDF
    from tvsmc.sweep.plan import make_plan
    from tvsmc.sweep.runner import run_one

    (tmp_path / "cfg" / "arms").mkdir(parents=True)
    shutil.copy(TWO_LINK_URDF, tmp_path / "cfg" / "arms" / "arm.urdf")
    cfg = tmp_path / "cfg" / "rel.toml"
    cfg.write_text(_REL)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    rel = Path("..") / "cfg" / "rel.toml"
    (tmp_path / "cfg" / "sim.toml").write_text(_REL.split("[sweep]")[0])
    assert load_scenario(Path("..") / "cfg" / "sim.toml").cases[0].experiment.plant.n == 2   # simulate
    cmp_text = _REL.split("[sweep]")[0] + '[compare]\ntarget = "a"\n'
    (tmp_path / "cfg" / "cmp.toml").write_text(cmp_text)
    scn, _ = load_comparison(Path("..") / "cfg" / "cmp.toml")                         # compare
    assert scn.cases[0].experiment.plant.n == 2
    for command in ("sweep", "tune"):                                                # sweep and tune read it so
        doc, source = load_document(command, str(rel))
        assert Path(doc["plant"]["urdf"]).is_absolute()
    doc, source = load_document("sweep", str(rel))
    plan = make_plan(doc, source)
    run = plan.runs[0]
    status, mets, _ = run_one(plan.doc, source, run.case, run.applied, plan.n_joints)
    assert status == "ok" and np.all(np.isfinite(mets["iae"]))


def test_cli_plugin_option_imports_the_users_module(tmp_path, monkeypatch, capsys):
    from tvsmc.cli import main

    monkeypatch.syspath_prepend(str(PLUGINS))
    cfg = tmp_path / "p.toml"
    cfg.write_text('name = "p"\n[simulation]\nT = 0.01\n[metrics]\nT = 0.01\n[controller]\ntype = "scaled_pd"\n'
                   'Kp = 3.0\n[[cases]]\nlabel = "mine"\n')
    assert main(["--plugin", "scaled_pd", "simulate", str(cfg), "--json"]) == 0
    assert '"label": "mine"' in capsys.readouterr().out
    assert main(["--plugin", "no_such_plugin_module", "simulate", str(cfg)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tvsmc: error: --plugin no_such_plugin_module: cannot import it") and "\n" not in err


def test_a_sweep_varies_a_key_of_a_component_table():
    """`hardware.sensor.L` (a velocity estimator's gain) is a sweep key like any other (issue 15,
    item 5): the plan sets it in the [hardware.sensor] table, each run builds that estimator."""
    from tvsmc.sweep.plan import make_plan
    from tvsmc.sweep.runner import run_one

    doc = {"name": "sw", "simulation": {"T": 0.01}, "metrics": {"T": 0.01},
           "hardware": {"sensor": {"type": "differentiator", "order": 2, "L": 2000.0}},
           "cases": [{"label": "a"}],
           "sweep": {"params": [{"key": "hardware.sensor.L", "values": [500.0, 8000.0]},
                                {"key": "hardware.sensor.order", "values": [2, 3]}]}}
    plan = make_plan(doc, "<dict>")
    assert len(plan.runs) == 4 and len({r.key for r in plan.runs}) == 4
    built = []
    for run in plan.runs:
        d = __import__("tvsmc.sweep.spec", fromlist=["apply_overrides"]).apply_overrides(plan.doc, run.applied)
        sensor = parse_scenario(d).cases[0].experiment.hardware.sensor
        built.append((float(np.asarray(sensor.L).flat[0]), sensor.order))
    assert sorted(built) == [(500.0, 2), (500.0, 3), (8000.0, 2), (8000.0, 3)]
    status, mets, _ = run_one(plan.doc, "<dict>", plan.runs[0].case, plan.runs[0].applied, plan.n_joints)
    assert status == "ok" and np.all(np.isfinite(mets["iae"]))
