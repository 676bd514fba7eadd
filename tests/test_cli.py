"""The command line: output format, JSON schema, exit status 2 on bad input."""

import json
import subprocess
import sys

import pytest

from tvsmc.cli import main


def test_design_table(capsys):
    assert main(["design", "--c", "10", "--e0", "-1", "--de0", "0", "--tf", "0.8", "--tn", "0.2", "0.4", "0.6"]) == 0
    out = capsys.readouterr().out
    assert "alpha" in out and "0.400000" in out and len(out.strip().splitlines()) == 5


def test_design_json_schema(capsys):
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.2", "0.4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    keys = {"c", "e0", "de0", "tf", "tn", "alpha", "iae", "itae", "peak_f", "peak_error_accel"}
    assert [set(d) for d in data["designs"]] == [keys, keys]
    assert data["designs"][1]["tn"] == 0.4


def test_design_plot(tmp_path):
    out = tmp_path / "fig.png"
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.2", "0.4", "--plot", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_inverse_design_cli(capsys):
    assert main(["design", "--c", "10", "--e0", "-1", "--max-error-accel", "30", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["designs"][0]
    assert d["peak_error_accel"] <= 30 and d["tf"] == pytest.approx(1.0505, abs=1e-3)
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--max-error-accel", "1"]) == 2
    assert "no switching time" in capsys.readouterr().err


@pytest.mark.parametrize("args,needle", [
    (["--tf", "0.8", "--tn", "0.9"], "tn = 0.9"),
    (["--tf", "-1", "--tn", "0.1"], "tf = -1.0"),
    (["--tf", "0.8", "--tn", "nan"], "tn = nan"),
])
def test_bad_input_exit_2_no_traceback(args, needle):
    proc = subprocess.run([sys.executable, "-m", "tvsmc.cli", "design", "--c", "10", "--e0", "-1", *args],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_unwritable_destination_names_the_file(tmp_path, capsys):
    target = tmp_path / "no_dir_here" / "sub"
    target.parent.write_text("a file, not a folder")
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.4", "--plot", str(target / "f.png")]) == 2
    err = capsys.readouterr().err
    assert f"cannot write {target / 'f.png'}" in err and ".tmp-" not in err
