"""Sub-command ``tvsmc design``: TVSMC design from the ideal sliding motion (forward or inverse)."""

from __future__ import annotations

import argparse
import json
import sys

from .common import say_written, use_file_backend


def add_commands(sub) -> None:
    """Register ``design`` on the sub-parser set."""
    d = sub.add_parser("design", help="TVSMC design from the ideal sliding motion (forward or inverse)",
                       description="Forward design: alpha, IAE, ITAE, peak |f|, peak |e''| per tn. Inverse design "
                                   "(--max-error-accel): the smallest tf (without --tf) or the smallest tn (with --tf) "
                                   "whose peak |e''| stays within the bound.")
    d.add_argument("--c", type=float, required=True, help="slope c > 0 [1/s]")
    d.add_argument("--e0", type=float, required=True, help="initial error [rad]")
    d.add_argument("--de0", type=float, default=0.0, help="initial error rate [rad/s] (default 0)")
    d.add_argument("--tf", type=float, help="terminal time [s]")
    d.add_argument("--tn", type=float, nargs="+", help="switching time(s) [s], 0 < tn < tf")
    d.add_argument("--tn-ratio", type=float, default=None, help="tn / tf when tn is not given (default 0.5)")
    d.add_argument("--T", type=float, default=1.0, help="horizon of IAE and ITAE [s] (default 1)")
    d.add_argument("--max-error-accel", type=float, help="bound on peak |e''| [rad/s^2] for the inverse design")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.add_argument("--plot", metavar="FILE", help="draw e(t) and f(t) (PNG/PDF/SVG by suffix)")
    d.set_defaults(func=cmd_design)


def cmd_design(args: argparse.Namespace) -> int:
    from .. import design as dz

    if args.plot is not None:
        from ..plotting import figure_format

        if not args.plot.strip():
            raise ValueError("design: --plot '' is empty: give a file name such as fig1.png")
        try:
            figure_format(args.plot)
        except ValueError as exc:
            raise ValueError(f"design: --plot: {exc}") from None
    if args.tn and args.tn_ratio is not None:
        raise ValueError("design: give either --tn or --tn-ratio (tn = tn_ratio * tf), not both")
    ratio = 0.5 if args.tn_ratio is None else args.tn_ratio
    if not 0 < ratio < 1:  # named here: the forcing function would blame the tn made from it
        raise ValueError(f"design: --tn-ratio = {ratio:g} is invalid: must satisfy 0 < tn_ratio < 1 (tn = tn_ratio * tf)")
    if args.max_error_accel is not None:
        if args.tn:
            raise ValueError("design: give either --tn (forward design) or --max-error-accel (inverse design), not both")
        if args.tf is None:
            designs = [dz.min_terminal_time(args.c, args.e0, args.de0, args.max_error_accel, tn_ratio=ratio)]
        else:
            designs = [dz.min_switching_time(args.c, args.e0, args.de0, args.tf, args.max_error_accel)]
    else:
        if args.tf is None:
            raise ValueError("design: --tf is required for the forward design (or give --max-error-accel)")
        tns = args.tn if args.tn else [ratio * args.tf]
        designs = [dz.design(args.c, args.e0, args.de0, args.tf, tn, T=args.T) for tn in tns]
    created = None
    if args.plot is not None:  # drawn first: a destination that cannot be written stops before any output
        from .._io import missing_folders
        from ..forcing import TimeVaryingForcing

        use_file_backend()
        from ..plotting import plot_ideal, save_figure

        fns = [TimeVaryingForcing(d.c, d.e0, d.de0, d.tf, d.tn) for d in designs]
        bound = "" if args.max_error_accel is None else f", peak |e''| <= {args.max_error_accel:g} rad/s^2"
        title = (f"TVSMC design: e' = -c e + f(t), c = {args.c:g} 1/s, e0 = {args.e0:g} rad, "
                 f"de0 = {args.de0:g} rad/s{bound}")
        fig, _ = plot_ideal(fns, [f"tf = {d.tf:.4g} s, tn = {d.tn:.4g} s" for d in designs],
                            T=max(args.T, max(d.tf for d in designs)), title=title)
        created = missing_folders(args.plot)
        try:
            save_figure(fig, args.plot)
        finally:
            import matplotlib.pyplot as plt

            plt.close(fig)
    if args.json:
        print(json.dumps({"designs": [d.to_dict() for d in designs]}))
    else:
        cols = (("tf [s]", 12), ("tn [s]", 12), ("alpha [rad/s]", 14), ("IAE [rad s]", 12), ("ITAE [rad s^2]", 14),
                ("peak|f| [rad/s]", 15), ("peak|e''| [rad/s^2]", 19))
        print(f"TVSMC design, c = {args.c:g} 1/s, e0 = {args.e0:g} rad, de0 = {args.de0:g} rad/s "
              f"(IAE, ITAE over [0, {args.T:g}] s)")
        print(" ".join(f"{name:>{w}}" for name, w in cols))
        for d in designs:  # significant digits, not fixed decimals: tf = 1e-12 s must not print as 0.000000
            vals = (d.tf, d.tn, d.alpha, d.iae, d.itae, d.peak_f, d.peak_error_accel)
            print(" ".join(f"{v:>{w}.7g}" for v, (_, w) in zip(vals, cols)))
    if created is not None:
        say_written(args.plot, created, sys.stderr if args.json else sys.stdout)
    return 0
