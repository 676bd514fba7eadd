"""A battery of bad inputs: command lines and Python calls, each must fail cleanly.

* :data:`BAD` (command lines): one line ``tvsmc: error: ...`` naming the field, exit status 2,
  nothing on stdout (run in-process through :func:`tvsmc.cli.main`: fast);
* :data:`PY_BAD` (the Python API): a ``TypeError`` or ``ValueError`` whose message names the
  argument.

Used by ``tests/test_cli_bad_inputs.py`` and runnable on its own to count the clean ones::

    python tests/bad_inputs.py          # prints "clean: N of M" and every unclean case

Each entry is ``(id, argv, needle)``: ``needle`` is a fragment the error line must contain (the
field's name or the value). Paths in argv are relative to a scratch folder made by
:func:`make_files`; ``{d}`` is replaced by that folder.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from pathlib import Path

_OK = 'name = "x"\n[simulation]\nT = 0.05\n[metrics]\nT = 0.05\n[[cases]]\nlabel = "a"\n'

#: file name -> content (bytes or str) written by make_files
FILES = {
    "empty.toml": "",
    "bad_syntax.toml": "name = \n",
    "binary.toml": b"\xff\xfe\x00name",
    "no_name.toml": '[[cases]]\nlabel = "a"\n',
    "bad_name.toml": 'name = "Bad Name"\n[[cases]]\nlabel = "a"\n',
    "unknown_top.toml": 'name = "x"\nspeed = 3\n[[cases]]\nlabel = "a"\n',
    "neg_tf.toml": 'name = "x"\n[controller]\ntf = -0.8\n[[cases]]\nlabel = "a"\n',
    "payload_str.toml": 'name = "x"\n[[cases]]\nlabel = "a"\nplant = { payload = "heavy" }\n',
    "no_cases.toml": 'name = "x"\n',
    "empty_cases.toml": 'name = "x"\ncases = []\n',
    "no_label.toml": 'name = "x"\n[[cases]]\nplant = { payload = 0.1 }\n',
    "dup_label.toml": 'name = "x"\n[[cases]]\nlabel = "a"\n[[cases]]\nlabel = "a"\n',
    "claim_type.toml": 'name = "x"\n[[cases]]\nlabel = "a"\n[[claims]]\ntype = "magic"\n',
    "claim_case.toml": 'name = "x"\n[[cases]]\nlabel = "a"\n[[claims]]\ntype = "no_reaching_phase"\ncases = ["b"]\n',
    "sim_T0.toml": 'name = "x"\n[simulation]\nT = 0\n[[cases]]\nlabel = "a"\n',
    "sim_Ts.toml": 'name = "x"\n[simulation]\nTs = -1e-4\n[[cases]]\nlabel = "a"\n',
    "substeps.toml": 'name = "x"\n[simulation]\nsubsteps = 0\n[[cases]]\nlabel = "a"\n',
    "velocity.toml": 'name = "x"\n[hardware]\nvelocity = "magic"\n[[cases]]\nlabel = "a"\n',
    "metrics_T.toml": 'name = "x"\n[simulation]\nT = 0.5\n[metrics]\nT = 1.0\n[[cases]]\nlabel = "a"\n',
    "tn_tf.toml": 'name = "x"\n[controller]\ntf = 0.8\ntn = 0.9\n[[cases]]\nlabel = "a"\n',
    "kind.toml": 'name = "x"\nkind = "weird"\n[[cases]]\nlabel = "a"\n',
    "q0_len.toml": 'name = "x"\n[simulation]\nq0 = [0.0, 0.0, 0.0]\n[[cases]]\nlabel = "a"\n',
    "section_str.toml": 'name = "x"\ncontroller = "fast"\n[[cases]]\nlabel = "a"\n',
    "case_key.toml": 'name = "x"\n[[cases]]\nlabel = "a"\nspeed = 3\n',
    "ok.toml": _OK,
    # issue 15: velocity estimators and implicit discretisation
    "diff_order.toml": 'name = "x"\n[hardware.sensor]\ntype = "differentiator"\norder = 0\n[[cases]]\nlabel = "a"\n',
    "diff_L.toml": 'name = "x"\n[hardware.sensor]\ntype = "differentiator"\nL = -5.0\n[[cases]]\nlabel = "a"\n',
    "filt_order.toml": ('name = "x"\n[hardware.sensor]\ntype = "filtering_differentiator"\norder = 3\n'
                        'filtering_order = 3\n[[cases]]\nlabel = "a"\n'),
    "obs_eps.toml": 'name = "x"\n[hardware.sensor]\ntype = "observer"\neps = 0.0\n[[cases]]\nlabel = "a"\n',
    "implicit_ct.toml": ('name = "x"\n[controller]\ntype = "computed_torque"\ndiscretisation = "implicit"\n'
                         '[[cases]]\nlabel = "a"\n'),
    "disc_word.toml": 'name = "x"\n[controller]\ndiscretisation = "backward"\n[[cases]]\nlabel = "a"\n',
    "afile": "not a folder",
    "cmp.toml": _OK.replace('label = "a"\n', 'label = "a"\n[[cases]]\nlabel = "b"\ncontroller = { forcing = "exponential" }\n')
    + '[compare]\ntarget = "a"\n[compare.tune]\nb = { gain = "c", lo = 6.0, hi = 15.0 }\n',
    "cmp_target.toml": _OK + '[compare]\ntarget = "NOPE"\n',
    "sw.toml": _OK + '[sweep]\n[[sweep.params]]\nkey = "plant.payload"\nvalues = [0.1, 0.2]\n',
    "sw_both.toml": _OK + '[sweep]\nsamples = 4\n[[sweep.params]]\nkey = "plant.payload"\nvalues = [0.1]\n'
    'dist = "uniform"\nlo = 0.0\nhi = 0.5\n',
    "tu.toml": _OK + '[tune]\ntrials = 2\nobjectives = [{ key = "controller.tf" }]\n[[tune.space]]\n'
    'key = "controller.tf"\nlo = 0.3\nhi = 1.2\n',
    "tu_space.toml": _OK + '[tune]\ntrials = 2\nobjectives = [{ key = "controller.tf" }]\n[[tune.space]]\n'
    'key = "controller.tff"\nlo = 0.3\nhi = 1.2\n',
    "q0_huge.toml": _OK.replace("T = 0.05\n[metrics]", "T = 0.05\nq0 = [1e300, 0.0]\n[metrics]", 1),
    "delay_long.toml": _OK + "[hardware]\ndelay_periods = 5000\n",
    "record_long.toml": _OK.replace("T = 0.05\n[metrics]", "T = 0.05\nrecord_every = 100000\n[metrics]", 1),
    "multi.toml": _OK + '[[cases]]\nlabel = "b"\n',
    "ideal.toml": 'name = "x"\nkind = "ideal"\n[[cases]]\nlabel = "a"\n',
}

#: Keys of a closed-loop scenario and a bad value for each: (section, key, value as TOML, needle).
#: Each becomes a file ``key_<section>_<key>_<n>.toml`` run by ``simulate`` (and the numeric
#: ones by ``codegen``, ``sweep`` and ``tune`` too: one parser for every command).
KEY_CASES = [
    *[("simulation", k, v, f"simulation.{k}") for k in ("T", "Ts", "state_bound") for v in ('"x"', "-1.0", "0.0")],
    *[("simulation", k, v, f"simulation.{k}") for k in ("substeps", "record_every") for v in ('"x"', "0", "1.5")],
    *[("simulation", k, v, f"simulation.{k}") for k in ("q0", "qd0") for v in ('"x"', "[1.0]", '["a", "b"]')],
    *[("plant", k, v, f"plant.{k}") for k in ("m1", "m2", "I1", "I2", "l1", "l2", "l1c", "l2c", "payload")
      for v in ('"x"', "-1.0")],
    ("plant", "type", '"three_link"', "plant.type"), ("plant", "g", '"x"', "plant.g"),
    *[("hardware", k, v, f"hardware.{k}") for k in ("counts_per_rev", "dac_bits", "delay_periods")
      for v in ('"x"', "-1", "2.5")],
    *[("hardware", k, v, f"hardware.{k}") for k in ("tach_clock_hz", "tach_timeout", "friction_velocity")
      for v in ('"x"', "-1.0")],
    *[("hardware", k, v, f"hardware.{k}") for k in ("torque_limit", "coulomb", "viscous") for v in ('"x"', "[-1.0, 1.0]")],
    ("hardware", "velocity", '"magic"', "hardware.velocity"),
    *[("controller", k, v, f"controller.{k}") for k in ("c", "K", "D", "phi", "tf") for v in ('"x"', "-1.0", "[1.0, 2.0, 3.0]")],
    *[("controller", k, v, f"controller.{k}") for k in ("tn_ratio", "model_payload") for v in ('"x"', "-0.5")],
    ("controller", "tn_ratio", "1.5", "controller.tn_ratio"), ("controller", "forcing", '"magic"', "controller.forcing"),
    ("controller", "switching", '"tanh"', "controller.switching"), ("controller", "type", '"pid"', "controller.type"),
    ("controller", "P", '"x"', "controller.P"), ("controller", "P", "{ m_q = 1.0 }", "controller.P"),
    *[("reference", k, v, f"reference.{k}") for k in ("q_d", "delta") for v in ('"x"', "[1.0, 2.0, 3.0]")],
    ("reference", "type", '"spiral"', "reference.type"),
    *[("metrics", k, v, f"metrics.{k}") for k in ("T", "settling_fraction", "approach_fraction", "contour_after")
      for v in ('"x"', "-0.5")],
    ("metrics", "settling_fraction", "1.5", "metrics.settling_fraction"),
    *[("plot", k, v, f"plot.{k}") for k in ("t_torque", "t_error", "zoom") for v in ('"x"', "-1.0")],
    *[(sec, "bogus_key", "1.0", "bogus_key") for sec in ("simulation", "plant", "hardware", "controller", "reference",
                                                          "metrics", "plot")],
]

#: Keys of the other control laws: (law type, key, value as TOML); the needle is ``controller.<key>``.
LAW_CASES = [
    *[("smc", k, v) for k in ("lam", "K", "eta", "phi") for v in ('"x"', "-1.0")],
    *[("terminal", k, v) for k in ("beta", "p", "q", "K", "eta", "phi", "e_min") for v in ('"x"', "-1.0")],
    *[("nonsingular_terminal", k, v) for k in ("beta", "p", "q", "K", "eta") for v in ('"x"', "-1.0")],
    *[("fast_terminal", k, v) for k in ("k1", "k2", "lam1", "lam2", "K", "eta") for v in ('"x"', "-1.0")],
    *[("super_twisting", k, v) for k in ("c", "k1", "k2") for v in ('"x"', "-1.0")],
    *[("computed_torque", k, v) for k in ("Kp", "Kd") for v in ('"x"', "-1.0")],
    *[("pd_gravity", k, v) for k in ("Kp", "Kd") for v in ('"x"', "-1.0")],
    *[(law, "bogus_gain", "1.0") for law in ("smc", "terminal", "super_twisting", "computed_torque")],
]


def _with(sec: str, line: str) -> str:
    """_OK with ``line`` in its table ``[sec]`` (added at the end when _OK has none)."""
    head = f"[{sec}]\n"
    if line.startswith("T = ") and head + "T = 0.05\n" in _OK:  # a key _OK sets: replaced, not repeated
        return _OK.replace(head + "T = 0.05\n", head + line, 1)
    return _OK.replace(head, head + line, 1) if head in _OK else _OK + head + line


def _key_files() -> dict:
    out = {}
    for i, (sec, key, val, _) in enumerate(KEY_CASES):
        out[f"key_{i}.toml"] = _with(sec, f"{key} = {val}\n")
        out[f"skey_{i}.toml"] = out[f"key_{i}.toml"] + '[sweep]\n[[sweep.params]]\nkey = "plant.payload"\nvalues = [0.1]\n'
    for i, (law, key, val) in enumerate(LAW_CASES):
        extra = "Kp = 100.0\nKd = 20.0\n" if law == "pd_gravity" and key not in ("Kp", "Kd") else ""
        other = {"Kp": "Kd = 20.0\n", "Kd": "Kp = 100.0\n"}.get(key, "") if law == "pd_gravity" else ""
        out[f"law_{i}.toml"] = _OK + f'[controller]\ntype = "{law}"\n{key} = {val}\n{extra}{other}'
    return out


FILES.update(_key_files())

D = "{d}"
BAD: list[tuple[str, list[str], str]] = [
    # ---------------------------------------------------------------- top level
    ("no-command", [], "COMMAND"),
    ("unknown-command", ["fly"], "fly"),
    ("top-unknown-flag", ["--bogus"], "--bogus"),
    # ---------------------------------------------------------------- design
    ("design-no-args", ["design"], "--c"),
    ("design-no-tf", ["design", "--c", "10", "--e0", "-1"], "--tf"),
    ("design-c-word", ["design", "--c", "abc", "--e0", "-1", "--tf", "0.8"], "--c"),
    ("design-c-neg", ["design", "--c", "-10", "--e0", "-1", "--tf", "0.8"], "c = -10"),
    ("design-c-zero", ["design", "--c", "0", "--e0", "-1", "--tf", "0.8"], "c = 0"),
    ("design-c-nan", ["design", "--c", "nan", "--e0", "-1", "--tf", "0.8"], "c = nan"),
    ("design-c-inf", ["design", "--c", "inf", "--e0", "-1", "--tf", "0.8"], "c = inf"),
    ("design-e0-nan", ["design", "--c", "10", "--e0", "nan", "--tf", "0.8"], "e0 = nan"),
    ("design-e0-neginf", ["design", "--c", "10", "--e0", "-inf", "--tf", "0.8"], "e0 = -inf"),
    ("design-de0-nan", ["design", "--c", "10", "--e0", "-1", "--de0", "nan", "--tf", "0.8"], "de0 = nan"),
    ("design-tf-zero", ["design", "--c", "10", "--e0", "-1", "--tf", "0"], "tf = 0"),
    ("design-tf-neg", ["design", "--c", "10", "--e0", "-1", "--tf", "-0.8"], "tf = -0.8"),
    ("design-tf-negexp", ["design", "--c", "10", "--e0", "-1", "--tf", "-8e-1"], "tf = -0.8"),
    ("design-tf-nan", ["design", "--c", "10", "--e0", "-1", "--tf", "nan"], "tf = nan"),
    ("design-tf-overflow", ["design", "--c", "10", "--e0", "-1", "--tf", "1e400"], "tf = inf"),
    ("design-tn-above-tf", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.9"], "tn = 0.9"),
    ("design-tn-zero", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0"], "tn = 0"),
    ("design-tn-neg", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "-0.1"], "tn = -0.1"),
    ("design-tn-missing", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn"], "--tn"),
    ("design-e0-missing", ["design", "--c", "10", "--e0"], "--e0"),
    ("design-ratio-big", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn-ratio", "1.5"], "tn"),
    ("design-ratio-zero", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn-ratio", "0"], "tn"),
    ("design-T-zero", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--T", "0"], "T = 0"),
    ("design-T-nan", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--T", "nan"], "T = nan"),
    ("design-accel-zero", ["design", "--c", "10", "--e0", "-1", "--max-error-accel", "0"], "max_error_accel = 0"),
    ("design-accel-neg", ["design", "--c", "10", "--e0", "-1", "--max-error-accel", "-5"], "max_error_accel = -5"),
    ("design-accel-nan", ["design", "--c", "10", "--e0", "-1", "--max-error-accel", "nan"], "max_error_accel = nan"),
    ("design-accel-and-tn", ["design", "--c", "10", "--e0", "-1", "--max-error-accel", "30", "--tn", "0.2"], "--tn"),
    ("design-accel-infeasible", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--max-error-accel", "1"],
     "no switching time"),
    ("design-ratio-inverse", ["design", "--c", "10", "--e0", "-1", "--max-error-accel", "30", "--tn-ratio", "2"],
     "--tn-ratio = 2"),
    ("design-plot-suffix", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--plot", f"{D}/x.txt"], ".txt"),
    ("design-plot-empty", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--plot", ""], "--plot"),
    ("design-plot-under-file", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--plot", f"{D}/afile/x.png"],
     "afile"),
    ("design-plot-is-dir", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--plot", f"{D}/sub.png/"], "sub.png"),
    ("design-unknown-flag", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--bogus"], "--bogus"),
    # ---------------------------------------------------------------- simulate
    ("simulate-no-config", ["simulate"], "CONFIG"),
    ("simulate-diff-order", ["simulate", f"{D}/diff_order.toml"], "hardware.sensor.order = 0"),
    ("simulate-diff-L", ["simulate", f"{D}/diff_L.toml"], "hardware.sensor.L = -5"),
    ("simulate-filt-order", ["simulate", f"{D}/filt_order.toml"], "filtering_order = 3"),
    ("simulate-obs-eps", ["simulate", f"{D}/obs_eps.toml"], "hardware.sensor.eps = 0"),
    ("simulate-implicit-no-form", ["simulate", f"{D}/implicit_ct.toml"], "controller.discretisation"),
    ("simulate-disc-word", ["simulate", f"{D}/disc_word.toml"], "discretisation = 'backward'"),
    ("simulate-missing", ["simulate", f"{D}/missing.toml"], "missing.toml"),
    ("simulate-dir", ["simulate", D], "{d}"),
    ("simulate-empty", ["simulate", f"{D}/empty.toml"], "name"),
    ("simulate-syntax", ["simulate", f"{D}/bad_syntax.toml"], "invalid TOML"),
    ("simulate-binary", ["simulate", f"{D}/binary.toml"], "UTF-8"),
    ("simulate-no-name", ["simulate", f"{D}/no_name.toml"], "name"),
    ("simulate-bad-name", ["simulate", f"{D}/bad_name.toml"], "name = 'Bad Name'"),
    ("simulate-unknown-top", ["simulate", f"{D}/unknown_top.toml"], "speed"),
    ("simulate-neg-tf", ["simulate", f"{D}/neg_tf.toml"], "controller.tf = -0.8"),
    ("simulate-payload-str", ["simulate", f"{D}/payload_str.toml"], "cases[0].plant.payload"),
    ("simulate-no-cases", ["simulate", f"{D}/no_cases.toml"], "cases"),
    ("simulate-empty-cases", ["simulate", f"{D}/empty_cases.toml"], "cases"),
    ("simulate-no-label", ["simulate", f"{D}/no_label.toml"], "cases[0].label"),
    ("simulate-dup-label", ["simulate", f"{D}/dup_label.toml"], "cases[1].label"),
    ("simulate-claim-type", ["simulate", f"{D}/claim_type.toml"], "claims[0].type"),
    ("simulate-claim-case", ["simulate", f"{D}/claim_case.toml"], "claims[0].cases"),
    ("simulate-T0", ["simulate", f"{D}/sim_T0.toml"], "simulation.T"),
    ("simulate-Ts", ["simulate", f"{D}/sim_Ts.toml"], "simulation.Ts"),
    ("simulate-substeps", ["simulate", f"{D}/substeps.toml"], "simulation.substeps"),
    ("simulate-velocity", ["simulate", f"{D}/velocity.toml"], "hardware.velocity"),
    ("simulate-metrics-T", ["simulate", f"{D}/metrics_T.toml"], "metrics.T"),
    ("simulate-tn-tf", ["simulate", f"{D}/tn_tf.toml"], "tn"),
    ("simulate-kind", ["simulate", f"{D}/kind.toml"], "kind"),
    ("simulate-q0-len", ["simulate", f"{D}/q0_len.toml"], "simulation.q0"),
    ("simulate-section-str", ["simulate", f"{D}/section_str.toml"], "controller"),
    ("simulate-case-key", ["simulate", f"{D}/case_key.toml"], "cases[0].speed"),
    ("simulate-out-empty", ["simulate", f"{D}/ok.toml", "--out", ""], "--out"),
    ("simulate-out-file", ["simulate", f"{D}/ok.toml", "--out", f"{D}/afile", "--no-figures"], "afile"),
    ("simulate-unknown-flag", ["simulate", f"{D}/ok.toml", "--bogus"], "--bogus"),
    # ---------------------------------------------------------------- reproduce
    ("reproduce-unknown", ["reproduce", "fig9", "--out", f"{D}/r"], "fig9"),
    ("reproduce-all-and-name", ["reproduce", "all", "step", "--out", f"{D}/r"], "all"),
    ("reproduce-out-empty", ["reproduce", "fig1", "--out", ""], "--out"),
    ("reproduce-out-file", ["reproduce", "fig1", "--out", f"{D}/afile"], "afile"),
    ("reproduce-unknown-flag", ["reproduce", "fig1", "--fast"], "--fast"),
    # ---------------------------------------------------------------- scenarios
    ("scenarios-show-unknown", ["scenarios", "--show", "nope"], "nope"),
    ("scenarios-write-unknown", ["scenarios", "--write", "nope", f"{D}/n.toml"], "nope"),
    ("scenarios-write-one-arg", ["scenarios", "--write", "step"], "--write"),
    ("scenarios-write-exists", ["scenarios", "--write", "step", f"{D}/ok.toml"], "exists"),
    ("scenarios-write-under-file", ["scenarios", "--write", "step", f"{D}/afile/x.toml"], "afile"),
    ("scenarios-write-empty", ["scenarios", "--write", "step", ""], "FILE"),
    ("scenarios-show-and-write", ["scenarios", "--show", "step", "--write", "step", f"{D}/y.toml"], "--write"),
    ("scenarios-unknown-flag", ["scenarios", "--bogus"], "--bogus"),
]


# ---------------------------------------------------------------- issue 18: one behaviour for every command
BAD += [
    ("compare-out-empty", ["compare", f"{D}/cmp.toml", "--out", ""], "--out"),
    ("codegen-out-empty", ["codegen", f"{D}/ok.toml", "--out", ""], "--out"),
    ("sweep-out-empty", ["sweep", f"{D}/sw.toml", "--out", ""], "--out"),
    ("tune-out-empty", ["tune", f"{D}/tu.toml", "--out", ""], "--out"),
    ("compare-out-file", ["compare", f"{D}/cmp.toml", "--out", f"{D}/afile"], "--out"),
    ("codegen-out-file", ["codegen", f"{D}/ok.toml", "--out", f"{D}/afile"], "--out"),
    ("sweep-out-file", ["sweep", f"{D}/sw.toml", "--out", f"{D}/afile"], "--out"),
    ("tune-out-file", ["tune", f"{D}/tu.toml", "--out", f"{D}/afile"], "--out"),
    ("reproduce-out-under-file", ["reproduce", "fig1", "--out", f"{D}/afile/r"], "--out"),
    ("simulate-out-under-file", ["simulate", f"{D}/ok.toml", "--out", f"{D}/afile/r"], "--out"),
    ("compare-out-under-file", ["compare", f"{D}/cmp.toml", "--out", f"{D}/afile/r"], "--out"),
    ("codegen-out-under-file", ["codegen", f"{D}/ok.toml", "--out", f"{D}/afile/r"], "--out"),
    ("sweep-out-under-file", ["sweep", f"{D}/sw.toml", "--out", f"{D}/afile/r"], "--out"),
    ("tune-out-under-file", ["tune", f"{D}/tu.toml", "--out", f"{D}/afile/r"], "--out"),
    *[(f"{cmd}-out-long-name", [cmd, f"{D}/{f}", "--out", f"{D}/" + "x" * 300], "--out")
      for cmd, f in (("simulate", "ok.toml"), ("compare", "cmp.toml"), ("codegen", "ok.toml"), ("sweep", "sw.toml"),
                     ("tune", "tu.toml"))],
    ("reproduce-out-long-name", ["reproduce", "fig1", "--out", f"{D}/" + "x" * 300], "--out"),
    ("tune-workers-zero", ["tune", f"{D}/tu.toml", "--out", f"{D}/t", "--workers", "0"], "--workers"),
    ("tune-workers-neg", ["tune", f"{D}/tu.toml", "--out", f"{D}/t", "--workers", "-2"], "--workers"),
    ("sweep-workers-zero", ["sweep", f"{D}/sw.toml", "--out", f"{D}/s", "--workers", "0"], "--workers"),
    ("sweep-dask-workers-zero", ["sweep", f"{D}/sw.toml", "--out", f"{D}/s", "--dask-workers", "0"], "--dask-workers"),
    ("sweep-scheduler-timeout-neg", ["sweep", f"{D}/sw.toml", "--out", f"{D}/s", "--scheduler", "tcp://127.0.0.1:1",
                                     "--scheduler-timeout", "-1"], "--scheduler-timeout"),
    ("sweep-scheduler-timeout-nan", ["sweep", f"{D}/sw.toml", "--out", f"{D}/s", "--scheduler-timeout", "nan"],
     "--scheduler-timeout"),
    ("sweep-chunk-zero", ["sweep", f"{D}/sw.toml", "--out", f"{D}/s", "--chunk", "0"], "--chunk"),
    ("tune-trials-zero", ["tune", f"{D}/tu.toml", "--out", f"{D}/t", "--trials", "0"], "--trials"),
    ("tune-compare-bad", ["tune", f"{D}/tu.toml", "--out", f"{D}/t", "--compare", f"{D}/nosweep"], "--compare"),
    ("tune-compare-file", ["tune", f"{D}/tu.toml", "--out", f"{D}/t", "--compare", f"{D}/afile"], "--compare"),
    ("tune-space-unknown-key", ["tune", f"{D}/tu_space.toml", "--out", f"{D}/t"], "tune.space[0].key"),
    ("sweep-values-and-dist", ["sweep", f"{D}/sw_both.toml", "--out", f"{D}/s"], "values"),
    ("simulate-builtin-unknown", ["simulate", "stepp"], "stepp"),
    ("compare-builtin-unknown", ["compare", "comparee"], "comparee"),
    ("codegen-builtin-unknown", ["codegen", "stepp", "--out", f"{D}/c"], "stepp"),
    ("sweep-builtin-unknown", ["sweep", "nope_sweep", "--out", f"{D}/s"], "nope_sweep"),
    ("tune-builtin-unknown", ["tune", "nope_tune", "--out", f"{D}/t"], "nope_tune"),
    ("simulate-builtin-comparison", ["simulate", "compare"], "tvsmc compare"),
    ("simulate-builtin-sweep", ["simulate", "tf_payload_sweep"], "tvsmc sweep"),
    ("simulate-comparison-file", ["simulate", f"{D}/cmp.toml"], "tvsmc compare"),
    ("simulate-comparison-bad-target", ["simulate", f"{D}/cmp_target.toml"], "compare"),
    ("compare-bad-target", ["compare", f"{D}/cmp_target.toml"], "compare.target"),
    ("compare-builtin-scenario", ["compare", "step"], "tvsmc reproduce"),
    ("compare-not-comparison", ["compare", f"{D}/ok.toml"], "compare"),
    ("codegen-builtin-comparison", ["codegen", "compare", "--out", f"{D}/c"], "tvsmc compare"),
    ("codegen-ideal", ["codegen", f"{D}/ideal.toml", "--out", f"{D}/c"], "kind"),
    ("codegen-multi-no-case", ["codegen", f"{D}/multi.toml", "--out", f"{D}/c"], "--case"),
    ("codegen-unknown-case", ["codegen", f"{D}/multi.toml", "--out", f"{D}/c", "--case", "zz"], "--case"),
    ("reproduce-study", ["reproduce", "tf_payload_sweep"], "tvsmc sweep"),
    ("reproduce-tune-study", ["reproduce", "tf_payload_tune"], "tvsmc tune"),
    ("reproduce-unknown-lists-comparisons", ["reproduce", "bogus"], "compare_ur5"),
    ("scenarios-show-lists-all", ["scenarios", "--show", "bogus"], "compare_ur5"),
    ("scenarios-force-alone", ["scenarios", "--force"], "--force"),
    ("design-bogus-first", ["design", "--bogus"], "unrecognized arguments: --bogus"),
    ("simulate-bogus-first", ["simulate", "--bogus"], "unrecognized arguments: --bogus"),
    ("compare-bogus-first", ["compare", "--bogus"], "unrecognized arguments: --bogus"),
    ("sweep-bogus-first", ["sweep", "--bogus"], "unrecognized arguments: --bogus"),
    ("tune-bogus-first", ["tune", "--bogus"], "unrecognized arguments: --bogus"),
    ("codegen-bogus-first", ["codegen", "--bogus"], "unrecognized arguments: --bogus"),
    ("design-tn-ratio-one", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn-ratio", "1"], "--tn-ratio"),
    ("design-tn-ratio-nan", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn-ratio", "nan"], "--tn-ratio"),
    ("design-tn-and-ratio", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", "--tn", "0.3", "--tn-ratio", "0.2"],
     "--tn-ratio"),
    ("design-zero-error-inverse", ["design", "--c", "10", "--e0", "0", "--max-error-accel", "30"], "e0 = 0"),
    ("design-zero-error-inverse-tn", ["design", "--c", "10", "--e0", "0", "--tf", "0.8", "--max-error-accel", "30"],
     "e0 = 0"),
    ("simulate-q0-huge", ["simulate", f"{D}/q0_huge.toml", "--out", f"{D}/r"], "q0"),
    ("simulate-delay-long", ["simulate", f"{D}/delay_long.toml", "--out", f"{D}/r"], "delay_periods"),
    ("simulate-record-long", ["simulate", f"{D}/record_long.toml", "--out", f"{D}/r"], "record_every"),
    ("simulate-empty-config", ["simulate", ""], "CONFIG"),
    ("top-bogus-with-command", ["--bogus", "design"], "--bogus"),
]

# ---------------------------------------------------------------- every key of the schema, every command
BAD += [(f"simulate-key-{sec}.{key}-{i}", ["simulate", f"{D}/key_{i}.toml", "--out", f"{D}/r"], needle)
        for i, (sec, key, _, needle) in enumerate(KEY_CASES)]
BAD += [(f"codegen-key-{sec}.{key}-{i}", ["codegen", f"{D}/key_{i}.toml", "--out", f"{D}/c"], needle)
        for i, (sec, key, _, needle) in enumerate(KEY_CASES) if sec in ("controller", "plant", "simulation")]
BAD += [(f"sweep-key-{sec}.{key}-{i}", ["sweep", f"{D}/skey_{i}.toml", "--out", f"{D}/s"], needle)
        for i, (sec, key, _, needle) in enumerate(KEY_CASES) if sec in ("hardware", "reference")]
BAD += [(f"simulate-law-{law}.{key}-{i}", ["simulate", f"{D}/law_{i}.toml", "--out", f"{D}/r"], f"controller.{key}")
        for i, (law, key, _) in enumerate(LAW_CASES)]
BAD += [(f"design-{opt}-{v}", ["design", "--c", "10", "--e0", "-1", "--tf", "0.8", f"--{opt}", v], opt.replace("-", "_"))
        for opt in ("de0", "T") for v in ("abc", "inf")]


# ---------------------------------------------------------------- the Python API
def _py_cases() -> list[tuple[str, object, str]]:
    """``(id, call, needle)``: ``call()`` must raise TypeError or ValueError whose message holds ``needle``.

    Built lazily (imports tvsmc): every registered control law and plant, each of its numeric
    keys given text and a value below its bound, plus the functions a user calls.
    """
    import numpy as np

    import tvsmc
    from tvsmc import _registry
    from tvsmc.plants import TwoLinkArm

    arm = TwoLinkArm()
    out = []
    required = {"Kp": 100.0, "Kd": 20.0}
    for role in ("controller", "plant"):
        for name, cls in sorted(_registry.components(role).items()):
            if role == "plant" and name != "two_link":
                continue  # the URDF arm needs a file; its loader has cases below
            base = {"model": arm} if role == "controller" else {}
            keys = _registry.component_keys(cls)
            base.update({k: required.get(k, 1.0) for k, key in keys.items() if key.required})
            for k, key in keys.items():
                if key.kind not in ("float", "int", "joint"):
                    if key.choices:
                        out.append((f"py-{name}-{k}-choice", lambda c=cls, b=base, k=k: c(**{**b, k: "bogus"}), k))
                    continue
                out.append((f"py-{name}-{k}-text", lambda c=cls, b=base, k=k: c(**{**b, k: "x"}), k))
                if key.lo is not None:
                    bad = key.lo - 1.0 if not key.lo_open else key.lo
                    out.append((f"py-{name}-{k}-low", lambda c=cls, b=base, k=k, v=bad: c(**{**b, k: v}), k))
                if key.hi is not None:
                    bad = key.hi + 1.0 if not key.hi_open else key.hi
                    out.append((f"py-{name}-{k}-high", lambda c=cls, b=base, k=k, v=bad: c(**{**b, k: v}), k))
                out.append((f"py-{name}-{k}-nan", lambda c=cls, b=base, k=k: c(**{**b, k: float("nan")}), k))
    sc = tvsmc.SimulationConfig
    for k, v in (("T", -1.0), ("T", "1"), ("T", 0.0), ("Ts", -1e-4), ("Ts", 2.0), ("substeps", 0), ("substeps", 1.5),
                 ("record_every", 0), ("state_bound", 0.0), ("q0", "x"), ("q0", [1e300, 0.0]), ("qd0", [1.0]),
                 ("record_every", 10 ** 9)):
        out.append((f"py-SimulationConfig-{k}-{v!r:.12}", lambda k=k, v=v: sc(**{k: v}), k))
    tvf = tvsmc.TimeVaryingForcing
    good = dict(c=10.0, e0=-1.0, de0=0.0, tf=0.8, tn=0.4)
    for k, v in (("c", 0.0), ("c", "10"), ("e0", "-1"), ("e0", float("nan")), ("de0", "0"), ("tf", -0.8), ("tf", 0.0),
                 ("tn", 0.9), ("tn", 0.0), ("tn", "0.4"), ("tf", 1e300)):
        out.append((f"py-TimeVaryingForcing-{k}-{v!r:.12}", lambda k=k, v=v: tvf(**{**good, k: v}), k))
    for cls in (tvsmc.ExponentialForcing,):
        out.append((f"py-{cls.__name__}-c-text", lambda cls=cls: cls(c="10", e0=-1.0), "c"))
        out.append((f"py-{cls.__name__}-c-zero", lambda cls=cls: cls(c=0.0, e0=-1.0), "c"))
    from tvsmc.experiment_config import load_scenario, parse_scenario
    from tvsmc.reproduce import reproduce, run_scenario

    ok = {"name": "x", "simulation": {"T": 0.05}, "metrics": {"T": 0.05}, "cases": [{"label": "a"}]}
    out += [
        ("py-run_scenario-None", lambda: run_scenario(None), "scenario"),
        ("py-run_scenario-name", lambda: run_scenario("step"), "scenario"),
        ("py-run_scenario-T", lambda: run_scenario(parse_scenario(ok, "x"), T=-1.0), "T"),
        ("py-reproduce-str", lambda: reproduce("step", None), "scenarios"),
        ("py-reproduce-None-member", lambda: reproduce([None], None), "scenarios[0]"),
        ("py-load_scenario-None", lambda: load_scenario(None), "scenario = None"),
        ("py-load_scenario-missing", lambda: load_scenario("/nonexistent/x.toml"), "x.toml"),
        ("py-parse_scenario-cases-empty", lambda: parse_scenario({"name": "x", "cases": []}, "x"), "cases"),
        ("py-parse_scenario-no-name", lambda: parse_scenario({"cases": [{"label": "a"}]}, "x"), "name"),
        ("py-simulate_batch-None", lambda: tvsmc.simulate_batch([None]), "experiments[0]"),
        ("py-simulate_batch-one", lambda: tvsmc.simulate_batch(parse_scenario(ok, "x").cases[0].experiment),
         "experiments"),
        ("py-simulate_batch-keep", lambda: tvsmc.simulate_batch([], keep="all"), "keep"),
        ("py-simulate_batch-T", lambda: tvsmc.simulate_batch([], T=0.0), "T"),
        ("py-simulate_batch-workers", lambda: tvsmc.simulate_batch([], workers=0), "workers"),
        ("py-simulate-None", lambda: tvsmc.simulate(None), "simulate"),
        ("py-Experiment-plant", lambda: tvsmc.Experiment(None, None, None), "plant"),
        ("py-init-joints", lambda: parse_scenario(ok, "x").cases[0].experiment.controller.init(
            0.0, np.zeros(3), np.zeros(3), (np.zeros(3),) * 3), "q_meas"),
        ("py-delay-long", lambda: parse_scenario({**ok, "hardware": {"delay_periods": 5000}}, "x"), "delay_periods"),
        ("py-StepReference-text", lambda: tvsmc.StepReference(("a", "b")), "q_d"),
        ("py-TwoLinkArm-payload-text", lambda: TwoLinkArm(payload="heavy"), "payload"),
        ("py-TwoLinkArm-with_payload-neg", lambda: arm.with_payload(-1.0), "payload"),
    ]
    from tvsmc.plants.urdf import from_urdf

    out += [("py-from_urdf-None", lambda: from_urdf(None), "path"),
            ("py-from_urdf-missing", lambda: from_urdf("/nonexistent/arm.urdf"), "arm.urdf")]
    from tvsmc import design as dz

    for fn, args, needle in ((dz.design, (0.0, -1.0, 0.0, 0.8, 0.4), "c"), (dz.design, (10.0, -1.0, 0.0, 0.8, 0.9), "tn"),
                             (dz.design, (10.0, "x", 0.0, 0.8, 0.4), "e0"), (dz.design, (10.0, -1.0, 0.0, -0.8, 0.4), "tf"),
                             (dz.min_terminal_time, (10.0, -1.0, 0.0, 0.0), "max_error_accel"),
                             (dz.min_terminal_time, (10.0, 0.0, 0.0, 30.0), "e0"),
                             (dz.min_switching_time, (10.0, 0.0, 0.0, 0.8, 30.0), "e0"),
                             (dz.min_switching_time, (10.0, -1.0, 0.0, -0.8, 30.0), "tf")):
        out.append((f"py-{fn.__name__}-{needle}-{args[1]!r}", lambda fn=fn, args=args: fn(*args), needle))
    out.append(("py-min_terminal_time-ratio", lambda: dz.min_terminal_time(10.0, -1.0, 0.0, 30.0, tn_ratio=1.0),
                "tn_ratio"))
    from tvsmc import compare as cp
    from tvsmc import metrics as mt

    t = np.linspace(0.0, 1.0, 11)
    out += [
        ("py-control_energy-t", lambda: cp.control_energy([0.0], [1.0]), "t"),
        ("py-rms-shape", lambda: cp.rms(t, np.ones(5)), "x"),
        ("py-time_at_limit-t", lambda: cp.time_at_limit(t[::-1], np.ones(11), 1.0), "t"),
        ("py-reaching_time-shape", lambda: cp.reaching_time(t, np.ones(3)), "x"),
        ("py-tune_gain-bracket", lambda: cp.tune_gain(parse_scenario(ok, "x").cases[0].experiment, "c", 0.1, 5.0, 1.0),
         "bracket"),
        ("py-with_gain-unknown", lambda: cp.with_gain(parse_scenario(ok, "x").cases[0].experiment, "zeta", 1.0),
         "zeta"),
        ("py-load_comparison-none", lambda: cp.load_comparison("name = 'x'\n[[cases]]\nlabel = 'a'\n"), "compare"),
        ("py-load_comparison-target", lambda: cp.load_comparison(
            "name = 'x'\n[[cases]]\nlabel = 'a'\n[compare]\ntarget = 'NOPE'\n"), "compare.target"),
        ("py-settling_time-fraction", lambda: mt.settling_time(t, np.ones(11), fraction=1.5), "fraction"),
        ("py-iae-T", lambda: mt.iae(t, np.ones(11), -1.0), "T"),
    ]
    try:
        from tvsmc.sweep import parse_sweep
        from tvsmc.sweep.tune import parse_tune, run_tune
    except ImportError:  # pragma: no cover - without the sweep extra
        return out
    out += [
        ("py-parse_sweep-none", lambda: parse_sweep(None), "sweep"),
        ("py-parse_sweep-params", lambda: parse_sweep({"params": []}), "params"),
        ("py-parse_sweep-both", lambda: parse_sweep({"samples": 2, "params": [
            {"key": "plant.payload", "values": [0.1], "dist": "uniform", "lo": 0.0, "hi": 1.0}]}), "values"),
        ("py-parse_sweep-key", lambda: parse_sweep({"params": [{"key": "payload", "values": [0.1]}]}), "key"),
        ("py-parse_tune-none", lambda: parse_tune(None), "tune"),
        ("py-parse_tune-trials", lambda: parse_tune({"trials": 0}), "trials"),
        ("py-parse_tune-space", lambda: parse_tune({"space": []}), "space"),
        ("py-run_tune-no-table", lambda: run_tune({"name": "x", "cases": [{"label": "a"}]}, "x", "/tmp/never"), "tune"),
        ("py-run_tune-workers", lambda: run_tune({**ok, "tune": {}}, "x", "/tmp/never", workers=0), "workers"),
    ]
    return out


def py_run(call) -> tuple[bool, str]:
    """Run ``call()``; (raised TypeError/ValueError, its message or what happened instead)."""
    try:
        r = call()
    except (TypeError, ValueError) as exc:
        return True, str(exc)
    except Exception as exc:  # noqa: BLE001 - anything else is unclean
        return False, f"raised {type(exc).__name__}: {exc}"
    return False, f"accepted: {r!r:.200}"


def make_files(d: Path) -> None:
    """Write :data:`FILES` into the folder ``d``."""
    for name, content in FILES.items():
        p = d / name
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content)


def run(argv: list[str], d: Path) -> tuple[int, str, str]:
    """Run ``tvsmc argv`` in-process (cwd ``d``); return (exit status, stdout, stderr)."""
    from tvsmc.cli import main

    argv = [a.replace(D, str(d)) for a in argv]
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(d)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else 1
            except Exception as exc:  # noqa: BLE001 - a traceback is what we count as unclean
                import traceback

                traceback.print_exc()
                rc = f"raised {type(exc).__name__}"
    finally:
        os.chdir(cwd)
    return rc, out.getvalue(), err.getvalue()


def clean(rc, err: str) -> bool:
    """One line ``tvsmc: error: ...``, no traceback, exit status 2."""
    lines = err.strip().splitlines()
    return rc == 2 and len(lines) == 1 and lines[0].startswith("tvsmc: error: ") and "Traceback" not in err


if __name__ == "__main__":  # pragma: no cover
    import tempfile

    n_clean, bad = 0, []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        make_files(d)
        for ident, argv, needle in BAD:
            rc, _, err = run(argv, d)
            needle = needle.replace(D, str(d))
            ok = clean(rc, err) and needle in err
            n_clean += ok
            if not ok:
                bad.append(f"  {ident}: rc={rc} {err.strip()[:300]!r}")
    py = _py_cases()
    for ident, call, needle in py:
        ok, msg = py_run(call)
        ok = ok and needle in msg
        n_clean += ok
        if not ok:
            bad.append(f"  {ident}: {msg[:300]!r}")
    print(f"clean: {n_clean} of {len(BAD) + len(py)} ({len(BAD)} command lines, {len(py)} Python calls)")
    print("\n".join(bad))
    sys.exit(0)
