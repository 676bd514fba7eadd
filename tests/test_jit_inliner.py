"""``tvsmc._jit._InlinerCopy``: during a package compile, numba's IR inliner copies the blocks of one
callee with one memo.

numba inlines a callee by deep-copying its IR block by block (``InlineWorker.inline_ir``), so each
block's copy copies the whole variable scope again. The package's stand-in copies the blocks of one
callee together. The references here are the callee's own IR (the copy numba keeps unmutated, which
``inline_ir`` returns, must hold every block under its label with the same statements, each block and
statement a new object, its variables pointing to one new scope shared by all blocks as in the
original), the same functions compiled by plain ``numba.njit`` (numba's own copy, one scope per
block), and the Python functions themselves for the results.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba.core import inline_closurecall, ir
from numba.core.caching import NullCache
from numba.extending import overload

from tvsmc._jit import _INLINER_COPY, jit

#: numba's SSA pass warns "variable ... is not in scope" when it inlines an overload with a loop, with or
#: without the package (a plain ``numba.njit`` of ``_twice_ol`` gives the same warnings)
pytestmark = pytest.mark.filterwarnings("ignore::numba.core.errors.NumbaIRAssumptionWarning")


def _clip_sum(x, lo, hi):
    """Several blocks (a loop, branches), so that the copy has blocks to share a scope across."""
    s = 0.0
    for v in x:
        if v < lo:
            s += lo
        elif v > hi:
            s += hi
        else:
            s += v
    return s


_inlined = numba.njit(inline="always")(_clip_sum)


def _clip_sum_ol(x, lo, hi):
    return _clip_sum(x, lo, hi)


@overload(_clip_sum_ol, inline="always")
def _clip_sum_typer(x, lo, hi):
    return _clip_sum   # numba types this IR once per argument types and inlines that same IR at each call site


def _twice(x, a, b):
    """The same callee inlined at two call sites: two copies of its IR, which must not share."""
    return _inlined(x, a, b) - 2.0 * _inlined(x, b, a + b)


def _twice_ol(x, a, b):
    """:func:`_twice` through an inlined overload: both call sites copy the one typed IR numba keeps."""
    return _clip_sum_ol(x, a, b) - 2.0 * _clip_sum_ol(x, b, a + b)


CALLERS = {"function": _twice, "overload": _twice_ol}


def _package(f):
    disp = jit(f)
    disp._cache = NullCache()  # compiled here, not loaded from the disk cache: the inliner must run
    return disp


def _plain(f):
    return numba.njit(f)   # no cache: compiled here


def _copies(monkeypatch, compile_and_run):
    """(source IR, numba's unmutated copy) of each inlining done while ``compile_and_run`` runs."""
    seen = []
    real = inline_closurecall.InlineWorker.inline_ir

    def spy(self, caller_ir, block, i, callee_ir, *args, **kw):
        source = {label: (blk, [str(s) for s in blk.body]) for label, blk in callee_ir.blocks.items()}
        out = real(self, caller_ir, block, i, callee_ir, *args, **kw)
        seen.append((source, out[0]))
        return out

    monkeypatch.setattr(inline_closurecall.InlineWorker, "inline_ir", spy)
    compile_and_run()
    return [pair for pair in seen if len(pair[0]) > 2]   # the callee's inlinings (numba's own are one block)


def _vars(block):
    return [v for stmt in block.body for v in stmt.list_vars()]


@pytest.mark.parametrize("kind", sorted(CALLERS))
def test_a_package_compile_copies_a_callee_as_one_whole(monkeypatch, kind):
    x = np.array([0.5, -3.0, 2.0, 9.0])
    disp = _package(CALLERS[kind])
    copies = _copies(monkeypatch, lambda: disp(x, -1.0, 3.0))
    assert len(copies) == 2                                   # two call sites
    for source, copy in copies:
        assert set(copy.blocks) == set(source)                # every block, under its own label
        scopes = {id(b.scope) for b in copy.blocks.values()}
        assert len(scopes) == 1                               # one scope, as in the original
        (scope,) = {b.scope for b in copy.blocks.values()}
        assert all(scope is not blk.scope for blk, _ in source.values())   # ... and a copy of it
        for label, (blk, text) in source.items():
            new = copy.blocks[label]
            assert new is not blk and [str(s) for s in new.body] == text   # the same statements
            assert all(a is not b for a, b in zip(new.body, blk.body))     # ... as new objects
            assert all(v.scope is scope for v in _vars(new))               # variables point to the shared scope
    first, second = (set(map(id, c.blocks.values())) for _, c in copies)
    assert not first & second                                 # two inlinings never share blocks
    if kind == "overload":   # both call sites copy the one IR numba keeps: a memo kept across copies would alias
        assert copies[0][0].keys() == copies[1][0].keys()
        assert all(copies[0][0][k][0] is copies[1][0][k][0] for k in copies[0][0])
    assert disp(x, -1.0, 3.0) == CALLERS[kind](x, -1.0, 3.0)


def test_outside_a_package_compile_numba_copies_as_it_always_did(monkeypatch):
    x = np.array([0.5, -3.0, 2.0, 9.0])
    _package(_twice)(x, 0.0, 1.0)
    assert inline_closurecall.copy is _INLINER_COPY           # installed by that package compile
    copies = _copies(monkeypatch, lambda: _plain(_twice)(x, -1.0, 3.0))
    assert len(copies) == 2
    for source, copy in copies:
        assert len({id(b.scope) for b in copy.blocks.values()}) == len(source)   # numba's: a scope per block


@pytest.mark.parametrize("kind", sorted(CALLERS))
@given(values=st.lists(st.floats(-1e3, 1e3), min_size=0, max_size=8), a=st.floats(-10, 10), width=st.floats(0, 10))
def test_compiled_by_the_package_equals_python(kind, values, a, width):
    x = np.array(values, dtype=float)
    expect = CALLERS[kind](x, a, a + width)
    got = _COMPILED[kind](x, a, a + width)
    assert got == expect, (got, expect)


_COMPILED = {kind: _package(f) for kind, f in CALLERS.items()}


def test_nothing_is_held_after_a_compile():
    """The memo (and the copies it holds) is dropped when the outermost compile ends."""
    disp = _package(_twice)
    disp(np.ones(3), 0.0, 2.0)
    assert _INLINER_COPY.active == 0 and _INLINER_COPY._memo is None
    assert inline_closurecall.copy is _INLINER_COPY   # installed by the first package compile


@pytest.mark.parametrize("value", [ir.Loc("f.py", 3), [1, [2, 3]], {"a": (1, 2)}])
def test_from_any_other_caller_it_is_copy_deepcopy(value):
    """Outside ``copy_ir`` (here: a test function), even during a compile, a plain deep copy."""
    _INLINER_COPY.active += 1
    try:
        a, b = _INLINER_COPY.deepcopy(value), _INLINER_COPY.deepcopy(value)
        assert _INLINER_COPY._memo is None                    # no memo was started for these
    finally:
        _INLINER_COPY.active -= 1
        _INLINER_COPY.clear()
    assert a == value and a is not value and a is not b


def _not_copy_ir(the_ir):
    """Copies an IR's blocks one by one as ``copy_ir`` does (its argument's name too), under another name."""
    out = []
    for blk in the_ir.blocks.values():
        out.append(_INLINER_COPY.deepcopy(blk))
    return out


def test_only_numbas_copy_ir_shares_the_memo():
    """The same loop over an IR's blocks under another name, during a compile: numba's per-block copy."""
    from numba.core.compiler import run_frontend

    the_ir = run_frontend(_clip_sum)
    assert len(the_ir.blocks) > 2
    _INLINER_COPY.active += 1
    try:
        copies = _not_copy_ir(the_ir)
    finally:
        _INLINER_COPY.active -= 1
        _INLINER_COPY.clear()
    assert len({id(b.scope) for b in copies}) == len(copies)


def test_a_compile_that_fails_leaves_numba_copying_as_before(monkeypatch):
    """A typing error inside a package compile: the count of compiles in progress and the memo are back to
    nothing, and numba's own compile that follows copies block by block again."""
    def bad(x):
        return _inlined(x, 0.0, 1.0) + "text"

    with pytest.raises(numba.core.errors.TypingError):
        _package(bad)(np.ones(2))
    assert _INLINER_COPY.active == 0 and _INLINER_COPY._memo is None
    copies = _copies(monkeypatch, lambda: _plain(_twice)(np.ones(3), 0.0, 2.0))
    assert len(copies) == 2
    for source, copy in copies:
        assert len({id(b.scope) for b in copy.blocks.values()}) == len(source)
