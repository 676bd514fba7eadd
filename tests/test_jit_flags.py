"""``tvsmc._jit._Flags``: numba's compiler flags with their values read once, equal to numba's own.

numba looks its overload implementations up by the flags of the compile in progress, so the
package's flags must compare and hash exactly as :class:`numba.core.compiler.Flags` do, for any
values, and must never answer with values from before a change. The reference is numba's own
class (its ``values()``, ``==`` and ``hash``), not the memo under test.
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba.core.caching import NullCache
from numba.core.compiler import Flags
from numba.core.targetconfig import ConfigStack
from numba.extending import overload

from tvsmc._jit import _Flags, jit

#: numba's boolean options: any subset may be set, to either value
BOOLS = sorted(name for name, opt in Flags.options.items() if isinstance(opt.default, bool))
settings = st.dictionaries(st.sampled_from(BOOLS), st.booleans(), max_size=12)


def _numba(values: dict) -> Flags:
    f = Flags()
    for name, v in values.items():
        setattr(f, name, v)
    return f


@given(settings)
def test_equal_to_numbas_flags_with_the_same_values(values):
    ref = _numba(values)
    ours = _Flags(ref)
    assert ours.values() == ref.values()
    assert ours == ref and ref == ours
    assert hash(ours) == hash(ref)
    assert {ref: 1}[ours] == 1  # a lookup keyed by numba's flags finds ours, as numba's cache needs
    assert ours.copy() == ref and type(ours.copy()) is _Flags


@given(settings, st.sampled_from(BOOLS))
def test_a_change_after_a_read_is_seen(values, name):
    ref = _numba(values)
    ours = _Flags(ref)
    before = ours.values()                      # the memo is filled
    flipped = not getattr(ref, name)
    setattr(ours, name, flipped)
    assert ours.values()[name] is flipped
    assert ours != ref
    assert ours == _numba({**values, name: flipped})
    ours.values()
    delattr(ours, name)
    assert ours.values()[name] == Flags.options[name].default
    setattr(ours, name, flipped)
    ours.values()
    ours.discard(name)
    assert ours.values()[name] == Flags.options[name].default
    assert before == ref.values()               # what was handed out earlier was a copy


def test_values_hands_out_a_copy():
    ours = _Flags(_numba({"nrt": True}))
    ours.values()["nrt"] = False
    assert ours.values()["nrt"] is True and ours.nrt is True


def _probe():
    pass


_SEEN = []


@overload(_probe)
def _probe_typer():
    _SEEN.append(type(ConfigStack.top_or_none()))  # the flags of the compile that types this call
    return lambda: 7


def test_the_package_compiles_with_these_flags():
    @jit
    def caller():
        return _probe()

    caller._cache = NullCache()  # compiled here, not loaded from the disk cache: the typer must run
    assert caller() == 7
    assert _SEEN and _SEEN[-1] is _Flags


@pytest.mark.parametrize("other", [None, 3, "nrt"])
def test_not_equal_to_what_is_not_flags(other):
    assert _Flags() != other
