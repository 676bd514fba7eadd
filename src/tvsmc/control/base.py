"""The controller contract: one NumPy-side class, one compiled model, the same code everywhere.

A control law is a :class:`Controller`: a frozen, validated parameter object whose
:meth:`~Controller.compiled` returns an immutable model (a :class:`typing.NamedTuple` of the
law's own class). The law's module registers, with ``numba.extending.overload`` and
:func:`tvsmc._jit.is_model`, implementations of the compiled interface below for that class.
The sampled-data loop (:mod:`tvsmc.sim.kernel`) and :meth:`Controller.step` (for real
hardware, one period at a time from Python) both call exactly that interface, so what runs in
simulation is what runs on the robot; :meth:`Controller.stepper` pre-binds the step to its own
preallocated outputs for a real-time loop (:mod:`tvsmc.control.stepper`).

Compiled interface (``model`` is ``compiled()``; all arrays float64; nothing allocated in
``ctrl_init`` and ``ctrl_update``):

* ``ctrl_state_size(model, n)`` -> int, the length of the explicit state vector;
* ``ctrl_make_data(model, n)`` -> scratch arrays of the law (any numba value);
* ``ctrl_init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state)``: fill ``state`` from the
  first measurement (q, qd) and the reference at t0;
* ``ctrl_update(model, data, t, q, qd, q_d, qd_d, qdd_d, state, new_state, u, diag)``: one
  period: torque command ``u`` (n,), diagnostics ``diag`` (len(diag_names), n) and the next
  state (``new_state`` may be ``state``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numba
import numpy as np

from .._registry import define_role
from .._validation import fmt, writable_c
from ._interface import (_FP_SIX, _FP_VEC, _fingerprint, _init_alloc, _step_checked,  # noqa: F401
                         _step_flat, _step_into, ctrl_init, ctrl_make_data, ctrl_state_size, ctrl_update)

__all__ = ["Controller", "ctrl_state_size", "ctrl_make_data", "ctrl_init", "ctrl_update"]

# a law registers with tvsmc.register("controller", name, model=..., state_size=..., make_data=...,
# init=..., update=...): plain functions with the signatures of the module docstring; the stubs and
# the compiled step live in tvsmc.control._interface

_INPUTS = ("q_meas", "qd_meas", "q_d", "qd_d", "qdd_d")
_F64 = np.dtype(np.float64)
_ENTRIES = ("_step_entry", "_flat_entry")  # per-process machine-code entries: never pickled
_SEQ = (list, tuple)


class Controller(ABC):
    """Base of every control law.

    Contract of a subclass:

    1. ``n`` : int, the number of joints.
    2. ``state_size`` : int, the length of the explicit state vector.
    3. ``diag_names`` : tuple of str, the per-joint diagnostics the law reports, in the order
       of the rows of ``diag`` (e.g. ``("s", "sigma", "f")``); ``"s"`` is the law's sliding
       variable where it has one.
    4. ``compiled()`` : the compiled model (a NamedTuple of the law's own class), for which
       the law's module registers the compiled interface of :mod:`tvsmc.control.base`.
    5. ``to_dict()`` : the parameters as plain Python values (content keys, reports).
    6. Frozen and validated in ``__post_init__``: a bad parameter raises ``ValueError``
       naming the field, the value and what is allowed.

    7. Registered with :func:`tvsmc.register` (``"controller"``, its name), which writes the
       compiled interface from the law's functions; its configuration keys are its
       :func:`tvsmc.param` fields (``model`` is given by the scenario's plant).

    Provided: :meth:`init` and :meth:`step`, which run the compiled interface from Python,
    :meth:`stepper` (the step pre-bound, for a loop) and :meth:`with_gain`.
    """

    __slots__ = ("_step_entry", "_flat_entry")  # the compiled steps for this controller's types, found on first use

    @property
    @abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @property
    @abstractmethod
    def state_size(self) -> int:
        """Length of the state vector."""

    @property
    @abstractmethod
    def diag_names(self) -> tuple[str, ...]:
        """Names of the rows of the diagnostics."""

    @abstractmethod
    def compiled(self):
        """The compiled model (contract item 4)."""

    @abstractmethod
    def to_dict(self) -> dict:
        """The parameters as plain Python values."""

    def with_gain(self, name: str, value: float, q_ref=None) -> "Controller":
        """The same law with one gain set on every joint (tuning, :mod:`tvsmc.compare`).

        ``name`` is a field of the law; laws with a derived main gain (a bandwidth ``"wn"``,
        a perturbation bound ``"L"``) override this and document the names they accept;
        ``q_ref`` (n,) is the configuration the law is tuned about, for those that scale a
        gain by the model's inertia there.
        """
        import dataclasses

        if name not in {f.name for f in dataclasses.fields(self) if f.init} or name == "model":
            raise ValueError(f"{type(self).__name__}: gain = {name!r} is invalid: must be a field of the law "
                             f"({', '.join(f.name for f in dataclasses.fields(self) if f.init and f.name != 'model')})")
        return dataclasses.replace(self, **{name: value})

    def _args(self, q, qd, reference):
        """The five inputs as writable C-contiguous float64 arrays of shape (n,), converted once.

        Arrays that already are so pass through untouched (the sizes are checked in the
        compiled step); anything else is converted and checked here. A read-only array is
        copied: numba types it apart, so passing it on would compile the law once more
        (seconds) for the same numbers.
        """
        try:
            q_d, qd_d, qdd_d = reference
        except (TypeError, ValueError):
            raise ValueError(f"{type(self).__name__}: reference must be (q_d, qd_d, qdd_d), each of shape "
                             f"({self.n},)") from None
        out = [q, qd, q_d, qd_d, qdd_d]
        for i, x in enumerate(out):
            if (type(x) is not np.ndarray or x.dtype is not _F64 or x.ndim != 1 or x.strides[0] != 8
                    or not x.flags.writeable):
                out[i] = self._convert(_INPUTS[i], x)
        return out

    def _convert(self, field, x):
        try:
            a = writable_c(x)
        except (TypeError, ValueError):
            raise ValueError(f"{type(self).__name__}: {field} = {x!r} is invalid: must be an array of {self.n} "
                             "real numbers") from None
        if a.shape != (self.n,):
            raise ValueError(f"{type(self).__name__}: {field} must have shape ({self.n},), got shape {a.shape}")
        return a

    def __getstate__(self):
        # the machine-code entry found by step() belongs to this process: never pickle it
        # (dataclasses with slots pickle their fields only; this covers other subclasses)
        state = {}
        for cls in type(self).__mro__:
            for name in getattr(cls, "__slots__", ()):
                if name not in _ENTRIES and hasattr(self, name):
                    state[name] = getattr(self, name)
        state.update({k: v for k, v in getattr(self, "__dict__", {}).items() if k not in _ENTRIES})
        return state

    def __setstate__(self, state):
        for name, value in state.items():
            object.__setattr__(self, name, value)

    def _find_entry(self, *inputs):
        """The machine-code entry of the step for this controller's types, found once.

        It skips the dispatcher's per-call type resolution, which for a model of nested
        tuples costs more than the law itself; the inputs are normalised by :meth:`_args`,
        so their types never change.
        """
        model, n, n_diag, size = self.compiled(), self.n, len(self.diag_names), self.state_size
        outputs = (np.empty(size), np.empty(n), np.empty((n_diag, n)))
        args = (model, *inputs, *outputs)
        _step_into(*args)  # compiles (or loads from the cache) for these types
        entry = _step_into.overloads[tuple(numba.typeof(a) for a in args)].entry_point
        found = (entry, model, n, n_diag, size)
        object.__setattr__(self, "_step_entry", found)
        return found

    def _find_flat_entry(self, t, x, st):
        """:meth:`_find_entry` for the list path (:func:`_step_flat`): (entry, model, n, n_diag)."""
        model, n, n_diag, size = self.compiled(), self.n, len(self.diag_names), self.state_size
        args = (model, t, x, st, np.empty(size), np.empty(n), np.empty((n_diag, n)))
        _step_flat(*args)
        found = (_step_flat.overloads[tuple(numba.typeof(a) for a in args)].entry_point, model, n, n_diag)
        object.__setattr__(self, "_flat_entry", found)
        return found

    def _step_lists(self, t, q_meas, qd_meas, reference, state):
        """The step for inputs given as Python lists or tuples of numbers (None: not that case)."""
        try:
            q_d, qd_d, qdd_d = reference
        except (TypeError, ValueError):
            return None
        if not (type(qd_meas) in _SEQ and type(q_d) in _SEQ and type(qd_d) in _SEQ and type(qdd_d) in _SEQ
                and type(state) is np.ndarray and _fingerprint(state) == _FP_VEC):
            return None
        try:
            x = np.array([*q_meas, *qd_meas, *q_d, *qd_d, *qdd_d], dtype=np.float64)
        except (TypeError, ValueError):
            return None
        t = float(t)
        try:
            entry, model, n, n_diag = self._flat_entry
        except AttributeError:
            if x.ndim != 1:
                return None
            entry, model, n, n_diag = self._find_flat_entry(t, x, state)
        if x.ndim != 1 or len(q_meas) != n or len(qd_meas) != n or len(q_d) != n or len(qd_d) != n:
            return None  # (qdd_d's length follows from the total, checked in the compiled step)
        u = np.empty(n)
        new_state = np.empty(state.size)
        diag = np.empty((n_diag, n))
        if entry(model, t, x, state, new_state, u, diag) != 0:
            return None  # the general path names what is wrong
        return u, new_state, diag

    def init(self, t0, q_meas, qd_meas, reference) -> np.ndarray:
        """Controller state at the start, from the first measurement and the reference.

        Parameters
        ----------
        t0 : float
            Start time [s].
        q_meas, qd_meas : array_like, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        reference : tuple of array_like, shape (n,)
            (q_d, qd_d, qdd_d) at t0.

        Returns
        -------
        ndarray, shape (state_size,)
        """
        q, qd, q_d, qd_d, qdd_d = self._args(q_meas, qd_meas, reference)
        for name, a in zip(("q_meas", "qd_meas", "q_d", "qd_d", "qdd_d"), (q, qd, q_d, qd_d, qdd_d)):
            if a.shape != (self.n,):  # the compiled init would read past (or short of) the law's joints
                raise ValueError(f"{type(self).__name__}.init: {name} has shape {a.shape}, expected ({self.n},): "
                                 f"the law has {self.n} joints")
        if not (math.isfinite(float(t0)) and all(np.all(np.isfinite(a)) for a in (q, qd, q_d, qd_d, qdd_d))):
            raise ValueError(f"{type(self).__name__}.init: t0, q_meas, qd_meas and the reference must be finite "
                             f"(got t0 = {t0}, q_meas = {fmt(q)}, qd_meas = {fmt(qd)})")
        return _init_alloc(self.compiled(), float(t0), q, qd, q_d, qd_d, qdd_d)

    def stepper(self):
        """A pre-bound :meth:`step` for a real-time loop: no allocation per call.

        Returns
        -------
        Stepper
            Its ``step(t, q_meas, qd_meas, reference, state)`` takes the inputs of
            :meth:`step` and gives the same bits and errors, but returns the stepper's own
            arrays ``(u, new_state, diag)``, overwritten by its next call (pass ``new_state``
            back as ``state``). See :class:`tvsmc.control.stepper.Stepper`.
        """
        from .stepper import Stepper  # (numba extension types: registered on first use, not at import)

        return Stepper(self)

    def step(self, t, q_meas, qd_meas, reference, state):
        """One control period from Python (the loop's compiled code); for a loop, see :meth:`stepper`.

        Each call returns new arrays (a caller may keep them); :meth:`stepper` returns an
        object whose ``step`` writes into its own preallocated arrays instead, at about half
        the cost per call.

        Parameters
        ----------
        t : float
            Time [s] (on the clock of :meth:`init`'s t0).
        q_meas, qd_meas : array_like, shape (n,)
        reference : tuple of array_like, shape (n,)
            (q_d, qd_d, qdd_d) at t.
        state : ndarray, shape (state_size,)
            What :meth:`init` or the previous :meth:`step` returned.

        Returns
        -------
        u : ndarray, shape (n,)
            Torque command [N m].
        new_state : ndarray, shape (state_size,)
        diag : ndarray, shape (len(diag_names), n)
        """
        # the common case (six writable float64 C vectors) checked in C by numba's type fingerprint
        # of the six as one tuple (one call: a sixth of the cost of six)
        try:
            q_d, qd_d, qdd_d = reference
            fast = _fingerprint((q_meas, qd_meas, q_d, qd_d, qdd_d, state)) == _FP_SIX
        except (TypeError, ValueError, NotImplementedError):  # not a triple, or a value numba has no type for
            fast = False
        if fast:
            q, qd, st = q_meas, qd_meas, state
        else:
            if type(q_meas) in _SEQ:
                out = self._step_lists(t, q_meas, qd_meas, reference, state)
                if out is not None:
                    return out
            q, qd, q_d, qd_d, qdd_d, st = self._step_args(q_meas, qd_meas, reference, state)
        t = float(t)
        try:
            entry, model, n, n_diag, size = self._step_entry
        except AttributeError:
            entry, model, n, n_diag, size = self._find_entry(t, q, qd, q_d, qd_d, qdd_d, st)
        u = np.empty(n)
        new_state = np.empty(size)
        diag = np.empty((n_diag, n))
        code = entry(model, t, q, qd, q_d, qd_d, qdd_d, st, new_state, u, diag)
        if code == 0:
            return u, new_state, diag
        self._step_error(code, t, q, qd, q_d, qd_d, qdd_d, st)

    def _step_args(self, q_meas, qd_meas, reference, state):
        """The general path of :meth:`step`: the five inputs and the state as float64 C vectors, or a ValueError."""
        q, qd, q_d, qd_d, qdd_d = self._args(q_meas, qd_meas, reference)
        st = state
        if type(st) is not np.ndarray or _fingerprint(st) != _FP_VEC:
            st = writable_c(state)
            if st.ndim != 1:
                raise ValueError(f"{type(self).__name__}.step: state must be the float array of shape "
                                 f"({self.state_size},) that init() or step() returned, got shape {st.shape}")
        return q, qd, q_d, qd_d, qdd_d, st

    def _step_error(self, code, t, q, qd, q_d, qd_d, qdd_d, st):
        """Raise the ValueError of the compiled step's code (1 a size, 2 not finite, 3 the state's size)."""
        name, n = type(self).__name__, self.n
        if code == 1:
            for field, x in zip(_INPUTS, (q, qd, q_d, qd_d, qdd_d)):
                if x.shape != (n,):
                    raise ValueError(f"{name}: {field} must have shape ({n},), got shape {x.shape}")
        if code == 3:
            raise ValueError(f"{name}.step: state must be the float array of shape ({self.state_size},) that init() "
                             f"or step() returned, got shape {st.shape}")
        raise ValueError(f"{name}.step: t, q_meas, qd_meas, the reference and the state must be finite "
                         f"(got t = {t}, q_meas = {fmt(q)}, qd_meas = {fmt(qd)})")


def _default_make_data(model, n):
    return 0


def _default_init(model, data, t0, q, qd, q_d, qd_d, qdd_d, state):
    pass


define_role("controller", Controller, {
    "state_size": (ctrl_state_size, None),
    "make_data": (ctrl_make_data, _default_make_data),
    "init": (ctrl_init, _default_init),
    "update": (ctrl_update, None),
}, doc="control law: the torque command from the measurement and the reference")
