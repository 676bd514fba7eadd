"""What every sub-command of ``tvsmc`` shares: the parser, one-line errors, output helpers.

Bad input raises :class:`ValueError` (or :class:`UsageError` from the parser); :func:`tvsmc.cli.main`
prints it as one line ``tvsmc: error: ...`` without a traceback and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

__all__ = ["NEGATIVE_NUMBER", "UsageError", "Parser", "use_file_backend", "say_written", "DEFAULT_OUT", "load_document",
           "progress_bar", "need_sweep_extra", "check_out", "check_workers", "config_source", "unknown_options",
           "add_warm_option", "warm_cases", "add_figure_option", "figure_workers"]

#: What argparse takes for a negative number (its own pattern misses -1e6, -inf and -nan, so
#: ``--e0 -1e6`` failed with "expected one argument").
NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$|^-(?:inf|infinity|nan)$", re.IGNORECASE)

#: The output folder of ``reproduce`` and ``simulate`` when ``--out`` is not given.
DEFAULT_OUT = "results"


class UsageError(ValueError):
    """A command line argparse rejected (printed as one line, exit status 2)."""


class Parser(argparse.ArgumentParser):
    """argparse with negative numbers in any float notation and one-line errors.

    An error names the sub-command and points at its ``--help`` instead of printing the usage
    block (the style of every other tvsmc error: one line, exit status 2).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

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


def check_out(command: str, out: str, option: str = "--out", folder: bool = True) -> str:
    """``out`` checked before any work: not empty, no file in the way, names not too long, writable.

    ``folder``: ``out`` is a folder to create or fill (else a file to write). Raises ValueError
    naming ``option``, the path and the reason (never a raw ``[Errno ...]``).
    """
    what = "folder" if folder else "file"
    if not isinstance(out, str) or not out.strip():
        raise ValueError(f"{command}: {option} '' is empty: give a {what}, e.g. {option} "
                         f"{DEFAULT_OUT if folder else 'out.png'}")
    p = Path(out)
    for part in p.parts:  # first: exists() itself fails on a name the file system cannot hold
        if len(os.fsencode(part)) > 255:
            raise ValueError(f"{command}: {option} {out[:40]}...: the name {part[:20]}... is too long for a file "
                             f"system ({len(os.fsencode(part))} bytes; at most 255)")
    if folder and p.exists() and not p.is_dir():
        raise ValueError(f"{command}: {option} {out} is a file, not a folder: give a folder")
    if not folder and p.is_dir():
        raise ValueError(f"{command}: {option} {out} is a folder: give a file name")
    top = p
    while not top.exists() and top != top.parent:
        top = top.parent
    if top.exists() and not top.is_dir():
        raise ValueError(f"{command}: {option} {out} cannot be made: {top} is a file, not a folder")
    if top.exists() and not os.access(top, os.W_OK | os.X_OK):
        raise ValueError(f"{command}: {option} {out} cannot be written: {top} is read-only or not writable by you")
    return out


def check_workers(command: str, n, option: str = "--workers") -> None:
    """One rule for every command: a worker count is an integer >= 1 (or absent: all cores)."""
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ValueError(f"{command}: {option} = {n} is invalid: must be an integer >= 1 (or leave it out: all cores)")


def add_warm_option(p: argparse.ArgumentParser) -> None:
    """``--warm-workers N``: the option of every command that runs several cases (simulate, compare, reproduce)."""
    p.add_argument("--warm-workers", type=int, default=None, metavar="N",
                   help="processes that first compile, side by side, the loops of the cases' combinations of "
                        "components that the cache does not hold yet (default: the number of CPUs; 1: compile "
                        "as the runs go)")


def add_figure_option(p: argparse.ArgumentParser) -> None:
    """``--figure-workers N``: processes that draw the scenarios' figures side by side."""
    p.add_argument("--figure-workers", type=int, default=None, metavar="N",
                   help="processes that draw the scenarios' figures side by side (default: the number of CPUs; "
                        "1: one after the other in this process)")


def figure_workers(command: str, args) -> int:
    """``--figure-workers``, checked (absent: the number of CPUs)."""
    n = getattr(args, "figure_workers", None)
    check_workers(command, n, "--figure-workers")
    return n or os.cpu_count() or 1


def warm_workers(command: str, args) -> int:
    """``--warm-workers``, checked (absent: the number of CPUs)."""
    n = getattr(args, "warm_workers", None)
    check_workers(command, n, "--warm-workers")
    return n or os.cpu_count() or 1


def warm_cases(command: str, scns, args) -> None:
    """Compile ahead, on ``--warm-workers`` processes, the combinations of the scenarios' cases
    that the cache does not hold yet, when there are two or more (:func:`tvsmc.warm.warm_ahead`): a
    first run of a file with several laws compiles them side by side instead of one after the
    other. A failed warm-up is reported on stderr and the runs compile as they go.
    """
    from .. import warm as wm

    workers = warm_workers(command, args)
    say = (lambda line: None) if args.json else (lambda line: print(f"tvsmc: compiled {line}", file=sys.stderr))
    try:
        out = wm.warm_ahead(((c.label, c.experiment) for s in scns for c in s.cases), workers=workers, progress=say)
    except Exception as exc:  # the runs compile what is missing, and report their own errors
        print(f"tvsmc: the warm-up failed ({type(exc).__name__}: {exc}); compiling as the runs go", file=sys.stderr)
        return
    if out is not None and not args.json:
        print(f"tvsmc: compiled {out['combinations']} combinations on {min(workers, out['combinations'])} processes "
              f"in {out['seconds']:.1f} s (once for these sources)", file=sys.stderr)


def config_source(command: str, config: str) -> tuple[str, str | None]:
    """What ``CONFIG`` names: a file (``(path, None)``) or else a built-in (``(name, "builtin")``).

    A file of that name wins; a name that is neither is one line naming both possibilities.
    """
    from .. import scenarios

    if not isinstance(config, str) or not config.strip():
        raise ValueError(f"{command}: CONFIG '' is empty: give a scenario file or a built-in name")
    if Path(config).exists():
        if Path(config).is_dir():
            raise ValueError(f"{command}: {config} is a folder: give a scenario file (.toml) or a built-in name")
        return config, None
    if scenarios.kind(config) is not None:
        return config, "builtin"
    raise ValueError(f"{command}: {config}: cannot read the file: no such file, and no built-in has that name "
                     f"(built-ins: {', '.join(scenarios.every_name())})")


#: The tables that make a scenario file a comparison, run by ``tvsmc compare`` (``[compare]``: laws
#: tuned to one settling time; ``[promise]``: at one promised time; ``[chattering]``: the switching x
#: velocity-source study), and the kind of built-in (:func:`tvsmc.scenarios.kind`) of each.
COMPARISON_TABLES = {"compare": "comparison", "promise": "promise", "chattering": "runner"}


def comparison_source(command: str, config: str) -> tuple[str | None, str | None, str | None]:
    """What kind of comparison ``CONFIG`` (a file or a built-in's name) is: (table, path or TOML
    text, source for messages); table is a key of :data:`COMPARISON_TABLES`, or None when CONFIG
    is not a comparison. A file is read by the one reader (its errors name the file)."""
    from .. import scenarios
    from ..experiment_config import read_scenario_file

    where, builtin = config_source(command, config)
    if builtin:
        kind = scenarios.kind(config)
        table = next((t for t, k in COMPARISON_TABLES.items() if k == kind), None)
        return table, (scenarios.text(config) if table else None), f"{config}.toml"
    doc, _, _ = read_scenario_file(where)
    return next((t for t in COMPARISON_TABLES if t in doc), None), where, None


def unknown_options(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """The ``--options`` of ``argv`` that the sub-command's parser does not know (or abbreviate).

    Checked before argparse's own checks, so ``design --bogus`` says "unrecognized arguments:
    --bogus" rather than that ``--c`` is required.
    """
    known = [o for a in parser._actions for o in a.option_strings]  # argparse has no public accessor
    bad = []
    for tok in argv:
        if tok == "--":
            break
        if not tok.startswith("--") or NEGATIVE_NUMBER.match(tok):
            continue
        name = tok.split("=", 1)[0]
        if not any(o.startswith(name) for o in known):
            bad.append(tok)
    return bad


def load_document(command: str, config: str) -> tuple[dict, str]:
    """The TOML document of CONFIG (a file, or a built-in scenario's name) and its source name."""
    import tomllib

    from .. import scenarios
    from ..experiment_config import read_scenario_file

    where, builtin = config_source(command, config)
    if builtin:
        return tomllib.loads(scenarios.text(config)), f"{config}.toml"
    doc, _, _ = read_scenario_file(Path(where), str(config))   # the one reader: relative paths resolved
    return doc, str(config)


#: seconds before the progress bar first shows: a command that ends sooner prints no bar at all
PROGRESS_DELAY_S = 1.0


def progress_bar(args, desc: str, unit: str, total: int | None = 0):
    """The one progress bar of every command: tqdm on stderr when it is a terminal, else None.

    Never under ``--json``, in a pipe or in a log file (no ``\\r`` frames there); on a terminal,
    only once the command has run for :data:`PROGRESS_DELAY_S`.
    """
    if getattr(args, "json", False) or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, delay=PROGRESS_DELAY_S, leave=False, smoothing=0.1)


def need_sweep_extra() -> None:
    """Raise the one-line error of ``sweep``/``tune`` without the ``sweep`` extra."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise ValueError("sweep/tune need the 'sweep' extra: pip install 'tvsmc[sweep]'") from None
