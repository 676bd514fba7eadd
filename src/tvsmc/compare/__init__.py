"""A fair comparison of control laws: each law's main gain tuned to one settling time, then one experiment.

A comparison file is a closed-loop scenario (same schema as ``tvsmc simulate``, one case per
law, ``[controller] type = ...``) with a ``[compare]`` table::

    [compare]
    target = "TVSMC"          # label of the case that sets the target settling time, or a number [s]
    tolerance = 0.01          # |t_s / target - 1| that counts as tuned
    xtol = 0.002              # tolerance of the root-finder on log(gain)
    maxiter = 30              # evaluations of the root-finder per law
    [compare.tune]            # label -> the gain to tune and its bracket
    SMC = { gain = "lam", lo = 5.0, hi = 200.0 }

The package: :mod:`~tvsmc.compare.metrics` (pure functions of sampled signals),
:mod:`~tvsmc.compare.tuning` (one gain to one settling time), :mod:`~tvsmc.compare.comparison`
(the ``[compare]`` table, the run of every law), :mod:`~tvsmc.compare.writers` (files and
tables); the claims are computed by :func:`tvsmc.claims.comparison_claims`.

**Tuning** (:func:`tune_gain`): the settling time of a run is the largest over the joints of
the 5 % settling time (:func:`tvsmc.metrics.settling_time`, into 5 % of |e(0)|); the gain g,
one scalar for every joint, is found by Brent's method (:func:`scipy.optimize.brentq`) on
log g of ``t_s(g) - target``. A run that does not settle within the horizon, or does not
finish, counts as t_s = 2 T (slower than any target). The gain is set by the law's own
:meth:`~tvsmc.control.base.Controller.with_gain`: ``gain = "wn"`` is the bandwidth of
computed torque (Kp = wn^2, Kd = 2 wn) and of PD + gravity (the same, scaled by the model's
M_ii at the target); ``gain = "L"`` is super-twisting's perturbation-rate bound (k1 = 1.5 sqrt(L),
k2 = 1.1 L, Levant 2003); any other name is a field of the law's class, set on every joint.

**Metrics** per law and joint (:func:`law_metrics`): IAE, ITAE, settling time, approach time
(as :mod:`tvsmc.reproduce`), peak |u|, RMS u, control energy int u^2 dt, total variation of u
(``chattering`` of :mod:`tvsmc.reproduce` is that per second), final |e|, time at the torque limit and the reaching time of s; the pure
functions below compute the new ones from sampled signals.

**Claims** (computed): the target law's peak torque against each law's at equal settling
time, which laws reach the torque limits, which have a reaching phase (|s(0)| > 1e-6).
"""

from .comparison import Comparison, LawOutcome, load_comparison, run_comparison
from .metrics import (COMPARE_METRICS, REACHING_S0, UNITS, control_energy, has_reaching_phase, law_metrics,
                      reaching_time, rms, time_at_limit)
from .tuning import TuneResult, tune_gain, with_gain
from .writers import figure, markdown, summary, table_rows, write_comparison

__all__ = ["control_energy", "rms", "time_at_limit", "reaching_time", "has_reaching_phase", "law_metrics",
           "with_gain", "tune_gain", "TuneResult", "LawOutcome", "Comparison", "load_comparison", "run_comparison",
           "write_comparison", "table_rows", "markdown", "figure", "summary", "COMPARE_METRICS", "UNITS",
           "REACHING_S0"]
