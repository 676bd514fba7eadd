"""Digital tachometer: joint rate from the timing of encoder pulses (spec section 5).

A timer measures the interval between successive encoder edges; the time of an edge within a
plant sub-step is found by linear interpolation of q and rounded down to the timer clock
(``clock`` s; 0 = exact). The reported speed is delta / (last interval) with the direction of
the last edge; an edge that reverses the direction restarts the timing (the rate passed
through zero), and the reading is 0 until the next edge in the same direction. While no new
edge arrives, the speed cannot exceed delta / (time since the last edge), so the report is the
smaller of the two; after ``timeout`` without an edge it is 0.

State per joint i (``tach`` rows): 0 count, 1 time of last edge, 2 last interval,
3 direction, 4 edges seen (the start counts as one: the timer is reset there).
"""

from __future__ import annotations

import math

from .._jit import jit
from .encoder import encoder_count

__all__ = ["tach_edges", "tach_velocity"]


@jit(inner=True)
def _edge_time(q_edge, qa, qb, ta, tb, clock):
    """Time at which the line (ta, qa) -> (tb, qb) crosses q_edge, on the timer's clock."""
    te = ta + (q_edge - qa) / (qb - qa) * (tb - ta)
    if clock > 0.0:
        te = math.floor(te / clock) * clock
    return te


@jit(inline="always")  # once per sub-step and joint in the loop: a call costs more than its work
def tach_edges(qa, qb, ta, tb, q_zero, delta, clock, tach, i):
    """Record encoder edges crossed by joint i between sub-step samples (ta, qa) -> (tb, qb).

    Only the last two edges of a sub-step matter to the reading, so the work is O(1) however
    many edges were crossed.
    """
    if not (math.isfinite(qa) and math.isfinite(qb)):
        return
    ca = encoder_count(qa, q_zero, delta)
    cb = encoder_count(qb, q_zero, delta)
    if cb == ca:
        return
    d = 1.0 if cb > ca else -1.0
    te = _edge_time(q_zero + (cb - 0.5 * d) * delta, qa, qb, ta, tb, clock)  # the last edge crossed
    if abs(cb - ca) >= 2.0:
        # at least two edges in this sub-step, both in direction d: their interval is the reading
        tach[2, i] = te - _edge_time(q_zero + (cb - 1.5 * d) * delta, qa, qb, ta, tb, clock)
        tach[4, i] = max(tach[4, i], 1.0) + 2.0
    elif d != tach[3, i] and tach[3, i] != 0.0:
        # reversal: the new edge is the one just crossed the other way, so the interval says
        # nothing about speed (the rate passed through zero); start timing afresh
        tach[4, i] = 1.0
    else:
        tach[2, i] = te - tach[1, i]
        tach[4, i] += 1.0
    tach[1, i] = te
    tach[3, i] = d
    tach[0, i] = cb


@jit(inner=True)
def tach_velocity(t, delta, timeout, tach, i):
    """Tachometer reading of joint i at time t (see module notes)."""
    if tach[4, i] < 2.0:
        return 0.0
    since = t - tach[1, i]
    if since > timeout:
        return 0.0
    interval = max(tach[2, i], since)
    if interval <= 0.0:
        return 0.0
    return tach[3, i] * delta / interval
