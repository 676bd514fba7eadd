"""Command-line interface: ``tvsmc design``, ``tvsmc simulate``, ``tvsmc reproduce``, ...

One module per command (:mod:`tvsmc.cli.design`, :mod:`~tvsmc.cli.simulate`,
:mod:`~tvsmc.cli.reproduce`, :mod:`~tvsmc.cli.scenarios`, :mod:`~tvsmc.cli.compare`,
:mod:`~tvsmc.cli.sweep`, :mod:`~tvsmc.cli.tune`, :mod:`~tvsmc.cli.codegen`), what they share in
:mod:`tvsmc.cli.common`. Each module's ``add_commands(sub)`` registers its sub-parser.

Bad input prints one line ``tvsmc: error: ...`` naming the field, the value and what is
allowed, without a traceback, and exits with status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .common import Parser, UsageError, unknown_options

__all__ = ["main", "build_parser", "COMMANDS"]

#: The sub-commands, in the order ``tvsmc --help`` lists them; each is the module ``tvsmc.cli.<name>``.
COMMANDS = ("design", "reproduce", "simulate", "scenarios", "compare", "sweep", "tune", "codegen", "warm")


def build_parser() -> Parser:
    """The ``tvsmc`` parser with every sub-command of :data:`COMMANDS`."""
    from .._version import __version__
    from . import codegen, compare, design, reproduce, scenarios, simulate, sweep, tune, warm

    modules = {"design": design, "reproduce": reproduce, "simulate": simulate, "scenarios": scenarios,
               "compare": compare, "sweep": sweep, "tune": tune, "codegen": codegen, "warm": warm}

    p = Parser(prog="tvsmc", description="Finite-time sliding-mode control of robot manipulators.")
    p.add_argument("--version", action="version", version=f"tvsmc {__version__}")
    p.add_argument("--plugin", metavar="MODULE", action="append",
                   help="import MODULE first (repeatable, before the command): your own registered components, "
                        "selectable in scenario files by name")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           help=f"{', '.join(COMMANDS)} (tvsmc COMMAND --help)")
    for name in COMMANDS:
        modules[name].add_commands(sub)
    p.subcommands = dict(sub.choices)  # name -> its parser (main checks unknown options first)
    return p


def load_plugins(argv: list[str]) -> list[str]:
    """Import the modules of leading ``--plugin MODULE`` options (the user's own components,
    which register themselves on import) and return the rest of ``argv``.

    A scenario file never imports code; this is how a user allows it explicitly. The current
    folder is importable, as with ``python -m``.
    """
    import importlib

    rest = list(argv)
    while rest and (rest[0] == "--plugin" or rest[0].startswith("--plugin=")):
        if rest[0] == "--plugin":
            if len(rest) < 2 or rest[1].startswith("-") or not rest[1]:
                raise UsageError("--plugin needs a module name (tvsmc --plugin my_laws simulate my.toml)")
            name, rest = rest[1], rest[2:]
        else:
            name, rest = rest[0].split("=", 1)[1], rest[1:]
        if "" not in sys.path and "." not in sys.path and str(Path.cwd()) not in sys.path:
            sys.path.insert(0, str(Path.cwd()))
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise UsageError(f"--plugin {name}: cannot import it: {exc}") from None
    return rest


def main(argv: list[str] | None = None) -> int:
    """Run ``tvsmc argv``; return the exit status (0 done, 1 a claim failed, 2 bad input, 130 interrupted)."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    commands = set(COMMANDS)
    try:
        argv = load_plugins(argv)
        if argv and argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version"):
            raise UsageError(f"unrecognized arguments: {' '.join(argv)}; give a command first: "
                             f"{', '.join(sorted(commands))} (see: tvsmc --help)")
        if argv and argv[0] in parser.subcommands:  # an unknown option is named before a missing one
            bad = unknown_options(parser.subcommands[argv[0]], argv[1:])
            if bad:
                raise UsageError(f"{argv[0]}: unrecognized arguments: {' '.join(bad)} (see: tvsmc {argv[0]} --help)")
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
