"""Reference trajectories q_d(t) with their analytic first and second derivatives.

Source: paper.md section 7 (experiments 2-5: step; experiment 6: circular tip path of the
two-link arm of section 5, joint references by inverse kinematics with continuous second
derivatives).

Every reference is a pure, immutable object whose :meth:`Reference.evaluate` accepts a scalar
or an array of times; :meth:`Reference.sample` precomputes C-contiguous ``(len(t), n)`` arrays
that the simulator hands to compiled (numba) code.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tvsmc._validation import as_float_array, fmt, require
from tvsmc.plants.two_link import two_link_fk

__all__ = ["Reference", "StepReference", "CircleReference", "TrajectoryReference", "two_link_fk",
           "quintic_coefficients"]

_COS_TOL = 1e-12  # how far cos(q2) may leave [-1, 1] through rounding before IK refuses


class Reference(ABC):
    """Base class of joint reference trajectories.

    Contract:

    1. ``n`` is the joint count (int, >= 1).
    2. ``evaluate(t)`` takes a time in seconds, a scalar or an array of any shape, and returns
       ``(q_d, qd_d, qdd_d)``: float64 ndarrays of shape ``t.shape + (n,)`` (``(n,)`` for a
       scalar ``t``), in rad, rad/s and rad/s^2.
    3. ``qd_d`` and ``qdd_d`` are the exact (analytic) first and second time derivatives of
       ``q_d``; ``q_d`` is twice continuously differentiable in t.
    4. Batching rule: ``evaluate(T)[k][b] == evaluate(T[b])[k]`` for every index ``b``.
    5. References are immutable and stateless: equal times give equal outputs.
    6. ``sample(t_grid)`` evaluates on a 1-D grid and returns C-contiguous arrays of shape
       ``(len(t_grid), n)`` for compiled code.
    """

    __slots__ = ()

    @abstractmethod
    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position, velocity and acceleration at time(s) ``t``.

        Parameters
        ----------
        t : float or array_like, shape (...)
            Time in s.

        Returns
        -------
        q_d, qd_d, qdd_d : ndarray, shape (...) + (n,)
        """

    def sample(self, t_grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate on a time grid, for precomputation before a compiled simulation loop.

        Parameters
        ----------
        t_grid : array_like, shape (N,)
            Finite sample times in s.

        Returns
        -------
        q_d, qd_d, qdd_d : ndarray, shape (N, n)
            C-contiguous float64 arrays.
        """
        t = as_float_array(type(self).__name__, "t_grid", t_grid)
        require(t.ndim == 1, type(self).__name__, "t_grid", f"array of shape {t.shape}",
                "be one-dimensional, shape (N,)")
        return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in self.evaluate(t))


@dataclass(frozen=True, slots=True)
class StepReference(Reference):
    """Constant target: ``q_d(t) = q_d``, ``qd_d = qdd_d = 0`` (paper.md section 7, exp. 2-5).

    Parameters
    ----------
    q_d : sequence of float, shape (n,)
        Target joint angles in rad; stored as a tuple of floats.

    Examples
    --------
    >>> ref = StepReference((-0.5707963, 1.0))
    >>> [a.shape for a in ref.evaluate([0.0, 0.5, 1.0])]
    [(3, 2), (3, 2), (3, 2)]
    """

    q_d: tuple[float, ...]

    def __post_init__(self):
        q = as_float_array("StepReference", "q_d", self.q_d)
        require(q.ndim == 1 and q.size >= 1, "StepReference", "q_d", q,
                "be a non-empty 1-D sequence of joint angles, shape (n,)")
        object.__setattr__(self, "q_d", tuple(float(v) for v in q))

    @property
    def n(self) -> int:
        """Joint count."""
        return len(self.q_d)

    def evaluate(self, t):
        t = as_float_array("StepReference", "t", t)
        # np.tile copies the row in blocks, a copy of the broadcast view goes row by row: for the
        # paper's 12,209 periods 204 -> 85 us, about 1 % of a 1 s two-link simulate
        q = np.tile(np.asarray(self.q_d), t.shape + (1,))
        return q, np.zeros(q.shape), np.zeros(q.shape)


@dataclass(frozen=True, slots=True)
class TrajectoryReference(Reference):
    """Reference built from user callables.

    Parameters
    ----------
    q_d, qd_d, qdd_d : callable
        Each maps a float64 ndarray ``t`` of shape (...) to an array of shape (...) + (n,):
        position (rad), velocity (rad/s), acceleration (rad/s^2). The user guarantees that
        ``qd_d`` and ``qdd_d`` are the derivatives of ``q_d``.
    n : int
        Joint count; the callables' outputs are checked against it.

    Examples
    --------
    >>> ref = TrajectoryReference(lambda t: np.sin(t)[..., None], lambda t: np.cos(t)[..., None],
    ...                           lambda t: -np.sin(t)[..., None], n=1)
    >>> ref.evaluate(0.0)[1]
    array([1.])
    """

    q_d: Callable[[np.ndarray], np.ndarray]
    qd_d: Callable[[np.ndarray], np.ndarray]
    qdd_d: Callable[[np.ndarray], np.ndarray]
    n: int

    def __post_init__(self):
        for name in ("q_d", "qd_d", "qdd_d"):
            value = getattr(self, name)
            require(callable(value), "TrajectoryReference", name, repr(value), "be callable")
        require(isinstance(self.n, (int, np.integer)) and self.n >= 1, "TrajectoryReference",
                "n", self.n, "be an integer >= 1")

    def evaluate(self, t):
        t = as_float_array("TrajectoryReference", "t", t)
        out = tuple(np.asarray(f(t), dtype=float) for f in (self.q_d, self.qd_d, self.qdd_d))
        for name, a in zip(("q_d", "qd_d", "qdd_d"), out):
            if a.shape != t.shape + (self.n,):
                raise ValueError(f"TrajectoryReference: {name}(t) returned shape {a.shape} for t of "
                                 f"shape {t.shape}; expected {t.shape + (self.n,)}")
        return out


def _two_link_ik(phi, p, pd, pdd, l1, l2, sign):
    """Inverse kinematics with rates: q from (polar angle phi, p), qd = J^-1 pd, qdd = J^-1 (pdd - Jdot qd).

    ``phi`` is the polar angle of ``p`` chosen continuous in time by the caller; ``sign`` is
    +1 (q2 >= 0) or -1 (q2 <= 0). Shapes: phi (...), p, pd, pdd (..., 2). Returns three arrays
    of shape (..., 2).
    """
    c2 = (np.sum(p * p, axis=-1) - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    bad = np.abs(c2) > 1.0 + _COS_TOL
    if np.any(bad):
        x, y = p[bad][0]
        raise ValueError(f"two-link IK: point ({x:.6g}, {y:.6g}) is out of reach: cos(q2) = "
                         f"{c2[bad][0]:.15g} lies outside [-1, 1] by more than {_COS_TOL:g}")
    q2 = sign * np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = phi - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    det = l1 * l2 * np.sin(q2)  # det J; nonzero away from the stretched/folded arm

    def solve(b):  # J^-1 b for J = [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]]
        bx, by = b[..., 0], b[..., 1]
        return np.stack([(l2 * c12 * bx + l2 * s12 * by) / det,
                         (-(l1 * c1 + l2 * c12) * bx - (l1 * s1 + l2 * s12) * by) / det], axis=-1)

    qd = solve(pd)
    w1, w12 = qd[..., 0], qd[..., 0] + qd[..., 1]
    jdot_qd = -np.stack([l1 * c1 * w1**2 + l2 * c12 * w12**2, l1 * s1 * w1**2 + l2 * s12 * w12**2], axis=-1)
    qdd = solve(pdd - jdot_qd)
    return np.stack([q1, q2], axis=-1), qd, qdd


def quintic_coefficients(q0, q1, qd1, qdd1, T: float) -> np.ndarray:
    """Coefficients of the quintic from rest at ``q0`` (t = 0) to ``(q1, qd1, qdd1)`` at t = T.

    Parameters
    ----------
    q0, q1, qd1, qdd1 : array_like, shape (n,)
        Start position (zero velocity and acceleration); end position, velocity, acceleration.
    T : float
        Duration in s, > 0.

    Returns
    -------
    a : ndarray, shape (6, n)
        ``q(t) = sum_k a[k] t^k`` with ``a[1] = a[2] = 0``.

    Notes
    -----
    With h = q1 - q0: a3 = (20 h - 8 qd1 T + qdd1 T^2) / (2 T^3),
    a4 = (-30 h + 14 qd1 T - 2 qdd1 T^2) / (2 T^4), a5 = (12 h - 6 qd1 T + qdd1 T^2) / (2 T^5).
    """
    q0, q1, v, a = (np.asarray(x, dtype=float) for x in (q0, q1, qd1, qdd1))
    h = q1 - q0
    z = np.zeros_like(h)
    return np.stack([q0, z, z,
                     (20 * h - 8 * v * T + a * T**2) / (2 * T**3),
                     (-30 * h + 14 * v * T - 2 * a * T**2) / (2 * T**4),
                     (12 * h - 6 * v * T + a * T**2) / (2 * T**5)])


@dataclass(frozen=True, slots=True)
class CircleReference(Reference):
    """Circular tip path of the two-link arm by inverse kinematics (paper.md section 7, exp. 6).

    The tip follows ``x = xc + r cos(omega t)``, ``y = yc + r sin(omega t)`` (absolute time t,
    as in the paper) for ``t >= t_blend``. For ``0 <= t < t_blend`` the joint reference is a
    quintic in joint space from rest at ``q_start`` to the inverse-kinematics state
    ``(q, qd, qdd)`` of the circle at ``t_blend``; for ``t < 0`` it rests at ``q_start``. So q_d
    is C2 for all t and the blend never needs IK near the singular straight-down start.

    Parameters
    ----------
    l1, l2 : float
        Link lengths in m, > 0 (paper: 0.117, 0.105).
    center : tuple of float, shape (2,)
        Circle centre (xc, yc) in m. Default (0.1, -0.1) (paper.md **assumption**).
    radius : float
        Circle radius r in m, > 0. Default 0.05.
    omega : float
        Angular rate w in rad/s, finite (negative: clockwise). Default 1.28.
    elbow : {"down", "up"}
        Inverse-kinematics branch: "down" gives q2 > 0, "up" gives q2 < 0 (for a tip to the
        right of the base the elbow then lies below / above the base-to-tip line). Default "down".
    t_blend : float
        Duration in s of the joint-space blend, >= 0; 0 follows the circle from t = 0 (the paper's
        raw reference, with an initial tracking error; the default, as in scenario files). With
        t_blend = 1.0 s, about 0.2 of a revolution at w = 1.28, the paper's arm and elbow "down",
        the blend moves q2 by 1.94 rad with peak |qd_d| = 3.3 rad/s and |qdd_d| = 9.9 rad/s^2
        (circle alone: 0.74 and 1.3).
    q_start : tuple of float, shape (2,)
        Joint angles in rad where the blend starts at rest. Default (-pi/2, 0): arm hanging down,
        tip at (0, -(l1 + l2)) (paper.md section 7).
    workspace_margin : float
        Every circle point must lie at a distance d from joint 1 with
        ``|l1 - l2| + margin < d < l1 + l2 - margin`` (m, >= 0), keeping the arm away from the
        singular stretched/folded configurations where J is not invertible. Default 1e-3.

    Notes
    -----
    IK: cos q2 = (x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2), q2 = +-arccos, q1 = phi - atan2(l2 sin q2,
    l1 + l2 cos q2) with phi the polar angle of the tip taken continuous in t (and shifted by a
    multiple of 2 pi so that q1(t_blend) is nearest q_start[0]). Rates: J qd = xd and
    J qdd = xdd - Jdot qd, solved in closed form (det J = l1 l2 sin q2).

    Examples
    --------
    >>> ref = CircleReference(0.117, 0.105, t_blend=1.0)   # blended from q_start onto the circle
    >>> q, qd, qdd = ref.evaluate(0.0)
    >>> bool(np.allclose(q, [-np.pi / 2, 0.0]))
    True
    >>> bool(np.allclose(ref.desired_tip(2.0), [0.1 + 0.05 * np.cos(2.56), -0.1 + 0.05 * np.sin(2.56)]))
    True
    """

    l1: float
    l2: float
    center: tuple[float, float] = (0.1, -0.1)
    radius: float = 0.05
    omega: float = 1.28
    elbow: str = "down"
    t_blend: float = 0.0
    q_start: tuple[float, float] = (-np.pi / 2, 0.0)
    workspace_margin: float = 1e-3
    _q1_offset: float = field(init=False, repr=False, compare=False)
    _coeffs: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        own = "CircleReference"
        for name, ok, allowed in (("l1", ">", "be > 0 (m)"), ("l2", ">", "be > 0 (m)"),
                                  ("radius", ">", "be > 0 (m)"), ("omega", "", ""),
                                  ("t_blend", ">=", "be >= 0 (s)"), ("workspace_margin", ">=", "be >= 0 (m)")):
            v = float(as_float_array(own, name, getattr(self, name), shape=()))
            require({">": v > 0, ">=": v >= 0, "": True}[ok], own, name, v, allowed)
            object.__setattr__(self, name, v)
        for name in ("center", "q_start"):
            object.__setattr__(self, name, tuple(float(v) for v in
                                                 as_float_array(own, name, getattr(self, name), shape=(2,))))
        if self.elbow not in ("down", "up"):
            raise ValueError(f"{own}: elbow = {self.elbow!r} is invalid: must be one of 'down', 'up'")
        self._check_workspace()
        object.__setattr__(self, "_q1_offset", 0.0)
        if self.t_blend > 0:
            q, qd, qdd = self._circle_state(np.asarray(self.t_blend))
            k = np.round((self.q_start[0] - q[0]) / (2 * np.pi))
            q[0] += 2 * np.pi * k
            object.__setattr__(self, "_q1_offset", float(2 * np.pi * k))
            object.__setattr__(self, "_coeffs", quintic_coefficients(self.q_start, q, qd, qdd, self.t_blend))
        else:
            object.__setattr__(self, "_coeffs", np.zeros((6, 2)))

    def _check_workspace(self):
        c = np.asarray(self.center)
        rho, r = float(np.hypot(*c)), self.radius
        lo, hi = abs(self.l1 - self.l2), self.l1 + self.l2
        u = c / rho if rho > 0 else np.array([1.0, 0.0])
        for d, p in ((rho + r, c + r * u), (abs(rho - r), c - r * u)):  # farthest, nearest point
            if not (lo + self.workspace_margin < d < hi - self.workspace_margin):
                raise ValueError(
                    f"CircleReference: circle point ({p[0]:.6g}, {p[1]:.6g}) at distance {d:.6g} m is "
                    f"outside the workspace [{lo:.6g}, {hi:.6g}] m of the arm (center = {fmt(c)}, "
                    f"radius = {r:g}; the distance must lie strictly inside, at least "
                    f"workspace_margin = {self.workspace_margin:g} m from both ends, to keep away "
                    f"from the singular stretched/folded arm)")

    @property
    def n(self) -> int:
        """Joint count (2)."""
        return 2

    def _circle_tip(self, t):
        """Circle position, velocity, acceleration and angle theta = omega t; shapes (..., 2), (...)."""
        theta = self.omega * t
        u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
        v = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
        r, w = self.radius, self.omega
        return np.asarray(self.center) + r * u, r * w * v, -r * w * w * u, theta

    def _circle_state(self, t):
        p, pd, pdd, theta = self._circle_tip(t)
        c = np.asarray(self.center)
        if np.hypot(*c) > self.radius:  # joint 1 outside the circle: angle relative to c stays in (-pi/2, pi/2)
            ref_angle, ref = np.arctan2(c[1], c[0]) + 0.0 * theta, np.broadcast_to(c, p.shape)
        else:  # joint 1 inside: angle relative to the radial direction u winds with theta
            ref_angle, ref = theta, np.stack([np.cos(theta), np.sin(theta)], axis=-1)
        cross = ref[..., 0] * p[..., 1] - ref[..., 1] * p[..., 0]
        phi = ref_angle + np.arctan2(cross, np.sum(ref * p, axis=-1))
        sign = 1.0 if self.elbow == "down" else -1.0
        return _two_link_ik(phi, p, pd, pdd, self.l1, self.l2, sign)

    def evaluate(self, t):
        t = as_float_array("CircleReference", "t", t)
        q, qd, qdd = self._circle_state(t)
        q[..., 0] += self._q1_offset
        if self.t_blend == 0:
            return q, qd, qdd
        a = self._coeffs
        tb = np.clip(t, 0.0, self.t_blend)[..., None]
        qb = a[0] + tb**3 * (a[3] + tb * (a[4] + tb * a[5]))
        qdb = tb**2 * (3 * a[3] + tb * (4 * a[4] + tb * 5 * a[5]))
        qddb = tb * (6 * a[3] + tb * (12 * a[4] + tb * 20 * a[5]))
        in_blend = (t < self.t_blend)[..., None]
        return np.where(in_blend, qb, q), np.where(in_blend, qdb, qd), np.where(in_blend, qddb, qdd)

    def desired_tip(self, t) -> np.ndarray:
        """Tip of the joint reference, ``two_link_fk(q_d(t))``: shape t.shape + (2,), in m.

        On the circle for ``t >= t_blend``, on the joint-space blend's path before.
        """
        return two_link_fk(self.evaluate(t)[0], self.l1, self.l2)

    def contour_error(self, tip_xy) -> np.ndarray:
        """Distance ``| ||p - c|| - r |`` (m) from tip points ``tip_xy``, shape (..., 2), to the circle.

        Returns an ndarray of shape (...).
        """
        p = as_float_array("CircleReference", "tip_xy", tip_xy)
        require(p.ndim >= 1 and p.shape[-1] == 2, "CircleReference", "tip_xy", f"array of shape {p.shape}",
                "have shape (..., 2)")
        return np.abs(np.hypot(p[..., 0] - self.center[0], p[..., 1] - self.center[1]) - self.radius)
