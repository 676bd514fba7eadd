"""Start-up: ``import tvsmc`` imports no numba, and importing a module compiles nothing.

Issue 14 item 10: nothing is compiled at import time (the forcing package used to build numba
ufuncs when it was imported: 1.4 s cold). The timings are in ``benchmarks/bench_startup.py``;
these tests check the behaviour the timings rest on, in fresh interpreters.
"""

import subprocess
import sys

import pytest


def _run(code: str) -> str:
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return p.stdout.strip()


def test_import_tvsmc_imports_neither_numba_nor_scipy():
    out = _run("import sys, tvsmc; print(sorted(m for m in ('numba', 'scipy', 'matplotlib') if m in sys.modules))")
    assert out == "[]"


def test_lazy_names_resolve_to_their_definitions():
    out = _run(
        "import tvsmc\n"
        "from tvsmc.sim.simulate import simulate\n"
        "from tvsmc.forcing.time_varying import TimeVaryingForcing\n"
        "print(tvsmc.simulate is simulate, tvsmc.TimeVaryingForcing is TimeVaryingForcing,\n"
        "      all(hasattr(tvsmc, n) for n in tvsmc.__all__), callable(tvsmc.experiment_config.load_scenario))")
    assert out == "True True True True"


def test_unknown_attribute_is_an_attribute_error():
    import tvsmc

    with pytest.raises(AttributeError, match="no_such_name"):
        tvsmc.no_such_name  # noqa: B018


@pytest.mark.parametrize("module", ["tvsmc.forcing", "tvsmc.control", "tvsmc.sim", "tvsmc.metrics"])
def test_importing_compiles_nothing(module):
    # every numba dispatcher reachable from the package's modules has no compiled signature yet
    code = (
        "import importlib, sys\n"
        f"importlib.import_module({module!r})\n"
        "from numba.core.registry import CPUDispatcher\n"
        "from numba.np.ufunc.ufunc_base import UfuncBase\n"
        "compiled = []\n"
        "for name, mod in list(sys.modules.items()):\n"
        "    if not name.startswith('tvsmc'):\n"
        "        continue\n"
        "    for attr, obj in vars(mod).items():\n"
        "        if isinstance(obj, CPUDispatcher) and obj.signatures:\n"
        "            compiled.append(f'{name}.{attr}')\n"
        "        if isinstance(obj, UfuncBase) and obj.types:  # a numba ufunc, built for its signatures\n"
        "            compiled.append(f'{name}.{attr} (ufunc)')\n"
        "print(compiled)")
    assert _run(code) == "[]"


def test_every_module_defines_the_names_of_its_all():
    """``from tvsmc.x import *`` works for every module: each name of a module's ``__all__`` is defined (directly or
    by the module's lazy ``__getattr__``). A module needing an optional extra that is not installed is left out."""
    import importlib
    import pkgutil

    import tvsmc

    missing, checked = {}, 0
    for info in pkgutil.walk_packages(tvsmc.__path__, "tvsmc."):
        if info.name.endswith(".__main__"):   # runs the command line
            continue
        try:
            mod = importlib.import_module(info.name)
        except ModuleNotFoundError as exc:
            if exc.name and not exc.name.startswith("tvsmc"):
                continue
            raise
        names = getattr(mod, "__all__", ())
        checked += bool(names)
        gone = [n for n in names if not hasattr(mod, n)]
        if gone:
            missing[info.name] = gone
    assert checked > 40 and not missing, missing
