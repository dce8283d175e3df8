"""The compiled program of a sweep: one ``jit(vmap)`` (``shard_map`` over devices) per
function, helicopter structure, chunk size and devices, kept in a bounded cache."""

from __future__ import annotations

import pickle
import time
from collections import OrderedDict

import jax
import numpy as np
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from jaxheli._compile import stored_program, stored_shapes
from jaxheli.validity import point_code

# ------------------------------------------------------------------------------- compilation
_CACHE: OrderedDict = OrderedDict()


_CACHE_SIZE = 16


#: Measured XLA temporaries of each function's programs: ``(bytes per point, chunk size)`` by
#: ``(fn, compiler options)`` (other options, another fusion, other temporaries).
_MEASURED: dict = {}


def _options_key(compiler_options: dict | None) -> tuple:
    return tuple(sorted((compiler_options or {}).items()))


def _measured_key(fn, compiler_options: dict | None) -> tuple:
    return fn, _options_key(compiler_options)


def measured_temp(fn, compiler_options: dict | None) -> int | None:
    """The temporaries per point (bytes) measured for ``fn``'s programs, or None."""
    hit = _MEASURED.get(_measured_key(fn, compiler_options))
    return None if hit is None else hit[0]


def record_temp(fn, compiler_options: dict | None, per_point: int, chunk: int) -> None:
    """Keep ``per_point`` (bytes, measured on a program of ``chunk`` points) unless a program of
    a larger chunk was measured: a program's fixed temporaries, spread over few points, would
    make every later sweep of the function choose too small a chunk."""
    key = _measured_key(fn, compiler_options)
    hit = _MEASURED.get(key)
    if hit is None or chunk >= hit[1]:
        _MEASURED[key] = (per_point, chunk)


def _mesh(devices) -> Mesh:
    devs = list(jax.devices() if devices is None else devices)
    if not devs:
        raise ValueError("sweep: no devices")
    return Mesh(np.array(devs), ("batch",))


def _program(fn, treedef, mesh: Mesh, columns: tuple[int, ...] | None = None):
    """``jit`` of: for each row of ``vals`` (``(C, K)``), the base leaves (``(L + 1,)``, the
    last a spare slot) with entries ``idx`` (``(K,)``) replaced by the row, rebuilt into
    ``(heli, flight)`` and passed to ``fn``; split over ``mesh`` along the rows. Returns
    ``(outputs, reason codes)`` (:func:`jaxheli.validity.point_code`, int32 per row).

    ``columns`` (static leaf indices: the unpadded start of the ``idx`` of every call)
    specialises the program to one set of swept leaves: then only those leaves vary along the
    batch, the others stay scalars, so what depends on them alone is computed once per chunk,
    not once per point.
    """
    n_leaves = treedef.num_leaves

    def point(base, row, idx):
        if columns is None:
            leaves = list(base.at[idx].set(row)[:n_leaves])
        else:
            leaves = [base[i] for i in range(n_leaves)]
            for j, i in enumerate(columns):
                leaves[i] = row[j]
        heli, flight = jax.tree.unflatten(treedef, leaves)
        out = fn(heli, flight)
        return out, point_code(heli, flight, out)

    def chunk(base, vals, idx):
        return jax.vmap(point, in_axes=(None, 0, None))(base, vals, idx)

    if mesh.size > 1:
        chunk = jax.shard_map(
            chunk,
            mesh=mesh,
            in_specs=(P(), P("batch"), P()),
            out_specs=P("batch"),
            check_vma=False,
        )
    return jax.jit(chunk)


def _compile(
    fn,
    treedef,
    mesh: Mesh,
    args,
    columns: tuple[int, ...] | None = None,
    compiler_options: dict | None = None,
):
    key = (
        fn,
        treedef,
        columns,
        _options_key(compiler_options),
        tuple(d.id for d in mesh.devices.flat),
        tuple((np.shape(x), np.dtype(x.dtype).str) for x in args),
    )
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit, 0.0
    t0 = time.perf_counter()
    program = _program(fn, treedef, mesh, columns)
    stored = _stored(fn, treedef, mesh, columns, program, args)
    lowered = (program if stored is None else jax.jit(stored)).lower(*args)
    compiled = lowered.compile(compiler_options)
    seconds = time.perf_counter() - t0
    _CACHE[key] = compiled
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return compiled, seconds


def _stored(fn, treedef, mesh: Mesh, columns, program, args):
    """The program read from (or written to) the program store of
    :func:`jaxheli.enable_compilation_cache`, so that a later process skips tracing and
    lowering it; ``None`` for several devices or a function outside jaxheli (only jaxheli's own
    source is hashed into a stored program's key, so a user's edited function must never be
    read back)."""
    name = _storable_name(fn)
    if mesh.size > 1 or name is None:
        return None
    key = ("sweep", name, pickle.dumps(treedef), columns)
    return stored_program(key, program, tuple(args), f"the sweep of {fn.__name__}")


def _storable_name(fn) -> str | None:
    """``fn``'s qualified name where it is a module-level function of jaxheli, else None."""
    module, qualname = getattr(fn, "__module__", ""), getattr(fn, "__qualname__", "<")
    if not module.startswith("jaxheli.") or "<" in qualname:
        return None
    return f"{module}.{qualname}"


def output_shapes(fn, heli, flight):
    """``jax.eval_shape(fn, heli, flight)``, from the program store for jaxheli's functions."""
    name = _storable_name(fn)
    if name is None:
        return jax.eval_shape(fn, heli, flight)
    return stored_shapes(("sweep", name), fn, (heli, flight))


def _memory_stats(compiled) -> dict | None:
    try:
        ma = compiled.memory_analysis()
    except Exception:  # noqa: BLE001 - not every backend reports it
        return None
    if ma is None:
        return None
    return {
        "temp": int(ma.temp_size_in_bytes),
        "argument": int(ma.argument_size_in_bytes),
        "output": int(ma.output_size_in_bytes),
    }


def clear_cache() -> None:
    """Forget the compiled sweep programs and the measured memory per point."""
    _CACHE.clear()
    _MEASURED.clear()
