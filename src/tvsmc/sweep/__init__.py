"""Sweeps, Monte Carlo and tuning at scale (``tvsmc sweep``, ``tvsmc tune``).

A sweep is a scenario plus a ``[sweep]`` table (:mod:`tvsmc.sweep.spec`); its runs are planned
and validated up front (:func:`make_plan`), run in chunks on local threads or a Dask cluster
(:mod:`tvsmc.sweep.engines`) and written to a Parquet dataset that a re-run resumes
(:mod:`tvsmc.sweep.store`). Needs the ``sweep`` extra (pyarrow, dask[distributed], optuna,
pandas).

Examples
--------
>>> from tvsmc.sweep import parse_sweep
>>> spec = parse_sweep({"params": [{"key": "plant.payload", "values": [0.0, 0.5]},
...                                {"key": "controller.tf", "lo": 0.4, "hi": 0.8, "num": 3}]})
>>> [p["controller.tf"] for p in spec.points()][:3]
[0.4, 0.6000000000000001, 0.8]
>>> len(spec.points())
6
"""

from .frames import to_pandas
from .plan import Plan, Run, make_plan
from .run import SweepOutcome, run_sweep
from .spec import METRICS, SweepSpec, run_key, parse_sweep
from .store import read_results

__all__ = ["parse_sweep", "make_plan", "run_sweep", "read_results", "to_pandas", "run_key", "Plan", "Run",
           "SweepSpec", "SweepOutcome", "METRICS"]
