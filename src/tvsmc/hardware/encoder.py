"""Incremental encoder: quantised joint angles (spec section 5: 8192 counts per revolution).

The count is ``round((q - q(0)) / delta)``, delta = 2 pi / counts_per_rev: the encoder is
zeroed at the start and q(0) sits mid-cell; the measurement is q(0) + count delta. Edges of
count boundary j lie at q(0) + (j + 1/2) delta.
"""

from __future__ import annotations

import math

from .._jit import jit

__all__ = ["encoder_count", "encoder_angle"]


@jit(inner=True)
def encoder_count(q, q_zero, delta):
    """Encoder count of angle q (zeroed at q_zero)."""
    return math.floor((q - q_zero) / delta + 0.5)


@jit(inner=True)
def encoder_angle(q, q_zero, delta):
    """Measured angle: q_zero + count delta (delta = 0: exact)."""
    if delta > 0.0:
        return q_zero + encoder_count(q, q_zero, delta) * delta
    return q
