"""The reproduce runner: every built-in runs, files are written atomically, JSON schema, claims PASS."""

import csv
import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from tvsmc import scenarios, simulate
from tvsmc.cli import main
from tvsmc.experiment_config import parse_scenario
from tvsmc.outcomes import JSON_JOINT_KEYS
from tvsmc.reproduce import CaseOutcome, check_claims, reproduce, run_scenario, summary, write_scenario

SHORT_T = 0.25  # s: horizon that keeps the figure/table tests fast


@pytest.fixture(scope="module")
def full_outcomes():
    """Every built-in at its real horizon, no files (a second of simulation in all)."""
    return {name: run_scenario(scenarios.load(name)) for name in scenarios.names()}


def test_step_scenario_claims_all_pass(full_outcomes):
    """The paper's step (spec section 7, experiment 2) at its real 1 s horizon."""
    o = full_outcomes["step"]
    assert [c.label for c in o.cases] == ["REA-GSMC", "TVSMC"] and all(c.status == "ok" for c in o.cases)
    assert {c.type for c in o.claims} == {"no_reaching_phase", "less_peak_torque", "less_sluggish"}
    for c in o.claims:
        assert c.passed, (c.claim, c.evidence)


@pytest.mark.parametrize("name", scenarios.names())
def test_every_builtin_claim_passes(full_outcomes, name):
    o = full_outcomes[name]
    assert o.claims
    failed = [(c.claim, c.evidence) for c in o.claims if not c.passed]
    assert not failed


def test_fig1_ideal_metrics_match_the_ode(full_outcomes):
    """IAE and ITAE of fig1 (exact quadrature of the closed forms (11), (12)) against an
    independent route: the ODE e' = -c e + f(t) integrated by scipy's DOP853 (rtol 1e-12) from
    f alone, and |e|, t |e| integrated by Simpson's rule on 200001 points (error < 1e-9)."""
    from scipy.integrate import simpson, solve_ivp

    from tvsmc import TimeVaryingForcing

    o = full_outcomes["fig1"]
    t = np.linspace(0.0, 1.0, 200_001)
    for case, tn in zip(o.cases, (0.2, 0.4, 0.6)):
        assert len(case.joints) == 1 and case.tn == tn and case.payload is None
        fn = TimeVaryingForcing(10.0, -1.0, 0.0, 0.8, tn)
        e = np.empty_like(t)
        y, edges = -1.0, [0.0, tn, 0.8, 1.0]
        for a, b in zip(edges[:-1], edges[1:]):  # restart at the kinks of f
            m = (t >= a) & (t <= b)
            sol = solve_ivp(lambda s, x: -10.0 * x + float(fn.value(s)), (a, b), [y], method="DOP853",
                            rtol=1e-12, atol=1e-14, dense_output=True)
            e[m], y = sol.sol(t[m])[0], float(sol.y[0, -1])
        assert case.joints[0]["iae"] == pytest.approx(simpson(np.abs(e), x=t), rel=1e-7)
        assert case.joints[0]["itae"] == pytest.approx(simpson(t * np.abs(e), x=t), rel=1e-7)
        assert case.joints[0]["peak_torque"] is None


def test_runner_metrics_from_the_trajectory(full_outcomes):
    """The runner's metrics against the formulas applied by hand to its own trajectory:
    IAE = sum of trapezoids of |e| over [0, 1] s, peak = max |u|, final = |e(T)|, chattering =
    sum |u[k+1] - u[k]| / duration, settling = first sample after the last one outside 5 %."""
    case = full_outcomes["step"].cases[1]
    res = case.result
    t, e, u = res.t, res.e, res.u
    assert t[-1] == pytest.approx(1.0, abs=1e-4)
    for j, m in enumerate(case.joints):
        a = np.abs(e[:, j])
        iae = float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t)))
        assert m["iae"] == pytest.approx(iae, rel=1e-3)  # the runner interpolates at exactly T = 1 s
        assert m["peak_torque"] == np.max(np.abs(u[:, j]))
        assert m["final_error"] == abs(e[-1, j])
        assert m["chattering"] == pytest.approx(np.sum(np.abs(np.diff(u[:, j]))) / (t[-1] - t[0]), rel=1e-12)
        last_out = np.flatnonzero(a > 0.05 * a[0])[-1]
        assert t[last_out] <= m["settling_time"] <= t[last_out + 1]
        assert m["max_sigma"] == np.max(np.abs(res.sigma[:, j]))


def test_paper_numbers_order_of_magnitude(full_outcomes):
    """Step: TVSMC needs well under half REA-GSMC's peak torque at the same 5 % settling time."""
    rea, tv = full_outcomes["step"].cases
    for j in range(2):
        assert tv.joints[j]["peak_torque"] < 0.5 * rea.joints[j]["peak_torque"]
        assert abs(tv.joints[j]["settling_time"] - rea.joints[j]["settling_time"]) < 0.02
        assert tv.joints[j]["sigma0"] == 0.0


# the tests of the module fixture below run on one xdist worker: it reproduces every built-in with
# its figures (25-80 s), and each worker that met one of them built it again
WRITTEN = pytest.mark.xdist_group("reproduce_written")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    calls = []
    scns = [scenarios.load(n) for n in scenarios.names()]
    outcomes = reproduce(scns, out, T=SHORT_T, progress=calls.append, figure_workers=2)  # as the CLI draws them
    return out, outcomes, scns, calls


@WRITTEN
def test_figures_drawn_side_by_side_are_the_ones_drawn_here(written, tmp_path):
    """The figure processes write, to the byte, the PNGs that one process writes (same outcome, backend,
    dpi), also under the caller's own matplotlib settings."""
    import matplotlib.pyplot as plt

    out = written[0]
    names = ["fig1", "step"]
    reproduce([scenarios.load(n) for n in names], tmp_path / "one", T=SHORT_T, figure_workers=1)
    for n in names:
        assert (tmp_path / "one" / n / f"{n}.png").read_bytes() == (out / n / f"{n}.png").read_bytes(), n
    with plt.rc_context({"lines.linewidth": 2.5, "axes.grid": True}):
        for w in (1, 2):
            reproduce([scenarios.load(n) for n in names], tmp_path / f"styled{w}", T=SHORT_T, figure_workers=w)
    for n in names:
        styled = (tmp_path / "styled2" / n / f"{n}.png").read_bytes()
        assert styled == (tmp_path / "styled1" / n / f"{n}.png").read_bytes(), n
        assert styled != (out / n / f"{n}.png").read_bytes(), n   # the settings did change the figure


def test_bad_figure_workers_is_a_named_error(tmp_path, capsys):
    with pytest.raises(ValueError, match=r"^reproduce: figure_workers = 0 is invalid: must be an integer >= 1"):
        reproduce([scenarios.load("fig1")], tmp_path, figure_workers=0)
    for command in (["reproduce", "fig1"], ["simulate", "step"]):
        assert main([*command, "--figure-workers", "0", "--out", str(tmp_path / "x")]) == 2
        assert "--figure-workers = 0 is invalid" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@WRITTEN
def test_every_scenario_writes_figures_and_tables(written):
    out, outcomes, scns, calls = written
    assert len(calls) == sum(len(s.cases) for s in scns) + len(scns)  # one per case and per figure
    for o in outcomes:
        d = out / o.name
        png, pdf = (d / f"{o.name}.png").read_bytes(), (d / f"{o.name}.pdf").read_bytes()
        assert png.startswith(b"\x89PNG") and len(png) > 20_000
        assert pdf.startswith(b"%PDF") and len(pdf) > 5_000
        rows = list(csv.DictReader((d / "metrics.csv").open()))
        n_joints = 1 if o.scenario.kind == "ideal" else o.scenario.cases[0].experiment.plant.n
        assert len(rows) == len(o.cases) * n_joints
        assert {r["case"] for r in rows} == {c.label for c in o.cases}
        assert all(float(r["iae [rad s]"]) > 0 for r in rows)  # units in the headers (item 15)
        rec = json.loads((d / "metrics.json").read_text())
        assert rec["name"] == o.name and len(rec["claims"]) == len(o.claims)
        assert all("evidence" in c for c in rec["claims"])


@WRITTEN
def test_no_temporary_files_left(written):
    out = written[0]
    assert not [p for p in out.rglob("*") if p.name.startswith(".") or ".tmp-" in p.name]


@WRITTEN
def test_report_lists_each_claim_and_embeds_figures(written):
    out, outcomes, _, _ = written
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(outcomes)
    assert "src='http" not in page and "<link" not in page  # self-contained
    for o in outcomes:
        assert f"(`{o.name}`)" in md and f"{o.name}/{o.name}.png" in md
        for c in o.claims:
            assert c.claim in md
            assert ("**PASS**" if c.passed else "**FAIL**") in md
    assert json.loads((out / "summary.json").read_text()) == summary(outcomes)


#: Each case's forcing function as the built-in scenario files give it (fig1: ``[ideal] forcing``;
#: step: each case's ``controller.forcing``; tn: ``[controller] forcing``), by scenario and label.
FORCING = {
    "fig1": {"tn = 0.2 s": "time_varying", "tn = 0.4 s": "time_varying", "tn = 0.6 s": "time_varying"},
    "step": {"REA-GSMC": "exponential", "TVSMC": "time_varying"},
    "tn": {"tn = 0.2 s": "time_varying", "tn = 0.4 s": "time_varying", "tn = 0.6 s": "time_varying"},
}


def _check_schema(data):
    assert set(data) == {"scenarios"}
    for s in data["scenarios"]:
        assert set(s) == {"name", "cases", "claims"}
        assert [(c["label"], c["forcing"]) for c in s["cases"]] == list(FORCING[s["name"]].items()), s["name"]
        for c in s["cases"]:
            assert set(c) == {"label", "law", "forcing", "tf", "tn", "payload", "joints"}
            # law and forcing are the file's own keys of that case (two names, two meanings)
            case = scenarios.load(s["name"]).case(c["label"])
            if case.experiment is None:
                assert (c["law"], c["forcing"]) == ("ideal", case.settings["ideal"]["forcing"])
            else:
                ctl = case.settings["controller"]
                assert c["law"] == ctl["type"]
                assert c["forcing"] == (ctl["forcing"] if ctl["type"] == "gsmc" else None)
            assert len(c["joints"]) == (1 if s["name"] == "fig1" else 2)
            for j in c["joints"]:
                assert set(j) == set(JSON_JOINT_KEYS)
                assert all(v is None or isinstance(v, float) for v in j.values())
        for cl in s["claims"]:
            assert set(cl) == {"claim", "passed"} and isinstance(cl["passed"], bool) and cl["claim"]


def test_json_schema_of_reproduce(tmp_path, capsys):
    rc = main(["reproduce", "fig1", "step", "--json", "--no-figures", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert captured.err == "" and len(captured.out.strip().splitlines()) == 1
    _check_schema(data)
    assert [s["name"] for s in data["scenarios"]] == ["fig1", "step"]
    step = data["scenarios"][1]
    assert step["cases"][0]["tf"] is None and step["cases"][1]["tf"] == 0.8 and step["cases"][1]["tn"] == 0.4
    assert step["cases"][1]["payload"] == 0.2
    assert rc == 0 and all(c["passed"] for s in data["scenarios"] for c in s["claims"])


def test_text_output_and_unknown_name(tmp_path, capsys):
    assert main(["reproduce", "fig1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "claims: 3 of 3 PASS" in out and (tmp_path / "fig1" / "fig1.png").exists()
    assert main(["reproduce", "fig9", "--out", str(tmp_path)]) == 2
    assert "fig9" in capsys.readouterr().err


def test_failed_claim_gives_exit_1(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('name = "c"\n[simulation]\nT = 0.3\n[metrics]\nT = 0.3\n'
                   '[[cases]]\nlabel = "tf 0.2"\ncontroller = { tf = 0.2 }\n[[cases]]\nlabel = "tf 0.25"\n'
                   'controller = { tf = 0.25 }\n[[claims]]\ntype = "monotone"\ncases = ["tf 0.2", "tf 0.25"]\n'
                   'metric = "peak_torque"\norder = "increasing"\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "--no-figures"]) == 1
    assert "FAIL" in capsys.readouterr().out


def _case(label, **joint):
    base = dict.fromkeys(("iae", "itae", "settling_time", "approach_time", "peak_torque", "final_error",
                          "chattering", "sigma0", "max_sigma", "final_sigma"), 1.0)
    base.update(joint)
    return CaseOutcome(label, "gsmc", "time_varying", 0.8, 0.4, 0.2, "ok", (base, base), {})


@pytest.mark.parametrize("claim,cases,expected", [
    ({"type": "monotone", "cases": ["a", "b"], "metric": "iae", "order": "increasing"},
     [_case("a", iae=1.0), _case("b", iae=2.0)], True),
    ({"type": "monotone", "cases": ["a", "b"], "metric": "iae", "order": "increasing"},
     [_case("a", iae=2.0), _case("b", iae=2.0)], False),  # strict
    ({"type": "robust", "cases": ["a", "b"], "reference": "a"}, [_case("a", iae=1.0), _case("b", iae=1.04)], True),
    ({"type": "robust", "cases": ["a", "b"], "reference": "a"}, [_case("a", iae=1.0), _case("b", iae=1.06)], False),
    ({"type": "less_peak_torque", "case": "a", "baseline": "b"},
     [_case("a", peak_torque=1.0), _case("b", peak_torque=2.0)], True),
    ({"type": "less_peak_torque", "case": "a", "baseline": "b"},
     [_case("a", peak_torque=1.0, settling_time=0.8), _case("b", peak_torque=2.0, settling_time=0.5)], False),
    ({"type": "less_sluggish", "case": "a", "baseline": "b"},
     [_case("a", approach_time=0.1), _case("b", approach_time=0.1)], False),
    ({"type": "no_reaching_phase", "cases": ["a"]},
     [_case("a", sigma0=0.0, max_sigma=0.3, final_sigma=0.1), _case("b")], True),
    ({"type": "no_reaching_phase", "cases": ["a"]}, [_case("a", sigma0=10.0, max_sigma=10.0), _case("b")], False),
])
def test_claims_are_computed(claim, cases, expected):
    scn = parse_scenario({"name": "t", "cases": [{"label": "a"}, {"label": "b"}], "claims": [claim]})
    (res,) = check_claims(scn, cases)
    assert res.passed is expected and res.evidence


def test_unfinished_case_fails_its_claims():
    scn = parse_scenario({"name": "t", "cases": [{"label": "a"}, {"label": "b"}],
                          "claims": [{"type": "less_sluggish", "case": "a", "baseline": "b"}]})
    broken = replace(_case("b"), status="state bound exceeded at step 9 (t = 0.0007 s)", joints=())
    (res,) = check_claims(scn, [_case("a"), broken])
    assert not res.passed and "did not finish" in res.evidence


def test_diverging_case_is_reported_not_fatal(tmp_path):
    # the start (|q1(0)| = pi/2) lies within the bound; the step to q1 = -pi/2 + 1, q2 = 1 crosses it
    scn = parse_scenario({"name": "t", "simulation": {"T": 0.2, "state_bound": 1.6}, "metrics": {"T": 0.2},
                          "reference": {"delta": [1.0, 3.0]}, "cases": [{"label": "a"}]})
    o = run_scenario(scn)
    assert o.cases[0].status.startswith("state bound exceeded")
    paths = write_scenario(o, tmp_path)
    assert paths["png"].exists() and "state bound" in paths["csv"].read_text()


def test_progress_bar_quiet_under_json(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "tvsmc.cli", "reproduce", "tn", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == ""
    _check_schema(json.loads(proc.stdout))


def test_result_plot_delegates_to_plot_results():
    """SimulationResult.plot() draws the paper's layout through tvsmc.plotting.plot_results."""
    import matplotlib.pyplot as plt

    ex = scenarios.load("step").case("TVSMC").experiment
    res = simulate(replace(ex, config=replace(ex.config, T=0.05)))
    fig, axes = res.plot()
    assert axes.shape == (4, 2) and axes[1, 0].get_ylabel() == "u1 [N m]"
    assert len(axes[0, 0].lines) == 2  # the error and the zero line
    plt.close(fig)


def _labelled_figure():
    """A constrained-layout figure whose long labels move its axes (the layout matters)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(6, 4), constrained_layout=True)
    for k, ax in enumerate(axes.flat):
        ax.plot(np.linspace(0, 1, 50), np.sin(np.linspace(0, 7 + k, 50)))
        ax.set_ylabel("a long label that takes room [N m]" if k % 2 == 0 else "short")
        ax.set_title(f"panel {k}")
    return fig


def test_save_figures_computes_the_layout_once_and_writes_what_save_figure_writes(tmp_path, monkeypatch):
    """One layout for the PNG and the PDF (each save computed its own before), the same PNG bytes as separate saves,
    and the figure's own layout engine back afterwards."""
    import matplotlib.pyplot as plt
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    from tvsmc.plotting import save_figure, save_figures

    fig = _labelled_figure()
    for ext in ("png", "pdf"):
        save_figure(fig, tmp_path / f"separate.{ext}")
    plt.close(fig)
    calls = []
    original = ConstrainedLayoutEngine.execute
    monkeypatch.setattr(ConstrainedLayoutEngine, "execute", lambda self, f: (calls.append(f), original(self, f))[1])
    fig = _labelled_figure()
    engine = fig.get_layout_engine()
    save_figures(fig, [tmp_path / "once.png", tmp_path / "once.pdf"])
    assert len(calls) == 1
    assert fig.get_layout_engine() is engine
    assert (tmp_path / "once.png").read_bytes() == (tmp_path / "separate.png").read_bytes()
    assert (tmp_path / "once.pdf").read_bytes().startswith(b"%PDF")
    plt.close(fig)


def test_save_figures_names_a_bad_suffix_before_writing_any(tmp_path):
    import matplotlib.pyplot as plt

    from tvsmc.plotting import save_figures

    fig = _labelled_figure()
    with pytest.raises(ValueError, match=r"figure file .*figure\.xyz' has suffix \.xyz: must be one of"):
        save_figures(fig, [tmp_path / "figure.png", tmp_path / "figure.xyz"])
    plt.close(fig)
    assert not list(tmp_path.iterdir())
