"""The emitter registry: which function writes the C of which component.

One emitter per component. A control law's emitter is keyed by the law's name in the component
registry (:mod:`tvsmc._registry`, ``@register("controller", name, model=...)``) and checked
against the class of its *compiled model* (the NamedTuple its compiled code reads,
``controller.compiled()``): a law registered under another name, or one whose compiled model
is not the one the emitter mirrors, is refused rather than guessed at. Plant models are not
registry components: their emitters are keyed by the compiled model's class
(``controller.model.compiled()``).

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
    """A registered emitter: the component's name (as the user knows it), its compiled model and the function."""

    name: str
    emit: Callable
    model: type = object


#: registered name of a control law (``[controller] type = ...``) -> Emitter
LAW_EMITTERS: dict = {}
#: compiled-model class of a plant model -> Emitter
PLANT_EMITTERS: dict = {}


def register_law(model_cls, name: str, emit: Callable) -> None:
    """Register ``emit`` as the C emitter of the law registered as ``name`` with compiled model ``model_cls``."""
    LAW_EMITTERS[name] = Emitter(name, emit, model_cls)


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
    from .._registry import role_of

    try:
        model = controller.compiled()
    except NotImplementedError:
        model = None
    reg = role_of(type(controller))
    name = reg[1] if reg is not None and reg[0] == "controller" else None
    emitter = LAW_EMITTERS.get(name)
    if emitter is None or type(model) is not emitter.model:
        shown = f"{name!r} ({type(controller).__name__})" if name else type(controller).__name__
        raise ValueError(f"controller = {shown} (compiled model {type(model).__name__}) has no C emitter: codegen "
                         f"writes C for the controllers {', '.join(map(repr, supported()['controllers']))}")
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

    from .c_implicit import gsmc_implicit_c, smc_implicit_c, st_implicit_c, with_implicit

    register_law(GSMCModel, "gsmc", with_implicit(lambda ctl, model, plant, P: gsmc_c(ctl, plant, P), gsmc_implicit_c))
    register_law(SMCModel, "smc", with_implicit(c_laws.smc_c, smc_implicit_c))
    register_law(TSMCModel, "terminal", c_laws.tsmc_c)
    register_law(NTSMCModel, "nonsingular_terminal", c_laws.ntsmc_c)
    register_law(FTSMCModel, "fast_terminal", c_laws.ftsmc_c)
    register_law(STModel, "super_twisting", with_implicit(c_laws.st_c, st_implicit_c))
    register_law(CTModel, "computed_torque", c_laws.ct_c)
    register_law(PDGModel, "pd_gravity", c_laws.pdg_c)
    _load_new_laws()
    register_plant(TwoLinkModel, "TwoLinkArm",
                   lambda model, arm, P: two_link_c(model, tuple(arm.parameter_names), P))
    register_plant(RigidTreeModel, "RigidTree", rigid_tree_c)
    _LOADED.append(True)


def _load_new_laws() -> None:
    """The emitters of the time laws (codegen/c_timelaws.py) and the adaptive/integral laws and Gao's
    (codegen/c_adaptive.py)."""
    from ..control.adaptive_super_twisting import ASTModel
    from ..control.fixed_time import FixedTimeModel
    from ..control.gao import GaoModel
    from ..control.integral_smc import ISMCModel
    from ..control.predefined_time import PredefinedTimeModel
    from ..control.prescribed_time import PrescribedTimeModel
    from ..control.slotine_li import SlotineLiModel
    from . import c_adaptive, c_timelaws

    register_law(FixedTimeModel, "fixed_time", c_timelaws.fixed_time_c)
    register_law(PredefinedTimeModel, "predefined_time", c_timelaws.predefined_time_c)
    register_law(PrescribedTimeModel, "prescribed_time", c_timelaws.prescribed_time_c)
    register_law(ASTModel, "adaptive_super_twisting", c_adaptive.adaptive_super_twisting_c)
    register_law(ISMCModel, "integral_smc", c_adaptive.integral_smc_c)
    register_law(SlotineLiModel, "slotine_li", c_adaptive.slotine_li_c)
    register_law(GaoModel, "gao", c_adaptive.gao_c)
