"""Issue 18: what a new user hit; each test failed before its fix (the bad inputs that only need a
clean one-line error are in tests/bad_inputs.py)."""

from __future__ import annotations

import io
import json
import os
from contextlib import redirect_stderr, redirect_stdout

import pytest

from tvsmc import scenarios
from tvsmc.cli import main

TUNE = """
name = "tiny"
[simulation]
T = 0.05
[metrics]
T = 0.05
[[cases]]
label = "TVSMC"
[tune]
trials = 2
objectives = [{{ key = "controller.tf" }}]
constraints = [{{ metric = "limit_ratio", max = {cmax} }}]
[[tune.space]]
key = "controller.tf"
lo = 0.3
hi = 1.2
"""


def _run(argv, cwd):
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with redirect_stdout(out), redirect_stderr(err):
            rc = main(argv)
    finally:
        os.chdir(here)
    return rc, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------- item 1: reproduce compare --json
def test_reproduce_compare_json_without_out_writes_nothing(tmp_path, monkeypatch):
    from test_compare import SMALL

    real = scenarios.text
    monkeypatch.setattr(scenarios, "text", lambda name: SMALL if name == "compare" else real(name))
    rc, out, err = _run(["reproduce", "compare", "--json"], tmp_path)
    assert rc in (0, 1), err
    assert json.loads(out)["name"] == "small"
    assert list(tmp_path.iterdir()) == []          # the README: --json writes nothing unless --out is given


# ---------------------------------------------------------------- item 2: Ctrl-C during tune
def test_ctrl_c_during_tune_is_one_line(tmp_path, capfd, monkeypatch):
    pytest.importorskip("optuna")
    from tvsmc.sweep import tune

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(tune, "_evaluate", interrupted)
    cfg = tmp_path / "t.toml"
    cfg.write_text(TUNE.format(cmax=1.0))
    rc = main(["tune", str(cfg), "--out", str(tmp_path / "o")])
    out, err = capfd.readouterr()                  # file descriptors: Optuna's handler holds the real stderr
    assert rc == 130
    assert err == "tvsmc: interrupted\n" and "Traceback" not in out + err


# ---------------------------------------------------------------- item 5: built-in names everywhere
def test_simulate_and_codegen_take_a_builtin_name(tmp_path):
    rc, out, err = _run(["simulate", "step", "--no-figures", "--out", "r"], tmp_path)
    assert rc == 0, err
    assert (tmp_path / "r" / "step" / "metrics.csv").is_file()
    rc, out, err = _run(["codegen", "step", "--case", "TVSMC", "--out", "c"], tmp_path)
    assert rc == 0, err
    assert (tmp_path / "c" / "tvsmc_controller.c").is_file()


# ---------------------------------------------------------------- item 7: every command listed
def test_help_and_scenarios_list_everything(tmp_path):
    out = io.StringIO()
    with redirect_stdout(out), pytest.raises(SystemExit):
        main(["--help"])
    for cmd in ("design", "reproduce", "simulate", "scenarios", "compare", "sweep", "tune", "codegen"):
        assert cmd in out.getvalue()
    rc, text, _ = _run(["scenarios"], tmp_path)
    assert rc == 0
    for name in (*scenarios.names(), "compare", "compare_ur5", "tf_payload_sweep", "tf_payload_tune"):
        assert f"  {name} " in text
    assert "tvsmc compare NAME" in text and "tvsmc sweep NAME" in text


# ---------------------------------------------------------------- item 8: the command that runs a written file
def test_written_comparison_names_tvsmc_compare(tmp_path):
    rc, out, _ = _run(["scenarios", "--write", "compare", "x.toml"], tmp_path)
    assert rc == 0
    assert "then run: tvsmc compare x.toml" in out


# ---------------------------------------------------------------- item 11: infeasible tune exits 1
def test_infeasible_tune_exits_1(tmp_path):
    pytest.importorskip("optuna")
    (tmp_path / "t.toml").write_text(TUNE.format(cmax=1e-9))   # no design keeps |u_cmd| under 1e-9 of the limit
    rc, out, err = _run(["tune", "t.toml", "--out", "o"], tmp_path)
    assert "no feasible design found" in out
    assert rc == 1 and "no feasible design found" in err


# ---------------------------------------------------------------- item 12: read-only folder
def test_read_only_out_names_the_option(tmp_path, monkeypatch):
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(tmp_path / "ro") else real(p, mode))
    (tmp_path / "ro").mkdir()
    for argv in (["simulate", "step"], ["reproduce", "fig1"], ["codegen", "step", "--case", "TVSMC"]):
        rc, out, err = _run([*argv, "--out", str(tmp_path / "ro" / "x")], tmp_path)
        assert rc == 2 and out == ""
        assert err.startswith(f"tvsmc: error: {argv[0]}: --out {tmp_path / 'ro' / 'x'} cannot be written: ")
        assert "read-only" in err and "Errno" not in err


# ---------------------------------------------------------------- item 14: a non-ASCII file name
def test_non_ascii_write_name_is_transliterated_and_said(tmp_path):
    rc, out, err = _run(["scenarios", "--write", "step", "Müller.toml"], tmp_path)
    assert rc == 0
    assert 'name = "muller"' in (tmp_path / "Müller.toml").read_text()
    assert "warning" in err and "'muller'" in err


# ---------------------------------------------------------------- item 15: no \r frames in a log
@pytest.mark.parametrize("argv", [["compare", "c.toml", "--no-figures", "--out", "o"],
                                  ["simulate", "step", "--no-figures", "--out", "o"]])
def test_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path, monkeypatch, argv):
    """One progress helper for every command: no bar (so no \\r frames) into a log or a pipe."""
    import tqdm

    from test_compare import SMALL

    made = []

    class Bar(tqdm.tqdm):
        def __init__(self, *a, **k):
            made.append(k.get("desc"))
            super().__init__(*a, **k)

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    (tmp_path / "c.toml").write_text(SMALL)
    rc, out, err = _run(argv, tmp_path)   # stderr: a StringIO, not a terminal
    assert rc in (0, 1), err
    assert made == [] and "\r" not in err
