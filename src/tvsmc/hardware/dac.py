"""Actuator: torque limits and a bipolar DAC (spec section 5: 12-bit DAC, current amplifiers).

The command is clipped to +-limit and quantised by a bipolar ``bits`` DAC spanning +-limit:
u = round(u / lsb) lsb with lsb = limit / 2^(bits - 1), clipped to the representable codes
-2^(bits-1) ... 2^(bits-1) - 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, per_joint, require, require_int
from .base import Actuator

__all__ = ["TorqueDac", "LimitDacModel"]


class LimitDacModel(NamedTuple):
    """Compiled actuator: limits on, per-joint limit [N m], DAC scale 1 / 2^(bits-1) (0 = no DAC)."""

    limits_on: bool
    limit: np.ndarray
    dac: float


def _apply(model, u_cmd, u_out):
    dac = model.dac
    limit = model.limit
    for i in range(u_cmd.size):
        u = u_cmd[i]
        if model.limits_on:
            lim = limit[i]
            u = min(lim, max(-lim, u))
            if dac > 0.0:
                lsb = lim * dac
                code = math.floor(u / lsb + 0.5)
                top = 1.0 / dac
                code = min(top - 1.0, max(-top, code))
                u = code * lsb
        u_out[i] = u


@register("actuator", "dac", model=LimitDacModel, apply=_apply)
@dataclass(frozen=True, slots=True, eq=False)
class TorqueDac(Actuator):
    """Per-joint torque limits and a DAC spanning +-torque_limit (spec section 5).

    Parameters
    ----------
    torque_limit : float, ndarray of shape (n,), or None
        Peak motor torques [N m], > 0; ``None`` (default) applies the command unlimited and
        unquantised, whatever ``dac_bits`` says (the DAC spans +-torque_limit).
    dac_bits : int or None
        DAC resolution (default 12); ``None`` limits without quantising.
    """

    torque_limit: np.ndarray | None = param(None, kind="joint", unit="N m", lo=0, lo_open=True, allow_false=True,
                                            doc="peak motor torques (false or absent: no limits and no DAC)")
    dac_bits: int | None = param(12, kind="int", lo=2, hi=32, allow_false=True,
                                 doc="resolution of the torque DAC (false: unquantised)")

    def __post_init__(self) -> None:
        o = "TorqueDac"
        require_int(o, "dac_bits", self.dac_bits, 2, 32, or_none=True)
        if self.torque_limit is not None:
            lim = as_float_array(o, "torque_limit", self.torque_limit)
            if lim.ndim > 1:
                raise ValueError(f"{o}: torque_limit must be a number or an array of shape (n,), got shape {lim.shape}")
            require(lim > 0, o, "torque_limit", lim, "be > 0 [N m]")
            object.__setattr__(self, "torque_limit", lim.copy() if lim.ndim == 1 else float(lim))

    def limits(self, n: int) -> np.ndarray | None:
        """The per-joint limits (n,) [N m], or None."""
        return None if self.torque_limit is None else per_joint("TorqueDac", "torque_limit", self.torque_limit, n,
                                                                lambda a: a > 0, "be > 0 [N m]")

    def compiled(self, n: int) -> LimitDacModel:
        lim = self.limits(n)
        on = lim is not None
        dac = 0.0 if (not on or self.dac_bits is None) else 1.0 / 2.0 ** (self.dac_bits - 1)
        return LimitDacModel(on, np.full(n, np.inf) if lim is None else lim, dac)

    __eq__ = params_eq
    __hash__ = params_hash
