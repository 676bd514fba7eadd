"""What every sub-command of ``tvsmc`` shares: the parser, one-line errors, output helpers.

Bad input raises :class:`ValueError` (or :class:`UsageError` from the parser); :func:`tvsmc.cli.main`
prints it as one line ``tvsmc: error: ...`` without a traceback and exits with status 2.
"""

from __future__ import annotations

import argparse
import re
import sys

__all__ = ["NEGATIVE_NUMBER", "UsageError", "Parser", "use_file_backend", "say_written", "DEFAULT_OUT", "load_document",
           "run_bar", "need_sweep_extra"]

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


def load_document(config: str) -> tuple[dict, str]:
    """The TOML document of CONFIG (a file, or a built-in scenario's name) and its source name."""
    import tomllib
    from pathlib import Path

    path = Path(config)
    if not path.exists() and "/" not in config and not config.endswith(".toml"):
        from .. import scenarios

        return tomllib.loads(scenarios.text(config)), f"{config}.toml"
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{config}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ValueError(f"{config}: cannot read the file: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(text), str(config)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{config}: invalid TOML: {exc}") from None


def run_bar(args, desc: str):
    """A tqdm progress bar of runs on a terminal (runs done, runs/s, ETA), else None."""
    if args.json or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=0, desc=desc, unit="run", file=sys.stderr, leave=False, smoothing=0.1)


def need_sweep_extra() -> None:
    """Raise the one-line error of ``sweep``/``tune`` without the ``sweep`` extra."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise ValueError("sweep/tune need the 'sweep' extra: pip install 'tvsmc[sweep]'") from None
