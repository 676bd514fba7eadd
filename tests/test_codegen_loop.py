"""The generated C controller in the simulated loop, against the numba law.

The paper's step and circle scenarios (built-in TOMLs), GSMC with forcing none / REA /
TVSMC on the two-link arm with the default hardware: the C law (CController, called from the
compiled loop) and the numba law give the same closed loop to 1e-12 rad in double. The float
build stays within the stated bound: max |q_C - q_numba| <= 5e-4 rad (measured 1.2e-4, step
REA-GSMC) and |IAE_C - IAE_numba| <= 2e-5 rad s per joint over the first second (measured
2.3e-6); see docs/codegen.md.
"""

import dataclasses

import numpy as np
import pytest

import tvsmc
from tvsmc import metrics
from tvsmc.codegen import build_controller
from tvsmc.experiment_config import load_scenario

SCENARIOS = {}

#: Float build against the double numba loop (docs/codegen.md).
FLOAT_MAX_DQ = 5e-4  # rad
FLOAT_MAX_DIAE = 2e-5  # rad s


def _experiment(scenario: str, forcing: str):
    if scenario not in SCENARIOS:
        from importlib import resources

        SCENARIOS[scenario] = load_scenario(str(resources.files("tvsmc.scenarios") / f"{scenario}.toml"))
    base = SCENARIOS[scenario].case("TVSMC").experiment
    ctl = dataclasses.replace(base.controller, forcing=forcing)
    return dataclasses.replace(base, controller=ctl, config=dataclasses.replace(base.config, record_every=1))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``runs(scenario, forcing, law)``: the result with law "numba", "double" (C) or "float" (C), memoised
    (each pytest-xdist worker computes only the runs of the tests it was given)."""
    root = tmp_path_factory.mktemp("loop")
    memo = {}

    def get(scenario, forcing, law):
        key = scenario, forcing, law
        if key not in memo:
            ex = _experiment(scenario, forcing)
            if law != "numba":
                cc = build_controller(ex.controller, root / "_".join(key), float32=law == "float")
                ex = dataclasses.replace(ex, controller=cc)
            memo[key] = tvsmc.simulate(ex)
        return memo[key]

    return get


CASES = [(s, f) for s in ("step", "circle") for f in ("none", "exponential", "time_varying")]


@pytest.mark.parametrize("scenario,forcing", CASES)
def test_double_c_loop_equals_numba_loop(runs, scenario, forcing):
    py, c = runs(scenario, forcing, "numba"), runs(scenario, forcing, "double")
    assert py.ok and c.ok and py.t.shape == c.t.shape
    assert py.t.size > 12_000  # every period of the run was compared
    assert np.abs(c.q - py.q).max() <= 1e-12
    assert np.abs(c.qd - py.qd).max() <= 1e-9
    np.testing.assert_allclose(c.u_cmd, py.u_cmd, rtol=0, atol=1e-12)
    for name in ("s", "sigma", "f"):
        np.testing.assert_allclose(c.diagnostics[name], py.diagnostics[name], rtol=0, atol=1e-12)


@pytest.mark.parametrize("scenario,forcing", CASES)
def test_float_c_loop_within_the_stated_bound(runs, scenario, forcing):
    py, c = runs(scenario, forcing, "numba"), runs(scenario, forcing, "float")
    assert c.ok
    dq = np.abs(c.q - py.q).max()
    diae = np.abs(metrics.iae(c.t, c.e) - metrics.iae(py.t, py.e)).max()
    assert dq <= FLOAT_MAX_DQ and diae <= FLOAT_MAX_DIAE, (dq, diae)
    assert dq > 0  # it is a float build: it does differ from double


def test_the_loop_sees_the_c_law(runs):
    """A different C law in the loop gives a different run (the comparison above can fail)."""
    a, b = runs("step", "time_varying", "double"), runs("step", "exponential", "double")
    assert np.abs(a.q - b.q).max() > 1e-2


CHILD = """
import dataclasses, sys
import tvsmc
from tvsmc.codegen import CController
from tvsmc.sim.kernel import COMPILED
sys.path.insert(0, sys.argv[2])
from test_codegen_loop import _experiment
ex = _experiment("step", "time_varying")
res = tvsmc.simulate(dataclasses.replace(ex, controller=CController(sys.argv[1])))
hits = sum(n for sig, n in COMPILED["periods"].stats.cache_hits.items() if "CModel" in str(sig))
misses = sum(sum(f.stats.cache_misses.values()) for f in COMPILED.values())
print(res.ok, hits, misses)
"""


def test_kernel_disk_cache_holds_across_processes_and_libraries(tmp_path):
    """The loop compiled for CModel is loaded from the disk cache by a new process with a new library:
    no library address is in the cached machine code."""
    import subprocess
    import sys
    from pathlib import Path

    ex = _experiment("step", "time_varying")
    tvsmc.simulate(dataclasses.replace(ex, controller=build_controller(ex.controller, tmp_path / "a")))  # fills cache
    other = build_controller(dataclasses.replace(ex.controller, c=12.0), tmp_path / "b")  # a library not yet loaded
    proc = subprocess.run([sys.executable, "-c", CHILD, other.library, str(Path(__file__).parent)],
                          capture_output=True, text=True, check=True)
    assert proc.stdout.split() == ["True", "1", "0"], proc.stdout + proc.stderr


def test_c_law_on_threads_in_a_batch(runs, tmp_path):
    """simulate_batch runs members on threads (GIL released): the reentrant C law gives each member its
    single-run metrics."""
    exs = []
    for forcing in ("exponential", "time_varying"):
        ex = _experiment("step", forcing)
        exs.append(dataclasses.replace(ex, controller=build_controller(ex.controller, tmp_path / forcing)))
    batch = tvsmc.simulate_batch(exs * 2, workers=2, keep="metrics")
    for k, forcing in enumerate(("exponential", "time_varying") * 2):
        single = runs("step", forcing, "numba").metrics()
        assert batch[k].ok
        np.testing.assert_allclose(batch[k].metrics["iae"], single["iae"], rtol=1e-12)
