"""The GSMC sliding control law: switching function (2), (3) and control law (6).

One controller, three forcing functions (none / exponential / time-varying), per joint::

    s     = e' + c e - f(t)                                                      (2)
    sigma = s + c * int_0^t s                                                    (3)
    v     = qd_d - c e + f - c int s,        v' = qdd_d - c e' + f' - c s
    u     = H(q, q', v, v') p_hat - K sigma - Gamma sat(sigma / phi)             (6)
    gamma_i = D_i + sum_j |H_ij| P_j

with H p_hat = M_hat v' + C_hat v + g_hat (the linear-in-parameters model (4)).

``discretisation = "implicit"`` replaces sat(sigma / phi) (or sgn) in (6) by the implicit
switch xi_i = proj_[-1,1](((M_hat(q) - h K) sigma)_i / (h gamma_i)), h the period elapsed
since the previous step (Acary and Brogliato 2010; :mod:`tvsmc.control._implicit`): the
switch that puts the nominal sigma on 0 at the next sample.

The compiled core :func:`gsmc_update` (with :func:`_gsmc_update` and :func:`_gsmc_torque`) is the one place these equations are written; the
simulator's inner loop and :meth:`SlidingModeController.step` (for real hardware) both call
it. The controller's state is explicit (a float array), so one controller object can drive
many runs and a step has no hidden side effects.

State layout (length 2 + 5 n): ``[t0, t_prev, s_prev (n), int_s (n), e0 (n), de0 (n), alpha (n)]``.
The forcing function runs on the time since the start, t - t0. The integral of s is advanced by
the forward (rectangle) rule over the elapsed time t - t_prev, using the s of the previous
step, so sigma(t0) = s(t0) = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import jit
from .._params import params_eq, params_hash
from .._registry import param, register
from .._validation import as_float_array, fmt, per_joint, require
from ..forcing.exponential import rea_state
from ..forcing.time_varying import tv_alpha, tv_state
from ..forcing.zero import zero_state
from ..plants.base import Manipulator, check_mass_matrix, plant_make_data, plant_mass, plant_regressor_terms
from ._implicit import DISCRETISATIONS, check_discretisation, implicit_switch_i
from ._law import P_DOC, uncertain_columns
from .base import Controller

__all__ = ["SlidingModeController", "GSMCModel", "gsmc_init", "gsmc_update", "FORCING_KINDS"]

FORCING_KINDS = {"none": 0, "exponential": 1, "time_varying": 2}
#: The paper's gains and bounds for its two-link arm (spec section 6): :meth:`SlidingModeController.paper`.
PAPER_DESIGN = {"K": (0.10, 0.02), "D": (0.10, 0.02), "P": {"m_p": 0.1}}
SWITCHING = {"sat": 0, "sign": 1}


class GSMCModel(NamedTuple):
    """Compiled model of :class:`SlidingModeController`.

    ``joint`` holds the per-joint parameters as rows (one array: fewer arrays make the step
    from Python cheaper to call), in the order of :data:`JOINT_ROWS`: forcing kind (0 none,
    1 exponential (7), 2 time-varying (10)), c, K, D, phi, tf, tn.
    """

    sign_mode: bool          # sgn(sigma) instead of sat(sigma / phi)
    implicit: bool           # the implicit switch of tvsmc.control._implicit instead of either
    joint: np.ndarray        # (7, n), rows JOINT_ROWS
    P: np.ndarray            # (m,) bounds on |p_hat - p|
    plant: tuple             # the controller's model of the arm (its compiled model, at p_hat)
    cols: np.ndarray         # (k,) int64: the j with P_j > 0, the only columns of H that gamma weighs


JOINT_ROWS = ("kind", "c", "K", "D", "phi", "tf", "tn")


@jit(inner=True)
def _forcing(kind, t, c, e0, de0, alpha, tn, tf):
    """(f, f') of one joint's forcing function; the closed forms live in tvsmc.forcing."""
    if kind == 2.0:
        r = tv_state(t, c, e0, de0, alpha, tn, tf)
    elif kind == 1.0:
        r = rea_state(t, c, e0, de0)
    else:
        r = zero_state(t, c, e0, de0)
    return r[0], r[1]


@jit(inner=True)
def gsmc_init(model, t0, q, qd, q_d, qd_d, state):
    """Fill ``state`` from the error at the start: e0 = q - q_d, de0 = qd - qd_d, alpha (14)."""
    n = q.size
    state[0] = t0
    state[1] = t0
    for i in range(n):
        e0 = q[i] - q_d[i]
        de0 = qd[i] - qd_d[i]
        state[2 + i] = 0.0
        state[2 + n + i] = 0.0
        state[2 + 2 * n + i] = e0
        state[2 + 3 * n + i] = de0
        jp = model.joint
        if jp[0, i] == 2.0:
            state[2 + 4 * n + i] = tv_alpha(jp[1, i], e0, de0, jp[6, i], jp[5, i])
        else:
            state[2 + 4 * n + i] = 0.0


@jit(inline="always")
def gsmc_update(model, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, v, vd, H, pdata, Mw, est, HB):
    """One step of the sliding control law (2), (3), (6).

    Parameters
    ----------
    model : GSMCModel
    t : float
        Time on the clock of :func:`gsmc_init` [s].
    q, qd : ndarray, shape (n,)
        Measured joint angles and rates.
    q_d, qd_d, qdd_d : ndarray, shape (n,)
        Reference and its first two derivatives at t.
    state : ndarray, shape (2 + 5 n,)
        Controller state before the step. ``new_state`` may be the same array.
    u : ndarray, shape (n,)
        Output: torque command [N m].
    diag : ndarray, shape (3, n)
        Output: s, sigma, f.
    v, vd : ndarray, shape (n,); H : ndarray, shape (n, m); pdata; Mw : ndarray, shape (n, n); est : ndarray, shape (n,); HB : ndarray, shape (n, k)
        Work arrays (pdata: the model plant's scratch, ``plant_make_data(model.plant)``; Mw:
        M_hat(q) for the implicit switch; est = H p_hat and HB the columns ``model.cols`` of H,
        from :func:`~tvsmc.plants.base.plant_regressor_terms`, H its scratch).
    """
    # the model's arrays are read here once and passed on: where reference counting is on, each
    # read of an array field of a tuple costs a reference-count update (_gsmc_update is inlined,
    # so passing them costs nothing either)
    jp = model.joint
    _gsmc_update(model.sign_mode, model.implicit, jp[0], jp[1], jp[2], jp[3], jp[4], jp[5], jp[6], model.P,
                 model.cols, model.plant, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, v, vd, H, pdata, Mw,
                 est, HB)


# IR-inlined into its caller (the loop, the stepper): as a call it passed its ~200 words of
# arguments (seven per array) through the stack every period; inlined, the paper's two-link loop
# runs 1.08-1.16x faster (benchmarks/bench_mujoco.py) for about 7 % more compile time
# (tests/test_sim.py from an empty cache, 45 -> 48 s). Its callees other than _gsmc_torque stay calls.
@jit(inline="always")
def _gsmc_update(sign_mode, implicit, kind, c_, K, D, phi_, tf, tn, P, cols, plant, t, q, qd, q_d, qd_d, qdd_d, state,
                 new_state, u, diag, v, vd, H, pdata, Mw, est, HB):
    """(2), (3) per joint, then the regressor and the torque (6); the arguments as in gsmc_update."""
    n = q.size
    tau = t - state[0]                                       # time since the start, for f
    dt = t - state[1]
    for i in range(n):
        c = c_[i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        f, fd = _forcing(kind[i], tau, c, state[2 + 2 * n + i], state[2 + 3 * n + i],
                         state[2 + 4 * n + i], tn[i], tf[i])
        integ = state[2 + n + i] + dt * state[2 + i]        # int_0^t s, forward rule
        s = ed + c * e - f                                   # (2)
        sigma = s + c * integ                                # (3)
        v[i] = qd_d[i] - c * e + f - c * integ
        vd[i] = qdd_d[i] - c * ed + fd - c * s
        diag[0, i] = s
        diag[1, i] = sigma
        diag[2, i] = f
        new_state[2 + i] = s
        new_state[2 + n + i] = integ
        new_state[2 + 2 * n + i] = state[2 + 2 * n + i]
        new_state[2 + 3 * n + i] = state[2 + 3 * n + i]
        new_state[2 + 4 * n + i] = state[2 + 4 * n + i]
    new_state[0] = state[0]
    new_state[1] = t
    plant_regressor_terms(plant, pdata, q, qd, v, vd, cols, H, est, HB)   # H p_hat and the columns P weighs
    if implicit:
        plant_mass(plant, pdata, q, Mw)
    _gsmc_torque(sign_mode, implicit, dt, Mw, K, D, phi_, P, cols, est, HB, diag, u)


# inlined as well (79 words of arguments; measured 1.02-1.04x on the two-link loop, sim over
# plant floor 3.92-4.01 -> 3.76-3.94, for no compile time visible above noise)
@jit(inline="always")
def _gsmc_torque(sign_mode, implicit, h, Mw, K, D, phi_, P, cols, est, HB, diag, u):
    """u = H p_hat - K sigma - Gamma sat(sigma / phi), gamma_i = D_i + sum_j |H_ij| P_j   (6).

    ``est`` = H p_hat; ``HB[:, b]`` = column ``cols[b]`` of H, the j with P_j > 0 (the terms
    with P_j = 0 add nothing to gamma).

    With ``implicit`` the switch is the implicit one (Acary and Brogliato 2010) of
    :func:`tvsmc.control._implicit.implicit_switch_i` over the period h, Mw = M_hat(q).
    """
    n = est.size
    for i in range(n):
        gamma = D[i]
        for b in range(cols.size):
            gamma += abs(HB[i, b]) * P[cols[b]]
        sigma = diag[1, i]
        phi = phi_[i]
        if implicit:
            sw = implicit_switch_i(Mw, K[i], gamma, h, diag[1], i)
        elif sign_mode or phi == 0.0:
            sw = 1.0 if sigma > 0 else (-1.0 if sigma < 0 else 0.0)
        else:
            sw = min(1.0, max(-1.0, sigma / phi))
        u[i] = est[i] - K[i] * sigma - gamma * sw   # (6)


# ---------------------------------------------------------------------- compiled interface
def _state_size(model, n):
    return 2 + 5 * n


def _make_data(model, n):
    return (np.empty(n), np.empty(n), np.empty((n, model.P.size)), plant_make_data(model.plant), np.zeros((n, n)),
            np.empty(n), np.empty((n, model.cols.size)))


def _init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    gsmc_init(model, t0, q, qd, q_d, qd_d, state)


def _update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag):
    gsmc_update(model, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag, data[0], data[1], data[2], data[3],
                data[4], data[5], data[6])


@register("controller", "gsmc", model=GSMCModel, state_size=_state_size, make_data=_make_data, init=_init,
          update=_update)
@dataclass(frozen=True, slots=True, eq=False)
class SlidingModeController(Controller):
    """GSMC sliding controller (6) with a forcing function per joint (Lu, Chiu, Chen 2010).

    Parameters
    ----------
    model : Manipulator
        The controller's model, evaluated at its own parameters p_hat (e.g. ``TwoLinkArm(payload=0.2)``).
    forcing : {"none", "exponential", "time_varying"}
        Unforced GSMC (f = 0, with a reaching phase), REA-GSMC (7) or TVSMC (10)-(14).
    c : float or ndarray, shape (n,)
        Slopes of (2) [1/s], > 0. Paper: 10.
    K : float or ndarray, shape (n,)
        Linear feedback gains of (6) [N m s/rad], > 0 (default 0.1). Paper: (0.10, 0.02).
    D : float or ndarray, shape (n,)
        Disturbance bounds |d_i| <= D_i [N m], >= 0 (default 0). Paper: (0.10, 0.02).
    P : ndarray, shape (m,) or dict
        Bounds |p_hat_j - p_j| <= P_j on the model's parameters, in the order of
        ``model.parameter_names``; a dict maps names to bounds (others 0; default none). Paper: {"m_p": 0.1}.
    phi : float or ndarray, shape (n,)
        Boundary-layer thickness [rad/s], >= 0; 0 means the pure sign function. Paper: 1.0.
    tf, tn : float or ndarray, shape (n,)
        TVSMC terminal and switching times [s], 0 < tn < tf (used only for "time_varying");
        ``tn = None`` (default) means ``tn_ratio * tf``.
    tn_ratio : float
        tn / tf when tn is None, in (0, 1) (default 0.5, the paper's tn = tf / 2).
    switching : {"sat", "sign"}
        sat(sigma/phi) (boundary layer) or sgn(sigma).
    discretisation : {"explicit", "implicit"}
        ``"explicit"`` (default, the paper's): the switch evaluated at the current sample;
        ``"implicit"``: solved at the next sample, a projection onto [-1, 1] (Acary and
        Brogliato 2010; :mod:`tvsmc.control._implicit`), over the period elapsed since the
        previous step; it replaces sgn and sat, so phi and switching are then unused.

    Examples
    --------
    >>> import numpy as np
    >>> from tvsmc import SlidingModeController, TwoLinkArm
    >>> ctl = SlidingModeController(TwoLinkArm(payload=0.2), "time_varying", tf=0.8, tn=0.4)
    >>> ref = (np.array([-0.5708, 1.0]), np.zeros(2), np.zeros(2))
    >>> state = ctl.init(0.0, np.array([-np.pi / 2, 0.0]), np.zeros(2), ref)
    >>> u, state, diag = ctl.step(0.0, np.array([-np.pi / 2, 0.0]), np.zeros(2), ref, state)
    >>> bool(abs(diag[1]).max() < 1e-12)   # sigma(0) = 0: no reaching phase
    True
    """

    model: Manipulator
    forcing: str = param("time_varying", kind="str", choices=tuple(FORCING_KINDS),
                         doc="forcing function: none (unforced GSMC, f = 0), REA-GSMC (7) or TVSMC (10)")
    c: np.ndarray = param(10.0, kind="joint", unit="1/s", lo=0, lo_open=True, doc="slopes c of the switching function (2)")
    K: np.ndarray = param(0.1, kind="joint", unit="N m s/rad", lo=0, lo_open=True, doc="linear feedback gains of (6)")
    D: np.ndarray = param(0.0, kind="joint", unit="N m", lo=0, doc="disturbance bounds |d_i| <= D_i of (6)")
    P: object = param({}, kind="table", unit="SI", lo=0, doc=P_DOC)
    phi: np.ndarray = param(1.0, kind="joint", unit="rad/s", lo=0,
                            doc="boundary-layer thickness of sat(sigma / phi) (0: sign function)")
    tf: np.ndarray = param(0.8, kind="joint", unit="s", lo=0, lo_open=True,
                           doc="TVSMC terminal time (used only by forcing = 'time_varying')")
    tn: np.ndarray = param(None, kind="joint", unit="s", lo=0, lo_open=True,
                           doc="TVSMC switching time, 0 < tn < tf; default tn_ratio * tf")
    tn_ratio: float = param(0.5, lo=0, hi=1, lo_open=True, hi_open=True,
                            doc="tn / tf when tn is not given (the paper: tn = tf / 2)")
    switching: str = param("sat", kind="str", choices=tuple(SWITCHING), doc="switching term: sat(sigma / phi) or sgn(sigma)")
    discretisation: str = param("explicit", kind="str", choices=DISCRETISATIONS,
                                doc="switch at the current sample (explicit, the paper's) or solved at the next one "
                                    "(implicit: Acary and Brogliato 2010; phi and switching then unused)")
    _compiled_cache: GSMCModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "SlidingModeController"
        if not isinstance(self.model, Manipulator):
            raise ValueError(f"{owner}: model = {self.model!r} is invalid: must be a tvsmc.plants.Manipulator")
        check_mass_matrix(owner, self.model)
        n = self.model.n
        names = self.model.parameter_names
        if self.forcing not in FORCING_KINDS:
            raise ValueError(f"{owner}: forcing = {self.forcing!r} is invalid: must be one of {sorted(FORCING_KINDS)}")
        if self.switching not in SWITCHING:
            raise ValueError(f"{owner}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        check_discretisation(owner, self.discretisation)
        c = per_joint(owner, "c", self.c, n, lambda a: a > 0, "be > 0 [1/s]")
        K = per_joint(owner, "K", self.K, n, lambda a: a > 0, "be > 0")
        D = per_joint(owner, "D", self.D, n, lambda a: a >= 0, "be >= 0 [N m]")
        phi = per_joint(owner, "phi", self.phi, n, lambda a: a >= 0, "be >= 0 (0 = sign function)")
        # tf and tn shape only the time-varying forcing; for the others they are carried, unused
        tv = self.forcing == "time_varying"
        tf = per_joint(owner, "tf", self.tf, n, (lambda a: a > 0) if tv else np.isfinite, "be > 0 [s]")
        ratio = float(as_float_array(owner, "tn_ratio", self.tn_ratio))
        require(0.0 < ratio < 1.0, owner, "tn_ratio", ratio, "satisfy 0 < tn_ratio < 1")
        object.__setattr__(self, "tn_ratio", ratio)
        tn = (tf * ratio if self.tn is None
              else per_joint(owner, "tn", self.tn, n, (lambda a: a > 0) if tv else np.isfinite, "be > 0 [s]"))
        if tv:
            require(tn < tf, owner, "tn", tn, f"satisfy 0 < tn < tf (tf = {fmt(tf)})")
            # alpha (14) is linear in (e(0), e'(0)): finite for a unit error means finite for any
            from ..forcing.time_varying import TimeVaryingForcing

            try:
                TimeVaryingForcing(c, np.ones(n), np.zeros(n), tf, tn)
            except ValueError:
                raise ValueError(f"{owner}: tf = {fmt(tf)} is invalid: alpha (14) is not finite for c = {fmt(c)}, "
                                 f"tn = {fmt(tn)} (the design is outside floating-point range)") from None
        if isinstance(self.P, dict):
            unknown = sorted(set(self.P) - set(names))
            if unknown:
                raise ValueError(f"{owner}: P names unknown parameter(s) {unknown}; allowed: {list(names)}")
            P = np.array([float(as_float_array(owner, f"P[{k!r}]", self.P.get(k, 0.0))) for k in names])
        else:
            P = as_float_array(owner, "P", self.P)
            if P.shape != (len(names),):
                raise ValueError(f"{owner}: P has shape {P.shape}, expected ({len(names)},) for parameters {list(names)}")
        require(P >= 0, owner, "P", P, "be >= 0")
        for name, arr in (("c", c), ("K", K), ("D", D), ("phi", phi), ("tf", tf), ("tn", tn), ("P", P)):
            object.__setattr__(self, name, arr)
        kind = np.full(n, float(FORCING_KINDS[self.forcing]))
        model = GSMCModel(SWITCHING[self.switching] == 1, self.discretisation == "implicit", np.stack([kind, c, K, D, phi, tf, tn]), P,
                          self.model.compiled(), uncertain_columns(P))
        object.__setattr__(self, "_compiled_cache", model)

    @classmethod
    def paper(cls, model: Manipulator, forcing: str = "time_varying", **overrides) -> "SlidingModeController":
        """The paper's design for its two-link arm (spec section 6): c = 10, K = D = (0.10, 0.02),
        P = {"m_p": 0.1}, phi = 1, tf = 0.8, tn = tf / 2; ``overrides`` replace any of them.

        The class's own defaults fit any arm (K = 0.1, D = 0, no parameter bounds); this names
        the two-link numbers explicitly.
        """
        design = {"c": 10.0, "K": np.array(PAPER_DESIGN["K"]), "D": np.array(PAPER_DESIGN["D"]),
                  "P": dict(PAPER_DESIGN["P"]), "phi": 1.0, "tf": 0.8}
        design.update(overrides)
        return cls(model, forcing, **design)

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def state_size(self) -> int:
        return 2 + 5 * self.n

    @property
    def diag_names(self) -> tuple[str, ...]:
        """``("s", "sigma", "f")``: switching function (2), its integral form (3), forcing f."""
        return ("s", "sigma", "f")

    def compiled(self) -> GSMCModel:
        return self._compiled_cache

    def to_dict(self) -> dict:
        return {"model": self.model, "forcing": self.forcing, "c": self.c, "K": self.K, "D": self.D,
                "P": dict(zip(self.model.parameter_names, self.P.tolist())), "phi": self.phi, "tf": self.tf,
                "tn": self.tn, "tn_ratio": self.tn_ratio, "switching": self.switching,
                "discretisation": self.discretisation}

    __eq__ = params_eq
    __hash__ = params_hash
