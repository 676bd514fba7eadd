"""Experiment files: a TOML schema that builds :class:`tvsmc.Experiment` objects.

A scenario file describes one experiment of the paper (spec section 7) or a user's own: shared
settings in sections (``[simulation]``, ``[plant]``, ``[hardware]``, ``[controller]``,
``[reference]``, ``[metrics]``, ``[plot]``; or ``[ideal]`` for the ideal sliding motion), a list
of ``[[cases]]`` that override some of them, and a list of ``[[claims]]`` that
:mod:`tvsmc.reproduce` checks against the computed metrics. Every key, its unit and its
default are in :data:`tvsmc.config_schema.SCHEMA` (and in ``docs/config.md``).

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
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .config_schema import (_CASE_OVERRIDES, _CASES_KEY, _CIRCLE_KEYS, _CLAIM_COMMON, _CLOSED_SECTIONS,
                            _IDEAL_SECTIONS, _STEP_KEYS, _TWO_LINK_KEYS, _URDF_KEYS, CLAIM_SCHEMA, CONTROLLER_KEYS,
                            CONTROLLER_TYPE_KEY, SCHEMA, Key, _show, controller_schema, schema_markdown)
from .control import (ComputedTorque, ConventionalSMC, FastTerminalSMC, NonsingularTerminalSMC, PDGravity,
                      SlidingModeController, SuperTwistingSMC, TerminalSMC)
from .forcing import ExponentialForcing, TimeVaryingForcing, ZeroForcing
from .plants import TwoLinkArm
from .sim import Experiment, Hardware, SimulationConfig
from .trajectories import CircleReference, StepReference

__all__ = ["SCHEMA", "CLAIM_SCHEMA", "CONTROLLER_TYPES", "Key", "CaseSpec", "ClaimSpec", "Scenario", "parse_scenario",
           "load_scenario", "schema_markdown"]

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
    forcing : str or None
        The forcing function of GSMC (``controller.forcing``) or of the ideal motion
        (``ideal.forcing``); None for the other laws, which have none.
    tf, tn : float, list of float or None
        None when the forcing has no terminal time.
    payload : float or None
        The plant's true payload [kg] (None for the ideal motion).
    law : str
        The control law's type (``controller.type``), ``"ideal"`` for the ideal motion.
    """

    label: str
    settings: dict
    experiment: Experiment | None
    ideal: Any
    forcing: str | None
    tf: Any
    tn: Any
    payload: float | None
    law: str = "ideal"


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
    report calls only those the paper's experiments.
    """

    name: str
    title: str
    description: str
    kind: str
    cases: tuple[CaseSpec, ...]
    claims: tuple[ClaimSpec, ...]
    source: str
    builtin: bool = False

    def case(self, label: str) -> CaseSpec:
        for c in self.cases:
            if c.label == label:
                return c
        raise KeyError(label)


# --------------------------------------------------------------------------- validation
class _Err(ValueError):
    pass


def _bad(path: str, value, allowed: str) -> ValueError:
    return _Err(f"{path} = {_show(value)} is invalid: must {allowed}")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _in_range(key: Key, x: float) -> bool:
    return (math.isfinite(x) and (key.lo is None or (x > key.lo if key.lo_open else x >= key.lo))
            and (key.hi is None or (x < key.hi if key.hi_open else x <= key.hi)))


def _value(path: str, key: Key, v):
    """Validate one value; return it normalised (floats, lists of floats, None for false)."""
    if key.allow_false and v is False:
        return None
    k, bad = key.kind, _bad(path, v, key.allowed())
    if k == "str":
        if not isinstance(v, str) or (key.choices and v not in key.choices):
            raise bad
        return v
    if k == "list_str":
        if not (isinstance(v, list) and v and all(isinstance(x, str) for x in v)):
            raise bad
        return list(v)
    if k == "table":
        if not isinstance(v, dict):
            raise bad
        return {name: _value(f"{path}.{name}", dataclasses.replace(key, kind="float"), x) for name, x in v.items()}
    if k == "int":
        xs = [v] if isinstance(v, int) and not isinstance(v, bool) else None
    elif k == "float" or (k == "joint" and _is_num(v)):
        xs = [v] if _is_num(v) else None
    else:  # a list per joint (its length is checked against the plant later), or a 2-vector
        ok = isinstance(v, list) and (len(v) >= 1 if k == "joint" else len(v) == 2) and all(_is_num(x) for x in v)
        xs = v if ok else None
    if xs is None or not all(_in_range(key, float(x)) for x in xs):
        raise bad
    return v if k == "int" else [float(x) for x in v] if isinstance(v, list) else float(v)


def _section(path: str, schema: dict[str, Key], table, allowed_keys=None) -> dict:
    """Validate a table against ``schema``: unknown keys, types, ranges, required keys."""
    if not isinstance(table, dict):
        raise _bad(path.rstrip("."), table, "be a table")
    keys = set(schema) if allowed_keys is None else allowed_keys
    for name in table:
        if name not in keys:
            raise _Err(f"{path}{name} is not a known key; allowed here: {', '.join(sorted(keys))}")
    out = {}
    for name, key in schema.items():
        if name in table:
            out[name] = _value(path + name, key, table[name])
        elif key.required:
            raise _Err(f"{path}{name} is required: must {key.allowed()}")
        elif allowed_keys is None or name in allowed_keys:
            out[name] = key.default
    return out


class _Joints:
    """Per-joint values of one case, checked against the plant's joint count n."""

    def __init__(self, kp, s: dict, n: int, plant_type: str):
        self.kp, self.s, self.n, self.plant_type = kp, s, n, plant_type

    def __call__(self, sec: str, name: str, fallback=None) -> np.ndarray:
        """``sec.name`` as an array of shape (n,); a scalar is broadcast.

        ``fallback`` replaces the schema default (which is for the paper's two-link arm) when
        the plant has another joint count and the key was not given.
        """
        v = self.s[sec][name]
        default = SCHEMA[sec][name].default
        if v is default and fallback is not None and self.plant_type == "urdf":
            # the default is the two-link arm's; a URDF arm has its own (e.g. its effort limits)
            return np.broadcast_to(np.asarray(fallback, dtype=float), (self.n,)).copy()
        if v is default and isinstance(v, list) and len(v) != self.n:
            if fallback is None:
                raise _Err(f"{self.kp(sec, name)} must be given for this plant: its default {_show(v)} is for the "
                           f"two-link arm, the plant ({self.plant_type}) has {self.n} joints")
            return np.broadcast_to(np.asarray(fallback, dtype=float), (self.n,)).copy()
        a = np.asarray(v, dtype=float)
        if a.ndim == 1 and a.size != self.n:
            raise _bad(self.kp(sec, name), v, f"be a number or a list of {self.n} numbers, one per joint of the plant "
                       f"({self.plant_type}, {self.n} joints)")
        return np.broadcast_to(a, (self.n,)).copy()


def _robot_urdf(name: str) -> Path:
    """Path of a URDF shipped by the example-robot-data package (``ur5``, ``panda``, ...)."""
    from importlib import metadata

    try:
        files = metadata.files("example-robot-data") or []
    except metadata.PackageNotFoundError:
        raise _Err(f"plant.robot = {name!r} needs the example-robot-data package: pip install example-robot-data") from None
    urdfs = {Path(str(f)).stem: f for f in files if str(f).endswith(".urdf")}
    preferred = {"ur5": "ur5_robot", "ur3": "ur3_robot", "ur10": "ur10_robot", "panda": "panda"}
    stem = preferred.get(name, name)
    if stem not in urdfs:
        arms = sorted(k for k in urdfs if k in preferred.values() or k.startswith(("ur", "panda", "kinova", "z1")))
        raise _bad("plant.robot", name, f"name a URDF of example-robot-data, e.g. {', '.join(arms[:12])}")
    return Path(urdfs[stem].locate())


def _build_plant(kp, s: dict, base_dir: Path | None):
    pl = s["plant"]
    if pl["type"] == "two_link":
        return _wrap(kp("plant"), lambda: TwoLinkArm(**{k: v for k, v in pl.items() if k != "type"}))
    from .plants.urdf import from_urdf

    if (pl.get("urdf") is None) == (pl.get("robot") is None):
        raise _Err(f"{kp('plant', 'urdf', 'robot')}: give exactly one of plant.urdf (a file) and plant.robot (a "
                   "robot of example-robot-data) for plant.type = 'urdf'")
    if pl.get("urdf") is not None:
        path = Path(pl["urdf"])
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
    else:
        path = _robot_urdf(pl["robot"])
    if not path.is_file():
        raise _bad(kp("plant", "urdf"), str(pl["urdf"]), f"name an existing URDF file (looked for {path})")
    kwargs = {"payload": pl["payload"]}
    if pl.get("payload_frame") is not None:
        kwargs["payload_frame"] = pl["payload_frame"]
    try:
        return _wrap(kp("plant"), lambda: from_urdf(path, **kwargs))
    except ImportError:
        raise _Err(f"{kp('plant', 'type')} = 'urdf' needs Pinocchio: pip install \"tvsmc[urdf]\"") from None


def _scalar_or_list(x):
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or np.all(a == a.flat[0]):
        return float(a.flat[0])
    return [float(v) for v in a]


def _wrap(path: str, build):
    """Run ``build()``; re-raise a model's ValueError with the config path in front."""
    try:
        return build()
    except _Err:
        raise
    except ValueError as exc:
        raise _Err(f"{path}: {exc}") from None


def _build_closed_loop(kp, s: dict, base_dir: Path | None = None) -> tuple:
    sim, ctl, ref = s["simulation"], s["controller"], s["reference"]
    plant = _build_plant(kp, s, base_dir)
    n = plant.n
    joints = _Joints(kp, s, n, s["plant"]["type"])
    cfg = _wrap(kp("simulation"), lambda: SimulationConfig(sim["T"], sim["Ts"], sim["substeps"], joints("simulation", "q0", 0.0),
                                                          joints("simulation", "qd0", 0.0), sim["state_bound"], 1))
    if sim.get("record_every", 1) > max(1, round(cfg.T / cfg.Ts)):
        raise _bad(kp("simulation", "record_every"), sim["record_every"], f"be <= the run's {round(cfg.T / cfg.Ts)} "
                   "control periods (simulation.T / simulation.Ts): else the figures show only t = 0")
    if s["metrics"]["T"] > cfg.T + 1e-12:
        raise _bad(kp("metrics", "T"), s["metrics"]["T"], f"be <= simulation.T = {cfg.T:g} [s]")
    model = _wrap(kp("controller", "model_payload"), lambda: plant.with_payload(ctl["model_payload"]))
    controller, forcing, tf, tn = CONTROLLER_TYPES[ctl["type"]][1](kp, ctl, model, joints)
    q0 = cfg.q0
    if ref["type"] == "step":
        q_d = q0 + joints("reference", "delta") if ref.get("q_d") is None else joints("reference", "q_d")
        reference = _wrap(kp("reference"), lambda: StepReference(tuple(q_d)))
    else:
        if not isinstance(plant, TwoLinkArm):
            raise _bad(kp("reference", "type"), "circle", "be 'step' for this plant: the circular tip path uses the "
                       "two-link arm's planar inverse kinematics")
        qs = q0 if ref.get("q_start") is None else joints("reference", "q_start")
        reference = _wrap(kp("reference"), lambda: CircleReference(
            plant.l1, plant.l2, tuple(ref["center"]), ref["radius"], ref["omega"], ref["elbow"], ref["t_blend"],
            tuple(qs), ref["workspace_margin"]))
    hw = s["hardware"]
    urdf_limit = getattr(plant, "torque_limit", None)
    limit = None if hw["torque_limit"] is None else joints("hardware", "torque_limit", urdf_limit)
    hardware = _wrap(kp("hardware"), lambda: Hardware(
        hw["counts_per_rev"], hw["velocity"], hw["tach_clock_hz"], hw["tach_timeout"], hw["dac_bits"], limit,
        joints("hardware", "coulomb", 0.0), joints("hardware", "viscous", 0.0), hw["friction_velocity"],
        hw["delay_periods"], n))
    return plant, controller, reference, hardware, cfg, forcing, tf, tn


# --------------------------------------------------------------------------- controller types (issue 7)
# type -> (its keys, builder). A builder takes (kp, the validated [controller] table, the model, the
# per-joint resolver of the case) and returns (controller, forcing label, tf, tn); tf and tn are None for
# laws without a terminal time.
def _check_P(kp, ctl, model, default) -> None:
    names = model.parameter_names
    P = ctl["P"]
    if P is default and not set(P) <= set(names):
        raise _Err(f"{kp('controller', 'P')} must be given for this plant: its default {_show(P)} names parameters of "
                   f"the two-link arm; this plant's are {', '.join(names)}")
    for name in P:
        if name not in names:
            raise _Err(f"{kp('controller', 'P')}.{name} is not a parameter of the model; allowed: {', '.join(names)}")


def _build_gsmc(kp, ctl, model, joints):
    tf = joints("controller", "tf")
    tn = tf * ctl["tn_ratio"] if ctl["tn"] is None else joints("controller", "tn")
    if ctl["forcing"] == "time_varying" and np.any(tn >= tf):
        raise _bad(kp("controller", "tn", "tf", "tn_ratio"), _scalar_or_list(tn), f"satisfy 0 < tn < tf (controller.tf = {_show(_scalar_or_list(tf))}) [s]")
    P = ctl["P"]
    _check_P(kp, ctl, model, SCHEMA["controller"]["P"].default)
    K, D, c, phi = (joints("controller", k) for k in ("K", "D", "c", "phi"))
    controller = _wrap(kp("controller"), lambda: SlidingModeController(
        model, ctl["forcing"], c=c, K=K, D=D, P=dict(P), phi=phi, tf=tf, tn=tn, switching=ctl["switching"]))
    timed = ctl["forcing"] == "time_varying"
    return (controller, ctl["forcing"], _scalar_or_list(tf) if timed else None,
            _scalar_or_list(tn) if timed else None)


def _law_joint(kp, joints, ctl, name: str, key: Key) -> np.ndarray:
    """A per-joint key of a law as shape (n,), checked against the plant's joint count (as _Joints)."""
    v, n = ctl[name], joints.n
    if v is key.default and isinstance(v, list) and len(v) != n:
        raise _Err(f"{kp('controller', name)} must be given for this plant: its default {_show(v)} is for the "
                   f"two-link arm, the plant ({joints.plant_type}) has {n} joints")
    a = np.asarray(v, dtype=float)
    if a.ndim == 1 and a.size != n:
        raise _bad(kp("controller", name), v, f"be a number or a list of {n} numbers, one per joint of the plant "
                   f"({joints.plant_type}, {n} joints)")
    return np.broadcast_to(a, (n,)).copy()


def _law_builder(cls, ctype: str, odd: bool = False):
    """Builder for a law whose constructor takes the model and its schema keys by name."""
    def build(kp, ctl, model, joints):
        keys = CONTROLLER_KEYS[ctype]
        if "P" in keys:
            _check_P(kp, ctl, model, keys["P"].default)
        if odd:  # p, q odd with the ratio the law needs: checked first so the path names p and q
            # (with the case's D: the class default is the two-link arm's, wrong for another plant)
            _wrap(kp("controller", "p", "q"), lambda: cls(model, p=ctl["p"], q=ctl["q"],
                                                          D=_law_joint(kp, joints, ctl, "D", keys["D"]),
                                                          P=dict(ctl["P"])))
        kwargs = {name: (_law_joint(kp, joints, ctl, name, key) if key.kind == "joint"
                         else dict(ctl[name]) if key.kind == "table" else ctl[name]) for name, key in keys.items()}
        return _wrap(kp("controller"), lambda: cls(model, **kwargs)), ctype, None, None
    return build


CONTROLLER_TYPES = {
    "gsmc": (CONTROLLER_KEYS["gsmc"], _build_gsmc),
    "smc": (CONTROLLER_KEYS["smc"], _law_builder(ConventionalSMC, "smc")),
    "terminal": (CONTROLLER_KEYS["terminal"], _law_builder(TerminalSMC, "terminal", odd=True)),
    "nonsingular_terminal": (CONTROLLER_KEYS["nonsingular_terminal"],
                             _law_builder(NonsingularTerminalSMC, "nonsingular_terminal", odd=True)),
    "fast_terminal": (CONTROLLER_KEYS["fast_terminal"], _law_builder(FastTerminalSMC, "fast_terminal")),
    "super_twisting": (CONTROLLER_KEYS["super_twisting"], _law_builder(SuperTwistingSMC, "super_twisting")),
    "computed_torque": (CONTROLLER_KEYS["computed_torque"], _law_builder(ComputedTorque, "computed_torque")),
    "pd_gravity": (CONTROLLER_KEYS["pd_gravity"], _law_builder(PDGravity, "pd_gravity")),
}
# --------------------------------------------------------------------------- end of controller types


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
        raise _bad(kp("ideal", "forcing"), kind, "be 'exponential' or 'time_varying' here: conventional SMC has an "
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


def _one(where: str, sec: str, raw: dict) -> dict:
    """Validate one section (``where`` is its path prefix, e.g. ``"cases[1].reference."``)."""
    if sec == "controller":  # issue 7: the keys depend on controller.type
        ctype = raw.get("type", "gsmc")
        if ctype not in CONTROLLER_TYPES:
            raise _bad(where + "type", ctype, CONTROLLER_TYPE_KEY.allowed())
        return _section(where, controller_schema(ctype), raw)
    if sec == "plant":
        ptype = raw.get("type", "two_link")
        return _section(where, SCHEMA[sec], raw, _URDF_KEYS if ptype == "urdf" else _TWO_LINK_KEYS)
    if sec != "reference":
        return _section(where, SCHEMA[sec], raw)
    rtype = raw.get("type", "step")
    out = _section(where, SCHEMA[sec], raw, _CIRCLE_KEYS if rtype == "circle" else _STEP_KEYS)
    if rtype == "step" and raw.get("q_d") is not None and "delta" in raw:
        raise _Err(f"{where}q_d and {where}delta are both given; give one of them")
    return out


def _sections(p: str, kind: str, base_raw: dict, override: dict) -> dict:
    """Validate the shared sections merged with a case's overrides (key by key)."""
    names = _CLOSED_SECTIONS if kind == "closed_loop" else _IDEAL_SECTIONS
    out = {}
    for sec in names:
        raw = dict(base_raw.get(sec, {}))
        if sec in override:
            _one(sec + ".", sec, raw)  # an error in the shared section names the shared key
            if not isinstance(override[sec], dict):
                raise _bad(f"{p}{sec}", override[sec], "be a table")
            raw.update(override[sec])
        out[sec] = _one((p if sec in override else "") + sec + ".", sec, raw)
    if kind == "ideal" and out["metrics"]["T"] > out["ideal"]["T"] + 1e-12:
        raise _bad("metrics.T", out["metrics"]["T"], f"be <= ideal.T = {out['ideal']['T']:g} [s]")
    return out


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
    try:
        return _parse(data, None if base_dir is None else Path(base_dir))
    except _Err as exc:
        raise ValueError(f"{source}: {exc}") from None


def _parse(data: dict, base_dir: Path | None) -> Scenario:
    if not isinstance(data, dict):
        raise _Err(f"the document must be a table, got {type(data).__name__}")
    kind = data.get("kind", "closed_loop")
    top = {k: v for k, v in data.items() if k in SCHEMA[""]}
    top = _section("", SCHEMA[""], top)
    sections = _CLOSED_SECTIONS if kind == "closed_loop" else _IDEAL_SECTIONS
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
        ovr = _CASE_OVERRIDES[kind]
        for name in rc:
            if name != "label" and name not in ovr:
                raise _Err(f"{p}{name} is not a known key; allowed in a case: label, {', '.join(ovr)}")
        label = _value(p + "label", _CASES_KEY, rc.get("label")) if "label" in rc else None
        if label is None:
            raise _Err(f"{p}label is required: must be a string")
        if label in labels:
            raise _bad(p + "label", label, "be unique within the scenario")
        labels.add(label)
        s = _sections(p, kind, data, rc)
        kp = _key_path(p, rc)
        if kind == "closed_loop":
            plant, ctl, ref, hw, cfg, forcing, tf, tn = _build_closed_loop(kp, s, base_dir)
            ex = _wrap(p.rstrip("."), lambda: Experiment(plant, ctl, ref, hw, cfg, None, label))
            law = s["controller"]["type"]
            cases.append(CaseSpec(label, s, ex, None, forcing if law == "gsmc" else None, tf, tn,
                                  getattr(plant, "payload", None), law))
        else:
            fn, tf, tn = _build_ideal(kp, s)
            cases.append(CaseSpec(label, s, None, fn, s["ideal"]["forcing"], tf, tn, None))
    raw_claims = data.get("claims", [])
    if not isinstance(raw_claims, list) or not all(isinstance(c, dict) for c in raw_claims):
        raise _bad("claims", raw_claims, "be an array of tables ([[claims]])")
    claims = []
    for i, rc in enumerate(raw_claims):
        p = f"claims[{i}]."
        common = _section(p, _CLAIM_COMMON, {k: v for k, v in rc.items() if k in _CLAIM_COMMON})
        ctype = common["type"]
        prm = _section(p, CLAIM_SCHEMA[ctype], {k: v for k, v in rc.items() if k not in _CLAIM_COMMON})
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
                               f"phi = {_show(phi.tolist())}; the claim measures max |sigma| / phi)")
        if ctype == "contour_error":
            for lab in prm["cases"]:
                if not isinstance(next(c for c in cases if c.label == lab).experiment.reference, CircleReference):
                    raise _bad(p + "cases", prm["cases"], "name cases with reference.type = 'circle'")
        claims.append(ClaimSpec(ctype, prm, common["text"] or _claim_text(ctype, prm)))
    return Scenario(top["name"], top["title"], top["description"], kind, tuple(cases), tuple(claims), "")


def load_scenario(path_or_text: str | Path, source: str | None = None) -> Scenario:
    """Load a scenario from a TOML file (a path) or from TOML text (a str containing a newline).

    Raises
    ------
    ValueError
        A missing file, invalid TOML or an invalid value, naming the key path.
    """
    base_dir = None
    if not isinstance(path_or_text, (str, Path)):
        raise TypeError(f"load_scenario: path_or_text = {path_or_text!r} is invalid: must be a path or TOML text")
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
    return dataclasses.replace(parse_scenario(data, src, base_dir), source=src)

