"""Test configuration: float64 everywhere (gradient checks need it), XLA's backend
optimisation level 0 (compilation is most of the suite's time), a compilation cache shared by
the test files and the parallel workers of one run (several files compile the same models),
and the fixtures several files share (presets, jitted trim and linear models)."""

import atexit
import functools
import gc
import os
import shutil
import tempfile

import jax
import pytest

jax.config.update("jax_enable_x64", True)
# The suite's time is XLA compiling hundreds of different programs, each run a few times, and
# LLVM's optimisation of their machine code is a large part of each compilation. The tests
# compile at XLA's backend optimisation level 0: the same HLO programs (results equal to
# rounding), less optimised machine code. A given XLA_FLAGS is left as it is; the benchmarks
# and the library's users compile at XLA's defaults, except the programs the library itself
# compiles for time to answer (jaxheli._compile.FOR_TIME_TO_ANSWER).
os.environ.setdefault("XLA_FLAGS", "--xla_backend_optimization_level=0")
# Parallel workers share one accelerator, if there is one: none may take most of its memory.
os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
_cache = os.environ.get("JAXHELI_TEST_CACHE")
if not _cache:
    _cache = tempfile.mkdtemp(prefix="jaxheli-xla-cache-")
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
    # pytest-xdist's workers start after this file is imported in the controller: they
    # inherit the variable and so share one cache directory.
    os.environ["JAXHELI_TEST_CACHE"] = _cache
jax.config.update("jax_compilation_cache_dir", _cache)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker per usable core, at most 4 (each compiles its own copy of the
    shared fixtures, and holds 1-3 GB while it compiles)."""
    if hasattr(os, "sched_getaffinity"):  # Linux: the cores this process may use
        usable = len(os.sched_getaffinity(0))
    else:
        usable = os.cpu_count() or 1
    return max(1, min(usable, 4))


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Free every compiled program after each test file. XLA's CPU backend maps tens to
    thousands of memory regions per compiled executable, and a process may hold at most
    ``vm.max_map_count`` (65530 by default): a whole suite in one process passes that limit
    and LLVM aborts. A later file that needs a program again reads it from the compilation
    cache above."""
    yield
    from jaxheli.sweeps import _program

    _program._CACHE.clear()
    jax.clear_caches()
    gc.collect()


# ------------------------------------------------------------------------- shared fixtures
# Presets are immutable pytrees: one copy serves the whole session. The compiled functions are
# module-scoped, so that the fixture above frees their programs with the rest of each file's.


@pytest.fixture(scope="session")
def load_preset():
    """``load_preset(name)``: the preset helicopter ``name``, loaded once per session."""
    import jaxheli

    return functools.cache(jaxheli.presets.load)


@pytest.fixture(scope="session")
def hingeless(load_preset):
    """The ``generic_hingeless`` preset."""
    return load_preset("generic_hingeless")


@pytest.fixture(scope="module")
def trim_jit():
    """``jaxheli.trim`` (the full trim, six equations), jitted."""
    import jaxheli

    return jax.jit(jaxheli.trim)


@pytest.fixture(scope="module")
def symmetric_trim_jit():
    """``jaxheli.trim(..., lateral=False)`` (the symmetric trim of MODEL.md 6), jitted."""
    import jaxheli

    return jax.jit(functools.partial(jaxheli.trim, lateral=False))


@pytest.fixture(scope="module")
def longitudinal_jit():
    """``jaxheli.longitudinal``, jitted."""
    import jaxheli

    return jax.jit(jaxheli.longitudinal)


@pytest.fixture(scope="module")
def lateral_jit():
    """``jaxheli.linear.lateral``, jitted (``heading`` static)."""
    from jaxheli.linear import lateral

    return jax.jit(lateral, static_argnames="heading")


@pytest.fixture(scope="module")
def coupled_jit():
    """``jaxheli.linear.coupled``, jitted (``heading`` static)."""
    from jaxheli.linear import coupled

    return jax.jit(coupled, static_argnames="heading")


@pytest.fixture(scope="module")
def body_derivatives_jit():
    """``jaxheli.linear.body_derivatives``, jitted."""
    from jaxheli.linear import body_derivatives

    return jax.jit(body_derivatives)


@pytest.fixture(scope="module", params=[0.0, 40.0], ids=["hover", "40mps"])
def coupled_case(request, hingeless, coupled_jit):
    """``(helicopter, flight, coupled model)`` of ``generic_hingeless`` in hover and at 40 m/s."""
    import jaxheli

    flight = jaxheli.Flight(speed=request.param)
    return hingeless, flight, coupled_jit(hingeless, flight)
