"""Argument checks shared by the whole package.

Every check raises :class:`ValueError` with a message that names the argument, the value
it got and what is allowed, e.g. ``"TimeVaryingForcing: tn = 0.9 is invalid: must satisfy
0 < tn < tf (tf = 0.8)"``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["as_float_array", "require", "fmt", "per_joint", "require_int", "writable_c"]


def fmt(value) -> str:
    """Format a scalar or array value compactly for an error message."""
    arr = np.asarray(value)
    if arr.ndim == 0:
        try:
            return repr(float(arr))
        except (TypeError, ValueError):
            return repr(value)
    if arr.size <= 8:
        return np.array2string(arr, separator=", ", precision=6)
    return f"array of shape {arr.shape}"


def as_float_array(owner: str, name: str, value, *, shape: tuple | None = None) -> np.ndarray:
    """Convert ``value`` to a float64 array that is finite everywhere.

    Parameters
    ----------
    owner : str
        Who checks (class or function name), used as the message prefix.
    name : str
        The argument's name.
    value : array_like
        The value to check.
    shape : tuple of int, optional
        Required shape; ``None`` accepts any shape.
    """
    if isinstance(value, (str, bytes)) or (isinstance(value, (list, tuple)) and _has_text(value)):
        raise ValueError(f"{owner}: {name} = {value!r} is invalid: must be a real number or array, not text")
    try:
        # a copy in C order: a frozen parameter object must not share (and so follow) the
        # caller's array, and the compiled code gets one array type whatever was passed
        arr = np.array(value, dtype=float, order="C")
    except (TypeError, ValueError):
        raise ValueError(f"{owner}: {name} = {value!r} is invalid: must be a real number or array") from None
    if shape is not None and arr.shape != tuple(shape):
        raise ValueError(f"{owner}: {name} has shape {arr.shape}, expected {tuple(shape)}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{owner}: {name} = {fmt(arr)} is invalid: must be finite (no NaN or inf)")
    return arr


_NUMBER = (int, float, np.number)


def _has_text(seq) -> bool:
    """Whether a list or tuple holds a str or bytes, at any depth (arrays of text in it included).

    A flat sequence of numbers (the common case: per-joint gains, limits) is answered without
    building numpy's object array, which cost half of :func:`per_joint`. A ragged sequence
    leaves lists inside that object array: they are looked into too.
    """
    if all(isinstance(v, _NUMBER) for v in seq):
        return False
    return any(isinstance(v, (str, bytes)) or (isinstance(v, (list, tuple)) and _has_text(v))
               for v in np.ravel(np.asarray(seq, dtype=object)))


def writable_c(value) -> np.ndarray:
    """``value`` as a writable C-contiguous float64 array, copied only when it is not one already.

    For what goes to compiled code: numba types a read-only array apart from a writable one, so a
    read-only array passed on would compile the function again (seconds) for the same numbers.
    """
    a = np.ascontiguousarray(value, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def require(ok, owner: str, name: str, value, allowed: str) -> None:
    """Raise ``ValueError`` unless ``ok`` holds everywhere.

    The message reads ``"{owner}: {name} = {value} is invalid: must {allowed}"``.
    """
    if not (ok.all() if isinstance(ok, np.ndarray) else np.all(ok)):   # ndarray.all: a third of np.all's time
        raise ValueError(f"{owner}: {name} = {fmt(value)} is invalid: must {allowed}")


def per_joint(owner: str, name: str, value, n: int, ok, allowed: str) -> np.ndarray:
    """A scalar or shape-(n,) value as a finite float array of shape (n,) with ``ok(arr)`` true.

    Only a scalar is broadcast to every joint; a list must have one entry per joint.
    ``ok`` is a predicate on the array (e.g. ``lambda a: a > 0``); ``allowed`` says it in words.
    """
    arr = as_float_array(owner, name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ValueError(f"{owner}: {name} = {fmt(arr)} is invalid: must be a scalar or have one value per joint, "
                         f"shape ({n},), got shape {arr.shape}")
    require(ok(arr), owner, name, arr, allowed)
    return arr


def require_int(owner: str, name: str, value, lo: int = 1, hi: int | None = None, or_none: bool = False) -> None:
    """Raise ``ValueError`` unless ``value`` is an integer (not a bool) in [lo, hi] (or None if allowed)."""
    if or_none and value is None:
        return
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer)) and value >= lo \
        and (hi is None or value <= hi)
    if not ok:
        span = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{owner}: {name} = {value!r} is invalid: must be an integer {span}{' or None' if or_none else ''}")
