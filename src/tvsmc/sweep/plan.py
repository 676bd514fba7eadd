"""The plan of a sweep: every run (index, case, swept values, run key), validated up front.

:func:`make_plan` parses the scenario once per selected case, checks every swept key and value
against the schema (each grid value and the ends of each distribution, by parsing the scenario
with that value: an unknown key or an out-of-range value is a named :class:`ValueError` before
anything is written), normalises the values as the schema does (``0`` -> ``0.0`` for a float
key), and keys each run by :func:`tvsmc.sweep.spec.run_key` of its merged settings. Making a
plan does not parse one scenario per run, so planning 10,000 runs takes well under a second.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

from ..experiment_config import parse_scenario
from .spec import (SweepSpec, apply_overrides, base_document, canonical_json, get_in, merge_settings, parse_sweep,
                   split_key)

__all__ = ["Run", "Plan", "make_plan", "definition_hash", "value_type"]


@dataclass(frozen=True, slots=True)
class Run:
    """One planned run: its position, case label, swept values and run key.

    ``overrides`` are the swept values by column (dotted key, maybe indexed: ``K[1]``);
    ``applied`` the same as whole values set in the document (an indexed key becomes the
    case's full list with that entry replaced).
    """

    index: int
    case: str
    overrides: dict
    key: str
    applied: dict


@dataclass(frozen=True, slots=True)
class Plan:
    """A validated sweep: the base scenario, the runs, and what the results' columns hold."""

    name: str
    doc: dict
    source: str
    spec: SweepSpec
    runs: tuple[Run, ...]
    n_joints: int
    definition: str
    duplicates: int
    value_types: dict

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.spec.params)


def definition_hash(doc: dict) -> str:
    """sha256 of the canonical JSON of the whole document (scenario and ``[sweep]``)."""
    import hashlib

    try:
        text = canonical_json(doc)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"the scenario holds a value that is not plain data (number, string, list, table): {exc}") from None
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def value_type(values) -> str:
    """Column type for a parameter's values: ``int``, ``float``, ``bool``, ``str`` or ``json``."""
    vals = list(values)
    if all(isinstance(v, bool) for v in vals):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return "int"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return "float"
    if all(isinstance(v, str) for v in vals):
        return "str"
    return "json"


def _vkey(v):
    """A dictionary key for a swept value (numbers by type and value, others by canonical JSON)."""
    if isinstance(v, (bool, int, float, str)):
        return (type(v).__name__, v)
    return ("json", canonical_json(v))


def _get(settings: dict, key: str):
    sec, name, idx = split_key(key, key)
    v = get_in(settings.get(sec, {}), name)
    if idx is not None and isinstance(v, list):
        return v[idx]
    return v


def _check(doc: dict, source: str, label: str, key: str, value, case_settings: dict, n: int):
    """Parse ``doc`` with ``key = value`` for case ``label``; return the normalised value."""
    d = apply_overrides(doc, {key: value}, case_settings, n)
    d["cases"] = [c for c in d["cases"] if c.get("label") == label]
    try:
        scn = parse_scenario(d, source)
    except ValueError as exc:
        raise ValueError(f"sweep: {key} = {json.dumps(value)}: {exc}") from None
    return _get(scn.cases[0].settings, key)


def make_plan(doc: dict, source: str = "<dict>") -> Plan:
    """Validate a scenario with a ``[sweep]`` table and list its runs.

    Parameters
    ----------
    doc : dict
        The TOML document (``tomllib.loads``).
    source : str
        Prefix of error messages (the file name).

    Raises
    ------
    ValueError
        A named error for a bad ``[sweep]`` table, an unknown key, a value the schema rejects,
        or a case label that the scenario does not have.
    """
    if not isinstance(doc, dict) or "sweep" not in doc:
        raise ValueError(f"{source}: no [sweep] table: add one (see docs/sweep.md)")
    try:
        spec = parse_sweep(doc["sweep"])
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    base = base_document(doc)
    scn = parse_scenario(base, source)
    if scn.kind != "closed_loop":
        raise ValueError(f"{source}: kind = {scn.kind!r} is invalid for a sweep: must be 'closed_loop'")
    labels = [c.label for c in scn.cases]
    chosen = labels if spec.cases is None else list(spec.cases)
    for lab in chosen:
        if lab not in labels:
            raise ValueError(f"{source}: sweep.cases = {list(spec.cases)!r} is invalid: must name cases of the "
                             f"scenario: {', '.join(labels)}")
    cases = [scn.case(lab) for lab in chosen]
    n = max(c.experiment.plant.n for c in cases)
    src = f"{source} (sweep)"
    # normalise every grid value and check the ends of every distribution against the schema
    norm: dict[str, dict[str, object]] = {}
    rounding: dict[str, bool] = {}
    for p in spec.params:
        c0 = cases[0]
        if p.sampled:
            base_v = _get(c0.settings, p.key)
            rounding[p.key] = isinstance(base_v, int) and not isinstance(base_v, bool)
            probe = p.dist.support if p.dist.kind == "choice" else p.dist.ppf([0.0, 0.5, 1.0 - 1e-9])
            for v in probe:
                v = int(round(v)) if rounding[p.key] and isinstance(v, float) else v
                for c in cases:
                    _check(base, src, c.label, p.key, v, c.settings, n)
        else:
            m = {}
            nums = [v for v in p.values if isinstance(v, (int, float)) and not isinstance(v, bool)]
            if len(nums) == len(p.values) > 2:
                # a numeric grid: its ends are checked by the schema (every run is still parsed
                # in full when it runs); the others are normalised like the ends
                ends = (min(nums), max(nums))
                kinds = set()
                for v in ends:
                    for c in cases:
                        kinds.add(type(_check(base, src, c.label, p.key, v, c.settings, n)))
                as_float = float in kinds
                for v in nums:
                    m[_vkey(v)] = float(v) if as_float else v
            else:
                for v in p.values:
                    for c in cases:
                        m[_vkey(v)] = _check(base, src, c.label, p.key, v, c.settings, n)
            norm[p.key] = m
    runs, seen, dup = [], set(), 0
    points = spec.points()
    parts = {k: split_key(k, k) for k in (p.key for p in spec.params)}
    touched = sorted({sec for sec, _, _ in parts.values()})
    # canonical JSON of a dict is '{"a":' + canon(a) + ',"b":' + ... + '}': the sections no swept
    # key touches are serialised once per case (the key is still sha256 of the whole document)
    fixed = [{sec: canonical_json(v) for sec, v in c.settings.items()} for c in cases]
    names = {sec: json.dumps(sec) for c in cases for sec in c.settings}
    for point in points:
        ovr = {}
        for k, v in point.items():
            if k in norm:
                ovr[k] = norm[k][_vkey(v)]
            else:
                ovr[k] = int(round(v)) if rounding.get(k) and isinstance(v, float) else v
        for c, fx in zip(cases, fixed):
            merged = merge_settings({sec: c.settings[sec] for sec in touched if sec in c.settings}, ovr, n)
            body = {**fx, **{sec: canonical_json(merged[sec]) for sec in touched}}
            text = "{" + ",".join(f"{names[sec]}:{body[sec]}" for sec in sorted(body)) + "}"
            key = hashlib.sha256(text.encode("ascii")).hexdigest()
            if key in seen:
                dup += 1
                continue
            seen.add(key)
            applied = {f"{sec}.{name}": get_in(merged[sec], name) for sec, name, _ in (parts[k] for k in ovr)}
            runs.append(Run(len(runs), c.label, ovr, key, applied))
    types = {p.key: value_type(r.overrides[p.key] for r in runs) for p in spec.params}
    return Plan(scn.name, base, source, spec, tuple(runs), n, definition_hash(doc), dup, types)
