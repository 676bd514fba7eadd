"""The emitter registry: which function writes the C of which component.

One emitter per component, keyed by the class of the component's *compiled model* (the
NamedTuple its compiled code reads: ``controller.compiled()``, ``controller.model.compiled()``),
so a subclass or a wrapper that compiles to another model is refused rather than guessed at.

* law emitters: ``emit(controller, compiled_model, plant_c, precision) -> LawC``;
* plant emitters: ``emit(compiled_plant_model, manipulator, precision) -> PlantC``.

A component without an emitter is refused by name (:func:`law_emitter_for`,
:func:`plant_emitter_for` raise ``ValueError`` naming the component, its compiled model and
the components that have emitters).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

__all__ = ["Emitter", "register_law", "register_plant", "law_emitter_for", "plant_emitter_for", "LAW_EMITTERS",
           "PLANT_EMITTERS", "supported"]


class Emitter(NamedTuple):
    """A registered emitter: the component's name (as the user knows it) and the function."""

    name: str
    emit: Callable


#: compiled-model class of a control law -> Emitter
LAW_EMITTERS: dict = {}
#: compiled-model class of a plant model -> Emitter
PLANT_EMITTERS: dict = {}


def register_law(model_cls, name: str, emit: Callable) -> None:
    """Register ``emit`` as the C emitter of the law whose compiled model is ``model_cls``."""
    LAW_EMITTERS[model_cls] = Emitter(name, emit)


def register_plant(model_cls, name: str, emit: Callable) -> None:
    """Register ``emit`` as the C emitter of the plant whose compiled model is ``model_cls``."""
    PLANT_EMITTERS[model_cls] = Emitter(name, emit)


def supported() -> dict:
    """Names of the components with emitters: ``{"controllers": (...), "plant models": (...)}``."""
    _load()
    return {"controllers": tuple(e.name for e in LAW_EMITTERS.values()),
            "plant models": tuple(e.name for e in PLANT_EMITTERS.values())}


def law_emitter_for(controller):
    """``(Emitter, compiled model)`` of ``controller``; ValueError naming it when it has none."""
    _load()
    try:
        model = controller.compiled()
    except NotImplementedError:
        model = None
    emitter = LAW_EMITTERS.get(type(model))
    if emitter is None:
        raise ValueError(f"controller = {type(controller).__name__} (compiled model {type(model).__name__}) has no C "
                         f"emitter: codegen writes C for {', '.join(supported()['controllers'])}")
    return emitter, model


def plant_emitter_for(manipulator):
    """``(Emitter, compiled model)`` of a controller's plant model; ValueError naming it when it has none."""
    _load()
    try:
        model = manipulator.compiled()
    except NotImplementedError:
        model = None
    emitter = PLANT_EMITTERS.get(type(model))
    if emitter is None:
        raise ValueError(f"controller.model = {type(manipulator).__name__} (compiled model {type(model).__name__}) has "
                         f"no C emitter: codegen writes C for the plant models "
                         f"{', '.join(supported()['plant models'])}")
    return emitter, model


_LOADED = []


def _load() -> None:
    """Register the package's emitters (on first use: nothing is registered at import)."""
    if _LOADED:
        return
    from ..control.computed_torque import CTModel
    from ..control.fast_terminal import FTSMCModel
    from ..control.gsmc import GSMCModel
    from ..control.nonsingular_terminal import NTSMCModel
    from ..control.pd_gravity import PDGModel
    from ..control.smc import SMCModel
    from ..control.super_twisting import STModel
    from ..control.terminal import TSMCModel
    from ..plants.rigid_tree import RigidTreeModel
    from ..plants.two_link import TwoLinkModel
    from . import c_laws
    from .c_gsmc import gsmc_c
    from .c_tree import rigid_tree_c
    from .c_two_link import two_link_c

    register_law(GSMCModel, "SlidingModeController", lambda ctl, model, plant, P: gsmc_c(ctl, plant, P))
    register_law(SMCModel, "ConventionalSMC", c_laws.smc_c)
    register_law(TSMCModel, "TerminalSMC", c_laws.tsmc_c)
    register_law(NTSMCModel, "NonsingularTerminalSMC", c_laws.ntsmc_c)
    register_law(FTSMCModel, "FastTerminalSMC", c_laws.ftsmc_c)
    register_law(STModel, "SuperTwistingSMC", c_laws.st_c)
    register_law(CTModel, "ComputedTorque", c_laws.ct_c)
    register_law(PDGModel, "PDGravity", c_laws.pdg_c)
    register_plant(TwoLinkModel, "TwoLinkArm",
                   lambda model, arm, P: two_link_c(model, tuple(arm.parameter_names), P))
    register_plant(RigidTreeModel, "RigidTree", rigid_tree_c)
    _LOADED.append(True)
