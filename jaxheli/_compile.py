"""Public functions that compile themselves, once per model structure.

Called eagerly from Python, a function such as :func:`jaxheli.longitudinal` would otherwise run
op by op: every Newton iteration of the trim, every inner inflow solve and every closed form is
dispatched separately, which is seconds a call. :func:`self_compiling` wraps it so that an eager
call runs a jitted program instead, compiled once per *structure* of its arguments (the pytree
shapes, dtypes and static fields such as blade count, rotation direction and which parts exist)
and reused for every helicopter and flight condition of that structure: every float leaf is a
runtime argument, never a constant baked into the program.

Inside a transformation (the user's own ``jit``, ``vmap``, ``grad``) the jitted function composes
as any ``jax.jit`` function does: under ``grad`` its derivative program is compiled and cached
once too (an eager ``jax.grad`` of a design objective would otherwise differentiate op by op),
and inside the user's ``jit`` it is traced once per structure however often it is called.

A helicopter's ``name`` is static metadata that no result depends on; it is blanked before the
call so that two helicopters that differ only in name (a user TOML of the same layout as a
preset) share a program.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np

from jaxheli import pytree

__all__ = [
    "announce_compilations",
    "compilation_count",
    "default_cache_dir",
    "enable_compilation_cache",
    "self_compiling",
]

# Every self-compiling function, by its qualified name (what compilation_count reads).
_REGISTRY: dict[str, Any] = {}


def _unnamed(value: Any) -> Any:
    # Imported here: the eigenvalue layer uses this module and must not load the model with it.
    from jaxheli.model import Helicopter

    if isinstance(value, Helicopter) and value.name != "":
        return pytree.replace(value, name="")
    return value


def _structure(args: tuple, kwargs: dict) -> tuple:
    leaves, treedef = jax.tree_util.tree_flatten((args, kwargs))
    avals = tuple((np.shape(x), np.result_type(x).str, isinstance(x, float)) for x in leaves)
    return treedef, avals


_ANNOUNCE = False


def announce_compilations(on: bool) -> None:
    """Say on stderr when a self-compiling function compiles a new program (the CLI's choice)."""
    global _ANNOUNCE
    _ANNOUNCE = bool(on)


def self_compiling[F: Callable[..., Any]](
    fn: F, *, static_argnames: tuple[str, ...] = (), label: str | None = None
) -> F:
    """``fn`` that runs as one cached jitted program when called on concrete arrays.

    Args:
      fn: a pure function of pytrees (helicopter, flight condition, trim, arrays).
      static_argnames: keyword arguments that select a different program (``lateral=``,
        ``heading=``, ``method=``...); they must be hashable.
      label: what the compilation note calls the program (default ``fn``'s name).

    Returns:
      A function with ``fn``'s signature, docstring and results; ``.plain`` is ``fn`` itself.
    """
    jitted = jax.jit(fn, static_argnames=static_argnames)
    label = label or fn.__name__
    seen: set = set()

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        args = tuple(_unnamed(a) for a in args)
        kwargs = {k: _unnamed(v) for k, v in kwargs.items()}
        if _ANNOUNCE:
            key = _structure(args, kwargs)
            if key not in seen:
                seen.add(key)
                print(f"jaxheli: compiling {label} for this structure, once...", file=sys.stderr)
        return jitted(*args, **kwargs)

    wrapper.jitted = jitted  # type: ignore[attr-defined]
    wrapper.plain = fn  # type: ignore[attr-defined]
    _REGISTRY[f"{fn.__module__}.{fn.__qualname__}"] = jitted
    return wrapper  # type: ignore[return-value]


def compilation_count() -> int:
    """Programs compiled so far by every self-compiling function of jaxheli (one per structure,
    static arguments and input shapes)."""
    return sum(j._cache_size() for j in _REGISTRY.values())


def default_cache_dir() -> Path:
    """Where :func:`enable_compilation_cache` keeps compiled programs by default:
    ``$JAXHELI_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/jaxheli`` (``~/.cache/jaxheli``)."""
    env = os.environ.get("JAXHELI_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "jaxheli"


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path:
    """Keep XLA's compiled programs on disk (JAX's persistent compilation cache), so a later
    process with the same programs skips XLA's compilation.

    jaxheli never turns this on by itself on import; the ``jaxheli`` command does (``--no-cache``
    or ``JAXHELI_CACHE=off`` to turn it off). JAX keys every entry by its own version, the
    backend, the compiler flags and the program, so entries of another version are never used;
    an entry that cannot be read is recompiled (JAX warns and goes on).

    Args:
      path: the cache directory (created if missing); default :func:`default_cache_dir`.

    Returns:
      The directory in use.

    Raises:
      OSError: the directory cannot be created.
    """
    folder = Path(path).expanduser() if path is not None else default_cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    from jax.experimental.compilation_cache import compilation_cache

    if jax.config.jax_compilation_cache_dir != str(folder):
        compilation_cache.reset_cache()  # JAX opens its cache once: let it open this folder
    jax.config.update("jax_compilation_cache_dir", str(folder))
    # Programs that compile in under a second are cheaper to rebuild than to read back.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    return folder
