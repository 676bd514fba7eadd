"""Experiment files: a TOML schema that builds :class:`tvsmc.Experiment` objects.

A scenario file describes one experiment of the paper (spec section 7) or a user's own: shared
settings in sections (``[simulation]``, ``[plant]``, ``[hardware]``, ``[controller]``,
``[reference]``, ``[metrics]``, ``[plot]``; or ``[ideal]`` for the ideal sliding motion), a list
of ``[[cases]]`` that override some of them, and a list of ``[[claims]]`` that
:mod:`tvsmc.reproduce` checks against the computed metrics. Every key, its unit and its
default are in :data:`SCHEMA` (and in ``docs/config.md``).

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
ValueError: <dict>: controller.tf = -1.0 is invalid: must be a number or a list of 2 numbers > 0 [s]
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

from .control import SlidingModeController
from .forcing import ExponentialForcing, TimeVaryingForcing, ZeroForcing
from .plants import TwoLinkArm
from .sim import Experiment, Hardware, SimulationConfig
from .trajectories import CircleReference, StepReference

__all__ = ["SCHEMA", "CLAIM_SCHEMA", "Key", "CaseSpec", "ClaimSpec", "Scenario", "parse_scenario",
           "load_scenario", "schema_markdown"]

N_JOINTS = 2
_PAPER_TS = 0.08192e-3


@dataclass(frozen=True, slots=True)
class Key:
    """One key of the schema.

    Parameters
    ----------
    kind : {"float", "int", "str", "joint", "vec2", "table", "list_str"}
        ``joint``: a number or a list of ``N_JOINTS`` numbers (one per joint); ``vec2``: a list of
        two numbers; ``table``: a table of parameter name -> number; ``list_str``: list of labels.
    default : object
        Value when the key is absent (``None``: required, or computed as ``doc`` says).
    doc : str
    unit : str
    lo, hi : float, optional
        Bounds; ``lo_open`` / ``hi_open`` make them strict.
    choices : tuple of str, optional
    allow_false : bool
        ``false`` is accepted and means "off" (e.g. no torque limits).
    """

    kind: str
    default: Any
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    allow_false: bool = False
    required: bool = False

    def allowed(self) -> str:
        """What the key accepts, as the tail of an error message."""
        if self.choices:
            return "be one of " + ", ".join(repr(c) for c in self.choices)
        what = {"float": "a number", "int": "an integer", "str": "a string",
                "joint": f"a number or a list of {N_JOINTS} numbers", "vec2": "a list of 2 numbers",
                "table": "a table of name = number", "list_str": "a non-empty list of case labels"}[self.kind]
        rng = []
        if self.lo is not None:
            rng.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            rng.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        out = f"be {what}" + (" " + " and ".join(rng) if rng else "")
        if self.allow_false:
            out += " (or false: off)"
        return out + (f" [{self.unit}]" if self.unit else "")


def _f(default, doc, unit="", lo=None, hi=None, lo_open=False, hi_open=False, kind="float", **kw):
    return Key(kind, default, doc, unit, lo, hi, lo_open, hi_open, **kw)


_ARM = TwoLinkArm()
_HW = Hardware()
_ARM_UNITS = {"m1": "kg", "m2": "kg", "mb2": "kg", "payload": "kg", "I1": "kg m^2", "I2": "kg m^2",
              "Im1": "kg m^2", "Im2": "kg m^2", "IM2": "kg m^2", "l1": "m", "l2": "m", "l1c": "m",
              "l2c": "m", "g": "m/s^2"}
_ARM_DOCS = {"m1": "mass of link 1", "m2": "mass of link 2", "mb2": "stator mass of motor 2 (at the elbow)",
             "payload": "true point payload m_p at the tip (the plant's; the model's is controller.model_payload)",
             "I1": "inertia of link 1 about its mass centre", "I2": "inertia of link 2 about its mass centre",
             "Im1": "rotor inertia of motor 1", "Im2": "rotor inertia of motor 2",
             "IM2": "stator inertia of motor 2", "l1": "length of link 1", "l2": "length of link 2",
             "l1c": "joint 1 to mass centre of link 1", "l2c": "joint 2 to mass centre of link 2",
             "g": "gravitational acceleration (along -y)"}

#: The schema: section -> key -> :class:`Key`. ``""`` is the top level.
SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("str", None, "scenario name: lower-case letters, digits, '-' and '_'", required=True),
        "title": Key("str", "", "one-line title for the report"),
        "description": Key("str", "", "what the scenario shows (free text)"),
        "kind": Key("str", "closed_loop", "closed-loop simulation, or the ideal sliding motion e' = -c e + f "
                    "(closed forms, no simulation; uses [ideal] instead of the closed-loop sections)",
                    choices=("closed_loop", "ideal")),
    },
    "simulation": {
        "T": _f(1.0, "horizon of each run", "s", lo=0, lo_open=True),
        "Ts": _f(_PAPER_TS, "control period (the paper's 12.2 kHz)", "s", lo=0, lo_open=True),
        "substeps": _f(1, "RK4 sub-steps of the plant per control period", lo=1, kind="int"),
        "q0": _f([-math.pi / 2, 0.0], "initial joint angles (arm hanging down)", "rad", kind="joint"),
        "qd0": _f([0.0, 0.0], "initial joint rates", "rad/s", kind="joint"),
        "state_bound": _f(1e3, "a run whose |q| or |qd| exceeds this stops as diverged", "rad, rad/s",
                          lo=0, lo_open=True),
        "record_every": _f(1, "keep every k-th control period for the figures (metrics always use all)",
                           lo=1, kind="int"),
    },
    "plant": {f.name: _f(getattr(_ARM, f.name), _ARM_DOCS[f.name], _ARM_UNITS[f.name],
                         lo=None if f.name == "g" else 0.0, lo_open=f.name in ("l1", "l2"))
              for f in dataclasses.fields(TwoLinkArm)},
    "hardware": {
        "counts_per_rev": _f(_HW.counts_per_rev, "encoder counts per revolution after quadrature "
                             "(false: exact angles, then velocity must be 'ideal')", lo=1, kind="int", allow_false=True),
        "velocity": Key("str", _HW.velocity, "how joint rates are measured", choices=("tachometer", "difference", "ideal")),
        "tach_clock_hz": _f(_HW.tach_clock_hz, "clock of the tachometer's pulse timer (0: exact timing)", "Hz", lo=0),
        "tach_timeout": _f(_HW.tach_timeout, "time without an encoder edge after which the tachometer reads 0",
                           "s", lo=0, lo_open=True),
        "dac_bits": _f(_HW.dac_bits, "resolution of the torque DAC (false: unquantised)", lo=2, hi=32, kind="int",
                       allow_false=True),
        "torque_limit": _f(_HW.torque_limit.tolist(), "peak motor torques (assumption of spec section 5; "
                           "false: no limits and no DAC)", "N m", lo=0, lo_open=True, kind="joint", allow_false=True),
        "coulomb": _f(_HW.coulomb.tolist(), "Coulomb friction levels (part of the disturbance d)", "N m", lo=0, kind="joint"),
        "viscous": _f(_HW.viscous.tolist(), "viscous friction coefficients", "N m s/rad", lo=0, kind="joint"),
        "friction_velocity": _f(_HW.friction_velocity, "smoothing velocity of the Coulomb term", "rad/s",
                                lo=0, lo_open=True),
    },
    "controller": {
        "forcing": Key("str", "time_varying", "forcing function: conventional SMC (f = 0), REA-GSMC (7) or TVSMC (10)",
                       choices=("none", "exponential", "time_varying")),
        "c": _f(10.0, "slopes c of the switching function (2)", "1/s", lo=0, lo_open=True, kind="joint"),
        "K": _f([0.10, 0.02], "linear feedback gains of (6)", "N m s/rad", lo=0, lo_open=True, kind="joint"),
        "D": _f([0.10, 0.02], "disturbance bounds |d_i| <= D_i", "N m", lo=0, kind="joint"),
        "P": Key("table", {"m_p": 0.1}, "bounds |p_hat_j - p_j| <= P_j by parameter name (J1, J2, mr2, mr1, m_p); "
                 "others 0", "SI", lo=0),
        "phi": _f(1.0, "boundary-layer thickness of sat(sigma / phi) (0: sign function)", "rad/s", lo=0, kind="joint"),
        "tf": _f(0.8, "TVSMC terminal time (used only by forcing = 'time_varying')", "s", lo=0, lo_open=True, kind="joint"),
        "tn": _f(None, "TVSMC switching time, 0 < tn < tf; default tn_ratio * tf", "s", lo=0, lo_open=True, kind="joint"),
        "tn_ratio": _f(0.5, "tn / tf when tn is not given (the paper: tn = tf / 2)", lo=0, hi=1, lo_open=True, hi_open=True),
        "switching": Key("str", "sat", "switching term: sat(sigma / phi) or sgn(sigma)", choices=("sat", "sign")),
        "model_payload": _f(0.2, "payload of the controller's model, m_p_hat (the rest of the model is [plant])",
                            "kg", lo=0),
    },
    "reference": {
        "type": Key("str", "step", "desired motion: constant joint target, or circular tip path by inverse kinematics",
                    choices=("step", "circle")),
        "q_d": _f(None, "step: absolute joint target (give q_d or delta, not both)", "rad", kind="joint"),
        "delta": _f([1.0, 1.0], "step: target relative to simulation.q0, q_d = q0 + delta (used when q_d is absent)",
                    "rad", kind="joint"),
        "center": _f([0.1, -0.1], "circle: centre (x_c, y_c) (assumption of spec section 7)", "m", kind="vec2"),
        "radius": _f(0.05, "circle: radius r", "m", lo=0, lo_open=True),
        "omega": _f(1.28, "circle: angular rate w (negative: clockwise)", "rad/s"),
        "elbow": Key("str", "down", "circle: inverse-kinematics branch ('down': q2 > 0)", choices=("down", "up")),
        "t_blend": _f(0.0, "circle: duration of a joint-space quintic from q_start onto the circle (0: the paper's "
                      "raw reference, the forcing function removes the initial error)", "s", lo=0),
        "q_start": _f(None, "circle: where the blend starts; default simulation.q0", "rad", kind="joint"),
        "workspace_margin": _f(1e-3, "circle: minimum distance of the path from the workspace boundary", "m", lo=0),
    },
    "metrics": {
        "T": _f(1.0, "horizon of IAE and ITAE (the paper's 1 s); at most simulation.T", "s", lo=0, lo_open=True),
        "settling_fraction": _f(0.05, "settling time: last entry into this fraction of |e(0)|", lo=0, hi=1,
                                lo_open=True, hi_open=True),
        "approach_fraction": _f(0.2, "approach time = settling time(settling_fraction) - settling time(this "
                                "fraction): how long the last part of the approach takes", lo=0, hi=1, lo_open=True,
                                hi_open=True),
        "contour_after": _f(1.0, "circle: max contour error is taken over t >= this", "s", lo=0),
    },
    "plot": {
        "t_torque": _f(0.2, "torques are plotted over [0, t_torque]", "s", lo=0, lo_open=True),
        "t_error": _f(1.0, "errors and sigma are plotted over [0, t_error] (clipped to the horizon)", "s",
                      lo=0, lo_open=True),
        "zoom": _f(0.1, "ideal: half-width of the magnified view of e around tf", "s", lo=0, lo_open=True),
    },
    "ideal": {
        "forcing": Key("str", "time_varying", "forcing function of the ideal motion",
                       choices=("none", "exponential", "time_varying")),
        "c": _f(10.0, "slope c", "1/s", lo=0, lo_open=True),
        "e0": _f(-1.0, "initial error e(0)", "rad"),
        "de0": _f(0.0, "initial error rate e'(0)", "rad/s"),
        "T": _f(1.0, "horizon of the plot and of IAE and ITAE", "s", lo=0, lo_open=True),
        "tf": _f(0.8, "terminal time", "s", lo=0, lo_open=True),
        "tn": _f(None, "switching time, 0 < tn < tf; default tn_ratio * tf", "s", lo=0, lo_open=True),
        "tn_ratio": _f(0.5, "tn / tf when tn is not given", lo=0, hi=1, lo_open=True, hi_open=True),
    },
}

_CLOSED_SECTIONS = ("simulation", "plant", "hardware", "controller", "reference", "metrics", "plot")
_IDEAL_SECTIONS = ("ideal", "metrics", "plot")
_CASE_OVERRIDES = {"closed_loop": ("simulation", "plant", "hardware", "controller", "reference"), "ideal": ("ideal",)}
_STEP_KEYS = {"type", "q_d", "delta"}
_CIRCLE_KEYS = {"type", "center", "radius", "omega", "elbow", "t_blend", "q_start", "workspace_margin"}

_CASES_KEY = Key("str", None, "case label, unique in the scenario", required=True)

#: Claims: type -> key -> Key (``text`` and ``type`` are common to all).
CLAIM_SCHEMA: dict[str, dict[str, Key]] = {
    "no_reaching_phase": {
        "cases": Key("list_str", None, "cases checked", required=True),
        "sigma0_max": _f(1e-9, "|sigma(0)| must not exceed this", "rad/s", lo=0),
        "sigma_max": _f(1.0, "max |sigma| over the run must not exceed this (sigma bounded; the default is the paper's boundary layer phi: sigma never leaves it)", "rad/s", lo=0, lo_open=True),
    },
    "less_peak_torque": {
        "case": Key("str", None, "case that should need less torque", required=True),
        "baseline": Key("str", None, "case compared with", required=True),
        "settling_tolerance": _f(0.1, "settling times must agree within this fraction of the baseline's", lo=0),
        "peak_ratio": _f(0.75, "peak |u| of case <= peak_ratio * baseline's, every joint", lo=0, lo_open=True),
    },
    "less_sluggish": {
        "case": Key("str", None, "case that should approach the target faster", required=True),
        "baseline": Key("str", None, "case compared with", required=True),
    },
    "robust": {
        "cases": Key("list_str", None, "cases that differ in one parameter", required=True),
        "reference": Key("str", None, "nominal case", required=True),
        "metric": Key("str", "iae", "metric compared", choices=("iae", "itae", "settling_time", "final_error")),
        "tolerance": _f(0.05, "max |m - m_ref| / m_ref over cases and joints must be below this", lo=0, lo_open=True),
    },
    "monotone": {
        "cases": Key("list_str", None, "cases in the order of the varied parameter", required=True),
        "metric": Key("str", None, "metric compared", required=True,
                      choices=("iae", "itae", "settling_time", "peak_torque", "final_error", "chattering")),
        "order": Key("str", None, "along the list of cases the metric strictly", required=True,
                     choices=("increasing", "decreasing")),
    },
    "finite_time": {
        "cases": Key("list_str", None, "ideal cases checked", required=True),
        "tol": _f(1e-9, "|e(tf)| and max |e| over [tf, T] must not exceed this", "rad", lo=0),
    },
    "contour_error": {
        "cases": Key("list_str", None, "circle cases checked", required=True),
        "max": _f(1e-3, "max contour error over t >= metrics.contour_after must be below this", "m", lo=0, lo_open=True),
    },
}
_CLAIM_COMMON = {"type": Key("str", None, "kind of claim", required=True, choices=tuple(CLAIM_SCHEMA)),
                 "text": Key("str", "", "the claim in words (default: generated from the type and keys)")}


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
    forcing : str
    tf, tn : float, list of float or None
        None when the forcing has no terminal time.
    payload : float or None
        The plant's true payload [kg] (None for the ideal motion).
    """

    label: str
    settings: dict
    experiment: Experiment | None
    ideal: Any
    forcing: str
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
    """A validated scenario: cases to run and claims to check."""

    name: str
    title: str
    description: str
    kind: str
    cases: tuple[CaseSpec, ...]
    claims: tuple[ClaimSpec, ...]
    source: str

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


def _show(value) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_show(v)}" for k, v in value.items()) + "}"
    return repr(value)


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
    else:  # a list per joint, or a 2-vector
        ok = isinstance(v, list) and len(v) == (N_JOINTS if k == "joint" else 2) and all(_is_num(x) for x in v)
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


def _joint_array(x) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, dtype=float), (N_JOINTS,)).copy()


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


def _build_closed_loop(kp, s: dict) -> tuple:
    sim, ctl, ref = s["simulation"], s["controller"], s["reference"]
    cfg = _wrap(kp("simulation"), lambda: SimulationConfig(sim["T"], sim["Ts"], sim["substeps"], _joint_array(sim["q0"]),
                                                          _joint_array(sim["qd0"]), sim["state_bound"], 1))
    if s["metrics"]["T"] > cfg.T + 1e-12:
        raise _bad(kp("metrics", "T"), s["metrics"]["T"], f"be <= simulation.T = {cfg.T:g} [s]")
    plant = _wrap(kp("plant"), lambda: TwoLinkArm(**s["plant"]))
    model = _wrap(kp("controller", "model_payload"), lambda: plant.with_payload(ctl["model_payload"]))
    tf = _joint_array(ctl["tf"])
    tn = tf * ctl["tn_ratio"] if ctl["tn"] is None else _joint_array(ctl["tn"])
    if ctl["forcing"] == "time_varying" and np.any(tn >= tf):
        raise _bad(kp("controller", "tn", "tf", "tn_ratio"), _scalar_or_list(tn), f"satisfy 0 < tn < tf (controller.tf = {_show(_scalar_or_list(tf))}) [s]")
    names = model.parameter_names
    for name in ctl["P"]:
        if name not in names:
            raise _Err(f"{kp('controller', 'P')}.{name} is not a parameter of the model; allowed: {', '.join(names)}")
    controller = _wrap(kp("controller"), lambda: SlidingModeController(
        model, ctl["forcing"], c=_joint_array(ctl["c"]), K=_joint_array(ctl["K"]), D=_joint_array(ctl["D"]),
        P=dict(ctl["P"]), phi=_joint_array(ctl["phi"]), tf=tf, tn=tn, switching=ctl["switching"]))
    q0 = cfg.q0
    if ref["type"] == "step":
        q_d = q0 + _joint_array(ref["delta"]) if ref.get("q_d") is None else _joint_array(ref["q_d"])
        reference = _wrap(kp("reference"), lambda: StepReference(tuple(q_d)))
    else:
        qs = q0 if ref.get("q_start") is None else _joint_array(ref["q_start"])
        reference = _wrap(kp("reference"), lambda: CircleReference(
            plant.l1, plant.l2, tuple(ref["center"]), ref["radius"], ref["omega"], ref["elbow"], ref["t_blend"],
            tuple(qs), ref["workspace_margin"]))
    hw = s["hardware"]
    hardware = _wrap(kp("hardware"), lambda: Hardware(
        hw["counts_per_rev"], hw["velocity"], hw["tach_clock_hz"], hw["tach_timeout"], hw["dac_bits"],
        None if hw["torque_limit"] is None else _joint_array(hw["torque_limit"]), _joint_array(hw["coulomb"]),
        _joint_array(hw["viscous"]), hw["friction_velocity"], N_JOINTS))
    timed = ctl["forcing"] == "time_varying"
    return (plant, controller, reference, hardware, cfg, ctl["forcing"],
            _scalar_or_list(tf) if timed else None, _scalar_or_list(tn) if timed else None)


def _build_ideal(kp, s: dict):
    d = s["ideal"]
    kind = d["forcing"]
    if kind == "time_varying":
        tn = d["tn_ratio"] * d["tf"] if d["tn"] is None else d["tn"]
        if tn >= d["tf"]:
            raise _bad(kp("ideal", "tn", "tf", "tn_ratio"), tn, f"satisfy 0 < tn < tf (ideal.tf = {d['tf']:g}) [s]")
        fn = _wrap(kp("ideal"), lambda: TimeVaryingForcing(d["c"], d["e0"], d["de0"], d["tf"], tn))
        return fn, d["tf"], tn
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
        return (f"{', '.join(prm['cases'])}: no reaching phase (|sigma(0)| <= {prm['sigma0_max']:g} and "
                f"max |sigma| <= {prm['sigma_max']:g} rad/s)")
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


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a parsed TOML document and build its cases.

    Parameters
    ----------
    data : dict
        The document (``tomllib.loads(text)``).
    source : str
        Where it came from, prefixed to error messages.

    Raises
    ------
    ValueError
        ``"{source}: {key path} = {value} is invalid: must ..."`` for the first bad key.
    """
    try:
        return _parse(data)
    except _Err as exc:
        raise ValueError(f"{source}: {exc}") from None


def _parse(data: dict) -> Scenario:
    if not isinstance(data, dict):
        raise _Err(f"the document must be a table, got {type(data).__name__}")
    kind = data.get("kind", "closed_loop")
    top = {k: v for k, v in data.items() if k in SCHEMA[""]}
    top = _section("", SCHEMA[""], top)
    sections = _CLOSED_SECTIONS if kind == "closed_loop" else _IDEAL_SECTIONS
    allowed = set(SCHEMA[""]) | set(sections) | {"cases", "claims"}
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
            plant, ctl, ref, hw, cfg, forcing, tf, tn = _build_closed_loop(kp, s)
            ex = _wrap(p.rstrip("."), lambda: Experiment(plant, ctl, ref, hw, cfg, None, label))
            cases.append(CaseSpec(label, s, ex, None, forcing, tf, tn, plant.payload))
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
    if isinstance(path_or_text, str) and "\n" in path_or_text:
        text, src = path_or_text, source or "<text>"
    else:
        path = Path(path_or_text)
        src = source or str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"{src}: cannot read the file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{src}: invalid TOML: {exc}") from None
    return dataclasses.replace(parse_scenario(data, src), source=src)


def _toml(value) -> str:
    """A value as TOML would write it (for the docs)."""
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    return _show(value)


def schema_markdown() -> str:
    """Reference tables of every key (section, key, type, default, unit, meaning) as Markdown."""
    def default(key: Key) -> str:
        if key.required:
            return "required"
        if key.default is None:
            return "see meaning"
        return "`" + _toml(key.default) + "`"

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    out = []
    titles = {"": "Top level"}
    for sec, keys in SCHEMA.items():
        out.append(f"### {titles.get(sec, '[' + sec + ']')}\n")
        out.append("| key | accepts | default | unit | meaning |\n|---|---|---|---|---|")
        for name, key in keys.items():
            acc = key.allowed().removeprefix("be ").split(" [")[0].replace("|", "\\|")
            out.append(f"| `{(sec + '.') if sec else ''}{name}` | {acc} | {default(key)} | {key.unit or '-'} | {cell(key.doc)} |")
        out.append("")
    out.append("### [[claims]]\n")
    out.append("Every claim has `type` (one of " + ", ".join(f"`{t}`" for t in CLAIM_SCHEMA) + ") and an optional "
               "`text` (default: generated from the keys).\n")
    out.append("| type | key | accepts | default | unit | meaning |\n|---|---|---|---|---|---|")
    for ctype, keys in CLAIM_SCHEMA.items():
        for name, key in keys.items():
            acc = key.allowed().removeprefix("be ").split(" [")[0]
            out.append(f"| `{ctype}` | `{name}` | {acc} | {default(key)} | {key.unit or '-'} | {cell(key.doc)} |")
    return "\n".join(out) + "\n"
