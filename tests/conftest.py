import os

from hypothesis import HealthCheck, settings

# CI is deterministic (derandomize): a red CI run always reproduces; local runs explore new examples
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def pytest_configure(config):
    """A whole-suite run on pytest-xdist workers warms numba's disk cache first, in this process.

    Without it each worker compiles the loop for the combinations its tests meet, the same
    combination often on both workers at once; :func:`tvsmc.warm.warm` compiles each distinct
    combination of the built-in scenarios once, on all cores, before the workers start, into
    the cache they share (``NUMBA_CACHE_DIR``, else the package's ``__pycache__``). Only for a
    run of the whole suite (no paths given) on workers; a stamp makes it instant when the
    sources have not changed since; ``TVSMC_TEST_WARM=0`` turns it off.
    """
    from _pytest.config import Config

    if hasattr(config, "workerinput") or os.environ.get("TVSMC_TEST_WARM", "1") == "0":
        return
    workers = getattr(config.option, "numprocesses", None)
    if not workers or getattr(config, "args_source", None) != Config.ArgsSource.TESTPATHS:
        return
    import time

    from tvsmc.warm import warm

    t0 = time.perf_counter()
    out = warm(workers=os.cpu_count() or 1, step=False)  # the tests step two-link laws only: their workers compile those
    if not out["already_warm"]:
        print(f"\ntvsmc: warmed the numba cache: {out['combinations']} combinations in "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
