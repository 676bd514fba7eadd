"""Computation delay: the command computed from the samples at t_k reaches the actuator later.

On a DSP that samples at t_k and computes during the period, the torque computed from the
samples at t_k is applied at t_{k+d}: a delay of d whole control periods (d = 0: applied at
once, the paper's idealisation; d = 1: one period, the usual DSP case). Until the first
command arrives the actuator holds ``initial`` (0 N m).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import require_int
from .base import Delay

__all__ = ["PeriodDelay", "PeriodDelayModel", "MAX_DELAY_PERIODS"]


class PeriodDelayModel(NamedTuple):
    """Compiled delay of ``periods`` control periods (0 = none)."""

    periods: int


def _make_data(model, n):
    # ring buffer of the last `periods` commands (rows 0 .. periods - 1); the write
    # position in the last row (one array: no per-field reference counting)
    return np.zeros((model.periods + 1, n))


def _push(model, data, u_in, u_out):
    d = model.periods
    if d == 0:
        for i in range(u_in.size):
            u_out[i] = u_in[i]
        return
    j = int(data[d, 0])
    for i in range(u_in.size):
        u_out[i] = data[j, i]     # the command of d periods ago (0 before the first)
        data[j, i] = u_in[i]
    data[d, 0] = (j + 1) % d


#: Longest delay line [periods]: about 8 s at the paper's 12.2 kHz (it is allocated per run).
MAX_DELAY_PERIODS = 100_000


@register("delay", "periods", model=PeriodDelayModel, make_data=_make_data, push=_push)
@dataclass(frozen=True, slots=True, eq=False)
class PeriodDelay(Delay):
    """A computation delay of whole control periods (module notes).

    Parameters
    ----------
    periods : int
        The torque computed from the samples at t_k is applied from t_(k + periods) on
        (default 0: at once, the paper's scenarios; 1: a DSP that computes during the period).
    """

    periods: int = param(0, kind="int", unit="periods", lo=0, hi=MAX_DELAY_PERIODS,
                         doc="computation delay: the torque computed from the samples at t_k is applied from "
                             "t_(k + periods) on (0: at once, the paper's scenarios; 1: one period, a DSP that "
                             "computes during the period)")

    def __post_init__(self) -> None:
        require_int("PeriodDelay", "periods", self.periods, 0, MAX_DELAY_PERIODS)

    def compiled(self, n: int) -> PeriodDelayModel:
        return PeriodDelayModel(int(self.periods))

    __eq__ = params_eq
    __hash__ = params_hash
