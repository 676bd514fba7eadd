"""Issue 18, outputs a person reads (items 16-20): the figures and tables, checked on what they
show (axes, lines, legends, limits), each test failing before its fix. The PNGs were also looked at."""

from __future__ import annotations

import io
from contextlib import redirect_stdout
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from tvsmc import plotting  # noqa: E402


def _fake(n, tf, e_end=2e-3, T=1.0, N=2001, grow=0.0):
    """A run whose joint errors reach e_end at tf (and drift by ``grow`` after it)."""
    t = np.linspace(0.0, T, N)
    shape = np.where(t < tf, np.cos(0.5 * np.pi * t / tf) ** 2, 0.0)
    e = np.column_stack([-(1.0 - e_end) * shape - e_end - grow * np.clip(t - tf, 0, None) * (j + 1) for j in range(n)])
    return SimpleNamespace(t=t, e=e, u=np.ones((N, n)), diagnostics={"sigma": np.zeros((N, n))}, config={})


def _lines_x0(ax):
    return [float(np.min(ln.get_xdata())) for ln in ax.lines if len(ln.get_xdata()) > 2]


# ---------------------------------------------------------------- item 16: tf.png
def test_magnified_panel_shows_each_case_from_its_own_tf_and_legends_agree():
    runs = [_fake(2, tf) for tf in (0.6, 0.8, 1.0)]
    fig, axes = plotting.plot_results(runs, ["tf = 0.6 s", "tf = 0.8 s", "tf = 1.0 s"], tf=[0.6, 0.8, 1.0],
                                      case_tf=[0.6, 0.8, 1.0])
    try:
        starts = _lines_x0(axes[3, 0])
        assert starts[0] == pytest.approx(0.6, abs=1e-3) and starts[1] == pytest.approx(0.8, abs=1e-3)
        assert axes[3, 0].get_xlim()[0] == pytest.approx(0.6)      # the window opens at the first tf
        top = [t.get_text() for t in axes[0, 0].get_legend().get_texts() if "dotted" in t.get_text()]
        low = [t.get_text() for t in axes[3, 0].get_legend().get_texts() if "dotted" in t.get_text()]
        assert top == low == ["tf = 0.6 / 0.8 / 1 s (dotted)"]
        assert "end of run" in axes[3, 0].get_title()              # tf = 1 s: nothing after it, and said so
    finally:
        plt.close(fig)


# ---------------------------------------------------------------- item 17: ur5.png for 6 and 7 joints
@pytest.mark.parametrize("n", [6, 7])
def test_many_joints_keep_legible_panels_and_nothing_clipped(n):
    runs = [_fake(n, 0.8, grow=0.01), _fake(n, 0.8, e_end=-1e-3)]
    fig, axes = plotting.plot_results(runs, ["a", "b"], tf=[0.8], case_tf=[0.8, 0.8])
    try:
        assert axes.shape == (4, n)                                 # axes[quantity, joint] as before
        w, h = fig.get_size_inches()
        cols = len({round(ax.get_position().x0, 3) for ax in fig.axes})
        assert cols <= 4 and w / cols >= 3.5 and h / (fig.axes.__len__() / cols) >= 2.0   # inches per panel
        for j in range(n):                                          # the magnified view clips no curve
            lo, hi = axes[3, j].get_ylim()
            for ln in axes[3, j].lines:
                y = np.asarray(ln.get_ydata(), dtype=float)
                if y.size > 2:
                    assert lo <= y.min() and y.max() <= hi, (j, y.min(), y.max(), lo, hi)
    finally:
        plt.close(fig)


# ---------------------------------------------------------------- item 18: comparison outputs
@pytest.fixture(scope="module")
def small_comparison(tmp_path_factory):
    from test_compare import SMALL

    from tvsmc.compare import load_comparison, run_comparison, write_comparison

    scn, cfg = load_comparison(SMALL)
    comp = run_comparison(scn, cfg)
    out = tmp_path_factory.mktemp("cmp")
    return comp, write_comparison(comp, out)


def test_comparison_outputs_have_units_limits_and_an_html_report(small_comparison):
    from tvsmc.compare import figure, table_rows

    comp, paths = small_comparison
    head = paths["csv"].read_text().splitlines()[0].split(",")
    assert "iae [rad s]" in head and "energy [N^2 m^2 s]" in head and "peak_torque [N m]" in head
    cols, _ = table_rows(comp)
    assert "IAE [rad s]" in cols and "ITAE [rad s^2]" in cols and "final abs(e) [rad]" in cols
    page = paths["html"].read_text()
    assert page.startswith("<!DOCTYPE html>") and "data:image/png;base64," in page and "PASS" in page
    fig, axes = figure(comp)
    try:
        lim = np.asarray(comp.scenario.cases[0].experiment.hardware.torque_limit, dtype=float)
        ys = {round(float(ln.get_ydata()[0]), 6) for ln in axes[1, 0].lines if len(set(ln.get_ydata())) == 1}
        assert round(float(lim[0]), 6) in ys and round(-float(lim[0]), 6) in ys   # +-limit lines in the torque panel
        assert fig._suptitle.get_text().count(":") <= 1
    finally:
        plt.close(fig)


def test_a_law_that_cannot_be_tuned_is_marked_in_the_figure(small_comparison):
    import dataclasses

    from tvsmc.compare import figure

    comp, _ = small_comparison
    laws = tuple(dataclasses.replace(law, tuned=False, jump=(1.0, 0.5, 1.1, 0.1)) if law.label == "REA" else law
                 for law in comp.laws)
    fig, axes = figure(dataclasses.replace(comp, laws=laws))
    try:
        texts = [t.get_text() for t in axes[0, 0].get_legend().get_texts()]
        assert "REA (no gain settles at the target)" in texts and "TVSMC" in texts
    finally:
        plt.close(fig)


# ---------------------------------------------------------------- item 20: circle.png, design --plot, tables
def test_circle_figure_marks_the_transient_and_the_claim_threshold():
    from tvsmc import scenarios

    scn = scenarios.load("circle")
    ref = scn.cases[0].experiment.reference
    t = np.linspace(0.0, 2.0, 401)
    q = ref.sample(t)[0]
    run = SimpleNamespace(t=t, q=q, e=np.zeros_like(q), u=np.zeros_like(q), diagnostics={}, config={})
    fig, axes = plotting.plot_circle([run], ["ref"], ref, 0.25, 0.25, transient=1.0, threshold=1e-3)
    try:
        xs = [ln.get_xdata()[0] for ln in axes[0, 1].lines if len(set(ln.get_xdata())) == 1]
        ys = [ln.get_ydata()[0] for ln in axes[0, 1].lines if len(set(ln.get_ydata())) == 1]
        assert 1.0 in xs and 1e-3 in ys
        texts = [x.get_text() for x in axes[0, 1].get_legend().get_texts()]
        assert any("transient" in x for x in texts) and any("1 mm" in x for x in texts)
    finally:
        plt.close(fig)


def test_reproduce_passes_the_circle_scenario_threshold_and_transient(monkeypatch):
    from tvsmc import reproduce, scenarios

    seen = {}

    def fake(*a, **k):
        seen.update(k)
        raise RuntimeError("stop")

    monkeypatch.setattr(plotting, "plot_circle", fake)
    scn = scenarios.load("circle")
    case = SimpleNamespace(result=SimpleNamespace(t=np.zeros(3), decimate=lambda k: None), label="x")
    with pytest.raises(RuntimeError):
        reproduce._figure(SimpleNamespace(scenario=scn, cases=(case,) * len(scn.cases)))
    claim = next(c for c in scn.claims if c.type == "contour_error")
    assert seen["threshold"] == claim.params["max"] and seen["transient"] == scn.cases[0].settings["metrics"]["contour_after"]


def test_design_plot_title_carries_the_parameters(tmp_path, monkeypatch):
    from tvsmc.cli import main

    seen = {}
    real = plotting.plot_ideal

    def spy(*a, **k):
        seen.update(k)
        return real(*a, **k)

    monkeypatch.setattr(plotting, "plot_ideal", spy)
    assert main(["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--plot", str(tmp_path / "d.png")]) == 0
    assert "c = 10 1/s" in seen["title"] and "e0 = -1 rad" in seen["title"]


def test_console_table_stays_aligned_for_long_labels():
    from tvsmc.cli.simulate import print_outcomes

    joint = {k: 1.0 for k in ("iae", "itae", "settling_time", "peak_torque", "final_error")}
    cases = [SimpleNamespace(label=lab, status="ok", diverging="", joints=(joint,))
             for lab in ("a", "a case label much longer than sixteen")]
    o = SimpleNamespace(name="x", scenario=SimpleNamespace(title="t", kind="closed_loop"), cases=cases, claims=())
    buf = io.StringIO()
    with redirect_stdout(buf):
        print_outcomes([o], None, 0.0)
    rows = [ln for ln in buf.getvalue().splitlines() if ln.startswith("  ") and "1" in ln and "case" not in ln]
    head = next(ln for ln in buf.getvalue().splitlines() if ln.lstrip().startswith("case"))
    assert len({len(r) for r in rows}) == 1 and len(rows[0]) == len(head)
