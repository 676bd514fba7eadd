"""A battery of bad command lines: each must stop with one line ``tvsmc: error: ...`` and exit 2.

Used by ``tests/test_cli_bad_inputs.py`` (which also checks that the line names the field) and
runnable on its own to count the clean ones::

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
}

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
     "tn_ratio = 2"),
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
    print(f"clean: {n_clean} of {len(BAD)}")
    print("\n".join(bad))
    sys.exit(0)
