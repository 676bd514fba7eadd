"""What a new user hits (issue 9): diverging runs, the no-reaching-phase claim, titles from the
configuration, output folders that never disagree with their report, stale temporaries, units."""

import csv
import re
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tvsmc import scenarios
from tvsmc.cli import main
from tvsmc.experiment_config import load_scenario, parse_scenario
from tvsmc import reproduce as rp
from tvsmc.reproduce import CaseOutcome, check_claims, reproduce, run_scenario, write_scenario, write_scenario_report

SHORT = {"simulation": {"T": 0.3}, "metrics": {"T": 0.3}}


def _scenario(tmp_path, body: str, name="c.toml") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


# ---------------------------------------------------------------- item 2: diverging runs
DIVERGING = ('name = "spin"\n[simulation]\nT = 0.5\n[metrics]\nT = 0.5\n[controller]\nc = [1e5, 1e5]\n'
             'K = [0.10, 0.02]\nD = [0.10, 0.02]\nP = { m_p = 0.1 }\n'
             '[[cases]]\nlabel = "c = 1e5"\n[[cases]]\nlabel = "paper"\ncontroller = { c = 10.0 }\n'
             '[[claims]]\ntype = "robust"\ncases = ["c = 1e5"]\nreference = "paper"\ntolerance = 100\n')


@pytest.fixture(scope="module")
def spin():
    return run_scenario(load_scenario(DIVERGING))


def test_c_1e5_is_marked_diverging(spin):
    """controller.c = [1e5, 1e5]: the arm spins (|e| far beyond 1 rad) with status ok (issue 9, item 2)."""
    wild, paper = spin.cases
    assert wild.status == "ok" and paper.status == "ok"
    assert np.max(np.abs(wild.result.e)) > 5 * 1.0  # e(0) = (-1, -1) rad; RUNAWAY_GROWTH = 5
    assert wild.diverging.startswith("joint 2: max |e| = ") and paper.diverging == ""
    (claim,) = spin.claims  # a claim about a diverging case fails, whatever its tolerance
    assert not claim.passed and claim.evidence.startswith("diverging: c = 1e5")


def test_diverging_in_table_report_and_exit_status(tmp_path, capsys):
    cfg = _scenario(tmp_path, DIVERGING)
    rc = main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "--no-figures"])
    cap = capsys.readouterr()
    assert rc == 1
    assert "  c = 1e5          DIVERGING: joint 2: max |e| = " in cap.out
    assert "tvsmc: case diverging: spin/c = 1e5: joint 2: max |e| = " in cap.err
    md = (tmp_path / "o" / "report.md").read_text()
    assert "**Warning.** Diverging cases" in md and "spin/c = 1e5" in md and "DIVERGING: joint 2: max" in md
    rows = list(csv.DictReader((tmp_path / "o" / "spin" / "metrics.csv").open()))
    assert [r["diverging"] != "" for r in rows] == [True, True, False, False]
    assert float(rows[0]["error_growth [1]"]) > 5


@pytest.mark.parametrize("name", ["step", "circle"])
def test_builtins_are_not_diverging(name):
    o = run_scenario(scenarios.load(name), T=0.3)
    assert all(c.diverging == "" and c.extras["error_growth"] < 1.01 for c in o.cases)


# ---------------------------------------------------------------- item 3: no reaching phase
def _case(label, sigma0, max_sigma, final_sigma):
    joint = dict.fromkeys(("iae", "itae", "settling_time", "approach_time", "peak_torque", "final_error",
                           "chattering"), 1.0)
    joint.update(sigma0=sigma0, max_sigma=max_sigma, final_sigma=final_sigma)
    return CaseOutcome(label, "gsmc", "time_varying", 0.8, 0.4, 0.2, "ok", (joint, joint), {})


def test_no_reaching_phase_is_relative_to_phi():
    """|sigma| = 0.5 rad/s with phi = 0.1: five boundary layers out, a reaching phase. The old
    bound |sigma| <= 1 rad/s passed it (issue 9, item 3)."""
    scn = parse_scenario({"name": "t", "controller": {"phi": 0.1}, "cases": [{"label": "a"}],
                          "claims": [{"type": "no_reaching_phase", "cases": ["a"]}]})
    (res,) = check_claims(scn, [_case("a", 0.0, 0.5, 0.5)])
    assert not res.passed
    assert "max |sigma| / phi = (5, 5)" in res.evidence and "still rising" in res.evidence
    (res,) = check_claims(scn, [_case("a", 0.0, 0.05, 0.01)])
    assert res.passed and "max |sigma| / phi = (0.5, 0.5)" in res.evidence and "still rising" not in res.evidence
    assert "sigma(0) = 0" in res.claim and "max |sigma| / phi <= 1" in res.claim


def test_no_reaching_phase_fails_on_conventional_smc():
    """forcing = 'none' from e(0) = -1 rad: s(0) = e'(0) + c e(0) = -10 rad/s, a reaching phase."""
    scn = parse_scenario({"name": "t", **SHORT, "cases": [{"label": "smc", "controller": {"forcing": "none"}},
                                                          {"label": "tvsmc"}],
                          "claims": [{"type": "no_reaching_phase", "cases": ["smc"]},
                                     {"type": "no_reaching_phase", "cases": ["tvsmc"]}]})
    o = run_scenario(scn)
    assert o.cases[0].joints[0]["sigma0"] == pytest.approx(10.0, rel=1e-12)  # |k| = |0 + 10 (-1)|
    assert [c.passed for c in o.claims] == [False, True]


def test_no_reaching_phase_needs_a_boundary_layer():
    with pytest.raises(ValueError, match=r"^<dict>: claims\[0\]\.cases = \['a'\] is invalid: must name cases with "
                                         r"controller\.phi > 0"):
        parse_scenario({"name": "t", "controller": {"phi": 0.0}, "cases": [{"label": "a"}],
                        "claims": [{"type": "no_reaching_phase", "cases": ["a"]}]})


def test_payload_claim_shows_the_ratio():
    o = run_scenario(scenarios.load("payload"), T=0.3)
    ev = next(c for c in o.claims if c.type == "no_reaching_phase").evidence
    assert ev.count("max |sigma| / phi = (") == 3 and ev.count("at the end (") == 3


# ---------------------------------------------------------------- item 4: titles from the configuration
def test_figure_title_follows_the_file(tmp_path):
    """After editing tf to 0.6 the figure said "tf = 0.8 s" (issue 9, item 4)."""
    import matplotlib.pyplot as plt

    from tvsmc.reproduce import _figure

    text = scenarios.text("step").replace("tf = 0.8", "tf = 0.6").replace("payload = 0.2 ", "payload = 0.3 ")
    scn = load_scenario(text)
    o = run_scenario(scn, T=0.05)
    fig = _figure(o)
    title = fig._suptitle.get_text()
    plt.close(fig)
    assert "tf = 0.6 s" in title and "tn = 0.3 s" in title and "payload 0.3 kg" in title
    assert "0.8" not in title


def test_user_scenario_is_not_headed_as_the_paper(tmp_path):
    cfg = _scenario(tmp_path, 'name = "mine"\ntitle = "My arm"\n[simulation]\nT = 0.05\n[metrics]\nT = 0.05\n'
                              '[[cases]]\nlabel = "a"\n', "mine.toml")
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    md = (tmp_path / "o" / "report.md").read_text()
    assert md.startswith("# tvsmc: My arm\n") and "paper's experiments" not in md
    assert f"mine from {cfg}" in md
    html_text = (tmp_path / "o" / "report.html").read_text()
    assert "<h1>tvsmc: My arm</h1>" in html_text


def test_builtin_report_is_headed_as_the_paper(tmp_path):
    o = reproduce([scenarios.load("fig1")], tmp_path, figures=False)
    assert (tmp_path / "report.md").read_text().startswith("# tvsmc: the paper's experiments in simulation\n")
    assert o[0].scenario.builtin and not load_scenario(scenarios.text("fig1")).builtin


def test_builtin_titles_hold_no_numbers():
    """Numbers come from the configuration (parameter line), so a title cannot go stale."""
    for name in scenarios.names():
        # no values (a number not part of a name such as "UR5"): they come from the parameter line
        assert not re.search(r"(?<![A-Za-z])\d", scenarios.load(name).title), name


# ---------------------------------------------------------------- item 5: folders that agree with their report
def test_json_without_out_writes_nothing(tmp_path, monkeypatch, capsys):
    """reproduce --json wrote into ./results/ too, silently (issue 9, item 5)."""
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "fig1", "--json"]) == 0
    json.loads(capsys.readouterr().out)
    assert list(tmp_path.iterdir()) == []


def test_a_run_into_a_used_folder_removes_what_it_replaces(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["reproduce", "fig1", "--out", str(out)]) == 0
    assert (out / "fig1" / "fig1.png").exists()
    # a user's scenario of the same name, run without figures: the old figure must not stay beside the new tables
    cfg = _scenario(tmp_path, scenarios.text("fig1").replace("tf = 0.8", "tf = 0.7").replace('"tn = 0.2 s"', '"a"')
                    .replace('["tn = 0.2 s",', '["a",'), "fig1.toml")
    assert main(["simulate", str(cfg), "--out", str(out), "--no-figures"]) == 0
    assert not (out / "fig1" / "fig1.png").exists() and not (out / "fig1" / "fig1.pdf").exists()
    rec = json.loads((out / "fig1" / "metrics.json").read_text())
    assert rec["cases"][0]["label"] == "a" and rec["cases"][0]["tf"] == 0.7


def test_report_names_folders_it_does_not_cover(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["reproduce", "fig1", "--out", str(out), "--no-figures"]) == 0
    cfg = _scenario(tmp_path, 'name = "mine"\n[simulation]\nT = 0.05\n[metrics]\nT = 0.05\n[[cases]]\nlabel = "a"\n')
    assert main(["simulate", str(cfg), "--out", str(out), "--no-figures"]) == 0
    md = (out / "report.md").read_text()
    assert f"Not part of this report (folders from an earlier run in {out}): fig1." in md
    assert json.loads((out / "summary.json").read_text())["scenarios"][0]["name"] == "mine"


def test_interrupted_run_leaves_no_old_report(tmp_path, monkeypatch):
    """The old report disappears when the run starts, not when it ends."""
    from tvsmc import reproduce as rp

    out = tmp_path / "o"
    rp.reproduce([scenarios.load("fig1")], out, figures=False)
    assert (out / "report.md").exists()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rp, "run_scenario", boom)
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce([scenarios.load("fig1")], out, figures=False)
    assert not (out / "report.md").exists() and not (out / "report.html").exists()
    assert not (out / "summary.json").exists() and not (out / "fig1" / "metrics.csv").exists()


def test_scenarios_write_names_the_copy_after_its_file(tmp_path, capsys):
    dest = tmp_path / "new" / "My Run.toml"
    assert main(["scenarios", "--write", "step", str(dest)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"wrote {dest} (created {tmp_path / 'new'})\n")  # item 6: say what was written
    assert load_scenario(dest).name == "my_run"


# ---------------------------------------------------------------- item 6: stale temporaries, empty --out
def test_stale_temporaries_are_removed(tmp_path):
    """SIGKILL leaves 0-byte ``.step.pdf.tmp-*`` files; the next run removes those whose process is gone."""
    d = tmp_path / "step"
    d.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)  # a process that has exited
    stale = [d / f".step.pdf.tmp-{dead_pid}-1a2b3c4d.pdf", d / ".metrics.csv.tmp-k2j3h4g5.csv"]  # old format too
    live = d / f".step.png.tmp-{os.getppid()}-9f8e7d6c.png"  # a running process (pytest's parent)
    for p in [*stale, live]:
        p.write_bytes(b"")
    reproduce([scenarios.load("step")], tmp_path, figures=False, T=0.02)
    assert not any(p.exists() for p in stale)
    assert live.exists()


def test_killed_writer_leaves_a_temporary_that_the_next_write_removes(tmp_path):
    """A real SIGKILL in the middle of a write."""
    import signal

    code = ("import sys, time; from tvsmc._io import atomic_write\n"
            "def w(tmp):\n    print(tmp, flush=True); time.sleep(60)\n"
            f"atomic_write({str(tmp_path / 'x.pdf')!r}, w)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    tmp = Path(proc.stdout.readline().strip())
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert tmp.exists() and tmp.stat().st_size == 0
    from tvsmc._io import atomic_write_text

    atomic_write_text(tmp_path / "x.pdf", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.pdf"]


# ---------------------------------------------------------------- item 15: units and figures
def test_units_in_csv_and_report_headers(tmp_path):
    o = run_scenario(scenarios.load("step"), T=0.05)
    paths = write_scenario(o, tmp_path, figures=False)
    head = paths["csv"].read_text().splitlines()[0].split(",")
    for col in ("tf [s]", "tn [s]", "payload [kg]", "iae [rad s]", "itae [rad s^2]", "settling_time [s]",
                "peak_torque [N m]", "final_error [rad]", "chattering [N m/s]", "max_sigma [rad/s]"):
        assert col in head
    rec = json.loads(paths["json"].read_text())
    assert rec["units"]["itae"] == "rad s^2" and rec["parameters"].startswith("c = 10 1/s")
    write_scenario_report([o], tmp_path, [paths])
    md = (tmp_path / "report.md").read_text()
    assert "| IAE [rad s] | ITAE [rad s^2] |" in md


def test_step_figure_marks_tf_and_magnifies_the_final_error():
    import matplotlib.pyplot as plt

    from tvsmc.reproduce import _figure

    o = run_scenario(scenarios.load("payload"))
    fig = _figure(o)
    axes = np.array(fig.axes).reshape(4, 2)
    try:
        assert axes[3, 0].get_ylabel() == "e1 [mrad]"
        lo, hi = axes[3, 0].get_ylim()
        assert hi - lo < 20  # mrad: the few-count residual fills the panel
        tf_lines = [ln for ln in axes[0, 0].get_lines() if ln.get_label() == "tf = 0.8 s (dotted)"]
        assert len(tf_lines) == 1 and list(tf_lines[0].get_xdata()) == [0.8, 0.8]
        labels = axes[0, 0].get_legend_handles_labels()[1]
        assert "m_p = 0.2 kg (nominal)" in labels and "m_p = 0.1 kg" in labels
        assert axes[0, 1].get_legend() is None  # one legend for the case colours
    finally:
        plt.close(fig)


def test_tf_figure_marks_every_tf_once_in_the_legend():
    import matplotlib.pyplot as plt

    from tvsmc.reproduce import _figure

    fig = _figure(run_scenario(scenarios.load("tf")))
    try:
        ax = fig.axes[0]
        dotted = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
        assert sorted(ln.get_xdata()[0] for ln in dotted) == [0.6, 0.8, 1.0]
        labels = ax.get_legend_handles_labels()[1]
        assert labels.count("tf = 0.6 / 0.8 / 1 s (dotted)") == 1
        assert [lab for lab in labels if lab.startswith("tf = ")] == ["tf = 0.6 s", "tf = 0.8 s", "tf = 1.0 s",
                                                                      "tf = 0.6 / 0.8 / 1 s (dotted)"]
    finally:
        plt.close(fig)


def test_fig1_one_legend_x_labels_and_labelled_tf():
    import matplotlib.pyplot as plt

    from tvsmc.reproduce import _figure

    fig = _figure(run_scenario(scenarios.load("fig1")))
    try:
        assert sum(ax.get_legend() is not None for ax in fig.axes) == 1
        assert all(ax.get_xlabel() == "t [s]" for ax in fig.axes)
        assert not fig.axes[0].get_title()  # no title stacked under the figure's
        assert "tf = 0.8 s (dotted)" in fig.axes[0].get_legend_handles_labels()[1]
    finally:
        plt.close(fig)


def test_circle_figure_draws_the_circle_on_top_and_labels_the_base():
    import matplotlib.pyplot as plt

    from tvsmc.reproduce import _figure

    o = run_scenario(scenarios.load("circle"), T=0.3)
    fig = _figure(o)
    try:
        ax = fig.axes[0]
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        assert lines["desired circle"].get_zorder() > max(lines[k].get_zorder() for k in ("REA-GSMC", "TVSMC"))
        assert "joint 1 (base)" in lines
        assert "omega = 1.28 rad/s" in fig._suptitle.get_text()
        # joint errors and torques over the same window: the whole run (the toml's plot section)
        for k in (2, 4):
            assert fig.axes[k].get_lines()[0].get_xdata()[-1] == pytest.approx(0.3, abs=1e-3)
    finally:
        plt.close(fig)
