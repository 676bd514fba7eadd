"""``to_pandas``: results as pandas DataFrames (one row per sample, or per run, or per sweep row)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..sim.frames import batch_frame, result_frame

__all__ = ["to_pandas"]


def to_pandas(obj):
    """A pandas DataFrame of a result.

    Parameters
    ----------
    obj : SimulationResult, sequence of BatchResult, or path
        * a :class:`tvsmc.SimulationResult`: one row per recorded sample, columns ``t`` and
          ``<series>_<joint>`` (``q_1``, ``u_cmd_2``, ``sigma_1``, ...; joints from 1);
        * the list from :func:`tvsmc.simulate_batch`: one row per member, columns ``index``,
          ``label``, ``status``, ``ok`` and ``<metric>_<joint>`` (NaN where a member failed);
        * a sweep's output folder: its rows, in run order.
    """
    if isinstance(obj, (str, Path)):
        from .store import read_results

        return read_results(obj).to_pandas()
    if hasattr(obj, "t") and hasattr(obj, "status"):
        return result_frame(obj)
    if isinstance(obj, Sequence) and all(hasattr(b, "metrics") and hasattr(b, "status") for b in obj):
        return batch_frame(obj)
    raise ValueError(f"to_pandas: obj = {type(obj).__name__} is invalid: must be a SimulationResult, a list of "
                     "BatchResult or a sweep folder")
