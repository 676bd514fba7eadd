"""Results as pandas DataFrames: one row per recorded sample, or one per batch member.

:meth:`tvsmc.SimulationResult.to_pandas` and :meth:`tvsmc.BatchResult.to_pandas` use these;
:func:`tvsmc.sweep.to_pandas` adds a sweep folder. Needs pandas (the ``sweep`` extra).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["result_frame", "batch_frame", "SERIES"]

#: The recorded series of a result, in column order (``<series>_<joint>``, joints from 1).
SERIES = ("q", "qd", "q_meas", "qd_meas", "q_d", "e", "u_cmd", "u", "s", "sigma", "f")


def result_frame(res):
    """One row per recorded sample of a :class:`tvsmc.SimulationResult`: ``t``, ``q_1``, ``u_cmd_2``, ..."""
    import pandas as pd

    data = {"t": np.asarray(res.t)}
    for name in SERIES:
        arr = getattr(res, name, None)
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.ndim == 1:
            data[name] = arr
        else:
            for j in range(arr.shape[1]):
                data[f"{name}_{j + 1}"] = arr[:, j]
    return pd.DataFrame(data)


def batch_frame(batch: Sequence):
    """One row per member of :func:`tvsmc.simulate_batch`'s list: ``index``, ``label``, ``status``,
    ``ok`` and ``<metric>_<joint>`` (NaN where a member failed)."""
    import pandas as pd

    rows = []
    for i, br in enumerate(batch):
        row = {"index": i, "label": br.label, "status": br.status, "ok": br.ok}
        for name, v in (br.metrics or {}).items():
            for j, x in enumerate(np.atleast_1d(v)):
                row[f"{name}_{j + 1}"] = float(x)
        rows.append(row)
    return pd.DataFrame(rows)
