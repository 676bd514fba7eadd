"""Base class of the forcing functions f(t) of the switching function (2).

The ideal sliding motion s = 0 of (2) is the first-order system

    e' = -c e + f(t),   e(0) = e0,                                                  (2)

per joint. A forcing function is built from the error at the start (e0, de0) and the
slope c, and fixes condition (C1) of the paper, f(0) = de0 + c e0 = k, so that s(0) = 0.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_float_array, require

__all__ = ["ForcingFunction", "broadcast_eval"]


def broadcast_eval(kernel, which: int, *args) -> np.ndarray:
    """Evaluate a compiled element-wise ``kernel`` on NumPy-broadcast float64 arguments.

    ``kernel(which, a0, a1, ..., out)`` takes flat, contiguous float64 arrays of one length
    (``which`` is passed through as an int) and fills ``out``. This replaces numba ufuncs,
    which compile (or load from the disk cache) when they are *defined*, i.e. at import:
    a ``tvsmc.jit`` kernel compiles on its first call only, then comes from the cache.

    Returns
    -------
    ndarray, shape ``np.broadcast_shapes(*(np.shape(a) for a in args))``
    """
    arrs = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
    shape = arrs[0].shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrs]
    out = np.empty(flat[0].size)
    kernel(int(which), *flat, out)
    return out.reshape(shape)


class ForcingFunction:
    """A forcing function f(t) and the ideal sliding response it produces.

    Contract of a subclass:

    1. It is a frozen dataclass with fields ``c``, ``e0``, ``de0`` (broadcast together to the
       joint shape, ``()`` or ``(n,)``) and its own design parameters; ``__post_init__`` calls
       :meth:`_check_common` and validates the rest.
    2. ``kind`` is a class attribute: ``"none"``, ``"exponential"`` or ``"time_varying"``.
    3. It implements :meth:`_evaluate` (``which`` in 0..4 = f, f', e, e', e'' on arrays already
       broadcast to ``t.shape + joint shape``).
    4. ``value(0) == de0 + c * e0`` (condition C1, so s(0) = 0), ``value`` tends to 0 (C2) and
       ``rate`` is bounded (C3).
    5. ``error`` solves e' = -c e + f exactly, with ``error(0) == e0`` and
       ``error_rate(0) == de0``.

    All public methods take ``t`` as a scalar or an array of any shape (t >= 0) and return
    arrays of shape ``t.shape + joint_shape``: time first, joints last.
    """

    kind: str = ""

    # -- validation ---------------------------------------------------------------------
    def _check_common(self) -> None:
        owner = type(self).__name__
        c = as_float_array(owner, "c", self.c)
        e0 = as_float_array(owner, "e0", self.e0)
        de0 = as_float_array(owner, "de0", self.de0)
        require(c > 0, owner, "c", c, "be > 0")
        try:
            c, e0, de0 = np.broadcast_arrays(c, e0, de0)
        except ValueError:
            raise ValueError(
                f"{owner}: c, e0 and de0 have mismatched shapes {np.shape(c)}, {np.shape(e0)}, {np.shape(de0)}"
            ) from None
        if c.ndim > 1:
            raise ValueError(f"{owner}: c, e0, de0 must be scalars or of shape (n,), got shape {c.shape}")
        for name, arr in (("c", c), ("e0", e0), ("de0", de0)):
            object.__setattr__(self, name, np.array(arr, dtype=float))
        with np.errstate(over="ignore", invalid="ignore"):
            k = de0 + c * e0
        require(np.isfinite(k) & (np.abs(k) < 1e150), owner, "k = de0 + c e0", k,
                "be finite and below 1e150 in magnitude (c, e0 or de0 too large for floating point)")

    # -- public API -----------------------------------------------------------------------
    @property
    def k(self) -> np.ndarray:
        """k = de0 + c e0 = f(0): the value condition (C1) forces, shape of the joints."""
        return self.de0 + self.c * self.e0

    @property
    def joint_shape(self) -> tuple:
        return self.c.shape

    def value(self, t) -> np.ndarray:
        """f(t), shape ``t.shape + joint_shape``."""
        return self._call(0, t)

    def rate(self, t) -> np.ndarray:
        """f'(t), shape ``t.shape + joint_shape``."""
        return self._call(1, t)

    def error(self, t) -> np.ndarray:
        """Ideal error e(t) of the sliding motion e' = -c e + f, e(0) = e0."""
        return self._call(2, t)

    def error_rate(self, t) -> np.ndarray:
        """Ideal error rate e'(t)."""
        return self._call(3, t)

    def error_accel(self, t) -> np.ndarray:
        """Ideal error acceleration e''(t) = -c e' + f', which sets the control demand."""
        return self._call(4, t)

    def breakpoints(self) -> tuple[float, ...]:
        """Times where the closed form changes branch (for quadrature); none by default."""
        return ()

    # -- helpers ----------------------------------------------------------------------------
    def _call(self, which: int, t) -> np.ndarray:
        owner = type(self).__name__
        t = as_float_array(owner, "t", t)
        require(t >= 0, owner, "t", t, "be >= 0 (time since the start of the motion)")
        tt = t.reshape(t.shape + (1,) * len(self.joint_shape))
        return self._evaluate(which, tt)

    def _evaluate(self, which: int, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError
