"""Scenario files: TOML that builds :class:`tvsmc.Experiment` objects from registered components.

A scenario file describes one experiment of the paper (spec section 7) or a user's own: shared
settings in sections (``[simulation]``, ``[plant]``, ``[hardware]``, ``[controller]``,
``[reference]``, ``[metrics]``, ``[plot]``; or ``[ideal]`` for the ideal sliding motion), a list
of ``[[cases]]`` that override some of them, and a list of ``[[claims]]`` that
:mod:`tvsmc.reproduce` checks against the computed metrics. The keys of each component come
from the component's own class (:mod:`tvsmc._registry`); the others and the validation engine
are in :mod:`tvsmc.config_schema`; all are listed in ``docs/config.md``.

One loader (:func:`load_scenario`, :func:`read_scenario_file`) knows the file's folder, against
which relative paths (``plant.urdf``) resolve, whatever command reads it. A component named
``type = "module:Class"`` must already be imported (``tvsmc --plugin MODULE``, or the user's
own code) or offered by an installed entry point: loading a file never imports code.

Validation is strict: an unknown key, a value of the wrong type or out of range raises
:class:`ValueError` naming the key path (``controller.tf``, ``cases[1].plant.payload``), the
value and what is allowed.

Examples
--------
>>> scn = parse_scenario({"name": "mine", "cases": [{"label": "TVSMC"}]})
>>> scn.cases[0].experiment.controller.forcing
'time_varying'
>>> parse_scenario({"name": "x", "controller": {"tf": -1.0}, "cases": [{"label": "a"}]})
Traceback (most recent call last):
...
ValueError: <dict>: controller.tf = -1.0 is invalid: must be a number or a list of numbers (one per joint) > 0 [s]
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._registry import component_keys, config_hooks, lookup
from .config_schema import (CASE_LABEL, CASE_OVERRIDES, CLAIM_COMMON, CLAIM_SCHEMA, HARDWARE_ROLES, REFERENCE_KEYS,
                            SCHEMA, SECTIONS, Key, SchemaError, bad, check_section, check_value, component_section,
                            controller_section, hardware_flat_keys, schema_markdown, show)
from .forcing import ExponentialForcing, TimeVaryingForcing, ZeroForcing
from .hardware import FLAT_KEYS, Hardware
from .hardware.config import PAPER_FRICTION, PAPER_TORQUE_LIMIT, STANDARD_COMPONENTS as _STANDARD
from .plants import TwoLinkArm
from .sim import Experiment, SimulationConfig
from .trajectories import CircleReference, StepReference

__all__ = ["SCHEMA", "CLAIM_SCHEMA", "Key", "CaseSpec", "ClaimSpec", "Scenario", "parse_scenario", "load_scenario",
           "read_scenario_file", "resolve_relative_paths", "PATH_KEYS", "schema_markdown"]

_Err = SchemaError
_bad = bad


@dataclass(frozen=True, slots=True)
class CaseSpec:
    """One case of a scenario, resolved.

    Attributes
    ----------
    label : str
    settings : dict
        Validated section -> key -> value after merging the case's overrides.
    experiment : Experiment or None
        The closed-loop run (``kind = "closed_loop"``).
    ideal : ForcingFunction or None
        The scalar forcing function (``kind = "ideal"``).
    law : str
        The registered name of the control law (``controller.type``; ``"ideal"`` for the ideal motion).
    forcing : str or None
        The GSMC forcing function (``"none"``, ``"exponential"``, ``"time_varying"``) of a
        GSMC law or of the ideal motion; None for the other laws.
    tf, tn : float, list of float or None
        None when the forcing has no terminal time.
    payload : float or None
        The plant's true payload [kg] (None for the ideal motion).
    """

    label: str
    settings: dict
    experiment: Experiment | None
    ideal: Any
    law: str
    forcing: str | None
    tf: Any
    tn: Any
    payload: float | None


@dataclass(frozen=True, slots=True)
class ClaimSpec:
    """A claim to check: its type, its validated keys and its text."""

    type: str
    params: dict
    text: str


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario: cases to run and claims to check.

    ``builtin`` is True only for the unmodified built-ins (:func:`tvsmc.scenarios.load`): the
    report calls only those the paper's experiments. ``base_dir`` is the folder relative
    paths of the file resolve against (None: the current folder).
    """

    name: str
    title: str
    description: str
    kind: str
    cases: tuple[CaseSpec, ...]
    claims: tuple[ClaimSpec, ...]
    source: str
    builtin: bool = False
    base_dir: Path | None = None

    def case(self, label: str) -> CaseSpec:
        for c in self.cases:
            if c.label == label:
                return c
        raise KeyError(label)


# --------------------------------------------------------------------------- per-joint values
class _Joints:
    """Per-joint values of one case, checked against the plant's joint count n."""

    def __init__(self, kp, s: dict, n: int, plant_type: str):
        self.kp, self.s, self.n, self.plant_type = kp, s, n, plant_type

    def __call__(self, sec: str, name: str, fallback=None) -> np.ndarray:
        """``sec.name`` of a non-component section as an array of shape (n,); a scalar is broadcast.

        ``fallback`` replaces the schema default (the paper's two-link arm's) when the plant
        has another joint count and the key was not given.
        """
        v = self.s[sec][name]
        default = SCHEMA[sec][name].default
        if v is default and isinstance(v, list) and len(v) != self.n:
            if fallback is None:
                raise _Err(f"{self.kp(sec, name)} must be given for this plant: its default {show(v)} is for the "
                           f"two-link arm, the plant ({self.plant_type}) has {self.n} joints")
            return np.broadcast_to(np.asarray(fallback, dtype=float), (self.n,)).copy()
        return self.sized(self.kp(sec, name), v)

    def sized(self, path: str, v) -> np.ndarray | float:
        """A validated per-joint value: a scalar stays one (the component broadcasts it); a list
        must have one entry per joint."""
        if isinstance(v, list):
            if len(v) != self.n:
                raise _bad(path, v, f"be a number or a list of {self.n} numbers, one per joint of the plant "
                           f"({self.plant_type}, {self.n} joints)")
            return np.asarray(v, dtype=float)
        return v


def _scalar_or_list(x):
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or np.all(a == a.flat[0]):
        return float(a.flat[0])
    return [float(v) for v in a]


def _wrap(path: str, build):
    """Run ``build()``; re-raise a component's ValueError or TypeError with the config path in front."""
    try:
        return build()
    except _Err:
        raise
    except (ValueError, TypeError) as exc:
        raise _Err(f"{path}: {exc}") from None


# --------------------------------------------------------------------------- builders
def _plant_schema(cls) -> dict[str, Key]:
    return {"type": SCHEMA["plant"]["type"], **component_keys(cls)}


def _build_plant(kp, s: dict, base_dir: Path | None):
    pl = s["plant"]
    cls = lookup("plant", pl["type"], where=kp("plant", "type"))
    values = {k: v for k, v in pl.items() if k != "type"}
    hooks = config_hooks(cls)
    if hooks is not None:
        return _wrap(kp("plant"), lambda: hooks[1](values, base_dir=base_dir, where=kp("plant")))
    return _wrap(kp("plant"), lambda: cls(**values))


def _build_controller(kp, ctl: dict, raw_keys: set, model, joints):
    cls = lookup("controller", ctl["type"], where=kp("controller", "type"))
    keys = component_keys(cls)
    if "tn" in raw_keys and "tn_ratio" in raw_keys:
        raise _Err(f"{kp('controller', 'tn', 'tn_ratio')} and tn_ratio are both given; give tn (seconds) or "
                   "tn_ratio (a fraction of tf), not both")
    if "P" in keys:
        names = model.parameter_names
        for name in ctl.get("P") or {}:
            if name not in names:
                raise _Err(f"{kp('controller', 'P')}.{name} is not a parameter of the model; allowed: {', '.join(names)}")
    table = {k: v for k, v in ctl.items() if k in keys}
    values = {}
    for name, v in table.items():
        key = keys[name]
        values[name] = (joints.sized(kp("controller", name), v) if key.kind == "joint"
                        else dict(v) if key.kind == "table" else v)
    return _component(kp, "controller", ctl, keys, lambda: cls(model=model, **values))


def _component(kp, sec: str, table: dict, keys: dict, build):
    """Build a component; its own ValueError ``"Cls: field = v is invalid ..."`` is re-raised
    naming the key path (``controller.tn = 0.9 is invalid ...``), with the value as given."""
    try:
        return build()
    except _Err:
        raise
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        m = re.match(r"^[A-Za-z_][\w.]*: ([A-Za-z_]\w*)", msg)
        if m and m.group(1) in keys:
            name = m.group(1)
            rest = msg[m.end(1):]
            if rest.startswith(" = ") and name in table and " is invalid" in rest:
                rest = f" = {show(table[name])}" + rest[rest.index(" is invalid"):]
            raise _Err(f"{kp(sec, name)}{rest}") from None
        raise _Err(f"{kp(sec)}: {msg}") from None


def _paper_base(plant) -> dict:
    """The standard components' settings a scenario starts from: the paper's hardware on the
    two-link arm; the URDF's effort limits and no friction on another arm."""
    if isinstance(plant, TwoLinkArm):
        return {"sensor": {}, "actuator": {"torque_limit": np.array(PAPER_TORQUE_LIMIT)}, "delay": {},
                "disturbance": {k: np.array(v) for k, v in PAPER_FRICTION.items()}}
    lim = getattr(plant, "torque_limit", None)
    finite = lim is not None and np.all(np.isfinite(lim))
    return {"sensor": {}, "actuator": {"torque_limit": np.array(lim, dtype=float)} if finite else {}, "delay": {},
            "disturbance": {}}


def _build_hardware(kp, hw: dict, plant, joints, model=None) -> Hardware:
    base = _paper_base(plant)
    flat_keys = hardware_flat_keys()
    parts = {}
    for role in HARDWARE_ROLES:
        table = hw.get(role)
        standard = _STANDARD[role]
        if table is not None:   # a component table: that class's own defaults, whatever the arm
            cls = lookup(role, table["type"], where=kp("hardware", role) + ".type")
            kwargs = {}
        else:                   # the flat keys: the standard component, from the arm's standard hardware
            cls, kwargs = standard, dict(base[role])
        keys = component_keys(cls)
        given = {f: (joints.sized(kp("hardware", k), hw[k]) if flat_keys[k].kind == "joint" else hw[k])
                 for k, (r, f) in FLAT_KEYS.items()
                 if r == role and k in hw and hw[k] is not flat_keys[k].default}   # a filled default: the arm's
        if table is not None:
            path = kp("hardware", role) + "."
            given.update({k: (joints.sized(path + k, v) if keys[k].kind == "joint" else v)
                          for k, v in table.items() if k != "type"})
        kwargs.update(given)
        if model is not None and "model" in {f.name for f in dataclasses.fields(cls)} and "model" not in keys:
            kwargs["model"] = model     # context field (e.g. a model-based observer): the controller's model
        parts[role] = _wrap(kp("hardware", role) if table is not None else kp("hardware"), lambda: cls(**kwargs))
    return _wrap(kp("hardware"), lambda: Hardware(**parts))


def _build_closed_loop(kp, s: dict, raw_ctl_keys: set, base_dir: Path | None = None) -> tuple:
    sim, ctl, ref = s["simulation"], s["controller"], s["reference"]
    plant = _build_plant(kp, s, base_dir)
    n = plant.n
    joints = _Joints(kp, s, n, s["plant"]["type"])
    integrator = lookup("integrator", sim["integrator"], where=kp("simulation", "integrator"))()
    cfg = _wrap(kp("simulation"), lambda: SimulationConfig(sim["T"], sim["Ts"], sim["substeps"],
                                                          joints("simulation", "q0", 0.0),
                                                          joints("simulation", "qd0", 0.0), sim["state_bound"], 1,
                                                          integrator))
    if sim.get("record_every", 1) > max(1, round(cfg.T / cfg.Ts)):
        raise _bad(kp("simulation", "record_every"), sim["record_every"], f"be <= the run's {round(cfg.T / cfg.Ts)} "
                   "control periods (simulation.T / simulation.Ts): else the figures show only t = 0")
    if s["metrics"]["T"] > cfg.T + 1e-12:
        raise _bad(kp("metrics", "T"), s["metrics"]["T"], f"be <= simulation.T = {cfg.T:g} [s]")
    model = _wrap(kp("controller", "model_payload"), lambda: plant.with_payload(ctl["model_payload"]))
    controller = _build_controller(kp, ctl, raw_ctl_keys, model, joints)
    promise = getattr(controller, "promise", None)  # a law whose settling time is a design parameter (issue 16)
    if promise is not None and promise[1] > cfg.T + 1e-12:
        raise _bad(kp("controller", promise[0]), _scalar_or_list(getattr(controller, promise[0], promise[1])),
                   f"be <= simulation.T = {cfg.T:g} [s]: the promised settling time must fall within the run")
    q0 = cfg.q0
    if ref["type"] == "step":
        q_d = q0 + joints("reference", "delta") if ref.get("q_d") is None else joints("reference", "q_d")
        reference = _wrap(kp("reference"), lambda: StepReference(tuple(np.broadcast_to(q_d, (n,)))))
    else:
        if not isinstance(plant, TwoLinkArm):
            raise _bad(kp("reference", "type"), "circle", "be 'step' for this plant: the circular tip path uses the "
                       "two-link arm's planar inverse kinematics")
        qs = q0 if ref.get("q_start") is None else joints("reference", "q_start")
        reference = _wrap(kp("reference"), lambda: CircleReference(
            plant.l1, plant.l2, tuple(ref["center"]), ref["radius"], ref["omega"], ref["elbow"], ref["t_blend"],
            tuple(np.broadcast_to(qs, (n,))), ref["workspace_margin"]))
    hardware = _build_hardware(kp, s["hardware"], plant, joints, model)
    timed = ctl["type"] == "gsmc" and controller.forcing == "time_varying"
    forcing = controller.forcing if ctl["type"] == "gsmc" else None
    tf = _scalar_or_list(controller.tf) if timed else None
    tn = _scalar_or_list(controller.tn) if timed else None
    return plant, controller, reference, hardware, cfg, forcing, tf, tn


def _build_ideal(kp, s: dict):
    d = s["ideal"]
    kind = d["forcing"]
    if kind == "time_varying":
        tn = d["tn_ratio"] * d["tf"] if d["tn"] is None else d["tn"]
        if tn >= d["tf"]:
            raise _bad(kp("ideal", "tn", "tf", "tn_ratio"), tn, f"satisfy 0 < tn < tf (ideal.tf = {d['tf']:g}) [s]")
        fn = _wrap(kp("ideal"), lambda: TimeVaryingForcing(d["c"], d["e0"], d["de0"], d["tf"], tn))
        return fn, d["tf"], tn
    if kind == "none" and d["de0"] + d["c"] * d["e0"] != 0.0:
        raise _bad(kp("ideal", "forcing"), kind, "be 'exponential' or 'time_varying' here: unforced GSMC (f = 0) has an "
                   f"ideal sliding response only when s(0) = de0 + c e0 = 0 (here {d['de0'] + d['c'] * d['e0']:g})")
    cls = ExponentialForcing if kind == "exponential" else ZeroForcing
    return _wrap(kp("ideal"), lambda: cls(d["c"], d["e0"], d["de0"])), None, None


def _key_path(p: str, override: dict):
    """``kp(sec, key, *also)``: the path of ``sec.key``, with the case prefix ``p`` if the case set
    ``key`` (or one of ``also``; with no key given: any key of ``sec``), else the shared one."""
    def kp(sec: str, *keys: str) -> str:
        mine = override.get(sec, {})
        hit = any(k in mine for k in keys) if keys else bool(mine)
        return (p if hit else "") + sec + (f".{keys[0]}" if keys else "")
    return kp


def _controller_raw(where: str, raw: dict) -> dict:
    if not isinstance(raw, dict):
        raise _bad(where.rstrip("."), raw, "be a table")
    return raw


def _one(where: str, sec: str, raw: dict) -> dict:
    """Validate one section (``where`` is its path prefix, e.g. ``"cases[1].reference."``)."""
    if sec == "controller":
        raw = _controller_raw(where, raw)
        ctype = raw.get("type", "gsmc")
        cls = lookup("controller", ctype, where=where + "type")
        return check_section(where, controller_section(ctype if isinstance(ctype, str) else "", cls), raw)
    if sec == "plant":
        if not isinstance(raw, dict):
            raise _bad(where.rstrip("."), raw, "be a table")
        cls = lookup("plant", raw.get("type", "two_link"), where=where + "type")
        return check_section(where, _plant_schema(cls), raw)
    if sec == "hardware":
        return _hardware_section(where, raw)
    if sec == "simulation":
        out = check_section(where, SCHEMA[sec], raw)
        lookup("integrator", out["integrator"], where=where + "integrator")
        return out
    if sec != "reference":
        return check_section(where, SCHEMA[sec], raw)
    rtype = raw.get("type", "step") if isinstance(raw, dict) else None
    out = check_section(where, SCHEMA[sec], raw, REFERENCE_KEYS.get(rtype, REFERENCE_KEYS["step"]) | {"type"})
    if rtype == "step" and raw.get("q_d") is not None and "delta" in raw:
        raise _Err(f"{where}q_d and {where}delta are both given; give one of them")
    return out


def _hardware_section(where: str, raw) -> dict:
    """[hardware]: flat keys (of the standard components) and [hardware.<role>] tables."""
    if not isinstance(raw, dict):
        raise _bad(where.rstrip("."), raw, "be a table")
    flat_schema = hardware_flat_keys()
    allowed = set(flat_schema) | set(HARDWARE_ROLES)
    for name in raw:
        if name not in allowed:
            raise _Err(f"{where}{name} is not a known key; allowed here: {', '.join(sorted(allowed))}")
    out = check_section(where, flat_schema, {k: v for k, v in raw.items() if k in flat_schema}, fill=False)
    for role in HARDWARE_ROLES:
        if role not in raw:
            continue
        table = raw[role]
        if not isinstance(table, dict):
            raise _bad(where + role, table, f"be a table ([hardware.{role}] with type = ...)")
        mixed = sorted(k for k in out if k in FLAT_KEYS and FLAT_KEYS[k][0] == role)
        if mixed:
            raise _Err(f"{where}{role} and {where}{mixed[0]} are both given: set the {role} in one place (the flat "
                       f"key {mixed[0]} is [hardware.{role}] {FLAT_KEYS[mixed[0]][1]})")
        ctype = table.get("type", _STANDARD[role].registered_name)
        cls = lookup(role, ctype, where=f"{where}{role}.type")
        given = check_section(f"{where}{role}.", component_section(role, cls.registered_name), table, fill=False)
        out[role] = {**given, "type": cls.registered_name}
    for k, key in flat_schema.items():   # the defaults of the standard components (a sweep varies them)
        if k not in out and FLAT_KEYS[k][0] not in out:
            out[k] = key.default
    return out


def _merge(sec: str, base: dict, override: dict) -> dict:
    """A case's override of one section, key by key; a table of another component type
    (``controller``, ``hardware.<role>``) replaces the shared one."""
    out = dict(base)
    if sec == "controller" and "type" in override and override["type"] != base.get("type", "gsmc"):
        out = {k: v for k, v in base.items() if k in SCHEMA["controller"]}  # keep the common keys only
    if sec == "hardware":
        for role in HARDWARE_ROLES:
            if role in override and isinstance(override[role], dict) and isinstance(base.get(role), dict):
                b = base[role]
                o = override[role]
                same = o.get("type", b.get("type")) == b.get("type")
                out[role] = {**b, **o} if same else dict(o)
                override = {k: v for k, v in override.items() if k != role}
    out.update(override)
    return out


def _sections(p: str, kind: str, base_raw: dict, override: dict) -> tuple[dict, set]:
    """Validate the shared sections merged with a case's overrides; also the keys of [controller]
    the file gives (explicitly, shared or in the case)."""
    out = {}
    ctl_keys: set = set()
    for sec in SECTIONS[kind]:
        raw = dict(base_raw.get(sec, {})) if isinstance(base_raw.get(sec, {}), dict) else base_raw.get(sec)
        if sec in override:
            _one(sec + ".", sec, raw)  # an error in the shared section names the shared key
            if not isinstance(override[sec], dict):
                raise _bad(f"{p}{sec}", override[sec], "be a table")
            raw = _merge(sec, raw, override[sec])
        if sec == "controller" and isinstance(raw, dict):
            ctl_keys = set(raw)
        out[sec] = _one((p if sec in override else "") + sec + ".", sec, raw)
    if kind == "ideal" and out["metrics"]["T"] > out["ideal"]["T"] + 1e-12:
        raise _bad("metrics.T", out["metrics"]["T"], f"be <= ideal.T = {out['ideal']['T']:g} [s]")
    return out, ctl_keys


def _claim_text(ctype: str, prm: dict) -> str:
    if ctype == "no_reaching_phase":
        return (f"{', '.join(prm['cases'])}: no reaching phase: sigma(0) = 0 (|sigma(0)| <= {prm['sigma0_max']:g} "
                f"rad/s) and sigma stays inside the boundary layer (max |sigma| / phi <= {prm['sigma_phi_max']:g}, "
                f"every joint)")
    if ctype == "less_peak_torque":
        return (f"{prm['case']} vs {prm['baseline']}: for nearly the same 5 % settling time (within "
                f"{100 * prm['settling_tolerance']:g} %) {prm['case']} needs much less peak torque "
                f"(<= {prm['peak_ratio']:g} x, every joint)")
    if ctype == "less_sluggish":
        return (f"{prm['case']} vs {prm['baseline']}: {prm['case']} is less sluggish near the target "
                f"(shorter approach time, every joint)")
    if ctype == "robust":
        return (f"{', '.join(prm['cases'])}: {prm['metric'].upper()} varies by less than "
                f"{100 * prm['tolerance']:g} % from {prm['reference']} (robust)")
    if ctype == "monotone":
        return f"{prm['metric']} strictly {prm['order']} along {', '.join(prm['cases'])} (every joint)"
    if ctype == "finite_time":
        return f"{', '.join(prm['cases'])}: e(t) = 0 for t >= tf (|e| <= {prm['tol']:g} rad)"
    return f"{', '.join(prm['cases'])}: contour error < {prm['max'] * 1e3:g} mm after the transient"


def parse_scenario(data: dict, source: str = "<dict>", base_dir: str | Path | None = None) -> Scenario:
    """Validate a parsed TOML document and build its cases.

    Parameters
    ----------
    data : dict
        The document (``tomllib.loads(text)``).
    source : str
        Where it came from, prefixed to error messages.
    base_dir : path, optional
        Folder that relative file paths (``plant.urdf``) are resolved against (default: the
        current folder).

    Raises
    ------
    ValueError
        ``"{source}: {key path} = {value} is invalid: must ..."`` for the first bad key.
    """
    bd = None if base_dir is None else Path(base_dir)
    try:
        return dataclasses.replace(_parse(data, bd), source=source, base_dir=bd)
    except _Err as exc:
        raise ValueError(f"{source}: {exc}") from None
    except ValueError as exc:  # a registry lookup (controller.type, ...) names its own key
        raise ValueError(f"{source}: {exc}") from None


def _parse(data: dict, base_dir: Path | None) -> Scenario:
    if not isinstance(data, dict):
        raise _Err(f"the document must be a table, got {type(data).__name__}")
    kind = data.get("kind", "closed_loop")
    top = {k: v for k, v in data.items() if k in SCHEMA[""]}
    top = check_section("", SCHEMA[""], top)
    sections = SECTIONS.get(kind, SECTIONS["closed_loop"])
    allowed = set(SCHEMA[""]) | set(sections) | {"cases", "claims"} | ({"compare"} if kind == "closed_loop" else set())
    # ("compare": the tuning table of a comparison of laws, validated by tvsmc.compare)
    for name in data:
        if name not in allowed:
            raise _Err(f"{name} is not a known key for kind = {kind!r}; allowed at the top level: {', '.join(sorted(allowed))}")
    if not re.fullmatch(r"[a-z0-9][a-z0-9_-]*", top["name"]):
        raise _bad("name", top["name"], "be lower-case letters, digits, '-' or '_' (a file-name-safe word)")
    for sec in sections:
        if sec in data and not isinstance(data[sec], dict):
            raise _bad(sec, data[sec], "be a table")
    raw_cases = data.get("cases")
    if not isinstance(raw_cases, list) or not raw_cases or not all(isinstance(c, dict) for c in raw_cases):
        raise _bad("cases", raw_cases, "be a non-empty array of tables ([[cases]] with at least a label)")
    cases, labels = [], set()
    for i, rc in enumerate(raw_cases):
        p = f"cases[{i}]."
        ovr = CASE_OVERRIDES[kind]
        for name in rc:
            if name != "label" and name not in ovr:
                raise _Err(f"{p}{name} is not a known key; allowed in a case: label, {', '.join(ovr)}")
        label = check_value(p + "label", CASE_LABEL, rc.get("label")) if "label" in rc else None
        if label is None:
            raise _Err(f"{p}label is required: must be a string")
        if label in labels:
            raise _bad(p + "label", label, "be unique within the scenario")
        labels.add(label)
        s, ctl_keys = _sections(p, kind, data, rc)
        kp = _key_path(p, rc)
        if kind == "closed_loop":
            plant, ctl, ref, hw, cfg, forcing, tf, tn = _build_closed_loop(kp, s, ctl_keys, base_dir)
            ex = _wrap(p.rstrip("."), lambda: Experiment(plant, ctl, ref, hw, cfg, None, label))
            cases.append(CaseSpec(label, s, ex, None, s["controller"]["type"], forcing, tf, tn,
                                  getattr(plant, "payload", None)))
        else:
            fn, tf, tn = _build_ideal(kp, s)
            cases.append(CaseSpec(label, s, None, fn, "ideal", s["ideal"]["forcing"], tf, tn, None))
    raw_claims = data.get("claims", [])
    if not isinstance(raw_claims, list) or not all(isinstance(c, dict) for c in raw_claims):
        raise _bad("claims", raw_claims, "be an array of tables ([[claims]])")
    claims = []
    for i, rc in enumerate(raw_claims):
        p = f"claims[{i}]."
        common = check_section(p, CLAIM_COMMON, {k: v for k, v in rc.items() if k in CLAIM_COMMON})
        ctype = common["type"]
        prm = check_section(p, CLAIM_SCHEMA[ctype], {k: v for k, v in rc.items() if k not in CLAIM_COMMON})
        for name in ("case", "baseline", "reference", "cases"):
            for lab in ([prm[name]] if isinstance(prm.get(name), str) else prm.get(name, [])):
                if lab not in labels:
                    raise _bad(p + name, prm[name], f"name cases of this scenario: {', '.join(sorted(labels))}")
        if ctype in ("monotone",) and len(prm["cases"]) < 2:
            raise _bad(p + "cases", prm["cases"], "list at least 2 cases")
        need = {"finite_time": "ideal", "contour_error": "closed_loop", "no_reaching_phase": "closed_loop",
                "less_peak_torque": "closed_loop", "less_sluggish": "closed_loop"}.get(ctype)
        if need is not None and need != kind:
            raise _bad(p + "type", ctype, f"suit kind = {kind!r} (this claim needs kind = {need!r})")
        if ctype == "no_reaching_phase":
            for lab in prm["cases"]:
                phi = np.asarray(next(c for c in cases if c.label == lab).settings["controller"]["phi"])
                if np.any(phi <= 0):
                    raise _bad(p + "cases", prm["cases"], f"name cases with controller.phi > 0 (case {lab!r} has "
                               f"phi = {show(phi.tolist())}; the claim measures max |sigma| / phi)")
        if ctype == "contour_error":
            for lab in prm["cases"]:
                if not isinstance(next(c for c in cases if c.label == lab).experiment.reference, CircleReference):
                    raise _bad(p + "cases", prm["cases"], "name cases with reference.type = 'circle'")
        claims.append(ClaimSpec(ctype, prm, common["text"] or _claim_text(ctype, prm)))
    return Scenario(top["name"], top["title"], top["description"], kind, tuple(cases), tuple(claims), "")


def read_scenario_file(path_or_text: str | Path, source: str | None = None) -> tuple[dict, str, Path | None]:
    """Read a scenario's TOML: (document, source for messages, folder of the file or None).

    The one reader of scenario files: :func:`load_scenario`, ``tvsmc compare``, ``sweep``
    and ``tune`` use it, so relative paths resolve against the file's folder everywhere.
    ``path_or_text`` is a path, or TOML text (a str containing a newline).

    Raises
    ------
    ValueError
        A missing or unreadable file, not UTF-8, or invalid TOML, naming the file.
    """
    base_dir = None
    if path_or_text is None or not isinstance(path_or_text, (str, Path)):
        raise TypeError(f"scenario = {path_or_text!r} is invalid: must be a path or TOML text")
    if isinstance(path_or_text, str) and "\n" in path_or_text:
        text, src = path_or_text, source or "<text>"
    else:
        path = Path(path_or_text)
        base_dir = path.resolve().parent
        src = source or str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
        except OSError as exc:
            raise ValueError(f"{src}: cannot read the file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{src}: invalid TOML: {exc}") from None
    return (data if base_dir is None else resolve_relative_paths(data, base_dir)), src, base_dir


#: Keys of a scenario that name files: (section, key). Relative ones resolve against the file's folder.
PATH_KEYS = (("plant", "urdf"),)


def resolve_relative_paths(doc: dict, base_dir: str | Path) -> dict:
    """A copy of ``doc`` whose relative file paths (:data:`PATH_KEYS`, shared and in every case) are
    absolute, resolved against ``base_dir``: the document then means the same from any folder and
    in any process (a sweep's Dask workers, a tune's trials)."""
    import copy

    out = copy.deepcopy(doc)
    base = Path(base_dir)
    tables = [out] + [c for c in out.get("cases", []) if isinstance(c, dict)] if isinstance(out, dict) else []
    for table in tables:
        for sec, key in PATH_KEYS:
            t = table.get(sec)
            if isinstance(t, dict) and isinstance(t.get(key), str) and t[key] and not Path(t[key]).is_absolute():
                t[key] = str(base / t[key])
    return out


def load_scenario(path_or_text: str | Path, source: str | None = None) -> Scenario:
    """Load a scenario from a TOML file (a path) or from TOML text (a str containing a newline).

    Raises
    ------
    ValueError
        A missing file, invalid TOML or an invalid value, naming the key path.
    """
    data, src, base_dir = read_scenario_file(path_or_text, source)
    return parse_scenario(data, src, base_dir)
