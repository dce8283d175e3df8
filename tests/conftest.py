"""Test configuration: float64 everywhere (gradient checks need it), and a compilation cache
shared by the test files of one run (several files compile the same models)."""

import atexit
import gc
import os
import shutil
import tempfile

import jax
import pytest

jax.config.update("jax_enable_x64", True)
_cache = os.environ.get("JAXHELI_TEST_CACHE")
if not _cache:
    _cache = tempfile.mkdtemp(prefix="jaxheli-xla-cache-")
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
jax.config.update("jax_compilation_cache_dir", _cache)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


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
