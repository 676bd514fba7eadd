"""``tvsmc warm`` / :func:`tvsmc.warm.warm`: after it, the same parts run without compiling.

Checked in fresh interpreters with an empty ``NUMBA_CACHE_DIR``: warm the ``step`` scenario,
then a new process runs the scenario's full 1 s case and numba's own counters of the loop
(``run_closed_loop.stats``) show cache hits and no miss; a second ``warm`` returns at once (its
stamp); a name that is not a built-in is a one-line error with exit status 2.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tvsmc.cli import main
from tvsmc.warm import jobs


def _py(code: str, cache) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr
    return p.stdout.strip().splitlines()[-1]


def test_distinct_combinations_of_the_builtins():
    # step: REA-GSMC and TVSMC are one law type (the forcing is data): one combination
    todo, skipped = jobs(["step"])
    assert [(n, i) for n, i, _ in todo] == [("step", 0)] and skipped == []
    # compare: one case per law, and the two GSMC cases (TVSMC, REA-GSMC) share a type (the forcing
    # is data): one combination per law type, counted here from the scenario file's own cases
    import tomllib
    from importlib.resources import files
    doc = tomllib.loads(files("tvsmc.scenarios").joinpath("compare.toml").read_text())
    laws = [case["controller"]["type"] for case in doc["cases"]]
    assert laws.count("gsmc") == 2
    todo, _ = jobs(["compare"])
    assert len(todo) == len(set(laws)) == len(laws) - 1
    assert len({label for _, _, label in todo}) == len(todo)


def test_warm_then_a_new_process_compiles_nothing(tmp_path):
    out = json.loads(_py("import json; from tvsmc.warm import warm; print(json.dumps(warm(['step'], workers=1)))",
                         tmp_path))
    assert out["combinations"] == 1 and not out["already_warm"]
    again = json.loads(_py("import json; from tvsmc.warm import warm; print(json.dumps(warm(['step'], workers=1)))",
                           tmp_path))
    assert again["already_warm"] and again["combinations"] == 0
    stats = _py(
        "import json\n"
        "from tvsmc import scenarios, simulate\n"
        "from tvsmc.sim.kernel import run_closed_loop\n"
        "res = simulate(scenarios.load('step').cases[1].experiment)\n"
        "s = run_closed_loop.stats\n"
        "print(json.dumps([str(res.status), sum(s.cache_hits.values()), sum(s.cache_misses.values()), res.t.size]))",
        tmp_path)
    status, hits, misses, size = json.loads(stats)
    assert status == "ok" and size > 12000     # the full run, not the warm-up's four periods
    assert hits >= 1 and misses == 0


def test_unknown_name_is_a_named_error(capsys):
    assert main(["warm", "no_such_scenario"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tvsmc: error: warm: scenario 'no_such_scenario' is invalid: must be one of")
    assert "\n" not in err


@pytest.mark.parametrize("workers", ["0", "-1"])
def test_bad_workers_is_a_named_error(capsys, workers):
    assert main(["warm", "step", "--workers", workers]) == 2
    assert "workers = " in capsys.readouterr().err


def _record_jobs(monkeypatch, tmp_path):
    """warm() into a cache folder of its own, with each combination's compile recorded, not run."""
    import numba

    import tvsmc.warm as wm
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    ran = []
    monkeypatch.setattr(wm, "_run_job", lambda name, i, step=True: (ran.append((name, i, step)), (name, i, 0.0))[1])
    return wm, ran


def test_a_warm_up_of_every_builtin_covers_each_one(monkeypatch, tmp_path):
    wm, ran = _record_jobs(monkeypatch, tmp_path)
    out = wm.warm(["step"], workers=1, step=False)
    assert not out["already_warm"] and ran == [("step", 0, False)]
    ran.clear()
    out = wm.warm(["payload"], workers=1, step=False)    # another name's stamp does not cover payload
    assert not out["already_warm"] and ran and {n for n, _, _ in ran} == {"payload"}
    ran.clear()
    every = wm.warm(None, workers=1, step=False)           # every built-in, without the Python step
    assert every["combinations"] == len(ran) == len(wm.jobs()[0])
    # the chattering study's estimators (differentiator, observer) are in no other built-in
    assert {"chattering", "compare", "compare_ur5"} <= {n for n, _, _ in ran}
    assert wm.jobs(["compare_promise"])[1] == []          # its [promise] table is not read as cases
    ran.clear()
    for name in ("tf", "compare"):
        assert wm.warm([name], workers=1, step=False)["already_warm"]
    assert ran == []
    # ... but not a warm-up that also wants the Python step
    assert not wm.warm(["tf"], workers=1, step=True)["already_warm"]
    assert ran and all(step for _, _, step in ran)


def test_reproduce_warms_its_builtins_first_on_its_workers(monkeypatch, tmp_path, capsys):
    import tvsmc.warm as wm
    calls = []

    def fake_warm(names, workers=None, step=True, progress=None, force=False):
        calls.append((list(names), workers, step))
        return {"combinations": 0, "skipped": [], "seconds": 0.0, "already_warm": True}

    monkeypatch.setattr(wm, "warm", fake_warm)
    assert main(["reproduce", "step", "--warm-workers", "2", "--no-figures", "--out", str(tmp_path / "r")]) == 0
    assert calls == [(["step"], 2, False)]
    calls.clear()
    assert main(["reproduce", "step", "--warm-workers", "1", "--no-figures", "--out", str(tmp_path / "s")]) == 0
    assert calls == []                                      # one worker: the runs compile as they go
    assert main(["reproduce", "step", "--warm-workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "--warm-workers = 0 is invalid" in err and calls == []
