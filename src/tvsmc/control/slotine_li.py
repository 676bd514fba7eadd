"""The Slotine-Li adaptive controller (Slotine and Li 1987): parameters estimated online.

J.-J. E. Slotine and W. Li, "On the adaptive control of robot manipulators", Int. J. Robotics
Research 6(3) (1987) 49-59. With e = q - q_d and the regressor H of the model (eq. (4) of Lu,
Chiu and Chen 2010, H p = M(q) vd + C(q, q') v + g(q), C in Christoffel form)::

    qr'  = qd_d - Lam e,      qr'' = qdd_d - Lam e',      s = q' - qr' = e' + Lam e           (1)
    u    = H(q, q', qr', qr'') p_hat - K s                                                  (2)
    p_hat_A' = -Gamma H_A(q, q', qr', qr'')^T s       (the adapted entries A of p)           (3)

(the paper's (14)-(16)); the entries of p outside A stay at the model's values. If those are
exact, the Lyapunov function

    V = s^T M(q) s / 2 + (p_hat_A - p_A)^T Gamma^-1 (p_hat_A - p_A) / 2                        (4)

obeys V' = -s^T K s <= 0 (M' - 2 C skew-symmetric): V is non-increasing, s -> 0 and e -> 0.
Under persistent excitation of H_A along the motion, p_hat_A -> p_A.

``adapt`` names the adapted entries; by default the payload mass (``m_p`` of the two-link arm,
``payload.m`` of a URDF arm). The estimate is in the diagnostics (rows ``p_hat[name]``, the
same value in every joint's column) and in the state.

**Discretisation**: p_hat advances by forward Euler over the elapsed time with the previous
period's H_A^T s (the command at t_k uses p_hat_k).

State layout (length 1 + 2 k, k = len(adapt)): ``[t_prev, p_hat_A (k), rate_prev (k)]``.
Units: Lam in 1/s, K in N m s/rad, Gamma in (unit of p)^2 / (N m rad s^-1 s) per entry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, per_joint, require
from ..plants.base import Manipulator, plant_make_data, plant_regressor
from ._law import require_model
from .base import Controller

__all__ = ["SlotineLiAdaptive", "SlotineLiModel", "slotine_li_update", "PAYLOAD_NAMES"]

#: Names under which the plants of the package call the payload mass.
PAYLOAD_NAMES = ("m_p", "payload.m")


class SlotineLiModel(NamedTuple):
    """Compiled model of :class:`SlotineLiAdaptive`."""

    lam: np.ndarray
    K: np.ndarray
    idx: np.ndarray          # (k,) int64, indices of the adapted entries in p
    gamma: np.ndarray        # (k,)
    plant: tuple


@jit(inline="always")
def slotine_li_init(model, t0, state):
    k = model.idx.size
    state[0] = t0
    for j in range(k):
        state[1 + j] = model.plant.p[model.idx[j]]
        state[1 + k + j] = 0.0


@jit(inline="always")
def slotine_li_update(model, pdata, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, v, vd, H, s):
    """One period of the Slotine-Li law, (1)-(3) of the module; diag rows s, p_hat[...]."""
    n = q.size
    k = model.idx.size
    dt = t - state[0]
    p = model.plant.p
    for i in range(n):
        lam = model.lam[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        s[i] = ed + lam * e                                                        # (1)
        v[i] = qd_d[i] - lam * e
        vd[i] = qdd_d[i] - lam * ed
        diag[0, i] = s[i]
    plant_regressor(model.plant, pdata, q, qd, v, vd, H)
    for i in range(n):
        est = 0.0
        for j in range(p.size):
            est += H[i, j] * p[j]
        u[i] = est - model.K[i] * s[i]                                             # (2) at the model's p
    for j in range(k):
        col = model.idx[j]
        ph = state[1 + j] + dt * state[1 + k + j]                                  # (3), forward Euler
        rate = 0.0
        for i in range(n):
            u[i] += H[i, col] * (ph - p[col])                                      # (2): p_hat_A replaces p_A
            rate -= H[i, col] * s[i]
            diag[1 + j, i] = ph
        new_state[1 + j] = ph
        new_state[1 + k + j] = model.gamma[j] * rate
    new_state[0] = t


def _state_size(model, n):
    return 1 + 2 * model.idx.size


def _make_data(model, n):
    return (plant_make_data(model.plant), np.empty(n), np.empty(n), np.empty((n, model.plant.p.size)), np.empty(n))


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    slotine_li_init(model, t0, state)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    slotine_li_update(model, data[0], t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, data[1], data[2],
                      data[3], data[4])


@register("controller", "slotine_li", model=SlotineLiModel, state_size=_state_size, make_data=_make_data, init=_init, update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class SlotineLiAdaptive(Controller):
    """Slotine-Li adaptive control: chosen parameters estimated through the regressor (1987).

    Parameters
    ----------
    model : Manipulator
        The controller's model; its parameter values are the initial estimates (adapted
        entries) and the fixed values (the others). It must provide the regressor H.
    lam : float or ndarray, shape (n,)
        Lam of s = e' + Lam e [1/s], > 0 (default 10).
    K : float or ndarray, shape (n,)
        Gain K_D [N m s/rad], > 0 (default 1).
    Gamma : float or ndarray, shape (k,)
        Adaptation gains of (3), > 0, one per adapted entry or one for all (default 1).
    adapt : tuple of str or None
        Names of the adapted entries of p (default None: the payload mass, ``m_p`` or
        ``payload.m``, whichever the model has).

    Examples
    --------
    >>> from tvsmc import TwoLinkArm
    >>> from tvsmc.control.slotine_li import SlotineLiAdaptive
    >>> SlotineLiAdaptive(TwoLinkArm()).diag_names
    ('s', 'p_hat[m_p]')
    >>> SlotineLiAdaptive(TwoLinkArm(), Gamma=0.0)
    Traceback (most recent call last):
    ...
    ValueError: SlotineLiAdaptive: Gamma = 0.0 is invalid: must be > 0 (adaptation gain of (3))
    """

    model: Manipulator
    lam: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="Lam of s = e' + Lam e")
    K: np.ndarray = param(1.0, kind="joint", unit="N m s/rad", lo=0, lo_open=True, doc="gain K_D of -K_D s")
    Gamma: np.ndarray = param(1.0, lo=0, lo_open=True, doc="adaptation gain of p_hat' = -Gamma H^T s")
    adapt: tuple | None = param(None, kind="list_str",
                                doc="names of the adapted parameters (default: the payload mass)")
    _compiled_cache: SlotineLiModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "SlotineLiAdaptive"
        plant = require_model(o, self.model, regressor=True)
        n = self.model.n
        names = tuple(self.model.parameter_names)
        adapt = self.adapt
        if adapt is None:
            found = [x for x in PAYLOAD_NAMES if x in names]
            if not found:
                raise ValueError(f"{o}: adapt must be given for this model: it has no payload parameter "
                                 f"({' or '.join(PAYLOAD_NAMES)}); its parameters: {list(names)}")
            adapt = (found[0],)
        if isinstance(adapt, str):
            adapt = (adapt,)
        adapt = tuple(adapt)
        if not adapt or not all(isinstance(x, str) for x in adapt) or len(set(adapt)) != len(adapt):
            raise ValueError(f"{o}: adapt = {adapt!r} is invalid: must be distinct parameter names of the model")
        unknown = [x for x in adapt if x not in names]
        if unknown:
            raise ValueError(f"{o}: adapt names unknown parameter(s) {unknown}; allowed: {list(names)}")
        g = as_float_array(o, "Gamma", self.Gamma)
        if g.ndim == 0:
            require(g > 0, o, "Gamma", float(g), "be > 0 (adaptation gain of (3))")
            g = np.full(len(adapt), float(g))
        elif g.shape != (len(adapt),):
            raise ValueError(f"{o}: Gamma has shape {g.shape}, expected () or ({len(adapt)},) for adapt = {list(adapt)}")
        require(g > 0, o, "Gamma", g, "be > 0 (adaptation gain of (3))")
        vals = {"lam": per_joint(o, "lam", self.lam, n, lambda x: x > 0, "be > 0 [1/s]"),
                "K": per_joint(o, "K", self.K, n, lambda x: x > 0, "be > 0 [N m s/rad]")}
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "Gamma", g.astype(float))
        object.__setattr__(self, "adapt", adapt)
        idx = np.array([names.index(x) for x in adapt], dtype=np.int64)
        object.__setattr__(self, "_compiled_cache", SlotineLiModel(vals["lam"], vals["K"], idx, self.Gamma, plant))

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 1 + 2 * len(self.adapt)

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s", "p_hat[<name>]", ...)``: s of (1), then each adapted parameter's estimate."""
        return ("s", *(f"p_hat[{x}]" for x in self.adapt))

    def estimate(self, state) -> dict:
        """The adapted parameters' estimates in ``state`` (what init/step returned), by name."""
        st = np.asarray(state, float)
        return {x: float(st[1 + j]) for j, x in enumerate(self.adapt)}

    def compiled(self) -> SlotineLiModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "lam": self.lam, "K": self.K, "Gamma": self.Gamma, "adapt": list(self.adapt)}

    __eq__ = params_eq
    __hash__ = params_hash
