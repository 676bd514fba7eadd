"""``tvsmc._jit.overload_inline``: the registry's inlined overloads, typed once and never compiled alone.

The properties are checked from outside the template: numba's own base ``generic`` is counted
(a wrapper installed for the test only), the compile events come from ``numba.core.event``, and
results are compared with NumPy.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core import event, types
from numba.core.errors import TypingError
from numba.core.typing import templates

from tvsmc._jit import overload_inline


def _stub(x, out):
    raise NotImplementedError("compiled only")


def _twice(x, out):
    for i in range(x.size):
        out[i] = 2 * x[i]
    return x[0] + 1     # the return type follows the argument's dtype


def _typer(x, out):
    if isinstance(x, types.Array):
        return _twice


overload_inline(_stub, _typer)


def _caller_source():
    # a fresh caller each time (no cache): the loop makes type inference propagate more than once
    def caller(x, out):
        r = x[0]
        for _ in range(3):
            r = _stub(x, out)
        return r
    return numba.njit(caller)


def _count_generic(monkeypatch, stub) -> list:
    """Record the argument types of each call of numba's own ``_OverloadFunctionTemplate.generic``
    on a template of ``stub`` (for the test only)."""
    calls = []
    base = templates._OverloadFunctionTemplate.generic

    def counting(self, args, kws):
        if getattr(self.key, "__func__", self.key) is stub:
            calls.append(tuple(args))
        return base(self, args, kws)

    monkeypatch.setattr(templates._OverloadFunctionTemplate, "generic", counting)
    return calls


@pytest.fixture
def generic_calls(monkeypatch):
    """Calls of numba's own template ``generic`` on ``_stub``'s template, by argument types."""
    return _count_generic(monkeypatch, _stub)


def test_results_follow_the_implementation_for_each_argument_type():
    f = _caller_source()
    x = np.array([1.5, -2.0, 3.25])
    out = np.zeros(3)
    assert f(x, out) == 2.5 and isinstance(f(x, out), float)
    np.testing.assert_array_equal(out, 2 * x)
    xi = np.array([4, 5], dtype=np.int64)
    outi = np.zeros(2, dtype=np.int64)
    r = f(xi, outi)
    assert r == 5 and isinstance(r, int)       # typed for int64 on its own, not with the float signature
    np.testing.assert_array_equal(outi, [8, 10])


def test_the_implementation_is_typed_once_per_argument_types(generic_calls):
    f = _caller_source()
    f(np.ones(2, dtype=np.float32), np.zeros(2, dtype=np.float32))
    f(np.ones(2, dtype=np.float32), np.zeros(2, dtype=np.float32))
    assert len(generic_calls) == 1, generic_calls
    f(np.ones(2, dtype=np.int32), np.zeros(2, dtype=np.int32))
    assert len(generic_calls) == 2 and generic_calls[0] != generic_calls[1]


def test_numba_alone_types_it_at_every_resolution(monkeypatch):
    # the premise of the memo: numba's own overload types the same call more than once
    from numba.extending import overload

    def stub2(x, out):
        raise NotImplementedError

    def typer2(x, out):
        if isinstance(x, types.Array):
            return _twice

    overload(stub2, strict=False, inline="always")(typer2)
    plain = _count_generic(monkeypatch, stub2)

    @numba.njit
    def caller(x, out):
        r = x[0]
        for _ in range(3):
            r = stub2(x, out)
        return r

    caller(np.ones(2, dtype=np.float32), np.zeros(2, dtype=np.float32))
    assert len(plain) >= 2 and len(set(plain)) == 1, plain


def test_the_implementation_is_never_compiled_on_its_own():
    rec = event.RecordingListener()
    with event.install_listener("numba:compile", rec):
        f = _caller_source()
        f(np.ones(3, dtype=np.int16), np.zeros(3, dtype=np.int16))
    compiled = [ev.data["dispatcher"].py_func for _, ev in rec.buffer if ev.is_start]
    assert any(fn.__name__ == "caller" for fn in compiled), compiled
    assert _twice not in compiled, compiled


def test_a_typing_error_in_an_implementation_is_still_reported():
    def stub3(x):
        raise NotImplementedError

    def bad(x):
        return x + "text"

    overload_inline(stub3, lambda x: bad if isinstance(x, types.Array) else None)

    @numba.njit
    def caller(x):
        return stub3(x)

    with pytest.raises(TypingError, match="stub3|bad|add"):
        caller(np.ones(2))
