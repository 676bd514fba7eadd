"""One numba preset for the package, with a disk cache keyed to all of the package's sources.

numba keys a cached function to its own file only: a kernel in ``sim/kernel.py`` that inlines
a helper from ``hardware/encoder.py`` would load stale machine code from the cache after that
helper was edited. :func:`jit` compiles like ``numba.njit(cache=True, nogil=True,
error_model="numpy")`` but its cache entries carry a stamp of *every* ``.py`` file of the
package (a SHA-256 over their paths and contents), so any source change invalidates every
cached function at once. Entries go where numba would put them: ``NUMBA_CACHE_DIR`` if set,
else the ``__pycache__`` beside the source, else the user-wide numba cache directory.

Components dispatch through numba ``@overload`` on the *type* of their compiled model (a
:class:`typing.NamedTuple` class per component kind, see :func:`is_model`); unlike functions
passed as arguments, this keeps the disk cache valid across processes.

Wrappers: numba gives every compiled function a Python (CPython) wrapper and a C (cfunc)
wrapper, which compiled callers never use. The package's functions get no C wrapper (no kernel
is passed as a first-class function); a kernel only compiled code calls is marked
``@jit(inner=True)`` and gets no Python wrapper either. A call of such a kernel from Python
(a test, a notebook) goes to a twin compiled with its wrapper on first use, cached in files of
its own, so it works as before. A first ``simulate`` from an empty cache, run side by side with
the tree before (``benchmarks/bench_first_run.py --against``): two-link a median 0.86x the time
(8 pairs), UR5 0.86x (7 pairs); the loop's machine code is the same instructions.

Compiler flags: numba compares the flags of the compile in progress at every lookup of an
overload implementation, building a dict of all of its options each time; the package's
functions compile with flags that read their values once (:class:`_Flags`, with its figures).

Inlining: numba inlines a callee by deep-copying its IR block by block, each block's copy
copying the whole variable scope again; while a package function compiles, the blocks of one
callee are copied with one memo (:class:`_InlinerCopy`, with its figures).

What changes numba's state: the locator and the flags apply only to functions decorated with
:func:`jit`. The inliner's copy is the one thing replaced in numba itself (the ``copy`` module
its inliner module sees, at the first package compile, not at import): outside a package
compile (and of the functions compiled within one), and for any other caller, it is
``copy.deepcopy``.
"""

from __future__ import annotations

import contextlib
import copy as _copy_module
import functools
import hashlib
import itertools
import os
import pickle
import sys
from pathlib import Path

import numba
import numba.core.registry
from numba.core import types
from numba.core.caching import CompileResultCacheImpl, FunctionCache, IndexDataCacheFile, _CacheLocator
from numba.core.compiler import Flags
from numba.core.dispatcher import _FunctionCompiler
from numba.core.targetconfig import TargetConfig

__all__ = ["jit", "JIT_OPTIONS", "OVERLOAD", "OVERLOAD_OPTIONS", "overload_inline", "is_model", "package_stamp",
           "note_plugin", "plugin_sources"]

#: Options of every compiled function of the package. ``forceinline`` is set (False) so that
#: it is never inherited: numba gives a function compiled while a ``forceinline=True`` one
#: is being compiled that flag too, and the machine code of a shared helper would then depend
#: on which caller compiled it first. ``@jit(forceinline=True)`` marks a function itself only.
JIT_OPTIONS = {"nogil": True, "error_model": "numpy", "forceinline": False, "no_cfunc_wrapper": True}
#: The ``jit_options`` of a component implementation that is called, not inlined
#: (``@overload(f, jit_options=OVERLOAD_OPTIONS)``): only compiled code can call it, so it has
#: no wrappers.
OVERLOAD_OPTIONS = {"error_model": "numpy", "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
#: Keyword arguments of ``numba.extending.overload`` for component implementations written as raw
#: templates (``@overload(plant_accel, **OVERLOAD)``); the registry's own go through
#: :func:`overload_inline`, which compiles less. They are inlined into the caller (numba IR
#: inlining): a component's model is then read in the loop's own function, where the compiler
#: lifts the reads of its (loop-invariant) fields out of the loop. Called as separate
#: functions, each call would copy the model and update reference counts of its arrays, which
#: cost more than the two-link dynamics themselves.
#:
#: ``_dbg_optnone``: numba also compiles each such implementation on its own, once per
#: signature, only to check that it compiles (``_OverloadFunctionTemplate._build_impl``);
#: what the caller gets is its typed IR, and that machine code never runs, so LLVM need not
#: optimise it. It does not reach the functions the implementation calls (each compiles with
#: its own options) nor the caller the IR is inlined into.
OVERLOAD = {"jit_options": {**OVERLOAD_OPTIONS, "_dbg_optnone": True}, "inline": "always"}

_PACKAGE_DIR = Path(__file__).resolve().parent


def overload_inline(stub, typer) -> None:
    """``numba.extending.overload(stub, strict=False, **OVERLOAD)(typer)``, with less compiling.

    ``typer(*argument_types)`` returns the implementation (a plain Python function) for those
    types, or None. How the registry turns a component's functions into the loop's
    (:func:`tvsmc.register`). Two things numba's template for an inlined overload
    (``_OverloadFunctionTemplate``) does that buy nothing here are left out:

    * it types the implementation again (its untyped passes and whole type inference) *every
      time* the call is resolved, and type inference resolves each call again in every round of
      its propagation, until no type changes: up to 20 times for a call in the loop, and as
      often for the inlined calls inside that implementation. The signature depends only on the
      argument types (numba keeps the typed IR it inlines keyed by them,
      ``_inline_overloads[args]``), so here it is found once per argument types;
    * it compiles the implementation on its own, once per signature, to machine code that
      never runs (the caller inlines its typed IR): here its dispatcher never compiles. A
      typing error in it is still reported, by its type inference.

    A first two-link ``simulate`` from an empty cache, in one slow phase of the machine:
    26.2-27.4 s with numba's template, 20.9-21.3 s with the first change, 15.9-16.5 s with both;
    a first UR5 ``simulate`` 42.0 -> 29.3 s for the second (``benchmarks/bench_first_run.py``
    times them). The template is still numba's own
    (``make_overload_template``), registered as ``overload`` registers it: only these
    templates change, nothing global. An implementation must not use ``numba.literally``
    (that needs the dispatcher to compile); none of the registry's roles takes a literal.
    """
    from numba.core import extending
    from numba.core.typing.templates import infer_global, make_overload_template

    opts = {**extending._overload_default_jit_options, **OVERLOAD_OPTIONS}
    base = make_overload_template(stub, typer, opts, False, OVERLOAD["inline"])

    def generic(self, args, kws):
        key = (self.context, tuple(args), tuple(kws.items()))
        memo = type(self)._signatures
        if key not in memo:
            memo[key] = base.generic(self, args, kws)
        return memo[key]

    def _get_jit_decorator(self):
        jitter = base._get_jit_decorator(self)

        def typing_only(**options):
            def wrap(pyfunc):
                disp = jitter(**options)(pyfunc)
                disp._can_compile = False   # typed (numba types its IR for the caller), never compiled alone
                return disp
            return wrap
        return typing_only

    template = type(base)(base.__name__, (base,), {"generic": generic, "_signatures": {},
                                                   "_get_jit_decorator": _get_jit_decorator})
    extending.infer(template)
    infer_global(stub, types.Function(template))


@functools.lru_cache(maxsize=None)
def package_stamp() -> str:
    """SHA-256 over the relative paths and contents of every ``.py`` file of the package.

    Computed once per process (the sources of a running process do not change under it).
    """
    h = hashlib.sha256()
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE_DIR)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


class _PackageLocator(_CacheLocator):
    """numba cache locator whose source stamp is :func:`package_stamp`."""

    def __init__(self, py_func, py_file: str, cache_path: str):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = cache_path

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self):
        return package_stamp()

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not os.path.exists(py_file):
            return None
        candidates = []
        if numba.config.CACHE_DIR:
            candidates.append(os.path.join(numba.config.CACHE_DIR, cls.get_suitable_cache_subpath(py_file)))
        candidates.append(os.path.join(os.path.dirname(py_file), "__pycache__"))
        from numba.misc.appdirs import AppDirs

        user = AppDirs(appname="numba", appauthor=False).user_cache_dir
        candidates.append(os.path.join(user, cls.get_suitable_cache_subpath(py_file)))
        for path in candidates:
            self = cls(py_func, py_file, path)
            try:
                self.ensure_cache_path()
            except OSError:
                continue
            return self
        return None


class _PackageCacheImpl(CompileResultCacheImpl):
    _locator_classes = [_PackageLocator]


class _SafeIndex(IndexDataCacheFile):
    """numba's index of a function's cache files, safe to share between processes.

    * Entries may name classes this process cannot import (another process's plug-in): the
      index then reads as empty (a miss, recompiled), never as an error.
    * Saves from several processes at once (the test workers, ``tvsmc warm``'s processes, a
      sweep's workers) keep every entry with its own machine code. numba's own save reads the
      index, takes the first data-file number it does not list and writes both files, unlocked:
      two processes saving two signatures at once take the same number, and the index can end
      up naming one signature's file while the file holds the other's machine code. A process
      that loads it runs code compiled for other types (seen in the suite: the release of a
      GSMC stepper's context ran the fixed-time law's code, a segmentation fault). Here a save
      holds an exclusive lock on the index (:func:`_locked`) from reading it to writing it, and
      writes the data file before the index that names it.
    * Each data file holds the package's source stamp and its entry's whole index key beside the
      machine code, and a load compares them with the index's own (argument types, CPU,
      bytecode, plug-in digests): a file mixed up by another writer (where no lock could be
      taken), or rewritten by a process with other sources between this one's reads of the
      index and of the file, is a miss, recompiled, never run.
    """

    _KEYED = "tvsmc-keyed-entry-1"   # first item of a data file written by this class

    def _load_index(self):
        try:
            return super()._load_index()
        except (ImportError, AttributeError, EOFError, TypeError, pickle.UnpicklingError):
            return {}

    def save(self, key, data):
        with _locked(self._index_path + ".lock"):
            overloads = self._load_index()
            name = overloads.get(key)
            if name is None:
                taken = set(overloads.values())
                name = next(n for n in map(self._data_name, itertools.count(1)) if n not in taken)
                overloads[key] = name
            self._save_data(name, (self._KEYED, self._source_stamp, key, data))
            self._save_index(overloads)

    def load(self, key):
        data = super().load(key)
        if (isinstance(data, tuple) and len(data) == 4 and data[0] == self._KEYED
                and data[1] == self._source_stamp and data[2] == key):
            return data[3]
        return None   # no entry, or a file that holds another entry (or was not written by this class)


@contextlib.contextmanager
def _locked(path: str):
    """An exclusive ``flock`` on the file ``path`` (created if missing) for the ``with`` body.

    Where no lock can be had (no ``fcntl``: not POSIX; a file that cannot be opened; a file
    system without ``flock``, e.g. NFS without its lock daemon), the body runs unlocked: entries
    may then be lost (misses), and the key check of :meth:`_SafeIndex.load` still keeps a
    mixed-up file from running.
    """
    try:
        import fcntl
        f = open(path, "ab")
    except (ImportError, OSError):
        yield
        return
    with f:   # closing the file releases the lock
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        except OSError:
            pass   # a file system without flock: unlocked
        yield


class _PackageCache(FunctionCache):
    """numba's function cache with the package's stamp; machine code specialised to plug-in
    components (from outside the package) goes to an index of its own per set of plug-in files,
    keyed to their contents, so it is never stale and never disturbs the package's own index."""

    _impl_class = _PackageCacheImpl

    def __init__(self, py_func):
        super().__init__(py_func)
        self._stamp = self._impl.locator.get_source_stamp()
        self._cache_file = _SafeIndex(cache_path=self._cache_path, filename_base=self._impl.filename_base,
                                      source_stamp=self._stamp)
        self._plugin_files = {}

    def _file_for(self, sig):
        ext = plugin_sources(sig)
        if not ext:
            return self._cache_file
        tag = hashlib.sha256("\0".join(path for path, _ in ext).encode()).hexdigest()[:12]
        f = self._plugin_files.get(tag)
        if f is None:
            f = _SafeIndex(cache_path=self._cache_path, filename_base=f"{self._impl.filename_base}-plugin-{tag}",
                           source_stamp=self._stamp)
            self._plugin_files[tag] = f
        return f

    def _index_key(self, sig, codegen):
        # a component registered from outside the package (a user's own law in their module) is
        # compiled into this function; its file is not part of package_stamp(), so its digest
        # joins the key of this signature: an edited plug-in is a miss, never a stale hit
        return (*super()._index_key(sig, codegen), tuple(d for _, d in plugin_sources(sig)))

    @staticmethod
    def _uncachable(sig) -> bool:
        return any(d == "" for _, d in plugin_sources(sig))   # a plug-in without a source file

    def _load_overload(self, sig, target_context):
        if not self._enabled or self._uncachable(sig):
            return None
        key = self._index_key(sig, target_context.codegen())
        data = self._file_for(sig).load(key)
        return None if data is None else self._impl.rebuild(target_context, data)

    def _save_overload(self, sig, data):
        if not self._enabled or not self._impl.check_cachable(data) or self._uncachable(sig):
            return
        self._impl.locator.ensure_cache_path()
        key = self._index_key(sig, data.codegen)
        self._file_for(sig).save(key, self._impl.reduce(data))


# --------------------------------------------------------------------------- plug-in components
_PLUGINS: dict = {}   # compiled-model class of a component from outside the package -> its source file (or None)


def note_plugin(model_cls, source) -> None:
    """Record that ``model_cls`` belongs to a component defined outside the package, in the file
    ``source`` (None where there is none); called by :func:`tvsmc.register`."""
    _PLUGINS[model_cls] = source


def plugin_sources(sig) -> tuple:
    """(path, SHA-256 digest) of the files of the plug-in components in a numba signature.

    Machine code compiled for a component defined outside the package is keyed to that
    component's file, so an edit to the file is a cache miss, never a stale hit. A component
    defined where there is no file has the digest ``""``: its machine code is not cached at all.
    """
    if not _PLUGINS:
        return ()
    found: set = set()
    _walk(sig, found, set())
    return tuple((str(p), hashlib.sha256(p.read_bytes()).hexdigest() if p is not None and p.is_file() else "")
                 for p in sorted(found, key=str))


def _walk(ty, found: set, seen: set) -> None:
    if id(ty) in seen:
        return
    seen.add(id(ty))
    cls = getattr(ty, "instance_class", None)
    if cls is not None and cls in _PLUGINS:
        found.add(_PLUGINS[cls])
    if isinstance(ty, (tuple, list)):
        for t in ty:
            _walk(t, found, seen)
        return
    for attr in ("types", "args"):
        sub = getattr(ty, attr, None)
        if isinstance(sub, (tuple, list)):
            for t in sub:
                _walk(t, found, seen)
    dtype = getattr(ty, "dtype", None)
    if dtype is not None and not isinstance(dtype, (str, int)):
        _walk(dtype, found, seen)


class _TwinLocator(_PackageLocator):
    """The cache files of an inner function's twin (compiled with its Python wrapper) are its own."""

    def get_disambiguator(self) -> str:
        return f"{self._lineno}-py"


class _TwinCacheImpl(CompileResultCacheImpl):
    _locator_classes = [_TwinLocator]


class _TwinCache(_PackageCache):
    _impl_class = _TwinCacheImpl


class _InnerDispatcher(numba.core.registry.CPUDispatcher):
    """A dispatcher compiled for callers in compiled code only: no Python wrapper.

    A call from Python goes to a twin of the same function, compiled (and cached) with its
    wrapper on first use, so such a call still works (tests call the kernels directly)."""

    _twin = None

    def __call__(self, *args, **kws):
        if self._twin is None:
            self._twin = _dispatcher(self.py_func, self._tvsmc_options, _TwinCache)
        return self._twin(*args, **kws)


class _Flags(Flags):
    """numba's compiler flags, with their values read once instead of at every comparison.

    numba keys its cache of overload implementations by the flags of the compile in progress
    (``_OverloadFunctionTemplate._get_impl``); each lookup hashes them and compares them with the
    key's, and each of those builds a dict of all of numba's options by property access. A
    first two-link ``simulate`` looks up 14,704 times, for which numba's flags built that dict
    55,200-55,900 times (the count moves with the order of type inference). With these flags,
    46 are built, and 715 more in numba's own compiles. The lookups took 1.8-2.3 s, and
    1.1-1.3 s with these flags; a first UR5 run makes 27,637 lookups, 3.1-3.4 s -> 1.5-1.6 s
    (``benchmarks/bench_first_run.py --lookups``).

    The same options, the same values, the same equality and hash as
    :class:`numba.core.compiler.Flags` (which they compare equal to); any change of a value drops
    the memo. numba's own class is untouched: only the package's dispatchers compile with these
    (:class:`_Compiler`).
    """

    __slots__ = ("_memo",)
    _HASH = hash(tuple(sorted(Flags.options)))   # Flags.__hash__: the sorted option names

    def __setattr__(self, name, value):
        object.__setattr__(self, "_memo", None)
        super().__setattr__(name, value)

    def __delattr__(self, name):
        object.__setattr__(self, "_memo", None)
        super().__delattr__(name)

    def discard(self, name):
        object.__setattr__(self, "_memo", None)
        super().discard(name)

    def _values_memo(self) -> dict:
        memo = getattr(self, "_memo", None)
        if memo is None:
            memo = {k: getattr(self, k) for k in self.options}
            object.__setattr__(self, "_memo", memo)
        return memo

    def values(self):
        return dict(self._values_memo())

    def __eq__(self, other):
        if isinstance(other, _Flags):
            return self._values_memo() == other._values_memo()
        if isinstance(other, TargetConfig):
            return self._values_memo() == other.values()
        return NotImplemented

    def __hash__(self):
        return self._HASH


class _InlinerCopy:
    """The ``copy`` module as numba's IR inliner sees it: during a package compile, the blocks of
    one callee's IR are deep-copied with one memo.

    numba inlines a callee (an ``@overload(..., inline="always")`` implementation, a
    ``jit(inline="always")`` function) by copying its IR block by block
    (``numba.core.inline_closurecall.InlineWorker.inline_ir``, its inner ``copy_ir``:
    ``copy.deepcopy(block)`` for each block, twice per call site). All blocks share one variable
    scope, and every variable points to it, so each block's copy copies the whole scope again:
    the cost grows with blocks x variables. Called from ``copy_ir`` while a package function
    compiles, :meth:`deepcopy` copies the blocks of one ``copy_ir`` call with a memo they
    share: the scope, and anything else the blocks share, is copied once and shared in the copy
    as in the original (what ``copy.deepcopy`` of all the blocks at once gives). numba then
    points every inlined block at the caller's scope. A new memo starts with the first block of
    each ``copy_ir`` call, so two copies of one callee (two call sites) never share an object.
    From any other caller, or outside a package compile, it is ``copy.deepcopy`` itself; a
    function of numba's (or a user's) compiled *during* a package compile, because the package
    function calls it, is copied this way too. In a first two-link ``simulate`` the
    inliner's 418 block copies took 0.77 s of 11.1 s, and take 0.29-0.34 s (UR5: 398 copies,
    0.91 -> 0.31-0.33 s of 17.7 s; ``benchmarks/bench_first_run.py --inliner``); the loop's machine
    code is the same instructions.
    """

    def __init__(self):
        self.active = 0          # package compiles in progress (numba's compiler lock: one thread)
        self._memo = None        # the memo of the copy_ir call in progress (or the last one)

    def __getattr__(self, name):     # copy.copy, copy.Error, ...: the module's own
        return getattr(_copy_module, name)

    def deepcopy(self, x, memo=None):
        if self.active and memo is None:
            frame = sys._getframe(1)
            the_ir = frame.f_locals.get("the_ir") if frame.f_code.co_name == "copy_ir" else None
            blocks = getattr(the_ir, "blocks", None)
            if isinstance(blocks, dict) and blocks:
                if self._memo is None or x is next(iter(blocks.values())):  # copy_ir starts with the first block
                    self._memo = {}
                return _copy_module.deepcopy(x, self._memo)
        return _copy_module.deepcopy(x, memo)

    def clear(self):
        self._memo = None


_INLINER_COPY = _InlinerCopy()


def _install_inliner_copy() -> None:
    """Point numba's inliner at :data:`_INLINER_COPY` (once, at the first package compile; it
    is ``copy`` itself outside package compiles). Left alone if something else replaced it."""
    from numba.core import inline_closurecall

    if inline_closurecall.copy is _copy_module:
        inline_closurecall.copy = _INLINER_COPY


class _Compiler(_FunctionCompiler):
    """numba's function compiler, compiling with :class:`_Flags` (through its hook for the flags)
    and with :class:`_InlinerCopy` copying the IR it inlines."""

    def _customize_flags(self, flags):
        return _Flags(super()._customize_flags(flags))

    def _compile_core(self, args, return_type):
        _install_inliner_copy()
        _INLINER_COPY.active += 1
        try:
            return super()._compile_core(args, return_type)
        finally:
            _INLINER_COPY.active -= 1
            if not _INLINER_COPY.active:
                _INLINER_COPY.clear()


def _dispatcher(f, options: dict, cache_class=_PackageCache):
    """``numba.njit(**options)(f)`` with its disk cache keyed to the package (``cache_class``)."""
    disp = numba.njit(**{**options, "cache": False})(f)
    disp._cache = cache_class(disp.py_func)  # what Dispatcher.enable_caching does, with our locator
    disp._compiler.__class__ = _Compiler
    return disp


def jit(fn=None, *, inner=False, **options):
    """``numba.njit`` with the package's options and a cache keyed to all package sources.

    Use as ``@jit`` or ``@jit(fastmath=False)``; ``options`` override :data:`JIT_OPTIONS`.
    ``inner=True``: a function only compiled code calls; its machine code has no Python wrapper
    (a call from Python compiles a twin with one).
    """
    def wrap(f):
        opts = {**JIT_OPTIONS, **options}
        disp = _dispatcher(f, {**opts, **({"no_cpython_wrapper": True} if inner else {})})
        if inner:
            disp.__class__ = _InnerDispatcher
            disp._tvsmc_options = opts
        return disp

    return wrap if fn is None else wrap(fn)


def is_model(ty, cls) -> bool:
    """Whether the numba type ``ty`` is an instance of the NamedTuple class ``cls``.

    Used in ``@overload`` templates to pick a component's implementation.
    """
    return isinstance(ty, types.BaseNamedTuple) and ty.instance_class is cls
