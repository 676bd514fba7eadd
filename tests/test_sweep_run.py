"""Sweeps on local threads: rows equal direct simulations, resume skips what is written, SIGKILL
loses no row and doubles none, a changed definition is refused, bad input exits 2 and writes
nothing, and the report's statistics are right on data with known answers."""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pd = pytest.importorskip("pandas")

from tvsmc import simulate, simulate_batch  # noqa: E402
from tvsmc.cli import main  # noqa: E402
from tvsmc.experiment_config import parse_scenario  # noqa: E402
from tvsmc.sweep import make_plan, read_results, run_sweep, to_pandas  # noqa: E402
from tvsmc.sweep.engines import LocalEngine  # noqa: E402
from tvsmc.sweep.question import answer_question  # noqa: E402
from tvsmc.sweep.sweep_report import sensitivity  # noqa: E402
from tvsmc.sweep.spec import MetricBound, Question  # noqa: E402

TOML = """
name = "tiny"
[simulation]
T = {T}
[metrics]
T = {T}
[controller]
tf = 0.8
[[cases]]
label = "TVSMC"
[sweep]
seed = 4
sampler = "lhs"
samples = {samples}
[[sweep.params]]
key = "plant.payload"
values = [0.0, 0.5]
[[sweep.params]]
key = "hardware.coulomb[0]"
dist = "uniform"
lo = 0.0
hi = 0.06
"""


def write(tmp_path, T=0.03, samples=3, name="s.toml"):
    p = tmp_path / name
    p.write_text(TOML.format(T=T, samples=samples))
    return p


def direct_metrics(run, T):
    """The run by another route: set the values in the document by hand, parse, simulate_batch."""
    doc = tomllib.loads(TOML.format(T=T, samples=1))
    doc.pop("sweep")
    doc["plant"] = {"payload": run["plant.payload"]}
    doc["hardware"] = {"coulomb": [run["hardware.coulomb[0]"], 0.006]}
    ex = parse_scenario(doc).cases[0].experiment
    br = simulate_batch([ex], T=T)[0]
    full = simulate(ex)  # u_cmd of the full-resolution run, for the command metrics
    return br, np.abs(full.u_cmd).max(axis=0)


def test_rows_equal_direct_simulations_and_resume_skips(tmp_path):
    cfg = write(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "--out", str(out), "--chunk", "2", "--json", "--workers", "2"]) == 0
    df = to_pandas(out)
    assert len(df) == 6 and df["key"].is_unique and list(df["index"]) == list(range(6))
    assert df["ok"].all() and (df["elapsed"] > 0).all()
    for _, row in df.iterrows():
        br, peak_cmd = direct_metrics(row, 0.03)
        for m, v in br.metrics.items():
            np.testing.assert_array_equal(row[[f"{m}_1", f"{m}_2"]].to_numpy(dtype=float), v)
        np.testing.assert_array_equal(row[["peak_command_1", "peak_command_2"]].to_numpy(dtype=float), peak_cmd)
        np.testing.assert_allclose(row[["limit_ratio_1", "limit_ratio_2"]].to_numpy(dtype=float),
                                   peak_cmd / np.array([3.82, 0.955]), rtol=1e-15)
    parts = sorted(p.name for p in (out / "runs").iterdir())
    assert len(parts) == 3 and all(p.startswith("part-") and p.endswith(".parquet") for p in parts)
    # the same command again: nothing to run, nothing written
    main(["sweep", str(cfg), "--out", str(out), "--json"])
    assert sorted(p.name for p in (out / "runs").iterdir()) == parts
    # lose one part: only its rows are re-run, and they come back equal
    lost = out / "runs" / parts[1]
    before = pd.read_parquet(lost)
    lost.unlink()
    plan = make_plan(tomllib.loads(cfg.read_text()), str(cfg))
    res = run_sweep(plan, out, LocalEngine(1), chunk=64)
    assert (res.n_skipped, res.n_run) == (4, 2)
    again = to_pandas(out)
    assert again["key"].is_unique and len(again) == 6
    cols = [c for c in before.columns if c != "elapsed"]
    pd.testing.assert_frame_equal(again[again["key"].isin(before["key"])][cols].reset_index(drop=True),
                                  before.sort_values("index")[cols].reset_index(drop=True))


def test_sigkill_loses_no_written_row_and_doubles_none(tmp_path):
    cfg = write(tmp_path, T=0.02, samples=60)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tvsmc.cli", "sweep", str(cfg), "--out", str(out), "--chunk", "1", "--workers", "2", "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs").is_dir() and len(list((out / "runs").glob("*.parquet"))) >= 5:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed = proc.returncode == -signal.SIGKILL
    written = pd.read_parquet(out / "runs")
    assert written["key"].is_unique  # every part file on disk is whole and none repeats a row
    assert main(["sweep", str(cfg), "--out", str(out), "--json"]) == 0
    df = to_pandas(out)
    assert len(df) == 120 and df["key"].is_unique and sorted(df["index"]) == list(range(120))
    assert not (out / ".tmp").exists()  # the unfinished part files of the killed run are gone
    # rows written before the kill are unchanged
    keep = [c for c in written.columns if c != "elapsed"]
    merged = written[keep].merge(df[keep], on="key", suffixes=("_a", "_b"))
    assert len(merged) == len(written)
    for c in keep:
        if c != "key":
            a, b = merged[f"{c}_a"], merged[f"{c}_b"]
            assert ((a == b) | (a.isna() & b.isna())).all(), c
    assert killed, "the sweep finished before it could be killed; make it longer"


def test_changed_definition_is_refused_or_written_beside(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path, samples=2)), "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    changed = write(tmp_path, samples=3, name="t.toml")
    assert main(["sweep", str(changed), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tvsmc: error: sweep: --out ") and "holds a different sweep" in err
    assert len(to_pandas(out)) == 4
    assert main(["sweep", str(changed), "--out", str(out), "--on-change", "beside", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["out"].startswith(str(out) + "-") and len(to_pandas(res["out"])) == 6


@pytest.mark.parametrize("edit, start", [
    (lambda t: t.replace('key = "plant.payload"', 'key = "plant.colour"'), "tvsmc: error: sweep: plant.colour"),
    (lambda t: t.replace("values = [0.0, 0.5]", "values = []"), "tvsmc: error: {cfg}: sweep.params[0].values = []"),
    (lambda t: t.replace("hi = 0.06", "hi = -0.06"), "tvsmc: error: {cfg}: sweep.params[1].lo"),
    (lambda t: t.replace('dist = "uniform"', 'dist = "normal"\nmean = 0.03\nstd = -1.0').replace("lo = 0.0\nhi = 0.06", ""),
     "tvsmc: error: {cfg}: sweep.params[1].std"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, edit, start):
    cfg = tmp_path / "s.toml"
    cfg.write_text(edit(TOML.format(T=0.03, samples=2)))
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(start.format(cfg=cfg)) and err.count("\n") == 1
    assert not out.exists()


def test_unreachable_scheduler_exits_2_and_writes_nothing(tmp_path, capsys):
    pytest.importorskip("distributed")
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    out = tmp_path / "out"
    rc = main(["sweep", str(write(tmp_path)), "--out", str(out), "--scheduler", f"tcp://127.0.0.1:{port}",
               "--scheduler-timeout", "1"])
    assert rc == 2
    assert capsys.readouterr().err.startswith(f"tvsmc: error: sweep: --scheduler tcp://127.0.0.1:{port}: cannot connect")
    assert not out.exists()


def test_a_folder_with_other_files_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["sweep", str(write(tmp_path)), "--out", str(out)]) == 2
    assert "holds no sweep" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_report_files_and_readers(tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path)), "--out", str(out), "--report", "--json"]) == 0
    rep = out / "report"
    assert {"report.html", "summary.json", "distributions.png", "sensitivity.png"} <= {p.name for p in rep.iterdir()}
    summ = json.loads((rep / "summary.json").read_text())
    assert summ["runs"] == 6 and summ["failed"] == 0 and summ["failure_rate"] == 0.0
    # the worst IAE run named in the report is the row with the largest IAE
    df = read_results(out).to_pandas()
    worst = summ["worst"]["iae"][0]
    assert worst["value"] == df[["iae_1", "iae_2"]].max(axis=1).max()
    assert df.loc[df["index"] == worst["index"], "plant.payload"].item() == worst["plant.payload"]
    import pyarrow.dataset as ds

    assert ds.dataset(out / "runs").count_rows() == 6


@pytest.mark.parametrize("reader", ["polars", "duckdb"])
def test_other_readers(tmp_path, reader):
    """The documented one-liners of docs/sweep.md (optional libraries: skipped when absent) read
    the same table as pyarrow (tvsmc.sweep.to_pandas) and pandas: every column, its values
    (exactly; NaN and inf where they are) and its dtype, rows matched by ``index``."""
    lib = pytest.importorskip(reader)
    out = tmp_path / "out"
    cfg = write(tmp_path)
    # the friction of joint 2 given, so that hardware.coulomb[0] can be swept (not a default)
    cfg.write_text(cfg.read_text() + "[hardware]\ncoulomb = [0.0, 0.006]\n")
    assert main(["sweep", str(cfg), "--out", str(out), "--json"]) == 0
    glob = str(out / "runs" / "*.parquet")
    if reader == "polars":
        df = lib.read_parquet(glob).to_pandas()
    else:
        df = lib.sql(f"SELECT * FROM read_parquet('{glob}')").df()
    ref = to_pandas(out)
    assert len(ref) == 6
    pq = pytest.importorskip("pyarrow.parquet")
    for other in (pd.read_parquet(out / "runs"), pq.read_table(out / "runs").to_pandas()):
        other = other.sort_values("index", ignore_index=True)
        pd.testing.assert_frame_equal(ref, other, check_exact=True)
    # the table itself: a row per run with its key, the swept values and the metrics per joint
    assert list(ref.columns[:5]) == ["key", "index", "case", "plant.payload", "hardware.coulomb[0]"]
    assert sorted(ref["index"]) == list(range(6)) and ref["key"].nunique() == 6
    assert str(ref["index"].dtype) == "int64" and ref["ok"].dtype == bool and ref["ok"].all()
    assert {str(ref[c].dtype) for c in ref.columns if c.endswith(("_1", "_2"))} == {"float64"}
    assert sorted(set(ref["plant.payload"])) == [0.0, 0.5] and ref["hardware.coulomb[0]"].between(0, 0.06).all()
    assert list(df.columns) == list(ref.columns)
    df = df.sort_values("index", ignore_index=True)
    assert {c: str(df[c].dtype) for c in df.columns} == {c: str(ref[c].dtype) for c in ref.columns}
    pd.testing.assert_frame_equal(df, ref, check_exact=True)


def test_sensitivity_is_a_rank_correlation():
    x = np.linspace(0.1, 2.0, 12)
    df = pd.DataFrame({"ok": True, "p": x, "q": np.ones(12), "iae_1": x ** 3, "iae_2": -np.exp(x)})
    rho = sensitivity(df, ["p", "q"], ["iae"])
    # a strictly increasing (decreasing) function of x has Spearman rho = +1 (-1) by definition
    assert rho.loc["p", "iae_1"] == pytest.approx(1.0) and rho.loc["p", "iae_2"] == pytest.approx(-1.0)
    assert np.isnan(rho.loc["q", "iae_1"])  # a constant parameter has no rank correlation


def test_question_finds_the_threshold_per_group():
    rows = []
    for tn in (0.4, 0.6):
        for tf in (0.3, 0.4, 0.5, 0.6):
            for m in (0.0, 0.5):
                need = 0.45 if tn == 0.4 else 0.35  # feasible from tf > need, at every payload
                rows.append({"ok": True, "tn": tn, "tf": tf, "m": m,
                             "limit_ratio_1": 0.5, "limit_ratio_2": 0.9 if tf > need or m == 0.0 else 1.2})
    df = pd.DataFrame(rows)
    q = Question("tf", ("tn",), (MetricBound("limit_ratio", 1.0),))
    ans = answer_question(df, q)
    assert [g["answer"] for g in ans["groups"]] == [0.5, 0.4]
    assert ans["best"]["per"] == {"tn": 0.6} and all(g["threshold"] for g in ans["groups"])
    # a point with fewer rows than planned is not declared feasible
    short = answer_question(df.drop(index=df.index[(df.tn == 0.6) & (df.tf == 0.4) & (df.m == 0.5)]), q,
                            {(tn, tf): 2 for tn in (0.4, 0.6) for tf in (0.3, 0.4, 0.5, 0.6)})
    assert [g["answer"] for g in short["groups"]] == [0.5, 0.5]


def test_to_pandas_of_a_result_and_of_a_batch():
    from tvsmc import scenarios

    ex = scenarios.load("step").case("TVSMC").experiment
    import dataclasses

    from tvsmc import SimulationConfig

    ex = dataclasses.replace(ex, config=SimulationConfig(T=0.01, record_every=1))
    res = simulate(ex)
    df = to_pandas(res)
    assert len(df) == len(res.t)
    np.testing.assert_array_equal(df["u_cmd_2"], res.u_cmd[:, 1])
    np.testing.assert_array_equal(df["sigma_1"], res.sigma[:, 0])
    bdf = to_pandas(simulate_batch([ex, ex], T=0.01))
    assert list(bdf["index"]) == [0, 1] and bdf["ok"].all()
    assert bdf.loc[0, "iae_1"] == res.metrics(T=0.01)["iae"][0]
    with pytest.raises(ValueError, match=r"^to_pandas: obj = int"):
        to_pandas(3)


def test_question_end_to_end(tmp_path):
    """The report's answer equals a direct pandas reading of the rows."""
    p = tmp_path / "q.toml"
    p.write_text("""
name = "q"
[simulation]
T = 0.05
[metrics]
T = 0.05
[[cases]]
label = "TVSMC"
[sweep]
[[sweep.params]]
key = "controller.tf"
values = [0.3, 0.5, 0.8]
[[sweep.params]]
key = "plant.payload"
values = [0.0, 0.5]
[sweep.question]
minimise = "controller.tf"
constraints = [{ metric = "peak_command", max = 2.0 }]
""")
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out), "--report", "--json"]) == 0
    summ = json.loads((out / "report" / "summary.json").read_text())
    df = to_pandas(out)
    worst = df.assign(w=df[["peak_command_1", "peak_command_2"]].max(axis=1)).groupby("controller.tf")["w"].max()
    feasible = [tf for tf, w in worst.items() if w <= 2.0]
    expect = min(feasible) if feasible else None
    assert expect == 0.5  # 0.3 needs 3.47 N m on joint 1 (at 0.5 kg), 0.5 needs 1.93
    assert summ["answer"]["groups"][0]["answer"] == expect
    assert (out / "report" / "question.png").exists()


def test_a_key_added_to_the_schema_sweeps_with_no_change(tmp_path):
    """hardware.delay_periods came with the hardware refactor; the sweep takes it as any key."""
    doc = tomllib.loads(TOML.format(T=0.02, samples=1))
    doc["sweep"] = {"params": [{"key": "hardware.delay_periods", "values": [0, 1, 3]}]}
    plan = make_plan(doc)
    assert [r.overrides["hardware.delay_periods"] for r in plan.runs] == [0, 1, 3]
    assert plan.value_types == {"hardware.delay_periods": "int"}
    res = run_sweep(plan, tmp_path / "out", LocalEngine(1))
    df = to_pandas(tmp_path / "out")
    assert res.n_run == 3 and df["ok"].all()
    for _, row in df.iterrows():  # each row is the run with that delay, parsed and simulated directly
        d = tomllib.loads(TOML.format(T=0.02, samples=1))
        d.pop("sweep")
        d["hardware"] = {"delay_periods": int(row["hardware.delay_periods"])}
        br = simulate_batch([parse_scenario(d).cases[0].experiment], T=0.02)[0]
        assert row["iae_1"] == br.metrics["iae"][0] and row["iae_2"] == br.metrics["iae"][1]
    assert df["iae_1"].nunique() == 3


def test_a_sweep_killed_before_its_manifest_can_start_again(tmp_path):
    out = tmp_path / "out"
    for name in ("runs", ".tmp"):
        (out / name).mkdir(parents=True)
    (out / ".lock").write_text("")
    assert main(["sweep", str(write(tmp_path, samples=1)), "--out", str(out), "--json"]) == 0
    assert len(to_pandas(out)) == 2


def test_rows_of_other_configurations_are_refused(tmp_path, capsys):
    """Same document, other merged configurations (as after an upgrade that changes a default)."""
    cfg = write(tmp_path, samples=1)
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "--out", str(out), "--json"]) == 0
    import pyarrow.parquet as pq

    part = next((out / "runs").glob("*.parquet"))
    t = pq.read_table(part)
    t = t.set_column(0, "key", pa.array(["0" * 64] + t.column("key").to_pylist()[1:]))
    pq.write_table(t, part)
    capsys.readouterr()
    assert main(["sweep", str(cfg), "--out", str(out)]) == 2
    assert "holds 1 rows whose configuration this sweep does not plan" in capsys.readouterr().err
