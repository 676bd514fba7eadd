"""Sub-command ``tvsmc scenarios [--show NAME] [--write NAME FILE [--force]]``: the built-ins.

List the built-in scenarios, print one, or write one out as the starting point of one's own.
"""

from __future__ import annotations

import sys

from .common import COMPARISON_TABLES, say_written


def add_commands(sub) -> None:
    """Register ``scenarios`` on the sub-parser set."""
    c = sub.add_parser("scenarios", help="list the built-in scenarios, or write one out",
                       description="Without options, list the built-in scenarios.")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--show", metavar="NAME", help="print the TOML of a built-in scenario")
    g.add_argument("--write", nargs=2, metavar=("NAME", "FILE"), help="write a built-in scenario to FILE")
    c.add_argument("--force", action="store_true", help="with --write: overwrite an existing FILE")
    c.set_defaults(func=cmd_scenarios)


def cmd_scenarios(args) -> int:
    from pathlib import Path

    from .. import scenarios
    from .._io import atomic_write_text

    if args.force and not args.write:
        raise ValueError("scenarios: --force is only for --write NAME FILE (it overwrites FILE)")
    if args.show:
        sys.stdout.write(scenarios.text(args.show))
        return 0
    if args.write:
        from .._io import missing_folders

        name, dest = args.write
        text = scenarios.text(name)
        if not dest.strip():
            raise ValueError("scenarios: --write FILE '' is empty: give a file name such as my.toml")
        path = Path(dest)
        if path.is_dir():
            raise ValueError(f"scenarios: --write {dest} is a folder: give a file name such as {path / 'my.toml'}")
        if path.exists() and not args.force:
            raise ValueError(f"scenarios: {dest} exists; pass --force to overwrite it")
        mine = own_name(path)
        plain = path.stem.lower().replace(" ", "_")
        if mine != plain:
            print(f"tvsmc: warning: the file name {path.name!r} is not a valid scenario name ([a-z0-9_-]); "
                  f"the scenario is named {mine!r}", file=sys.stderr)
        text = rename_scenario(text, mine)
        created = missing_folders(path)
        atomic_write_text(path, text)
        say_written(dest, created)
        import tomllib

        doc = tomllib.loads(text)
        run = next((c for c in ("sweep", "tune") if c in doc), None) or \
            ("compare" if set(COMPARISON_TABLES) & set(doc) else "simulate")  # its command
        print(f'its name is "{mine}" (results go to <out>/{mine}/); edit it, then run: tvsmc {run} {dest}')
        return 0
    every = scenarios.every_name()
    w = max(len(n) for n in every)
    for head, group in (("scenarios (tvsmc reproduce NAME)", scenarios.names() + list(scenarios.RUNNERS)),
                        ("comparisons (tvsmc compare NAME)", list(scenarios.COMPARISONS)),
                        ("equal promised time (tvsmc reproduce NAME)", list(scenarios.PROMISES)),
                        ("studies (tvsmc sweep NAME / tvsmc tune NAME --out DIR)", scenarios.studies())):
        print(head)
        for name in group:
            why = scenarios.missing(name)
            print(f"  {name:<{w}}  {scenarios.title(name)}" + ("" if why is None else f" ({why})"))
    return 0


def own_name(path) -> str:
    """A scenario name from a file name: ``My Run.toml`` -> ``my_run``, ``Müller.toml`` -> ``muller``
    (lower case, ``[a-z0-9_-]``; ``mine`` when nothing is left)."""
    import re
    import unicodedata
    from pathlib import Path

    ascii_stem = unicodedata.normalize("NFKD", Path(path).stem).encode("ascii", "ignore").decode("ascii")
    stem = re.sub(r"[^a-z0-9_-]+", "_", ascii_stem.lower()).strip("_-")
    return stem or "mine"


def rename_scenario(text: str, name: str) -> str:
    """``text`` with its top-level ``name = "..."`` line replaced by ``name``.

    A scenario written out keeps the built-in's name otherwise, and ``tvsmc simulate`` would
    write over the reproduction's ``<out>/<built-in>/`` folder.
    """
    import re

    new, n = re.subn(r'^name = "[^"\n]*"', f'name = "{name}"', text, count=1, flags=re.MULTILINE)
    if n != 1:  # pragma: no cover - every built-in has a name line
        raise AssertionError("built-in scenario without a name line")
    return new
