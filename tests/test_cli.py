"""The command line: output format, JSON schema, exit status 2 on bad input."""

import io
import json
import subprocess
import sys

import numpy as np
import pytest

from tvsmc.cli import common, main


def _rows(out):
    """The numeric rows of the design table."""
    return [[float(x) for x in line.split()] for line in out.strip().splitlines()[2:]]


def test_design_table(capsys):
    assert main(["design", "--c", "10", "--e0", "-1", "--de0", "0", "--tf", "0.8", "--tn", "0.2", "0.4", "0.6"]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    assert len(lines) == 5
    # every quantity carries its unit (issue 9, item 15)
    for head in ("tf [s]", "tn [s]", "alpha [rad/s]", "IAE [rad s]", "ITAE [rad s^2]", "peak|f| [rad/s]",
                 "peak|e''| [rad/s^2]"):
        assert head in lines[1]
    rows = _rows(out)
    assert [r[1] for r in rows] == [0.2, 0.4, 0.6] and all(r[0] == 0.8 for r in rows)
    # peak |f| = |k| = |de0 + c e0| = 10 here: f(0) = k (condition C1) and f stays between k and 0
    assert all(r[5] == 10.0 for r in rows)


def test_design_prints_significant_digits(capsys):
    """tf = 1e-12 s printed as 0.000000 with fixed decimals (issue 9, item 8)."""
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "1e-12"]) == 0
    (row,) = _rows(capsys.readouterr().out)
    assert row[0] == 1e-12 and row[1] == 5e-13  # tn = tf / 2, read back from the table


@pytest.mark.parametrize("token,value", [("-1e6", -1e6), ("-1E+2", -100.0), ("-2.5e-1", -0.25), ("-.5", -0.5)])
def test_negative_numbers_parse(capsys, token, value):
    """``--e0 -1e6`` failed in argparse ("expected one argument"); only ``--e0=-1e6`` worked (item 7)."""
    assert main(["design", "--c", "10", "--e0", token, "--tf", "0.8", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["designs"][0]["e0"] == value


def test_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"tvsmc {version('tvsmc')}"  # the installed distribution's


@pytest.mark.parametrize("cmd", [["design", "--c", "1", "--e0", "1", "--tf", "1"], ["reproduce", "fig1"],
                                 ["simulate", "x.toml"], ["scenarios"]])
def test_unknown_flag_names_the_sub_command(capsys, cmd):
    """An unknown flag of a sub-command showed the top-level usage (item 11)."""
    assert main([*cmd, "--bogus"]) == 2
    err = capsys.readouterr().err
    assert err == f"tvsmc: error: {cmd[0]}: unrecognized arguments: --bogus (see: tvsmc {cmd[0]} --help)\n"


def test_design_json_schema(capsys):
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.2", "0.4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    keys = {"c", "e0", "de0", "tf", "tn", "alpha", "iae", "itae", "peak_f", "peak_error_accel"}
    assert [set(d) for d in data["designs"]] == [keys, keys]
    assert data["designs"][1]["tn"] == 0.4


def test_design_plot(tmp_path, capsys, monkeypatch):
    """The written PNG is the figure (size, not blank, both curves drawn) and the figure shows the
    two designs: e(0) = e0, e(t) = 0 for t >= tf and f(0) = de0 + c e0 (spec section 4)."""
    from figure_checks import FigureSpy, check_png, data_lines

    spy = FigureSpy(monkeypatch)
    out = tmp_path / "fig.png"
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.2", "0.4", "--plot", str(out)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"wrote {out}"
    fig = spy.figure(out)
    check_png(out, fig, colours=("C0", "C1"))
    ax_e, ax_f, ax_zoom = fig.axes[:3]
    labels = ["tf = 0.8 s, tn = 0.2 s", "tf = 0.8 s, tn = 0.4 s"]
    for ax in (ax_e, ax_f, ax_zoom):
        assert [ln.get_label() for ln in data_lines(ax)] == labels
    for ln_e, ln_f, ln_z in zip(data_lines(ax_e), data_lines(ax_f), data_lines(ax_zoom)):
        t, e = ln_e.get_xdata(), ln_e.get_ydata()
        assert t[0] == 0.0 and t[-1] >= 0.8 and e[0] == pytest.approx(-1.0, abs=1e-12)
        assert np.abs(e[t >= 0.8]).max() < 1e-9 and np.abs(e[t < 0.7]).min() > 1e-6
        assert ln_f.get_ydata()[0] == pytest.approx(0.0 + 10 * -1.0, abs=1e-12)     # k = de0 + c e0
        assert np.abs(ln_f.get_ydata()[ln_f.get_xdata() > 0.8]).max() < 1e-12
        tz, ez = ln_z.get_xdata(), ln_z.get_ydata()                                 # mrad, around tf
        assert tz[0] < 0.8 < tz[-1] and np.abs(ez[tz >= 0.8]).max() < 1e-6 and np.abs(ez[0]) > 1e-3
    e1, e2 = (ln.get_ydata() for ln in data_lines(ax_e))
    assert np.abs(e1 - e2).max() > 0.05                                              # two designs


def test_design_plot_says_which_folders_it_created(tmp_path, capsys):
    """--plot /missing/dir/x.png created folders silently and printed nothing (item 6)."""
    out = tmp_path / "a" / "b" / "fig.png"
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--plot", str(out), "--json"]) == 0
    cap = capsys.readouterr()
    json.loads(cap.out)  # stdout stays one JSON object
    assert cap.err == f"wrote {out} (created {tmp_path / 'a'}, {tmp_path / 'a' / 'b'})\n"


def test_design_plot_legend_has_units(tmp_path, monkeypatch):
    from tvsmc import plotting

    seen = {}
    orig = plotting.plot_ideal

    def spy(fns, labels, **kw):
        seen["labels"] = list(labels)
        return orig(fns, labels, **kw)

    monkeypatch.setattr(plotting, "plot_ideal", spy)
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.2", "--plot", str(tmp_path / "f.png")]) == 0
    assert seen["labels"] == ["tf = 0.8 s, tn = 0.2 s"]


def _peak_e_dd_numeric(tf, tn):
    """max |e''| of the closed form by central second differences on a 2e5-point grid.

    An independent route to the peak (tvsmc.design uses the analytic e'' and a bounded
    optimiser); the difference error is O(h^2 max |e''''|), below 1e-3 rad/s^2 here.
    """
    from tvsmc import TimeVaryingForcing

    fn = TimeVaryingForcing(10.0, -1.0, 0.0, tf, tn)
    t = np.linspace(0.0, tf, 200_001)
    h = t[1] - t[0]
    e = fn.error(t)
    return float(np.max(np.abs(e[2:] - 2 * e[1:-1] + e[:-2]) / h**2))


def test_inverse_design_cli(capsys):
    """The smallest tf meeting peak |e''| <= 30 rad/s^2: feasible, and 1 ms less is not."""
    assert main(["design", "--c", "10", "--e0", "-1", "--max-error-accel", "30", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["designs"][0]
    assert d["tn"] == pytest.approx(0.5 * d["tf"], rel=1e-12)
    assert _peak_e_dd_numeric(d["tf"], d["tn"]) <= 30 + 1e-3
    assert _peak_e_dd_numeric(d["tf"] - 1e-3, 0.5 * (d["tf"] - 1e-3)) > 30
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
    cap = capsys.readouterr()
    assert f"cannot write {target / 'f.png'}" in cap.err and ".tmp-" not in cap.err
    assert cap.out == ""  # the table is not printed when the figure cannot be written


# ---------------------------------------------------------------- progress bar: a terminal only
def test_progress_bar_not_in_logs(tmp_path):
    """Through a pipe (a log), no tqdm frames: the bar wrote \\r frames into logs (item 11)."""
    proc = subprocess.run([sys.executable, "-m", "tvsmc.cli", "reproduce", "tn", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0
    assert "\r" not in proc.stderr
    # on a cache that does not hold the loop yet, the compile's own lines, and nothing else
    assert all(line.startswith("tvsmc: compiled ") for line in proc.stderr.splitlines()), proc.stderr


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_on_a_terminal(tmp_path, monkeypatch):
    """On a terminal the bar draws \\r frames; the delay is set to 0 so that a fast machine, which
    runs ``tn`` in under the default 1 s, still shows it."""
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.setattr(common, "PROGRESS_DELAY_S", 0.0)
    assert main(["reproduce", "tn", "--out", str(tmp_path)]) == 0
    assert "\r" in term.getvalue() and "tvsmc:" in term.getvalue()


def test_progress_bar_waits_for_its_delay(tmp_path, monkeypatch):
    """A command that ends before the delay leaves nothing on the terminal (no flash of a bar)."""
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.setattr(common, "PROGRESS_DELAY_S", 1e6)
    assert main(["reproduce", "tn", "--out", str(tmp_path)]) == 0
    assert "\r" not in term.getvalue() and "it/s" not in term.getvalue()
    # on a cache that does not hold the loop yet, the compile's own lines, and nothing else
    assert all(line.startswith("tvsmc: compiled ") for line in term.getvalue().splitlines()), term.getvalue()
