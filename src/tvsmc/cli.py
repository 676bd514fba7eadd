"""Command-line interface: ``tvsmc design``, ``tvsmc simulate``, ``tvsmc reproduce``, ...

Bad input prints one line ``tvsmc: error: ...`` naming the field, the value and what is
allowed, without a traceback, and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import re
import sys

__all__ = ["main"]

#: What argparse takes for a negative number (its own pattern misses -1e6, -inf and -nan, so
#: ``--e0 -1e6`` failed with "expected one argument").
_NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$|^-(?:inf|infinity|nan)$", re.IGNORECASE)


class UsageError(ValueError):
    """A command line argparse rejected (printed as one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse with negative numbers in any float notation and one-line errors.

    An error names the sub-command and points at its ``--help`` instead of printing the usage
    block (the style of every other tvsmc error: one line, exit status 2).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        sub = self.prog.removeprefix("tvsmc").strip()
        raise UsageError(f"{sub + ': ' if sub else ''}{message} (see: {self.prog} --help)")


def use_file_backend() -> None:
    """Draw with matplotlib's Agg backend (files only): the command line's choice, not the library's."""
    import matplotlib

    matplotlib.use("Agg")


def say_written(path, created, stream=None) -> None:
    """Print ``wrote PATH`` and the folders that were created for it."""
    extra = f" (created {', '.join(str(c) for c in created)})" if created else ""
    print(f"wrote {path}{extra}", file=stream or sys.stdout)


def _cmd_design(args: argparse.Namespace) -> int:
    from . import design as dz

    if args.plot is not None:
        from .plotting import figure_format

        if not args.plot.strip():
            raise ValueError("design: --plot '' is empty: give a file name such as fig1.png")
        try:
            figure_format(args.plot)
        except ValueError as exc:
            raise ValueError(f"design: --plot: {exc}") from None
    if args.max_error_accel is not None:
        if args.tn:
            raise ValueError("design: give either --tn (forward design) or --max-error-accel (inverse design), not both")
        if args.tf is None:
            designs = [dz.min_terminal_time(args.c, args.e0, args.de0, args.max_error_accel, tn_ratio=args.tn_ratio)]
        else:
            designs = [dz.min_switching_time(args.c, args.e0, args.de0, args.tf, args.max_error_accel)]
    else:
        if args.tf is None:
            raise ValueError("design: --tf is required for the forward design (or give --max-error-accel)")
        tns = args.tn if args.tn else [args.tn_ratio * args.tf]
        designs = [dz.design(args.c, args.e0, args.de0, args.tf, tn, T=args.T) for tn in tns]
    created = None
    if args.plot is not None:  # drawn first: a destination that cannot be written stops before any output
        from ._io import missing_folders
        from .forcing import TimeVaryingForcing

        use_file_backend()
        from .plotting import plot_ideal, save_figure

        fns = [TimeVaryingForcing(d.c, d.e0, d.de0, d.tf, d.tn) for d in designs]
        fig, _ = plot_ideal(fns, [f"tf = {d.tf:.4g} s, tn = {d.tn:.4g} s" for d in designs],
                            T=max(args.T, max(d.tf for d in designs)))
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


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _Parser(prog="tvsmc", description="Finite-time sliding-mode control of robot manipulators.")
    p.add_argument("--version", action="version", version=f"tvsmc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           help="design, reproduce, simulate or scenarios (tvsmc COMMAND --help)")

    d = sub.add_parser("design", help="TVSMC design from the ideal sliding motion (forward or inverse)",
                       description="Forward design: alpha, IAE, ITAE, peak |f|, peak |e''| per tn. Inverse design "
                                   "(--max-error-accel): the smallest tf (without --tf) or the smallest tn (with --tf) "
                                   "whose peak |e''| stays within the bound.")
    d.add_argument("--c", type=float, required=True, help="slope c > 0 [1/s]")
    d.add_argument("--e0", type=float, required=True, help="initial error [rad]")
    d.add_argument("--de0", type=float, default=0.0, help="initial error rate [rad/s] (default 0)")
    d.add_argument("--tf", type=float, help="terminal time [s]")
    d.add_argument("--tn", type=float, nargs="+", help="switching time(s) [s], 0 < tn < tf")
    d.add_argument("--tn-ratio", type=float, default=0.5, help="tn / tf when tn is not given (default 0.5)")
    d.add_argument("--T", type=float, default=1.0, help="horizon of IAE and ITAE [s] (default 1)")
    d.add_argument("--max-error-accel", type=float, help="bound on peak |e''| [rad/s^2] for the inverse design")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.add_argument("--plot", metavar="FILE", help="draw e(t) and f(t) (PNG/PDF/SVG by suffix)")
    d.set_defaults(func=_cmd_design)

    from . import _cli_sim

    _cli_sim.add_commands(sub)
    from . import _cli_codegen
    _cli_codegen.add_commands(sub)
    from . import _cli_compare  # issue 7: tvsmc compare
    _cli_compare.add_commands(sub)
    from . import _cli_sweep  # sweep, tune
    _cli_sweep.add_commands(sub)
    from . import _cli_warm  # issue 19: warm the disk cache
    _cli_warm.add_commands(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    commands = {"design", "reproduce", "simulate", "scenarios", "compare", "sweep", "tune", "codegen", "warm"}
    try:
        if argv and argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version") \
                and not commands & set(argv):
            raise UsageError(f"unrecognized arguments: {' '.join(argv)}; give a command first: "
                             f"{', '.join(sorted(commands))} (see: tvsmc --help)")
        args, extra = parser.parse_known_args(argv)
        if extra:  # name the sub-command whose options were wrong, not the top level
            raise UsageError(f"{args.command}: unrecognized arguments: {' '.join(extra)} "
                             f"(see: tvsmc {args.command} --help)")
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:
        print(f"tvsmc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tvsmc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
