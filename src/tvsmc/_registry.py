"""The component registry: every plant, law, sensor, actuator, delay, disturbance and integrator
describes its own configuration keys and registers itself here, once.

A component is a frozen dataclass whose configurable fields are declared with :func:`param`
(default, unit, range, documentation: the single source of its TOML keys, of their validation
and of ``docs/config.md``), and whose ``compiled()`` returns a :class:`typing.NamedTuple` model
read by the compiled loop. :func:`register` records the class under its role and name and
writes the numba overloads of the role's compiled functions for the model's type from plain
Python implementations (the "small spec": state size, data, init, update, ...)::

    @register("controller", "my_law", model=MyLawModel, state_size=0, make_data=_make_data,
              update=_update)
    @dataclass(frozen=True, slots=True, eq=False)
    class MyLaw(Controller):
        model: Manipulator
        k: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="gain k")

Roles and their compiled functions are declared by the role's base module with
:func:`define_role` (:mod:`tvsmc.control.base`, :mod:`tvsmc.hardware.base`,
:mod:`tvsmc.plants.base`, :mod:`tvsmc.sim.integrators`).

Components defined outside the package register the same way (their module must be imported
first, by the user's own code, ``tvsmc --plugin MODULE`` or an entry point of the group
``tvsmc.components`` of an installed distribution): :func:`lookup` never imports a module a
scenario file names unless it is allowed explicitly. Their compiled code is cached keyed to
their module's source (see :func:`tvsmc._jit.plugin_sources`), so an edited plug-in never runs stale.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import sys
from dataclasses import MISSING, dataclass
from pathlib import Path
from typing import Any, Callable

from ._jit import is_model, note_plugin, overload_inline

__all__ = ["Key", "param", "register", "define_role", "lookup", "components", "component_keys", "role_of",
           "config_hooks", "ROLES", "ENTRY_POINT_GROUP"]

#: Entry-point group through which an installed distribution offers components.
ENTRY_POINT_GROUP = "tvsmc.components"

_PACKAGE_DIR = Path(__file__).resolve().parent


# --------------------------------------------------------------------------- keys (the schema)
@dataclass(frozen=True, slots=True)
class Key:
    """One configuration key: its kind, default, meaning, unit and allowed values.

    Parameters
    ----------
    kind : {"float", "int", "str", "bool", "joint", "vec2", "table", "list_str"}
        ``joint``: a number (every joint) or a list of one number per joint of the plant (its
        length is checked once the plant is built); ``vec2``: a list of two numbers;
        ``table``: a table of name -> number; ``list_str``: a non-empty list of labels.
    default : object
        Value when the key is absent (``None`` with ``required = False``: computed as ``doc`` says).
    doc, unit : str
    lo, hi : float, optional
        Bounds; ``lo_open`` / ``hi_open`` make them strict.
    choices : tuple of str
    allow_false : bool
        ``false`` is accepted and means "off" (e.g. no torque limits).
    required : bool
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
        """What the key accepts, as the tail of an error message (``"be ..."``)."""
        if self.choices:
            return "be one of " + ", ".join(repr(c) for c in self.choices)
        what = {"float": "a number", "int": "an integer", "str": "a string", "bool": "true or false",
                "joint": "a number or a list of numbers (one per joint)", "vec2": "a list of 2 numbers",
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

    def in_range(self, x: float) -> bool:
        return (math.isfinite(x) and (self.lo is None or (x > self.lo if self.lo_open else x >= self.lo))
                and (self.hi is None or (x < self.hi if self.hi_open else x <= self.hi)))


def param(default=MISSING, *, doc: str, unit: str = "", kind: str = "float", lo=None, hi=None, lo_open=False,
          hi_open=False, choices=(), allow_false=False):
    """A dataclass field that is also a configuration key (the component's single source).

    A mutable default (list, dict) is copied per instance. No default: the key is required.
    """
    if kind == "joint" and isinstance(default, (list, tuple)):
        raise TypeError(f"param: a per-joint default must fit any number of joints (a scalar), got {default!r}")
    key = Key(kind, None if default is MISSING else default, doc, unit, lo, hi, lo_open, hi_open, tuple(choices),
              allow_false, default is MISSING)
    md = {"tvsmc": key}
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata=md)
    return dataclasses.field(default=default, metadata=md)


def component_keys(cls) -> dict[str, Key]:
    """The configuration keys of a component class: from its :func:`param` fields, in order, or
    from the ``config`` hook it was registered with."""
    hook = _CONFIG_HOOKS.get(cls)
    if hook is not None:
        return hook[0]()
    return {f.name: f.metadata["tvsmc"] for f in dataclasses.fields(cls) if "tvsmc" in f.metadata}


def config_hooks(cls):
    """(keys, build) of a component registered with ``config=``, or None (built from its fields)."""
    return _CONFIG_HOOKS.get(cls)


# --------------------------------------------------------------------------- roles
@dataclass(frozen=True, slots=True)
class _Role:
    name: str
    base: type
    functions: dict  # name -> (stub, default implementation or None when required)
    doc: str


#: role name -> its declaration (filled by the role's base module at import).
ROLES: dict[str, _Role] = {}
_CONFIG_HOOKS: dict = {}   # component class -> (keys, build) when its scenario keys are not its fields
_COMPONENTS: dict[str, dict[str, type]] = {}
_MODELS: dict[str, set] = {}   # role -> the compiled-model classes registered for it (with their overloads)


def define_role(name: str, base: type, functions: dict, doc: str = "") -> None:
    """Declare a role: its base class and compiled functions ``{name: (stub, default or None)}``."""
    ROLES[name] = _Role(name, base, dict(functions), doc)
    _COMPONENTS.setdefault(name, {})


def has_registered_model(role: str, model_cls) -> bool:
    """Whether ``model_cls`` is the compiled model of a component registered for ``role``.

    A role function added after components were written with raw ``@overload`` templates
    gives those a fallback only when this is False (no ambiguity with a registered one).
    """
    return model_cls in _MODELS.get(role, ())


def _const(value):
    def impl(model, n):
        return value
    return impl


def _write_overload(stub, model_cls, impl) -> None:
    def typer(*args):
        if is_model(args[0], model_cls):
            return impl

    overload_inline(stub, typer)


def register(role: str, name: str, *, model: type | None = None, config=None, **impls) -> Callable[[type], type]:
    """Class decorator: register a component class under ``role`` and ``name``.

    Parameters
    ----------
    role : str
        One of :data:`ROLES` (``controller``, ``sensor``, ``actuator``, ``delay``,
        ``disturbance``, ``integrator``, ``plant``).
    name : str
        The name a scenario selects it by (``type = name``).
    model : NamedTuple class, optional
        The class of the component's compiled model; with it, each of ``impls`` (plain
        Python functions with the signature of the role's compiled function of that name,
        or an int for ``state_size``) becomes the numba overload for that model type; a
        function the role marks optional falls back to its default.
    config : (keys, build), optional
        For a component whose scenario keys are not its fields (a tree read from a URDF):
        ``keys()`` gives its :class:`Key` s, ``build(values, base_dir=..., where=...)`` the
        component from the validated table (:func:`config_hooks`).
    """
    if role not in ROLES:
        _import_role(role)
    r = ROLES.get(role)
    if r is None:
        raise ValueError(f"register: role = {role!r} is invalid: must be one of {sorted(ROLES)}")
    unknown = sorted(set(impls) - set(r.functions))
    if unknown:
        raise ValueError(f"register({role!r}, {name!r}): unknown function(s) {unknown}; the role has "
                         f"{sorted(r.functions)}")
    if model is not None:
        missing = [f for f, (_, dflt) in r.functions.items() if dflt is None and f not in impls]
        if missing:
            raise ValueError(f"register({role!r}, {name!r}): missing the compiled function(s) {missing} of the role")
    elif impls:
        raise ValueError(f"register({role!r}, {name!r}): compiled functions need model = the compiled-model class")

    def deco(cls):
        if not issubclass(cls, r.base):
            raise TypeError(f"register({role!r}, {name!r}): {cls.__name__} must derive from {r.base.__name__}")
        old = _COMPONENTS[role].get(name)
        if old is not None and (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
            raise ValueError(f"register: {role} {name!r} is already {old.__module__}.{old.__qualname__}")
        if model is not None:
            for fname, (stub, dflt) in r.functions.items():
                impl = impls.get(fname, dflt)
                if isinstance(impl, int) and not isinstance(impl, bool):
                    impl = _const(impl)
                _write_overload(stub, model, impl)
            _MODELS.setdefault(role, set()).add(model)
            mod_file = getattr(sys.modules.get(cls.__module__), "__file__", None)
            src = Path(mod_file).resolve() if mod_file else None
            if src is None or _PACKAGE_DIR not in src.parents:
                note_plugin(model, src)    # src None: defined where there is no file (a notebook, python -c)
        _COMPONENTS[role][name] = cls
        if config is not None:
            _CONFIG_HOOKS[cls] = config
        cls.registered_name = name
        cls.registered_role = role
        return cls

    return deco


_ROLE_MODULES = {"controller": "tvsmc.control", "sensor": "tvsmc.hardware", "actuator": "tvsmc.hardware",
                 "delay": "tvsmc.hardware", "disturbance": "tvsmc.hardware", "integrator": "tvsmc.sim.integrators",
                 "plant": "tvsmc.plants"}


def _import_role(role: str) -> None:
    if role in _ROLE_MODULES:
        importlib.import_module(_ROLE_MODULES[role])


def components(role: str) -> dict[str, type]:
    """The registered components of a role: name -> class (the package's built-ins loaded)."""
    _import_role(role)
    _load_entry_points()
    return dict(_COMPONENTS.get(role, {}))


def role_of(cls) -> tuple[str, str] | None:
    """(role, name) of a registered component class, or None."""
    for role, named in _COMPONENTS.items():
        for name, c in named.items():
            if c is cls:
                return role, name
    return None


_ENTRY_POINTS_LOADED = False


def _load_entry_points() -> None:
    """Import the modules that installed distributions declare in :data:`ENTRY_POINT_GROUP`."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        ep.load()


def lookup(role: str, name, *, allow_import: tuple[str, ...] = (), where: str = "type") -> type:
    """The component class of ``role`` registered as ``name``.

    ``name`` may also be ``"module:Class"``: the class of an already imported module, or of a
    module in ``allow_import`` (imported now). A scenario file never makes tvsmc import code
    that the user did not install (entry points) or allow.

    Raises
    ------
    ValueError
        ``"{where} = ... is invalid: must be one of ..."`` naming the registered names.
    """
    named = components(role)
    if isinstance(name, str) and name in named:
        return named[name]
    if isinstance(name, str) and ":" in name:
        mod_name, _, cls_name = name.partition(":")
        mod = sys.modules.get(mod_name)
        if mod is None and mod_name in allow_import:
            mod = importlib.import_module(mod_name)
        if mod is None:
            raise ValueError(f"{where} = {name!r} is invalid: module {mod_name!r} is not imported; a scenario file "
                             f"never imports code: import it first, pass --plugin {mod_name}, or install it with an "
                             f"entry point in the group {ENTRY_POINT_GROUP!r}")
        cls = getattr(mod, cls_name, None)
        if cls is None or role_of(cls) is None or role_of(cls)[0] != role:
            raise ValueError(f"{where} = {name!r} is invalid: {mod_name}.{cls_name} is not a registered {role} "
                             f"(decorate it with tvsmc.register({role!r}, ...))")
        return cls
    shown = name if isinstance(name, str) else repr(name)
    raise ValueError(f"{where} = {shown!r} is invalid: must be one of " + ", ".join(repr(k) for k in sorted(named))
                     + " (or 'module:Class' of a registered component)")
