"""The schema of scenario files: every key, its type, range, unit, default and meaning, and its validation.

The keys of the components (plants, control laws, sensors, actuators, delays, disturbances,
integrators) are not written here: each component declares them with :func:`tvsmc.param` on
its own fields and registers itself (:mod:`tvsmc._registry`); :func:`component_section` reads
them. This module holds the keys of the other sections (:data:`SCHEMA`), of the claims
(:data:`CLAIM_SCHEMA`), the validation engine (:func:`check_value`, :func:`check_section`) that
:mod:`tvsmc.experiment_config` builds scenarios with, and :func:`schema_markdown`, which writes
the reference tables of ``docs/config.md`` (``python tools/gen_config_docs.py``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

from ._registry import Key, component_keys, components
from .hardware.config import FLAT_KEYS, PAPER_FRICTION, PAPER_TORQUE_LIMIT
from .hardware.config import STANDARD_COMPONENTS as _HW_STANDARD
from .sim.simulate import MAX_SUBSTEPS, PAPER_TS
from .trajectories import CircleReference

__all__ = ["Key", "SCHEMA", "CLAIM_SCHEMA", "CLAIM_COMMON", "CASE_LABEL", "HARDWARE_ROLES", "SchemaError",
           "check_value", "check_section", "component_section", "controller_section", "hardware_flat_keys",
           "schema_markdown", "show", "write_docs"]


def _f(default, doc, unit="", lo=None, hi=None, lo_open=False, hi_open=False, kind="float", **kw):
    return Key(kind, default, doc, unit, lo, hi, lo_open, hi_open, **kw)


#: One default for the circle's blend, the class's (``CircleReference.t_blend``), in Python and TOML.
_CIRCLE_T_BLEND = next(f.default for f in dataclasses.fields(CircleReference) if f.name == "t_blend")

#: Hardware roles of ``[hardware.<role>]`` tables, in order.
HARDWARE_ROLES = ("sensor", "actuator", "delay", "disturbance")

#: The schema: section -> key -> :class:`Key`. ``""`` is the top level.
SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("str", None, "scenario name: lower-case letters, digits, '-' and '_'", required=True),
        "title": Key("str", "", "one-line title of the figure and of the report's section (default: the name); "
                     "the parameters are added from the configuration, so keep numbers out of it"),
        "description": Key("str", "", "what the scenario shows (free text)"),
        "kind": Key("str", "closed_loop", "closed-loop simulation, or the ideal sliding motion e' = -c e + f "
                    "(closed forms, no simulation; uses [ideal] instead of the closed-loop sections)",
                    choices=("closed_loop", "ideal")),
    },
    "simulation": {
        "T": _f(1.0, "horizon of each run", "s", lo=0, lo_open=True),
        "Ts": _f(PAPER_TS, "control period (the paper's 12.2 kHz)", "s", lo=0, lo_open=True),
        "substeps": _f(1, "RK4 sub-steps of the plant per control period", lo=1, hi=MAX_SUBSTEPS, kind="int"),
        "q0": _f([-math.pi / 2, 0.0], "initial joint angles (arm hanging down)", "rad", kind="joint"),
        "qd0": _f([0.0, 0.0], "initial joint rates", "rad/s", kind="joint"),
        "state_bound": _f(1e3, "a run whose |q| or |qd| exceeds this stops as diverged", "rad, rad/s",
                          lo=0, lo_open=True),
        "record_every": _f(1, "keep every k-th control period for the figures (metrics always use all)",
                           lo=1, kind="int"),
    },
    "plant": {
        "type": Key("str", "two_link", "the arm: a registered plant ('two_link': the paper's arm; 'urdf': an n-DOF "
                    "arm from a URDF file); its keys are listed per type below", required=False),
    },
    "hardware": {},     # flat keys (hardware_flat_keys) and [hardware.<role>] tables (component_section)
    "controller": {
        "type": Key("str", "gsmc", "control law: a registered law (its keys are listed per type below)"),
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
        "omega": _f(1.28, "circle: angular rate omega (negative: clockwise)", "rad/s"),
        "elbow": Key("str", "down", "circle: inverse-kinematics branch ('down': q2 > 0)", choices=("down", "up")),
        "t_blend": _f(_CIRCLE_T_BLEND, "circle: duration of a joint-space quintic from q_start onto the circle (0: the paper's "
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


SCHEMA["simulation"]["integrator"] = Key("str", "rk4", "integrator of the plant over each sub-step: a registered "
                                         "integrator ('rk4': classical Runge-Kutta; 'semi_implicit_euler')")
SCHEMA["simulation"]["substeps"] = _f(1, "integrator sub-steps of the plant per control period", lo=1,
                                      hi=MAX_SUBSTEPS, kind="int")

_CLOSED_SECTIONS = ("simulation", "plant", "hardware", "controller", "reference", "metrics", "plot")
_IDEAL_SECTIONS = ("ideal", "metrics", "plot")
#: Sections of each kind of scenario, and those a case may override.
SECTIONS = {"closed_loop": _CLOSED_SECTIONS, "ideal": _IDEAL_SECTIONS}
CASE_OVERRIDES = {"closed_loop": ("simulation", "plant", "hardware", "controller", "reference"), "ideal": ("ideal",)}
#: Keys of [reference] by type.
REFERENCE_KEYS = {"step": {"type", "q_d", "delta"},
                  "circle": {"type", "center", "radius", "omega", "elbow", "t_blend", "q_start", "workspace_margin"}}


def _paper_default(role: str, name: str):
    """The default of a flat [hardware] key on the paper's two-link arm (the docs' column)."""
    if name == "torque_limit":
        return list(PAPER_TORQUE_LIMIT)
    if name in PAPER_FRICTION:
        return list(PAPER_FRICTION[name])
    return None


@functools.lru_cache(maxsize=None)
def _flat_keys() -> tuple:
    return tuple(_flat_items())


def hardware_flat_keys() -> dict[str, Key]:
    """The flat keys of [hardware] (today's settings), each the key of a standard component.

    The default shown is the paper's hardware for the two-link arm; on a URDF arm the torque
    limits default to the URDF's effort limits and friction to 0. The same Key objects on
    every call (a default is recognised by identity: an absent key, not an equal value).
    """
    return dict(_flat_keys())


def _flat_items():
    """The flat keys of [hardware] (today's settings), each the key of a standard component.

    The default shown is the paper's hardware for the two-link arm; on a URDF arm the torque
    limits default to the URDF's effort limits and friction to 0.
    """
    for flat, (role, fname) in FLAT_KEYS.items():
        key = component_keys(_HW_STANDARD[role])[fname]
        dflt = _paper_default(role, fname)
        yield flat, dataclasses.replace(key, default=key.default if dflt is None else dflt,
                                        doc=key.doc + f" (= [hardware.{role}] {fname})")


def component_section(role: str, ctype: str) -> dict[str, Key]:
    """The keys of a component table (``[hardware.sensor]``, ...) for ``type = ctype``: type first."""
    cls = components(role)[ctype]
    return {"type": Key("str", ctype, f"the {role}: a registered {role}"), **component_keys(cls)}


def controller_section(ctype: str, cls=None) -> dict[str, Key]:
    """The keys of ``[controller]`` for ``type = ctype`` (the common keys first)."""
    cls = cls or components("controller")[ctype]
    return {**SCHEMA["controller"], **component_keys(cls)}


CASE_LABEL = Key("str", None, "case label, unique in the scenario", required=True)

#: Claims: type -> key -> Key (``text`` and ``type`` are common to all).
CLAIM_SCHEMA: dict[str, dict[str, Key]] = {
    "no_reaching_phase": {
        "cases": Key("list_str", None, "cases checked", required=True),
        "sigma0_max": _f(1e-9, "|sigma(0)| must not exceed this: sigma(0) = 0 (a law with a reaching phase, "
                          "e.g. forcing = 'none' from e(0) != 0, starts at |sigma(0)| = |e'(0) + c e(0)|)", "rad/s", lo=0),
        "sigma_phi_max": _f(1.0, "max |sigma| / phi over the run, every joint, must not exceed this (1: sigma never "
                            "leaves the boundary layer, so sat(sigma / phi) never saturates; the evidence shows the "
                            "largest ratio and the ratio at the end); the cases need controller.phi > 0", lo=0,
                            lo_open=True),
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
        "tol": _f(1e-9, "|e(tf)| (closed form) and max |e| over [tf, T] of the ODE solved numerically must not exceed this", "rad", lo=0),
    },
    "contour_error": {
        "cases": Key("list_str", None, "circle cases checked", required=True),
        "max": _f(1e-3, "max contour error over t >= metrics.contour_after must be below this", "m", lo=0, lo_open=True),
    },
}
CLAIM_COMMON = {"type": Key("str", None, "kind of claim", required=True, choices=tuple(CLAIM_SCHEMA)),
                 "text": Key("str", "", "the claim in words (default: generated from the type and keys)")}


def show(value) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(show(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {show(v)}" for k, v in value.items()) + "}"
    return repr(value)


def toml_value(value) -> str:
    """A value as TOML would write it (for the docs)."""
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    return show(value)



# --------------------------------------------------------------------------- validation engine
class SchemaError(ValueError):
    """A bad key or value, its message starting with the key path."""


def bad(path: str, value, allowed: str) -> SchemaError:
    """The error ``"{path} = {value} is invalid: must {allowed}"``."""
    return SchemaError(f"{path} = {show(value)} is invalid: must {allowed}")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_value(path: str, key: Key, v):
    """Validate one value; return it normalised (floats, lists of floats, None for false)."""
    if key.allow_false and v is False:
        return None
    k, err = key.kind, bad(path, v, key.allowed())
    if k == "str":
        if not isinstance(v, str) or (key.choices and v not in key.choices):
            raise err
        return v
    if k == "bool":
        if not isinstance(v, bool):
            raise err
        return v
    if k == "list_str":
        if not (isinstance(v, list) and v and all(isinstance(x, str) for x in v)):
            raise err
        return list(v)
    if k == "table":
        if not isinstance(v, dict):
            raise err
        return {name: check_value(f"{path}.{name}", dataclasses.replace(key, kind="float"), x) for name, x in v.items()}
    if k == "int":
        xs = [v] if isinstance(v, int) and not isinstance(v, bool) else None
    elif k == "float" or (k == "joint" and _is_num(v)):
        xs = [v] if _is_num(v) else None
    else:  # a list per joint (its length is checked against the plant later), or a 2-vector
        ok = isinstance(v, list) and (len(v) >= 1 if k == "joint" else len(v) == 2) and all(_is_num(x) for x in v)
        xs = v if ok else None
    if xs is None or not all(key.in_range(float(x)) for x in xs):
        raise err
    return v if k == "int" else [float(x) for x in v] if isinstance(v, list) else float(v)


def check_section(path: str, schema: dict[str, Key], table, allowed_keys=None, fill: bool = True) -> dict:
    """Validate a table against ``schema``: unknown keys, types, ranges, required keys.

    Absent keys get their defaults (``fill``); ``allowed_keys`` narrows the keys accepted.
    """
    if not isinstance(table, dict):
        raise bad(path.rstrip("."), table, "be a table")
    keys = set(schema) if allowed_keys is None else allowed_keys
    for name in table:
        if name not in keys:
            raise SchemaError(f"{path}{name} is not a known key; allowed here: {', '.join(sorted(keys))}")
    out = {}
    for name, key in schema.items():
        if name in table:
            out[name] = check_value(path + name, key, table[name])
        elif key.required:
            raise SchemaError(f"{path}{name} is required: must {key.allowed()}")
        elif fill and (allowed_keys is None or name in allowed_keys):
            out[name] = key.default
    return out


# --------------------------------------------------------------------------- docs/config.md
def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _default_cell(key: Key) -> str:
    if key.required:
        return "required"
    if key.default is None:
        return "see meaning"
    return "`" + toml_value(key.default) + "`"


def _table(prefix: str, keys: dict[str, Key]) -> list[str]:
    out = ["| key | accepts | default | unit | meaning |", "|---|---|---|---|---|"]
    for name, key in keys.items():
        acc = key.allowed().removeprefix("be ").split(" [")[0].replace("|", "\\|")
        out.append(f"| `{prefix}{name}` | {acc} | {_default_cell(key)} | {key.unit or '-'} | {_cell(key.doc)} |")
    return out + [""]


def _doc_line(cls) -> str:
    doc = (cls.__doc__ or "").strip().splitlines()
    return doc[0] if doc else cls.__name__


def _builtin(named: dict) -> dict:
    """The package's own components (plug-ins document themselves)."""
    return {k: c for k, c in named.items() if c.__module__.split(".")[0] == "tvsmc"}


def schema_markdown() -> str:
    """Reference tables of every key (section, key, type, default, unit, meaning) as Markdown,
    the package components' from the registry."""
    titles = {"": "Top level"}
    out = []
    for sec, keys in SCHEMA.items():
        if sec == "hardware":
            out.append("### [hardware]\n")
            out.append("The hardware is one component per role, each a table `[hardware.<role>]` with its "
                       "`type` and keys (below, from the component's own defaults); the flat keys of this table "
                       "set the keys of the standard components (`encoder`, `dac`, `periods`, `friction`) and "
                       "may not be mixed with a table of the same role. Defaults of the flat keys: the paper's "
                       "hardware on the two-link arm; on a URDF arm the torque limits are the URDF's effort "
                       "limits and friction is 0.\n")
            out += _table("hardware.", hardware_flat_keys())
            for role in HARDWARE_ROLES:
                for name, cls in sorted(_builtin(components(role)).items()):
                    out.append(f"### [hardware.{role}] with type = \"{name}\"\n")
                    out.append(f"{_doc_line(cls)} (`{cls.__module__}.{cls.__name__}`)\n")
                    out += _table(f"hardware.{role}.", component_section(role, name))
            continue
        if sec == "plant":
            for name, cls in sorted(_builtin(components("plant")).items()):
                out.append(f"### [plant] with type = \"{name}\"\n")
                out.append(f"{_doc_line(cls)} (`{cls.__module__}.{cls.__name__}`)\n")
                out += _table("plant.", {"type": SCHEMA["plant"]["type"], **component_keys(cls)})
            continue
        if sec == "controller":
            laws = _builtin(components("controller"))
            for name, cls in sorted(laws.items(), key=lambda kv: (kv[0] != "gsmc", kv[0])):
                out.append(f"### [controller] with type = \"{name}\"" + (" (the default)" if name == "gsmc" else "") + "\n")
                out.append(f"{_doc_line(cls)} (`{cls.__module__}.{cls.__name__}`)\n")
                out += _table("controller.", controller_section(name, cls))
            continue
        out.append(f"### {titles.get(sec, '[' + sec + ']')}\n")
        out += _table((sec + ".") if sec else "", keys)
    out.append("### [[claims]]\n")
    out.append("Every claim has `type` (one of " + ", ".join(f"`{t}`" for t in CLAIM_SCHEMA) + ") and an optional "
               "`text` (default: generated from the keys).\n")
    out.append("| type | key | accepts | default | unit | meaning |\n|---|---|---|---|---|---|")
    for ctype, keys in CLAIM_SCHEMA.items():
        for name, key in keys.items():
            acc = key.allowed().removeprefix("be ").split(" [")[0]
            out.append(f"| `{ctype}` | `{name}` | {acc} | {_default_cell(key)} | {key.unit or '-'} | {_cell(key.doc)} |")
    return "\n".join(out) + "\n"


_BEGIN = "<!-- generated by tools/gen_config_docs.py: begin -->"
_END = "<!-- generated by tools/gen_config_docs.py: end -->"


def write_docs(path: str | Path) -> bool:
    """Replace the generated part of ``docs/config.md`` with :func:`schema_markdown`; True if it changed."""
    from ._io import atomic_write_text

    path = Path(path)
    text = path.read_text(encoding="utf-8")
    a, b = text.index(_BEGIN) + len(_BEGIN), text.index(_END)
    new = text[:a] + "\n" + schema_markdown() + text[b:]
    if new != text:
        atomic_write_text(path, new)
    return new != text

