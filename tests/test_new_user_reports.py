"""Issue 18 item 19: sweep and tune reports a person reads (no overflow, units and axis labels,
the tune objective in its figure, the best design as a table); each failed before its fix."""

from __future__ import annotations

import io
import re
from contextlib import redirect_stderr, redirect_stdout

import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("optuna")

from tvsmc.cli import main  # noqa: E402

BASE = """
name = "tiny"
[simulation]
T = 0.05
[metrics]
T = 0.05
[[cases]]
label = "TVSMC"
"""
SWEEP = BASE + """
[sweep]
[[sweep.params]]
key = "plant.payload"
values = [0.1, 0.3]
[[sweep.params]]
key = "controller.tf"
values = [0.6, 0.9]
"""
TUNE = BASE + """
[tune]
trials = 3
objectives = [{ key = "controller.tf" }]
constraints = [{ metric = "limit_ratio", max = 1.0 }]
[[tune.space]]
key = "controller.tf"
lo = 0.3
hi = 1.2
"""


def _cli(argv):
    with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()) as err:
        rc = main(argv)
    assert rc == 0, err.getvalue()


def test_sweep_report_tables_do_not_overflow_and_carry_units(tmp_path, monkeypatch):
    import matplotlib.figure

    labels = []
    real = matplotlib.figure.Figure.savefig

    def spy(fig, *a, **k):
        labels.extend((ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if ax.patches)   # histograms
        return real(fig, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    (tmp_path / "s.toml").write_text(SWEEP)
    _cli(["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--report", "--workers", "1"])
    page = (tmp_path / "o" / "report" / "report.html").read_text()
    assert page.count("<table") == page.count("<div class='wide'><table") > 0     # every table scrolls inside
    assert "overflow-x:auto" in page
    assert "iae_1 [rad s]" in page and "peak_torque_1 [N m]" in page            # units in the tables
    assert labels and all(y == "runs" and re.search(r"\[.+\]$", x) for x, y in labels), labels


def test_tune_report_shows_the_objective_and_a_best_design_table(tmp_path, monkeypatch):
    import matplotlib.figure

    seen = []
    real = matplotlib.figure.Figure.savefig

    def spy(fig, *a, **k):
        seen.extend(ax.get_ylabel() for ax in fig.axes)
        return real(fig, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    (tmp_path / "t.toml").write_text(TUNE)
    _cli(["tune", str(tmp_path / "t.toml"), "--out", str(tmp_path / "o"), "--workers", "1"])
    assert "objective: controller.tf" in seen                                     # the Pareto figure's axis
    page = (tmp_path / "o" / "report.html").read_text()
    assert "<pre>" not in page and "<h3>Best design</h3><table>" in page
    assert "<td>controller.tf</td>" in page and "worst IAE [rad s]" in page
