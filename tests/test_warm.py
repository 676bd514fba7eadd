"""``tvsmc warm`` / :func:`tvsmc.warm.warm`: after it, the same parts run without compiling.

Checked in fresh interpreters with an empty ``NUMBA_CACHE_DIR``: warm a user's two experiments
(one with a plug-in law) on two processes and the ``step`` scenario, then a new process runs the
scenario's full 1 s case and the plug-in's, and numba's own counters of the loop
(``kernel.COMPILED``'s ``.stats``) show cache hits and no miss; a second ``warm`` returns at once (its
stamp); a name that is not a built-in is a one-line error with exit status 2. ``tvsmc simulate``
and ``tvsmc compare`` warm a file's combinations first when there are two or more
(:func:`tvsmc.cli.common.warm_cases`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from tvsmc.cli import main
from tvsmc.warm import jobs


def _py(code: str, cache, env: dict | None = None) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), **(env or {}))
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


PLUGINS = Path(__file__).resolve().parent / "plugins"

_WARM_MIXED = """
import json, sys
import scaled_pd
from tvsmc import scenarios
from tvsmc.experiment_config import parse_scenario
from tvsmc.warm import warm_experiments
mine = parse_scenario({"name": "m", "simulation": {"T": 0.01}, "metrics": {"T": 0.01},
                       "controller": {"type": "scaled_pd"}, "cases": [{"label": "mine"}]}).cases[0].experiment
step = scenarios.load("step").cases[0].experiment
print(json.dumps(warm_experiments([("step", step), ("mine", mine)], workers=2)))
"""


def test_warm_then_a_new_process_compiles_nothing(tmp_path):
    """A user's experiments (one of them a plug-in law, imported by name in the workers) compile on
    two processes; then the built-in warm-up of the same parts, and a new process runs both."""
    env = {"PYTHONPATH": os.pathsep.join([str(PLUGINS), *sys.path])}   # the workers import scaled_pd by name
    mixed = json.loads(_py(_WARM_MIXED, tmp_path / "cache", env))
    assert mixed["combinations"] == 2 and not mixed["already_warm"]
    again = json.loads(_py(_WARM_MIXED, tmp_path / "cache", env))
    assert again["already_warm"] and again["combinations"] == 0     # the two combinations' stamps
    out = json.loads(_py("import json; from tvsmc.warm import warm; print(json.dumps(warm(['step'], workers=1)))",
                         tmp_path / "cache"))
    assert out["combinations"] == 1 and not out["already_warm"]      # its own stamp: a load from the cache
    again = json.loads(_py("import json; from tvsmc.warm import warm; print(json.dumps(warm(['step'], workers=1)))",
                           tmp_path / "cache"))
    assert again["already_warm"] and again["combinations"] == 0
    stats = _py(
        "import json\n"
        "import scaled_pd\n"
        "from tvsmc import scenarios, simulate\n"
        "from tvsmc.experiment_config import parse_scenario\n"
        "from tvsmc.sim.kernel import COMPILED\n"
        "res = simulate(scenarios.load('step').cases[1].experiment)\n"
        "mine = parse_scenario({'name': 'm', 'simulation': {'T': 0.02}, 'metrics': {'T': 0.02},\n"
        "                       'controller': {'type': 'scaled_pd'}, 'cases': [{'label': 'mine'}]}).cases[0].experiment\n"
        "res2 = simulate(mine)\n"
        "s = COMPILED['periods'].stats\n"
        "m = sum(sum(f.stats.cache_misses.values()) for f in COMPILED.values())\n"
        "print(json.dumps([str(res.status), str(res2.status), sum(s.cache_hits.values()), m,"
        " res.t.size]))",
        tmp_path / "cache", env)
    status, status2, hits, misses, size = json.loads(stats)
    assert status == status2 == "ok" and size > 12000     # the full run, not the warm-up's four periods
    assert hits >= 2 and misses == 0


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


# --------------------------------------------------------------------------- a user's own experiments
_TWO_LAWS = {"name": "two", "simulation": {"T": 0.01}, "metrics": {"T": 0.01},
             "cases": [{"label": "g1", "controller": {"type": "gsmc"}}, {"label": "s", "controller": {"type": "smc"}},
                       {"label": "g2", "controller": {"type": "gsmc", "tf": 0.3}}]}


def _cases(doc=_TWO_LAWS):
    from tvsmc.experiment_config import parse_scenario
    return parse_scenario(doc)


def test_pending_counts_each_combination_once_until_its_stamp(monkeypatch, tmp_path):
    import numba

    import tvsmc.warm as wm
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    scn = _cases()
    cases = [(c.label, c.experiment) for c in scn.cases]
    todo = wm.pending(cases)
    assert [label for label, _, _ in todo] == ["g1", "s"]        # g2 is g1's law type (tf is data)
    assert all(ex.config.T == 4 * ex.config.Ts for _, ex, _ in todo)
    assert wm.pending([("ideal", None)]) == []
    todo[0][2].write_text("g1\n")
    assert [label for label, _, _ in wm.pending(cases)] == ["s"]
    assert len(wm.pending(cases, step=True)) == 2                # no Python step compiled yet
    wm.combination_stamp(scn.cases[1].experiment, step=True).write_text("s\n")
    assert wm.pending(cases) == []                               # a warm-up with the step covers one without
    assert [label for label, _, _ in wm.pending(cases, step=True)] == ["g1"]


def test_a_plugins_stamp_follows_its_file(monkeypatch, tmp_path):
    """The stamp of a combination with a plug-in law changes with the plug-in's file; a plug-in
    defined where there is no file is never cached, so nothing is compiled ahead for it."""
    import numba

    import tvsmc._jit as jit
    import tvsmc.warm as wm
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    monkeypatch.syspath_prepend(str(PLUGINS))
    import scaled_pd
    ex = _cases({**_TWO_LAWS, "cases": [{"label": "p", "controller": {"type": "scaled_pd"}}]}).cases[0].experiment
    copy = tmp_path / "scaled_pd.py"
    copy.write_text((PLUGINS / "scaled_pd.py").read_text())
    monkeypatch.setitem(jit._PLUGINS, scaled_pd.ScaledPDModel, copy)
    first = wm.combination_stamp(ex)
    assert first is not None and first == wm.combination_stamp(ex)
    copy.write_text(copy.read_text().replace("GAIN = 1.0", "GAIN = 2.0"))
    assert wm.combination_stamp(ex) != first
    monkeypatch.setitem(jit._PLUGINS, scaled_pd.ScaledPDModel, None)
    assert wm.combination_stamp(ex) is None and wm.pending([("p", ex)]) == []


def _record_warm(monkeypatch, tmp_path):
    import numba

    import tvsmc.warm as wm
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    calls = []

    def fake(todo, workers, progress, step):
        calls.append(([label for label, _, _ in todo], workers))
        return {"combinations": len(calls[-1][0]), "seconds": 0.0, "already_warm": False}

    monkeypatch.setattr(wm, "_compile_pending", fake)   # what is compiled is recorded, not compiled
    return calls


def test_a_file_with_several_combinations_compiles_them_side_by_side_first(monkeypatch, tmp_path, capsys):
    from tvsmc.cli.common import warm_cases
    calls = _record_warm(monkeypatch, tmp_path)
    scn = _cases()
    warm_cases("simulate", [scn], SimpleNamespace(warm_workers=2, json=False))
    assert calls == [(["g1", "s"], 2)]
    assert "compiled 2 combinations on 2 processes" in capsys.readouterr().err
    calls.clear()
    warm_cases("simulate", [scn], SimpleNamespace(warm_workers=1, json=False))      # one worker: as the runs go
    one = _cases({**_TWO_LAWS, "cases": _TWO_LAWS["cases"][::2]})                   # one combination: the run's own
    warm_cases("compare", [one], SimpleNamespace(warm_workers=2, json=False))
    assert calls == []


def test_a_failed_warm_up_leaves_the_runs_to_compile(monkeypatch, tmp_path, capsys):
    import tvsmc.warm as wm
    from tvsmc.cli.common import warm_cases
    _record_warm(monkeypatch, tmp_path)

    def broken(*args, **kwargs):
        raise OSError("no space left on device")

    monkeypatch.setattr(wm, "_compile_pending", broken)
    warm_cases("simulate", [_cases()], SimpleNamespace(warm_workers=2, json=True))
    assert "the warm-up failed (OSError: no space left on device); compiling as the runs go" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["simulate", "compare"])
def test_bad_warm_workers_is_a_named_error(capsys, command):
    assert main([command, "compare", "--warm-workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"{command}: --warm-workers = 0 is invalid" in err and "\n" not in err


def test_a_sweep_over_several_laws_compiles_its_cases_side_by_side_first(monkeypatch, tmp_path):
    from tvsmc.sweep.plan import make_plan
    from tvsmc.sweep.run import warm_up
    calls = _record_warm(monkeypatch, tmp_path)
    sweep = {"sweep": {"seed": 0, "params": [{"key": "plant.payload", "values": [0.1, 0.3]}]}}
    warm_up(make_plan({**_TWO_LAWS, **sweep}, "two.toml"), workers=2)
    assert calls == [(["g1", "s"], 2)]                      # each case's first run; g2 is g1's combination
    calls.clear()
    warm_up(make_plan({**_TWO_LAWS, **sweep}, "two.toml"), workers=1)
    warm_up(make_plan({**_TWO_LAWS, "cases": _TWO_LAWS["cases"][:1], **sweep}, "one.toml"), workers=2)
    assert calls == []
