"""Processes that share one disk cache and save to it at once (test workers, ``tvsmc warm``, sweeps).

Reproduced before the fix (a clean-clone CI run, 2026-12-24): numba saves a cache entry by
reading the function's index, taking the first data-file number the index does not list, and
writing both files, with no lock. Two test workers saved the stepper's ``_free_context`` for two
laws at once; the index named the GSMC signature's file ``.5.nbc`` while that file held the
fixed-time law's machine code. Every later process that released a GSMC stepper ran it and died
of a segmentation fault (``tests/test_stepper.py``, in both workers, reproducible from that cache).

Each check here runs in new processes on a cache of its own, with a plug-in function (a module
in ``tmp_path`` using the package's ``jit``, so the package's cache index), and counts numba's
own cache statistics (``stats.cache_hits`` / ``cache_misses``) in a fresh process.
"""

from __future__ import annotations

import glob
import os
import pickle
import subprocess
import sys
import time

from numba.core import types
from numba.core.serialize import dumps

MODULE = '''
from tvsmc._jit import jit


@jit
def scale(x):
    return 2 * x


@jit
def weighted(xs):
    """sum of xs, times the tuple's length: one signature (and machine code) per length and type"""
    s = 0.0
    for x in xs:
        s += x
    return s * len(xs)
'''

ARGS = """
def args(kind, lengths=range(1, 11)):
    if kind == "int":
        return [tuple(range(3, 3 + k)) for k in lengths]
    return [tuple(i + 0.25 for i in range(k)) for k in lengths]


def expected(xs):
    return float(sum(xs)) * len(xs)
"""

# a writer: compiles its signatures, starting at a given wall-clock time; every write of an index
# or a data file waits first (0.1 s, 0.2 s), so each save's read-modify-write window is wide open
# to the other writer's, whichever file a save writes first
WRITER = """
import sys, time
import numba.core.caching as caching
def slow(write, pause):
    def slowed(self, *args):
        time.sleep(pause)
        write(self, *args)
    return slowed
caching.IndexDataCacheFile._save_index = slow(caching.IndexDataCacheFile._save_index, 0.1)
caching.IndexDataCacheFile._save_data = slow(caching.IndexDataCacheFile._save_data, 0.2)
sys.path.insert(0, sys.argv[1])
import plug, plugargs
start = float(sys.argv[3])
while time.time() < start:
    time.sleep(0.002)
t0 = time.time()
for xs in plugargs.args(sys.argv[2]):
    assert plug.weighted(xs) == plugargs.expected(xs)
print(sum(plug.weighted.stats.cache_misses.values()), t0, time.time())
"""

# a reader: every signature of both kinds, its result, and numba's hits and misses
READER = """
import sys
sys.path.insert(0, sys.argv[1])
import plug, plugargs
wrong = [xs for kind in ("int", "float") for xs in plugargs.args(kind) if plug.weighted(xs) != plugargs.expected(xs)]
st = plug.weighted.stats
print(len(wrong), sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""

N_SIGS = 20   # 10 lengths x 2 element types


def _setup(tmp_path):
    (tmp_path / "plug.py").write_text(MODULE)
    (tmp_path / "plugargs.py").write_text(ARGS)
    cache = tmp_path / "cache"
    cache.mkdir()
    return dict(os.environ, NUMBA_CACHE_DIR=str(cache)), cache


def _read(tmp_path, env):
    out = subprocess.run([sys.executable, "-c", READER, str(tmp_path)], env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    wrong, hits, misses = map(int, out.stdout.split())
    return wrong, hits, misses


def _index(cache):
    (path,) = glob.glob(str(cache / "**" / "plug.weighted-*.nbi"), recursive=True)
    with open(path, "rb") as f:
        version = pickle.load(f)
        stamp, overloads = pickle.loads(f.read())
    return path, version, stamp, overloads


def _signature_in(payload):
    """The numba ``Signature`` a cache file's payload (nested tuples) holds: its compile result's."""
    for x in payload:
        if type(x).__name__ == "Signature":
            return x
        if isinstance(x, tuple) and (found := _signature_in(x)) is not None:
            return found
    return None


def test_two_processes_saving_at_once_keep_every_entry_with_its_own_machine_code(tmp_path):
    env, cache = _setup(tmp_path)
    start = f"{time.time() + 4.0:.3f}"   # both writers are past their imports by then
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path), kind, start], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for kind in ("int", "float")]
    spans = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        misses, t0, t1 = out.split()
        assert int(misses) == N_SIGS // 2   # each writer compiled (and saved) all of its own
        spans.append((float(t0), float(t1)))
    assert max(t0 for t0, _ in spans) < min(t1 for _, t1 in spans)   # they did save at the same time
    _, _, _, overloads = _index(cache)
    assert len(overloads) == N_SIGS and len(set(overloads.values())) == N_SIGS   # none lost, no file shared
    wrong, hits, misses = _read(tmp_path, env)
    assert (wrong, hits, misses) == (0, N_SIGS, 0)


def test_an_entry_whose_file_holds_another_signatures_code_is_a_miss_not_run(tmp_path, monkeypatch):
    """The index left by numba's race, made by hand: two entries' file names swapped."""
    env, cache = _setup(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))   # the cache files name the module plug
    assert _read(tmp_path, env) == (0, 0, N_SIGS)   # compiles and saves all 20
    path, version, stamp, overloads = _index(cache)
    k1 = next(k for k in overloads if k[0] == (types.UniTuple(types.int64, 3),))
    k2 = next(k for k in overloads if k[0] == (types.UniTuple(types.float64, 3),))
    overloads[k1], overloads[k2] = overloads[k2], overloads[k1]
    with open(path, "wb") as f:
        pickle.dump(version, f, protocol=-1)
        f.write(dumps((stamp, overloads)))
    # the files really are mixed up: the one the index names for the int tuple holds the float code
    with open(os.path.join(os.path.dirname(path), overloads[k1]), "rb") as f:
        held = _signature_in(pickle.load(f))
    assert tuple(held.args) == tuple(k2[0]) != tuple(k1[0])
    # the swapped two are recompiled (the right results), the other 18 load
    assert _read(tmp_path, env) == (0, N_SIGS - 2, 2)


# explicit signatures of every form numba's compile takes, in a process that may make flock fail
EXPLICIT = """
import errno, fcntl, sys
if sys.argv[2] == "no-flock":
    def refuse(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")
    fcntl.flock = refuse
from numba.core import types
sys.path.insert(0, sys.argv[1])
import plug
plug.scale.compile("float64(float64)")
plug.scale.compile(types.int64(types.int64))
plug.scale.compile((types.complex128,))
assert plug.scale(1.5) == 3.0 and plug.scale(2) == 4 and plug.scale(1j) == 2j
st = plug.scale.stats
print(sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""


def _explicit(tmp_path, env, flock):
    out = subprocess.run([sys.executable, "-c", EXPLICIT, str(tmp_path), flock], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return tuple(map(int, out.stdout.split()))


def test_signatures_given_as_a_string_a_signature_or_a_tuple_hit_in_the_next_process(tmp_path):
    env, _ = _setup(tmp_path)
    assert _explicit(tmp_path, env, "flock") == (0, 3)
    assert _explicit(tmp_path, env, "flock") == (3, 0)


def test_a_file_system_without_flock_still_saves_and_loads(tmp_path):
    """flock failing (ENOLCK: NFS without its lock daemon) costs the lock, not the cache or the call."""
    env, _ = _setup(tmp_path)
    assert _explicit(tmp_path, env, "no-flock") == (0, 3)
    assert _explicit(tmp_path, env, "no-flock") == (3, 0)


def test_a_file_rewritten_by_a_process_with_other_sources_is_a_miss(tmp_path, monkeypatch):
    """The index read by this process names a file that a process with other package sources
    (another checkout on the same cache) rewrote for the same key: its code may inline other
    helpers, so it is recompiled, not run."""
    env, cache = _setup(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert _read(tmp_path, env) == (0, 0, N_SIGS)
    path, _, stamp, overloads = _index(cache)
    k = next(k for k in overloads if k[0] == (types.UniTuple(types.float64, 4),))
    data_path = os.path.join(os.path.dirname(path), overloads[k])
    with open(data_path, "rb") as f:
        held = pickle.load(f)
    assert stamp in held   # the file carries the sources' stamp of the process that wrote it
    with open(data_path, "wb") as f:
        f.write(dumps(tuple("0" * len(stamp) if x == stamp else x for x in held)))
    assert _read(tmp_path, env) == (0, N_SIGS - 1, 1)
