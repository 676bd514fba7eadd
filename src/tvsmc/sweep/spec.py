"""The ``[sweep]`` table of a scenario: what to vary, how to sample it, and the run key.

A sweep is a scenario (any closed-loop scenario file) plus::

    [sweep]
    sampler = "random"          # random | lhs | sobol: draws of the parameters that have a dist
    samples = 100               # number of draws (needed when a parameter has a dist)
    seed = 0                    # explicit and recorded: the same file gives the same runs
    cases = ["TVSMC"]           # optional: only these cases of the scenario (default: all)

    [[sweep.params]]            # a grid parameter: explicit values ...
    key = "plant.payload"
    values = [0.0, 0.25, 0.5]

    [[sweep.params]]            # ... or lo, hi, num (linspace; log = true for geomspace)
    key = "controller.tf"
    lo = 0.3
    hi = 1.0
    num = 8

    [[sweep.params]]            # a sampled parameter: a distribution (see samplers)
    key = "hardware.coulomb[0]"
    dist = "truncnormal"
    mean = 0.03
    std = 0.01
    lo = 0.0
    hi = 0.1

The runs are the Cartesian product of the grid parameters' values, times ``samples`` draws of
the sampled ones (the same draws at every grid point: common random numbers), times the
selected cases. ``key`` is any dotted key of the scenario schema (``section.name``), with an
optional ``[j]`` index for one entry of a per-joint list; a value is applied to the shared
section *and* to every case that sets the same key, so the swept value always wins. The schema
(:func:`tvsmc.experiment_config.parse_scenario`) validates every run.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from .samplers import SAMPLERS, Distribution

__all__ = ["SweepParam", "SweepSpec", "MetricBound", "Question", "parse_sweep", "parse_bound", "split_key", "get_in",
           "has_in", "set_in",
           "apply_overrides", "merge_settings", "base_document", "canonical_json", "run_key", "METRICS", "EXTRA_METRICS"]

try:  # the simulator's per-joint metrics (names only; the values come from simulate_batch)
    from ..sim.result import METRIC_NAMES as _SIM_METRICS
except ImportError:  # pragma: no cover - the lead's refactor may move them
    _SIM_METRICS = ("iae", "itae", "settling_time", "peak_torque", "sigma0", "final_error", "chattering")

#: Per-joint metrics the sweep adds from the commanded torque u_cmd (before limits and DAC):
#: peak |u_cmd|, peak |u_cmd| / torque_limit, and the time with |u_cmd| > torque_limit.
EXTRA_METRICS = ("peak_command", "limit_ratio", "time_at_limit")
#: Every per-joint metric of a sweep row (columns ``<metric>_<joint>``, joints from 1).
METRICS = tuple(_SIM_METRICS) + EXTRA_METRICS

_KEY_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)?)(?:\[(\d+)\])?")
_STRIP = ("sweep", "tune", "claims")


def split_key(path: str, key) -> tuple[str, str, int | None]:
    """``"controller.K[1]"`` -> ``("controller", "K", 1)``; ``path`` names the field in errors.

    A key of a component table is ``section.table.name``: ``"hardware.sensor.L[0]"`` ->
    ``("hardware", "sensor.L", 0)`` (the name is a path inside the section, see :func:`get_in`).
    """
    m = _KEY_RE.fullmatch(key) if isinstance(key, str) else None
    if m is None:
        raise ValueError(f"{path} = {key!r} is invalid: must be a dotted key 'section.name', 'section.name[j]' or "
                         "'section.table.name' (e.g. 'plant.payload', 'controller.K[1]', 'hardware.sensor.L')")
    sec, name, idx = m.groups()
    return sec, name, None if idx is None else int(idx)


def _num(path: str, v, what: str = "a number") -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{path} = {v!r} is invalid: must be {what}")
    return float(v)


def _int(path: str, v, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ValueError(f"{path} = {v!r} is invalid: must be an integer >= {lo}")
    return v


def _known(path: str, table: dict, allowed: tuple) -> None:
    for name in table:
        if name not in allowed:
            raise ValueError(f"{path}.{name} is not a known key; allowed here: {', '.join(allowed)}")


@dataclass(frozen=True, slots=True)
class SweepParam:
    """One swept key: grid ``values`` or a distribution ``dist`` (exactly one of them)."""

    key: str
    values: tuple = ()
    dist: Distribution | None = None

    @property
    def sampled(self) -> bool:
        return self.dist is not None

    @property
    def column(self) -> str:
        """Its column in the results: the dotted key itself."""
        return self.key


_PARAM_KEYS = ("key", "values", "lo", "hi", "num", "log", "dist", "mean", "std")


def _param(path: str, raw) -> SweepParam:
    if not isinstance(raw, dict):
        raise ValueError(f"{path} = {raw!r} is invalid: must be a table with key and values, lo/hi/num or dist")
    _known(path, raw, _PARAM_KEYS)
    if "key" not in raw:
        raise ValueError(f"{path}.key is required: must be a dotted key such as 'plant.payload'")
    key = raw["key"]
    split_key(path + ".key", key)
    if "dist" in raw:
        kind = raw["dist"]
        for name in ("num", "log"):
            if name in raw:
                raise ValueError(f"{path}.{name} is not used with dist = {kind!r}; give it for a grid (no dist)")
        values = raw.get("values", [])
        if "values" in raw and kind != "choice":
            raise ValueError(f"{path} has both values (a grid) and dist = {kind!r} (sampled): give one of them "
                             "(values go with a grid, or with dist = 'choice')")
        if kind == "choice" and not isinstance(values, list):
            raise ValueError(f"{path}.values = {values!r} is invalid: must be a list of values")
        prm = {n: (_num(f"{path}.{n}", raw[n]) if n in raw else None) for n in ("lo", "hi", "mean", "std")}
        try:
            dist = Distribution(kind if isinstance(kind, str) else repr(kind), values=tuple(values), **prm)
        except ValueError as exc:
            raise ValueError(f"{path}.{exc}") from None
        return SweepParam(key, (), dist)
    if "values" in raw:
        for name in ("lo", "hi", "num", "log", "mean", "std"):
            if name in raw:
                raise ValueError(f"{path}.{name} cannot be given with {path}.values")
        values = raw["values"]
        if not isinstance(values, list):
            raise ValueError(f"{path}.values = {values!r} is invalid: must be a list of values")
        if not values:
            raise ValueError(f"{path}.values = [] is an empty range: must list at least one value")
        return SweepParam(key, tuple(values))
    if not all(n in raw for n in ("lo", "hi", "num")):
        raise ValueError(f"{path} needs values, or lo, hi and num (a grid), or dist (sampled)")
    for name in ("mean", "std"):
        if name in raw:
            raise ValueError(f"{path}.{name} is used only with dist")
    lo, hi = _num(f"{path}.lo", raw["lo"]), _num(f"{path}.hi", raw["hi"])
    num = _int(f"{path}.num", raw["num"])
    log = raw.get("log", False)
    if not isinstance(log, bool):
        raise ValueError(f"{path}.log = {log!r} is invalid: must be true or false")
    if hi < lo or (num > 1 and hi == lo):
        raise ValueError(f"{path}.lo = {lo!r}, hi = {hi!r} is an empty range: must satisfy lo < hi (or lo = hi with num = 1)")
    if log and lo <= 0:
        raise ValueError(f"{path}.lo = {lo!r} is invalid: must be > 0 with log = true")
    grid = np.geomspace(lo, hi, num) if log else np.linspace(lo, hi, num)
    return SweepParam(key, tuple(float(x) for x in grid))


@dataclass(frozen=True, slots=True)
class MetricBound:
    """A per-joint metric reduced over joints (``joint``: 1-based index, or None for the worst)."""

    metric: str
    max: float | None = None
    joint: int | None = None


def parse_bound(path: str, raw, need_max: bool) -> MetricBound:
    """``{metric = "limit_ratio", max = 1.0, joint = 2}`` -> :class:`MetricBound` (named errors)."""
    if not isinstance(raw, dict):
        raise ValueError(f"{path} = {raw!r} is invalid: must be a table {{metric = ..., max = ...}}")
    _known(path, raw, ("metric", "max", "joint") if need_max else ("metric", "joint", "over", "direction"))
    metric = raw.get("metric")
    if metric not in METRICS:
        raise ValueError(f"{path}.metric = {metric!r} is invalid: must be one of {', '.join(METRICS)}")
    mx = None
    if need_max:
        if "max" not in raw:
            raise ValueError(f"{path}.max is required: must be a number")
        mx = _num(f"{path}.max", raw["max"])
    joint = raw.get("joint")
    if joint is not None:
        _int(f"{path}.joint", joint)
    return MetricBound(metric, mx, joint)


@dataclass(frozen=True, slots=True)
class Question:
    """The design question of a sweep: the smallest value of ``minimise`` (per value of ``per``)
    for which every run at that value (over all other swept parameters) finishes and meets the
    constraints."""

    minimise: str
    per: tuple[str, ...]
    constraints: tuple[MetricBound, ...]


@dataclass(frozen=True, slots=True)
class SweepSpec:
    """A validated ``[sweep]`` table."""

    params: tuple[SweepParam, ...]
    sampler: str = "random"
    samples: int | None = None
    seed: int = 0
    cases: tuple[str, ...] | None = None
    question: Question | None = None
    raw: dict = field(default_factory=dict, compare=False)

    @property
    def grid(self) -> tuple[SweepParam, ...]:
        return tuple(p for p in self.params if not p.sampled)

    @property
    def sampled(self) -> tuple[SweepParam, ...]:
        return tuple(p for p in self.params if p.sampled)

    def points(self) -> list[dict]:
        """Every combination of swept values, in a fixed order: a list of ``{key: value}``.

        Grid parameters vary slowest in the order they are declared; the draws of the sampled
        parameters vary fastest.
        """
        from .samplers import unit_points

        sampled = self.sampled
        draws: list[dict] = [{}]
        if sampled:
            U = unit_points(self.sampler, self.samples, len(sampled), self.seed)
            cols = [p.dist.ppf(U[:, i]) for i, p in enumerate(sampled)]
            draws = [{p.key: cols[i][r] for i, p in enumerate(sampled)} for r in range(self.samples)]
        out = []
        for combo in itertools.product(*[p.values for p in self.grid]):
            g = {p.key: v for p, v in zip(self.grid, combo)}
            out.extend({**g, **d} for d in draws)
        return out


_SWEEP_KEYS = ("sampler", "samples", "seed", "cases", "params", "question")


def parse_sweep(table, path: str = "sweep") -> SweepSpec:
    """Validate a ``[sweep]`` table.

    Raises
    ------
    ValueError
        Naming the field (``sweep.params[1].hi``), the value and what is allowed: an unknown
        field, an empty range, invalid distribution parameters, a key given twice.
    """
    if not isinstance(table, dict):
        raise ValueError(f"{path} = {table!r} is invalid: must be a table ([sweep])")
    _known(path, table, _SWEEP_KEYS)
    sampler = table.get("sampler", "random")
    if sampler not in SAMPLERS:
        raise ValueError(f"{path}.sampler = {sampler!r} is invalid: must be one of {', '.join(map(repr, SAMPLERS))}")
    seed = table.get("seed", 0)
    _int(f"{path}.seed", seed, lo=0)
    raw_params = table.get("params")
    if not isinstance(raw_params, list) or not raw_params:
        raise ValueError(f"{path}.params = {raw_params!r} is invalid: must be a non-empty array of tables ([[sweep.params]])")
    params = tuple(_param(f"{path}.params[{i}]", p) for i, p in enumerate(raw_params))
    seen = set()
    for i, p in enumerate(params):
        if p.key in seen:
            raise ValueError(f"{path}.params[{i}].key = {p.key!r} is invalid: each key may be swept once")
        seen.add(p.key)
    samples = table.get("samples")
    if any(p.sampled for p in params):
        if samples is None:
            raise ValueError(f"{path}.samples is required when a parameter has a dist: must be an integer >= 1")
        _int(f"{path}.samples", samples)
    elif samples is not None:
        raise ValueError(f"{path}.samples = {samples!r} is not used: no parameter has a dist (a grid runs every value)")
    cases = table.get("cases")
    if cases is not None and not (isinstance(cases, list) and cases and all(isinstance(c, str) for c in cases)):
        raise ValueError(f"{path}.cases = {cases!r} is invalid: must be a non-empty list of case labels")
    question = None
    if "question" in table:
        question = _question(f"{path}.question", table["question"], seen)
    return SweepSpec(params, sampler, samples, seed, None if cases is None else tuple(cases), question, table)


def _question(path: str, raw, swept: set) -> Question:
    if not isinstance(raw, dict):
        raise ValueError(f"{path} = {raw!r} is invalid: must be a table")
    _known(path, raw, ("minimise", "per", "constraints"))
    mn = raw.get("minimise")
    if mn not in swept:
        raise ValueError(f"{path}.minimise = {mn!r} is invalid: must be one of the swept keys: {', '.join(sorted(swept))}")
    per = raw.get("per", [])
    if not isinstance(per, list) or any(k not in swept or k == mn for k in per):
        raise ValueError(f"{path}.per = {per!r} is invalid: must be a list of other swept keys")
    cons = raw.get("constraints")
    if not isinstance(cons, list) or not cons:
        raise ValueError(f"{path}.constraints = {cons!r} is invalid: must be a non-empty array of "
                         "{metric = ..., max = ...}")
    return Question(mn, tuple(per), tuple(parse_bound(f"{path}.constraints[{i}]", c, True) for i, c in enumerate(cons)))


# --------------------------------------------------------------------------- documents
def base_document(doc: dict) -> dict:
    """The scenario without its ``[sweep]``, ``[tune]`` and ``[[claims]]`` tables (a deep copy)."""
    return {k: copy.deepcopy(v) for k, v in doc.items() if k not in _STRIP}


def get_in(table, name: str):
    """``table[name]`` where ``name`` may be a path ``"sensor.L"`` (a component table's key); None if absent."""
    for part in name.split("."):
        if not isinstance(table, dict):
            return None
        table = table.get(part)
    return table


def set_in(table: dict, name: str, value) -> None:
    """``table[name] = value`` where ``name`` may be a path ``"sensor.L"`` (tables created as needed)."""
    *head, last = name.split(".")
    for part in head:
        table = table.setdefault(part, {})
    table[last] = value


def has_in(table, name: str) -> bool:
    """Whether the path ``name`` exists in ``table``."""
    *head, last = name.split(".")
    for part in head:
        table = table.get(part) if isinstance(table, dict) else None
    return isinstance(table, dict) and last in table


def _set(table: dict, name: str, idx: int | None, value, current, n: int | None = None) -> None:
    if "." in name:   # a key of a component table inside the section: [hardware.sensor] L
        head, rest = name.split(".", 1)
        sub = table.get(head)
        if not isinstance(sub, dict):
            raise ValueError(f"{head}.{rest}: the scenario has no table {head} to set {rest} in (give it, with its "
                             "type, in the scenario)")
        sub = dict(sub)
        table[head] = sub
        _set(sub, rest, idx, value, current, n)
        return
    if idx is None:
        table[name] = value
        return
    old = table.get(name, current)
    if n is not None and isinstance(old, (int, float)) and not isinstance(old, bool):
        old = [old] * n  # a scalar per-joint value stands for the same value on every joint
    if isinstance(old, list):
        lst = list(old)
    else:
        raise ValueError(f"{name}[{idx}]: the scenario gives {name} = {old!r}; give it as a list (one value per "
                         "joint) to sweep one entry")
    if idx >= len(lst):
        raise ValueError(f"{name}[{idx}]: index out of range for {name} = {old!r} ({len(lst)} entries)")
    lst[idx] = value
    table[name] = lst


def apply_overrides(doc: dict, overrides: dict, defaults: dict | None = None, n: int | None = None) -> dict:
    """A copy of ``doc`` with dotted-key ``overrides`` set in the shared sections and in every
    case that sets the same key (so the swept value wins over a case's own).

    ``defaults`` (section -> name -> value, e.g. a parsed case's settings) supply the current
    list when an indexed key ``name[j]`` is set and the document does not give the list; a
    scalar there is expanded to ``n`` joints.
    """
    out = copy.deepcopy(doc)
    for key, value in overrides.items():
        sec, name, idx = split_key(key, key)
        cur = get_in((defaults or {}).get(sec, {}), name)
        shared = out.setdefault(sec, {})
        if not isinstance(shared, dict):
            raise ValueError(f"{sec} = {shared!r} is invalid: must be a table")
        _set(shared, name, idx, value, cur, n)
        for case in out.get("cases", []):
            if isinstance(case, dict) and isinstance(case.get(sec), dict) and has_in(case[sec], name):
                _set(case[sec], name, idx, value, cur, n)
    return out


def canonical_json(obj) -> str:
    """Canonical JSON: sorted keys, no spaces, floats by ``repr`` (exact round trip), no NaN."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=True)


def run_key(settings: dict) -> str:
    """sha256 (hex) of the canonical JSON of a run's fully merged configuration.

    ``settings`` is section -> key -> value after every default and override is applied (as in
    :attr:`tvsmc.experiment_config.CaseSpec.settings`): the same run gets the same key in any
    process and on any machine.
    """
    return hashlib.sha256(canonical_json(settings).encode("ascii")).hexdigest()


def merge_settings(settings: dict, overrides: dict, n: int | None = None) -> dict:
    """``settings`` (a parsed case's) with normalised dotted-key ``overrides`` set (a new dict)."""
    out = {sec: dict(v) if isinstance(v, dict) else v for sec, v in settings.items()}
    for key, value in overrides.items():
        sec, name, idx = split_key(key, key)
        _set(out.setdefault(sec, {}), name, idx, value, get_in(out.get(sec, {}), name), n)
    return out
