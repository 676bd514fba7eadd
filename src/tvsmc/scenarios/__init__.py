"""The built-in scenarios: the experiments of spec section 7 as TOML files.

Each ``<name>.toml`` in this package is one experiment; :func:`load` validates it with
:func:`tvsmc.experiment_config.load_scenario`. A built-in can be written out as the starting
point of one's own (``tvsmc scenarios --write step my.toml``).

A built-in with a ``[sweep]`` or ``[tune]`` table is a *study* (:func:`studies`): it is run by
``tvsmc sweep`` / ``tvsmc tune``, not by ``tvsmc reproduce all``, so :func:`names` leaves it out.

Examples
--------
>>> names()
['fig1', 'step', 'payload', 'tf', 'tn', 'circle', 'ur5']
>>> studies()
['tf_payload_sweep', 'tf_payload_tune']
>>> load("step").cases[1].label
'TVSMC'
"""

from __future__ import annotations

from importlib import resources

__all__ = ["names", "studies", "every_name", "kind", "command", "title", "text", "load", "missing", "ORDER",
           "COMPARISONS", "PROMISES", "RUNNERS"]

#: Order of the paper's experiments (spec section 7); other built-ins follow alphabetically.
ORDER = ("fig1", "step", "payload", "tf", "tn", "circle")

#: Built-in comparisons of control laws (``tvsmc reproduce compare``, :mod:`tvsmc.compare`): not
#: scenarios of the paper, so not in :func:`names` (they tune gains before running).
COMPARISONS = ("compare", "compare_ur5")
#: Built-in equal-promised-time comparisons (``tvsmc reproduce compare_promise``, :mod:`tvsmc.promise`).
PROMISES = ("compare_promise",)

#: Built-in studies with a runner of their own (``tvsmc reproduce NAME``, in ``reproduce all``):
#: name -> module with ``load_chattering``-style ``load``/``run``/``write`` (issue 15: chattering).
RUNNERS = ("chattering",)


def _all() -> dict[str, dict]:
    import tomllib

    return {p.name[:-5]: tomllib.loads(p.read_text(encoding="utf-8"))
            for p in resources.files(__name__).iterdir() if p.name.endswith(".toml")}


def _is_study(doc: dict) -> bool:
    return "sweep" in doc or "tune" in doc


def names() -> list[str]:
    """Names of the built-in scenarios (not the comparisons, not the studies), in the paper's order."""
    found = {n for n, d in _all().items() if not _is_study(d)} - set(COMPARISONS) - set(PROMISES) - set(RUNNERS)
    return [n for n in ORDER if n in found] + sorted(found - set(ORDER))


def studies() -> list[str]:
    """Names of the built-in sweeps and tuning studies (``[sweep]`` or ``[tune]`` table), sorted."""
    return sorted(n for n, d in _all().items() if _is_study(d))


def every_name() -> list[str]:
    """Every built-in: the scenarios (:func:`names`), the comparisons, then the studies."""
    return names() + list(RUNNERS) + list(COMPARISONS) + list(PROMISES) + studies()


def kind(name: str) -> str | None:
    """``"scenario"``, ``"comparison"``, ``"promise"``, ``"sweep"`` or ``"tune"`` for a built-in; None if none."""
    if name in COMPARISONS:
        return "comparison"
    if name in PROMISES:
        return "promise"
    if name in RUNNERS:
        return "runner"
    doc = _all().get(name)
    if doc is None:
        return None
    return "sweep" if "sweep" in doc else "tune" if "tune" in doc else "scenario"


def command(name: str) -> str | None:
    """The ``tvsmc`` command that runs the built-in ``name`` (``reproduce``, ``compare``, ``sweep``, ``tune``)."""
    return {"scenario": "reproduce", "comparison": "compare", "promise": "reproduce", "runner": "reproduce",
            "sweep": "sweep",
            "tune": "tune"}.get(kind(name))


def missing(name: str) -> str | None:
    """What a built-in needs that is not installed (e.g. the ``urdf`` extra for ``ur5``), or None.

    ``tvsmc reproduce all`` skips such a built-in and says so; asked for by name it is an error.
    """
    import importlib.util
    import tomllib

    plant = tomllib.loads(text(name)).get("plant", {})
    if plant.get("type") != "urdf":
        return None
    need = ["pinocchio"] + (["example-robot-data"] if "robot" in plant else [])
    absent = []
    for pkg in need:
        if pkg == "pinocchio" and importlib.util.find_spec("pinocchio") is None:
            absent.append(pkg)
        if pkg == "example-robot-data":
            from importlib import metadata

            try:
                metadata.distribution("example-robot-data")
            except metadata.PackageNotFoundError:
                absent.append(pkg)
    return None if not absent else f"needs {' and '.join(absent)}: pip install \"tvsmc[urdf]\""


def title(name: str) -> str:
    """The ``title`` of a built-in scenario or study."""
    import tomllib

    return str(tomllib.loads(text(name)).get("title", ""))


def text(name: str) -> str:
    """The TOML text of a built-in scenario.

    Raises
    ------
    ValueError
        If there is no built-in of that name (the message lists them).
    """
    if not isinstance(name, str) or kind(name) is None:
        raise ValueError(f"scenario {name!r} is not a built-in; available: {', '.join(every_name())}")
    return resources.files(__name__).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def load(name: str):
    """The validated built-in scenario ``name`` (a :class:`tvsmc.experiment_config.Scenario`)."""
    import dataclasses

    from ..experiment_config import load_scenario

    k = kind(name) if isinstance(name, str) else None
    if k in ("sweep", "tune"):
        raise ValueError(f"scenario {name!r} is a {'sweep' if k == 'sweep' else 'tuning study'}: run it with "
                         f"tvsmc {k} {name} --out DIR")
    if k == "comparison":
        raise ValueError(f"scenario {name!r} is a comparison of control laws: run it with tvsmc compare {name} "
                         "(or tvsmc reproduce " + name + ")")
    return dataclasses.replace(load_scenario(text(name), source=f"{name}.toml"), builtin=True)
