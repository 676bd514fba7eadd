"""The GSMC sliding control law: switching function (2), (3) and control law (6).

One controller, three forcing functions (none / exponential / time-varying), per joint::

    s     = e' + c e - f(t)                                                      (2)
    sigma = s + c * int_0^t s                                                    (3)
    v     = qd_d - c e + f - c int s,        v' = qdd_d - c e' + f' - c s
    u     = H(q, q', v, v') p_hat - K sigma - Gamma sat(sigma / phi)             (6)
    gamma_i = D_i + sum_j |H_ij| P_j

with H p_hat = M_hat v' + C_hat v + g_hat (the linear-in-parameters model (4)).

The compiled core :func:`gsmc_update` is the one place these equations are written; the
simulator's inner loop and :meth:`SlidingModeController.step` (for real hardware) both call
it. The controller's state is explicit (a float array), so one controller object can drive
many runs and a step has no hidden side effects.

State layout (length 2 + 5 n): ``[t0, t_prev, s_prev (n), int_s (n), e0 (n), de0 (n), alpha (n)]``.
The forcing function runs on the time since the start, t - t0. The integral of s is advanced by
the forward (rectangle) rule over the elapsed time t - t_prev, using the s of the previous
step, so sigma(t0) = s(t0) = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numba.core.errors import TypingError

from .._validation import as_float_array, fmt, per_joint, require
from ..forcing.exponential import rea_state
from ..forcing.time_varying import tv_alpha, tv_state
from ..forcing.zero import zero_state
from ..plants.base import Manipulator
from ..plants.two_link import TwoLinkArm, two_link_regressor

__all__ = ["SlidingModeController", "gsmc_update", "FORCING_KINDS"]

FORCING_KINDS = {"none": 0, "exponential": 1, "time_varying": 2}
SWITCHING = {"sat": 0, "sign": 1}


# --------------------------------------------------------------------------- packed layout
# params = [n, m, switching, kind(n), c(n), K(n), D(n), phi(n), tf(n), tn(n), p_hat(m), P(m), consts(3)]
@njit(cache=True, nogil=True, error_model="numpy")
def _offsets(n, m):
    kind = 3
    c = kind + n
    K = c + n
    D = K + n
    phi = D + n
    tf = phi + n
    tn = tf + n
    p_hat = tn + n
    P = p_hat + m
    consts = P + m
    return kind, c, K, D, phi, tf, tn, p_hat, P, consts


@njit(cache=True, nogil=True, error_model="numpy")
def _forcing(kind, t, c, e0, de0, alpha, tn, tf):
    """(f, f') of one joint's forcing function; the closed forms live in tvsmc.forcing."""
    if kind == 2:
        r = tv_state(t, c, e0, de0, alpha, tn, tf)
    elif kind == 1:
        r = rea_state(t, c, e0, de0)
    else:
        r = zero_state(t, c, e0, de0)
    return r[0], r[1]


@njit(cache=True, nogil=True, error_model="numpy")
def gsmc_init(t0, q, qd, q_d, qd_d, params, state):
    """Fill ``state`` from the error at the start: e0 = q - q_d, de0 = qd - qd_d, alpha (14)."""
    n = q.size
    m = int(params[1])
    o_kind, o_c, _, _, _, o_tf, o_tn, _, _, _ = _offsets(n, m)
    state[0] = t0
    state[1] = t0
    for i in range(n):
        e0 = q[i] - q_d[i]
        de0 = qd[i] - qd_d[i]
        state[2 + i] = 0.0
        state[2 + n + i] = 0.0
        state[2 + 2 * n + i] = e0
        state[2 + 3 * n + i] = de0
        if int(params[o_kind + i]) == 2:
            state[2 + 4 * n + i] = tv_alpha(params[o_c + i], e0, de0, params[o_tn + i], params[o_tf + i])
        else:
            state[2 + 4 * n + i] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def gsmc_update(t, q, qd, q_d, qd_d, qdd_d, params, state, new_state, u, diag, v, vd, H):
    """One step of the sliding control law (2), (3), (6).

    Parameters
    ----------
    t : float
        Time since :func:`gsmc_init` [s].
    q, qd : ndarray, shape (n,)
        Measured joint angles and rates.
    q_d, qd_d, qdd_d : ndarray, shape (n,)
        Reference and its first two derivatives at t.
    params : ndarray
        Packed controller parameters (:meth:`SlidingModeController.packed`).
    state : ndarray, shape (2 + 5 n,)
        Controller state before the step. ``new_state`` may be the same array.
    u : ndarray, shape (n,)
        Output: torque command [N m].
    diag : ndarray, shape (3, n)
        Output: s, sigma, f.
    v, vd : ndarray, shape (n,); H : ndarray, shape (n, m)
        Work arrays.
    """
    n = q.size
    m = int(params[1])
    o_kind, o_c, o_K, o_D, o_phi, o_tf, o_tn, o_p, o_P, o_consts = _offsets(n, m)
    sign_mode = params[2] != 0.0
    tau = t - state[0]                                       # time since the start, for f
    dt = t - state[1]
    for i in range(n):
        c = params[o_c + i]
        e = q[i] - q_d[i]
        ed = qd[i] - qd_d[i]
        f, fd = _forcing(int(params[o_kind + i]), tau, c, state[2 + 2 * n + i], state[2 + 3 * n + i],
                         state[2 + 4 * n + i], params[o_tn + i], params[o_tf + i])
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
    two_link_regressor(q, qd, v, vd, params[o_consts:o_consts + 3], H)
    for i in range(n):
        model = 0.0
        gamma = params[o_D + i]
        for j in range(m):
            model += H[i, j] * params[o_p + j]
            gamma += abs(H[i, j]) * params[o_P + j]
        sigma = diag[1, i]
        phi = params[o_phi + i]
        if sign_mode or phi == 0.0:
            sw = 1.0 if sigma > 0 else (-1.0 if sigma < 0 else 0.0)
        else:
            sw = min(1.0, max(-1.0, sigma / phi))
        u[i] = model - params[o_K + i] * sigma - gamma * sw   # (6)


@njit(cache=True, nogil=True, error_model="numpy")
def _step_alloc(t, q, qd, q_d, qd_d, qdd_d, params, state):
    """Checked, allocating step: returns (u, new_state, diag, code); code 0 ok, 1 shape, 2 not finite."""
    n = int(params[0])
    m = int(params[1])
    new_state = np.empty_like(state)
    u = np.empty(n)
    diag = np.empty((3, n))
    if q.shape != (n,) or qd.shape != (n,) or q_d.shape != (n,) or qd_d.shape != (n,) or qdd_d.shape != (n,) \
            or state.shape != (2 + 5 * n,):
        return u, new_state, diag, 1
    finite = math.isfinite(t)
    for i in range(n):
        finite = finite and math.isfinite(q[i]) and math.isfinite(qd[i]) and math.isfinite(q_d[i]) \
            and math.isfinite(qd_d[i]) and math.isfinite(qdd_d[i])
    for i in range(state.size):
        finite = finite and math.isfinite(state[i])
    if not finite:
        return u, new_state, diag, 2
    v = np.empty(n)
    vd = np.empty(n)
    H = np.empty((n, m))
    gsmc_update(t, q, qd, q_d, qd_d, qdd_d, params, state, new_state, u, diag, v, vd, H)
    return u, new_state, diag, 0


@dataclass(frozen=True, slots=True)
class SlidingModeController:
    """GSMC sliding controller (6) with a forcing function per joint (Lu, Chiu, Chen 2010).

    Parameters
    ----------
    model : Manipulator
        The controller's model, evaluated at its own parameters p_hat (e.g. ``TwoLinkArm(payload=0.2)``).
    forcing : {"none", "exponential", "time_varying"}
        Conventional SMC, REA-GSMC (7) or TVSMC (10)-(14).
    c : float or ndarray, shape (n,)
        Slopes of (2) [1/s], > 0. Paper: 10.
    K : float or ndarray, shape (n,)
        Linear feedback gains of (6) [N m s/rad], > 0. Paper: (0.10, 0.02).
    D : float or ndarray, shape (n,)
        Disturbance bounds |d_i| <= D_i [N m], >= 0. Paper: (0.10, 0.02).
    P : ndarray, shape (m,) or dict
        Bounds |p_hat_j - p_j| <= P_j on the model's parameters, in the order of
        ``model.parameter_names``; a dict maps names to bounds (others 0). Paper: {"m_p": 0.1}.
    phi : float or ndarray, shape (n,)
        Boundary-layer thickness [rad/s], >= 0; 0 means the pure sign function. Paper: 1.0.
    tf, tn : float or ndarray, shape (n,)
        TVSMC terminal and switching times [s], 0 < tn < tf (used only for "time_varying").
    switching : {"sat", "sign"}
        sat(sigma/phi) (boundary layer) or sgn(sigma).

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
    forcing: str = "time_varying"
    c: np.ndarray = 10.0
    K: np.ndarray = field(default_factory=lambda: np.array([0.10, 0.02]))
    D: np.ndarray = field(default_factory=lambda: np.array([0.10, 0.02]))
    P: object = field(default_factory=lambda: {"m_p": 0.1})
    phi: np.ndarray = 1.0
    tf: np.ndarray = 0.8
    tn: np.ndarray = 0.4
    switching: str = "sat"
    _packed: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "SlidingModeController"
        if not isinstance(self.model, Manipulator):
            raise ValueError(f"{owner}: model = {self.model!r} is invalid: must be a tvsmc.plants.Manipulator")
        if not isinstance(self.model, TwoLinkArm):
            raise ValueError(f"{owner}: model is a {type(self.model).__name__}; the compiled control law supports TwoLinkArm")
        _check_mass_matrix(owner, self.model)
        n = self.model.n
        names = self.model.parameter_names
        if self.forcing not in FORCING_KINDS:
            raise ValueError(f"{owner}: forcing = {self.forcing!r} is invalid: must be one of {sorted(FORCING_KINDS)}")
        if self.switching not in SWITCHING:
            raise ValueError(f"{owner}: switching = {self.switching!r} is invalid: must be one of {sorted(SWITCHING)}")
        c = per_joint(owner, "c", self.c, n, lambda a: a > 0, "be > 0 [1/s]")
        K = per_joint(owner, "K", self.K, n, lambda a: a > 0, "be > 0")
        D = per_joint(owner, "D", self.D, n, lambda a: a >= 0, "be >= 0 [N m]")
        phi = per_joint(owner, "phi", self.phi, n, lambda a: a >= 0, "be >= 0 (0 = sign function)")
        # tf and tn shape only the time-varying forcing; for the others they are carried, unused
        tv = self.forcing == "time_varying"
        tf = per_joint(owner, "tf", self.tf, n, (lambda a: a > 0) if tv else np.isfinite, "be > 0 [s]")
        tn = per_joint(owner, "tn", self.tn, n, (lambda a: a > 0) if tv else np.isfinite, "be > 0 [s]")
        if tv:
            require(tn < tf, owner, "tn", tn, f"satisfy 0 < tn < tf (tf = {fmt(tf)})")
        if isinstance(self.P, dict):
            unknown = sorted(set(self.P) - set(names))
            if unknown:
                raise ValueError(f"{owner}: P names unknown parameter(s) {unknown}; allowed: {list(names)}")
            P = np.array([float(self.P.get(k, 0.0)) for k in names])
        else:
            P = as_float_array(owner, "P", self.P)
            if P.shape != (len(names),):
                raise ValueError(f"{owner}: P has shape {P.shape}, expected ({len(names)},) for parameters {list(names)}")
        P = as_float_array(owner, "P", P)
        require(P >= 0, owner, "P", P, "be >= 0")
        for name, arr in (("c", c), ("K", K), ("D", D), ("phi", phi), ("tf", tf), ("tn", tn), ("P", P)):
            object.__setattr__(self, name, arr)
        kind = np.full(n, FORCING_KINDS[self.forcing], dtype=float)
        packed = np.concatenate([[n, len(names), SWITCHING[self.switching]], kind, c, K, D, phi, tf, tn,
                                 self.model.parameters, P, self.model.consts]).astype(float)
        object.__setattr__(self, "_packed", packed)

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def packed(self) -> np.ndarray:
        """The parameters as one float array, the layout :func:`gsmc_update` reads."""
        return self._packed

    @property
    def state_size(self) -> int:
        return 2 + 5 * self.n

    def init(self, t0, q_meas, qd_meas, reference) -> np.ndarray:
        """Controller state at the start: forcing built from e0 = q - q_d, de0 = qd - qd_d.

        Parameters
        ----------
        t0 : float
            Start time (the forcing's t = 0).
        q_meas, qd_meas : ndarray, shape (n,)
        reference : tuple of ndarray, shape (n,)
            (q_d, qd_d, qdd_d) at t0.
        """
        q, qd, q_d, qd_d, _ = self._args(q_meas, qd_meas, reference)
        state = np.empty(self.state_size)
        gsmc_init(float(t0), q, qd, q_d, qd_d, self._packed, state)
        return state

    def step(self, t, q_meas, qd_meas, reference, state):
        """One control period: torque, new state and diagnostics.

        Returns
        -------
        u : ndarray, shape (n,)
            Torque command [N m].
        new_state : ndarray, shape (2 + 5 n,)
        diag : ndarray, shape (3, n)
            Rows s, sigma, f.
        """
        q_d, qd_d, qdd_d = reference
        try:
            u, new_state, diag, code = _step_alloc(float(t), q_meas, qd_meas, q_d, qd_d, qdd_d, self._packed, state)
        except TypingError:  # lists or other array-likes: convert (and check) once, then run
            args = self._args(q_meas, qd_meas, reference)
            u, new_state, diag, code = _step_alloc(float(t), *args, self._packed, np.asarray(state, dtype=float))
        if code == 1:
            self._args(q_meas, qd_meas, reference)  # names the argument with the wrong shape
            raise ValueError(f"SlidingModeController.step: state must be the float array of shape ({self.state_size},) "
                             f"that init() or step() returned, got shape {np.shape(state)}")
        if code == 2:
            raise ValueError(f"SlidingModeController.step: t, q_meas, qd_meas, the reference and the state must be "
                             f"finite (got t = {t}, q_meas = {fmt(q_meas)}, qd_meas = {fmt(qd_meas)})")
        return u, new_state, diag

    def _args(self, q, qd, reference):
        n = self.n
        out = [as_float_array("SlidingModeController", name, x, shape=(n,)) for name, x in
               (("q_meas", q), ("qd_meas", qd))]
        if len(reference) != 3:
            raise ValueError("SlidingModeController: reference must be (q_d, qd_d, qdd_d)")
        out += [as_float_array("SlidingModeController", name, x, shape=(n,)) for name, x in
                zip(("q_d", "qd_d", "qdd_d"), reference)]
        return out


def _check_mass_matrix(owner: str, model: Manipulator) -> None:
    """Raise unless M(q) is symmetric positive definite on a sample of configurations."""
    rng = np.random.default_rng(0)
    for q in [np.zeros(model.n), *rng.uniform(-math.pi, math.pi, size=(8, model.n))]:
        M = model.inertia(q)
        if not np.all(np.isfinite(M)) or not np.allclose(M, M.T, rtol=1e-12, atol=0.0):
            raise ValueError(f"{owner}: the model's mass matrix at q = {fmt(q)} is not symmetric: {fmt(M)}")
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise ValueError(f"{owner}: the model's mass matrix at q = {fmt(q)} is not positive definite: {fmt(M)}") from None
