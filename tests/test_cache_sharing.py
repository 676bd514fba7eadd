"""One disk cache shared by processes that do not all have the same plug-ins (test workers, users).

Reproduced before the fix: a process that compiled the loop for a plug-in law (a module outside
the package) wrote the plug-in's type into the loop's cache index; every later process
without that module on its path failed the *built-in* run with ``ModuleNotFoundError`` while
reading the index (seen in the test suite: tests/plugins/scaled_pd.py under xdist).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PLUGINS = Path(__file__).parent / "plugins"

RUN = """
import math, sys
from tvsmc import Experiment, SimulationConfig, StepReference, TwoLinkArm, simulate
from tvsmc.hardware import Hardware
if sys.argv[1] == "plugin":
    sys.path.insert(0, sys.argv[2])
    from scaled_pd import ScaledPD
    ctl = ScaledPD(TwoLinkArm())
else:
    from tvsmc import ComputedTorque
    ctl = ComputedTorque.from_bandwidth(TwoLinkArm(), 20.0)
ex = Experiment(TwoLinkArm(), ctl, StepReference([-math.pi / 2 + 0.1, 0.1]), Hardware.ideal(2),
                SimulationConfig(T=0.002))
print(simulate(ex).status)
"""


def _run(cache, *args):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return subprocess.run([sys.executable, "-c", RUN, *args], env=env, capture_output=True, text=True, timeout=900)


def test_builtin_run_reads_a_cache_that_holds_a_plugin_entry(tmp_path):
    first = _run(tmp_path, "plugin", str(PLUGINS))
    assert first.returncode == 0 and first.stdout.strip() == "ok", first.stderr
    # the same loop function, another combination, in a process that cannot import scaled_pd
    second = _run(tmp_path, "builtin")
    assert second.returncode == 0, second.stderr
    assert second.stdout.strip() == "ok"
    # and the plug-in's process still runs (its entry may have been rewritten: a miss, not an error)
    third = _run(tmp_path, "plugin", str(PLUGINS))
    assert third.returncode == 0 and third.stdout.strip() == "ok", third.stderr
