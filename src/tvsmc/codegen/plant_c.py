"""The C of a controller's plant model: what every plant emitter returns (:class:`PlantC`).

A plant emitter writes its model's known constants and up to three C functions, each the
mirror of one compiled-interface function of :mod:`tvsmc.plants.base`:

* ``plant_regressor(q, qd, v, vd, H)``: H(q, q', v, v') of (4), ``H p_hat = M v' + C v + g``
  (:func:`~tvsmc.plants.base.plant_regressor`);
* ``plant_inverse_dynamics(q, qd, v, vd, out)``: ``M(q) v' + C(q, q') v + g(q)``
  (:func:`~tvsmc.plants.base.plant_inverse_dynamics`);
* ``plant_gravity(q, out)``: ``g(q)`` (:func:`~tvsmc.plants.base.plant_gravity`).

A law names the functions it calls (:attr:`LawC.needs <tvsmc.codegen.laws.LawC>`); only those
and their static helpers are written (an unused static function is a warning, and the build
is ``-Werror``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["PlantC", "PLANT_FUNCTIONS"]

#: The plant functions a law may call. ``regressor_terms`` (trees): H p_hat by the RNEA and only the columns
#: of H that the bounds P weigh, ``plant_regressor_terms(q, qd, v, vd, est, HB)``.
PLANT_FUNCTIONS = ("regressor", "inverse_dynamics", "gravity", "regressor_terms")


@dataclass(frozen=True, slots=True)
class PlantC:
    """The C of a controller's plant model.

    Attributes
    ----------
    n, m : int
        Joints and model parameters (columns of H).
    p_hat : tuple of float
        The model's parameter vector, shape (m,), as the law uses it.
    parameter_names : tuple of str
    constants : str
        C definitions of the model's known constants (lengths, gravity, tables).
    parts : dict of str to str
        C definition of each function and helper, by name: the names of
        :data:`PLANT_FUNCTIONS` and the plant's own static helpers.
    requires : dict of str to tuple of str
        Helpers each part calls (written before it).
    description : str
        One line for the file's header comment.
    """

    n: int
    m: int
    p_hat: tuple
    parameter_names: tuple
    constants: str
    parts: dict
    description: str
    requires: dict = field(default_factory=dict)

    def code(self, needs, cols=()) -> str:
        """The C of the functions ``needs`` and their helpers, helpers first, each once.

        A part may be a function of ``cols`` (``regressor_terms``: the columns of H a law's
        bounds weigh); it is called with them.

        Raises
        ------
        ValueError
            A needed function this plant has no C for (named).
        """
        order: list[str] = []

        def visit(name):
            if name in order:
                return
            if name not in self.parts:
                raise ValueError(f"plant function {name!r} has no C emitter for {self.description}; available: "
                                 f"{', '.join(k for k in PLANT_FUNCTIONS if k in self.parts)}")
            for dep in self.requires.get(name, ()):
                visit(dep)
            order.append(name)

        for name in needs:
            visit(name)
        return "\n".join(p(cols) if callable(p) else p for p in (self.parts[name] for name in order))
