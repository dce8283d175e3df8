"""The sweep itself: plan the points and chunks, compile, run the chunks, assemble the result
(see :mod:`jaxheli.sweeps`)."""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P
from numpy.typing import ArrayLike

from jaxheli.model._flight import Flight
from jaxheli.model._helicopter import Helicopter, with_params
from jaxheli.pytree import replace
from jaxheli.sweeps._planning import (
    CPU_MAX_CHUNK,
    DEFAULT_MEMORY_BUDGET,
    TEMP_BYTES_PER_POINT,
    _nbytes_per_point,
    choose_chunk_size,
    chunk_bytes_per_point,
)
from jaxheli.sweeps._points import _split_paths, check_params, make_points
from jaxheli.sweeps._program import (
    _compile,
    _memory_stats,
    _mesh,
    measured_temp,
    output_shapes,
    record_temp,
)
from jaxheli.sweeps._progress import _isatty, _Progress
from jaxheli.sweeps._results import SweepResult
from jaxheli.validity import (
    PARAMETER_OUT_OF_RANGE,
    InvalidPointError,
)
from jaxheli.validity import count_reasons as _count_reasons
from jaxheli.validity import describe as _describe_code
from jaxheli.validity import out_of_range as _out_of_range


def sweep(
    fn: Callable,
    heli: Helicopter,
    params: Mapping[str, Any] | None = None,
    speeds: ArrayLike | None = None,
    *,
    mode: str = "grid",
    n: int | None = None,
    seed: int | None = 0,
    flight: Flight | None = None,
    chunk_size: int | None = None,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET,
    progress: bool | None = None,
    devices: Sequence[jax.Device] | None = None,
    checked: bool = False,
    compiler_options: dict | None = None,
) -> SweepResult:
    """Evaluate ``fn(heli, flight)`` over a set of points (:mod:`jaxheli.sweeps`).

    ``fn`` is compiled once per chunk size and helicopter layout (keep the same function
    object to reuse it). ``n_invalid`` of the result counts points with a reason code
    (:mod:`jaxheli.validity`): an output not finite, a ``converged`` output (if ``fn`` returns
    one, e.g. a trim's) False, an advance ratio beyond the model, a ``roots`` output faster
    than the flap regressing mode, a parameter outside its range. ``reasons`` holds the codes,
    ``reason_counts()`` the counts per reason, ``invalid_points()`` where they are.

    Args:
        fn: takes a :class:`~jaxheli.Helicopter` and a :class:`~jaxheli.Flight` with scalar
            leaves and returns a pytree of arrays (e.g.
            :func:`jaxheli.pipelines.longitudinal_roots`); traceable.
        heli: the helicopter (scalar leaves) whose leaves are swept.
        params: dotted paths (``"rotor.hub_stiffness"``, ``"tailplane.volume_ratio"``,
            ``"flight.density"``...) mapped to 1-D arrays of values (SI).
        speeds: airspeeds (m/s), 1-D (axis ``"speed"``).
        mode: ``"grid"``: every combination, axes in the order given then ``speed``;
            ``"random"`` / ``"lhs"``: ``n`` points drawn (uniform / Latin hypercube, ``seed``)
            within the range of each array; ``"points"``: the given arrays (one length) are the
            points.
        n: the number of points of ``"random"`` and ``"lhs"``.
        seed: the seed of ``"random"`` and ``"lhs"`` (the same on every process of a
            multi-host sweep).
        flight: gives the leaves not swept; ``None``: level flight at sea level.
        chunk_size: points per chunk (rounded up to a multiple of the number of devices),
            overriding the choice from ``memory_budget_bytes``.
        memory_budget_bytes: what the sweep itself may allocate (bytes): the results plus the
            chunks in flight (module docstring, **Memory**).
        progress: a text bar on stderr; ``None``: when stderr is a terminal and there is more
            than one chunk.
        devices: the devices the batch axis is split over; ``None``: ``jax.devices()``.
        checked: raise at the first invalid point instead of returning.
        compiler_options: XLA options of the sweep's program; ``None``: XLA's defaults. A
            small sweep run once (as the ``jaxheli`` command's) may take
            ``{"xla_backend_optimization_level": 0}``: less optimised machine code, compiled
            in less time.

    Returns:
        The :class:`SweepResult`: the outputs with named axes, ``valid``, ``reasons`` and
        ``info`` (chunk size, devices, compile and run times, bytes per point).

    Raises:
        jaxheli.validity.InvalidPointError: with ``checked=True``, at the first invalid point
            (in order), naming its parameters and reasons (a ``ValueError``).
        ValueError: bad points (see :func:`make_points`), a parameter value out of range, no
            devices, results alone larger than ``memory_budget_bytes``, a budget too small for
            one point a device, or a ``chunk_size`` that is not a positive integer.
        KeyError: an unknown parameter path.
        TypeError: a helicopter or flight with non-scalar leaves, or values that are not
            numbers.
    """
    plan = _plan(fn, heli, params, speeds, mode, n, seed, flight, chunk_size,
                 memory_budget_bytes, devices, compiler_options)  # fmt: skip
    compiled, compile_s = _compile_for(plan, fn, chunk_size, compiler_options)
    codes, results, run_s = _run_chunks(plan, compiled, progress, checked)
    return _assemble(plan, fn, codes, results, compile_s, run_s, compiler_options)


@dataclasses.dataclass
class _Plan:
    """What a sweep computes and how: its points, the leaves they change, the chunk size."""

    heli: Helicopter
    base_flight: Flight
    mode: str
    axes: tuple[str, ...]
    coords: dict
    flat: dict  # parameter -> (n_points,) values
    shape: tuple[int, ...]
    names: list[str]
    heli_paths: list[str]
    flight_fields: dict
    mesh: Mesh
    fdtype: np.dtype
    base_leaves: list
    treedef: Any
    base: np.ndarray  # the base leaves and a spare slot that padded columns point to
    columns: list[int]  # indices of the leaves the swept parameters touch
    idx_vec: np.ndarray  # those indices padded to K with the spare slot
    out_shape: Any  # jax.eval_shape of fn at one point
    in_bytes: int
    out_bytes: int
    result_bytes: int
    memory_budget_bytes: int
    chunk_budget: int
    cap: int | None
    chunk: int

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def n_devices(self) -> int:
        return self.mesh.size

    @property
    def K(self) -> int:
        return len(self.idx_vec)

    def touched(self, idx) -> dict:
        """Leaves at the points ``idx``: {leaf index: (len(idx),) values}."""
        return _touched(self.heli, self.base_flight, self.flat, self.heli_paths,
                        self.flight_fields, self.fdtype, idx)  # fmt: skip

    def per_point_bytes(self, temp_bytes: int) -> int:
        return chunk_bytes_per_point(self.in_bytes, self.out_bytes, temp_bytes, len(self.names))


def _touched(heli, base_flight, flat, heli_paths, flight_fields, fdtype, idx) -> dict:
    """The leaves of the helicopter and flight that vary at the points ``idx`` (derived
    parameters converted by :func:`with_params` on the host): {leaf index: values}."""
    h = with_params(heli, {p: flat[p][idx] for p in heli_paths}) if heli_paths else heli
    f = replace(base_flight, **{f: flat[a][idx] for a, f in flight_fields.items()})
    leaves = jax.tree.leaves((h, f))
    return {i: np.asarray(x, fdtype) for i, x in enumerate(leaves) if np.ndim(x) > 0}


def _plan(fn, heli, params, speeds, mode, n, seed, flight, chunk_size, memory_budget_bytes,
          devices, compiler_options=None) -> _Plan:  # fmt: skip
    """The points, the leaves they touch, the sizes and the first chunk size."""
    base_flight = Flight() if flight is None else flight
    axes, coords, flat, shape = make_points(params, speeds, mode=mode, n=n, seed=seed)
    names = list(flat)
    heli_paths, flight_fields = _split_paths(names)
    check_params(heli, flat)
    n_points = math.prod(shape)
    mesh = _mesh(devices)
    fdtype = np.dtype(jnp.result_type(float))
    # The helicopter and flight leaves as one base vector; per point only the leaves that the
    # swept parameters touch (derived ones converted on the host by with_params) travel.
    base_leaves, treedef = jax.tree.flatten((heli, base_flight))
    if any(np.ndim(x) != 0 for x in base_leaves):
        raise TypeError("sweep: the helicopter and flight must have scalar leaves")
    base = np.append(np.asarray(base_leaves, dtype=fdtype), 0.0).astype(fdtype)  # + spare
    touched = functools.partial(_touched, heli, base_flight, flat, heli_paths, flight_fields,
                                fdtype)  # fmt: skip
    columns = sorted(touched(np.zeros(1, int)))
    K = max(4, 1 << max(len(columns) - 1, 0).bit_length())  # padded: fewer compilations
    idx_vec = np.array(columns + [len(base_leaves)] * (K - len(columns)), dtype=np.int32)
    h1, f1 = jax.tree.unflatten(treedef, list(base[:-1]))
    out_shape = output_shapes(fn, h1, f1)
    out_bytes = _nbytes_per_point(out_shape) + 4  # + the int32 reason code
    result_bytes = n_points * (out_bytes + 1)  # + the valid mask
    on_cpu = all(d.platform == "cpu" for d in mesh.devices.flat)
    plan = _Plan(
        heli=heli, base_flight=base_flight, mode=mode, axes=axes, coords=coords, flat=flat,
        shape=shape, names=names, heli_paths=heli_paths, flight_fields=flight_fields, mesh=mesh,
        fdtype=fdtype, base_leaves=base_leaves, treedef=treedef, base=base, columns=columns,
        idx_vec=idx_vec, out_shape=out_shape, in_bytes=K * fdtype.itemsize, out_bytes=out_bytes,
        result_bytes=result_bytes, memory_budget_bytes=int(memory_budget_bytes),
        chunk_budget=memory_budget_bytes - result_bytes, cap=CPU_MAX_CHUNK if on_cpu else None,
        chunk=0,
    )  # fmt: skip
    n_dev = mesh.size
    if chunk_size is None:
        if plan.chunk_budget <= 0:
            raise ValueError(
                f"sweep: the results alone need {plan.result_bytes:,} bytes "
                f"({n_points:,} points x {plan.out_bytes:,} bytes), more than "
                f"memory_budget_bytes = {memory_budget_bytes:,}: raise the budget, return less "
                "from fn or sweep in parts"
            )
        measured = measured_temp(fn, compiler_options) or TEMP_BYTES_PER_POINT
        per_point = plan.per_point_bytes(measured)
        plan.chunk = choose_chunk_size(n_points, per_point, plan.chunk_budget, n_dev, plan.cap)
    else:
        if isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1:
            raise ValueError(f"sweep: chunk_size must be a positive integer, got {chunk_size!r}")
        plan.chunk = n_dev * math.ceil(int(chunk_size) / n_dev)
    return plan


def _put(x, sharding):
    return jax.make_array_from_callback(x.shape, sharding, lambda i: x[i])


def _chunk_args(plan: _Plan, start: int, size: int):
    """The compiled program's arguments for the points ``start .. start + size`` (the last
    chunk padded by repeating the last point)."""
    idx = np.minimum(np.arange(start, start + size), plan.n_points - 1)
    vals = np.zeros((size, plan.K), plan.fdtype)
    leaves = plan.touched(idx)
    assert sorted(leaves) == plan.columns, (sorted(leaves), plan.columns)
    for j, i in enumerate(plan.columns):
        vals[:, j] = leaves[i]
    replicated = NamedSharding(plan.mesh, P())
    return (
        _put(plan.base, replicated),
        _put(vals, NamedSharding(plan.mesh, P("batch"))),
        _put(plan.idx_vec, replicated),
    )


def _compile_for(plan: _Plan, fn, chunk_size, compiler_options=None):
    """The compiled program, and the chunk size the measured temporaries allow (``plan.chunk``
    shrinks and the program recompiles while a chunk does not fit the budget)."""
    compile_s = 0.0
    n_dev = plan.n_devices
    for _ in range(8):
        args0 = _chunk_args(plan, 0, plan.chunk)
        # One chunk: the program shared by every sweep of fn over up to K parameters (compile
        # time dominates). Several: one specialised to these parameters (run time dominates).
        specialised = tuple(plan.columns) if plan.n_points > plan.chunk else None
        compiled, secs = _compile(fn, plan.treedef, plan.mesh, args0, specialised, compiler_options)
        compile_s += secs
        stats = _memory_stats(compiled)
        if stats is None:
            break
        temp = max(math.ceil(stats["temp"] * n_dev / plan.chunk), 1)
        record_temp(fn, compiler_options, temp, plan.chunk)
        if chunk_size is not None:
            break
        per_point = plan.per_point_bytes(temp)
        if plan.chunk * per_point <= plan.chunk_budget or plan.chunk <= n_dev:
            break
        plan.chunk = choose_chunk_size(plan.n_points, per_point, plan.chunk_budget, n_dev,
                                       plan.cap)  # fmt: skip
    return compiled, compile_s


def _run_chunks(plan: _Plan, compiled, progress, checked):
    """Run every chunk (the next dispatched before the last is copied back); returns the
    reason codes, the output leaves (``(n_points, ...)`` each) and the run time (s)."""
    C, n_points = plan.chunk, plan.n_points
    n_chunks = math.ceil(n_points / C)
    out_leaves = jax.tree.leaves(plan.out_shape)
    results = [np.empty((n_points, *x.shape), x.dtype) for x in out_leaves]
    codes = np.zeros(n_points, np.int32)
    show = progress if progress is not None else (n_chunks > 1 and _isatty(sys.stderr))
    bar = _Progress(n_points, bool(show))
    multi = jax.process_count() > 1

    def collect(out, start: int):
        stop = min(start + C, n_points)
        leaves = jax.tree.leaves(out)  # fn's leaves, then the reason codes
        if multi:  # pragma: no cover - needs several hosts
            from jax.experimental import multihost_utils

            leaves = multihost_utils.process_allgather(leaves, tiled=True)
        for dst, leaf in zip(results, leaves[:-1], strict=True):
            dst[start:stop] = np.asarray(leaf)[: stop - start]
        codes[start:stop] = np.asarray(leaves[-1])[: stop - start]
        bar.update(stop)
        if checked:
            bad = np.flatnonzero(codes[start:stop])
            if bad.size:
                i = start + int(bad[0])
                at = ", ".join(f"{k} = {plan.flat[k][i]:.6g}" for k in plan.names)
                bar.close(stop)
                raise InvalidPointError(
                    f"sweep: point {i} ({at or 'the only point'}) is invalid: "
                    f"{_describe_code(codes[i])}"
                )

    t0 = time.perf_counter()
    pending = None
    for k in range(n_chunks):
        out = compiled(*_chunk_args(plan, k * C, C))  # dispatched asynchronously
        if pending is not None:
            collect(*pending)
        pending = (out, k * C)
        del out
    if pending is not None:
        collect(*pending)
    run_s = time.perf_counter() - t0
    bar.close(n_points)
    return codes, results, run_s


def _assemble(plan: _Plan, fn, codes, results, compile_s, run_s, compiler_options) -> SweepResult:
    """The :class:`SweepResult`: values with named axes, validity, and what the run did."""
    shape, n_points, C = plan.shape, plan.n_points, plan.chunk
    out_treedef = jax.tree.structure(plan.out_shape)
    values = jax.tree.unflatten(out_treedef, [r.reshape(shape + r.shape[1:]) for r in results])
    valid = codes == 0
    out_of_range_lines = []
    flagged = np.flatnonzero(codes & PARAMETER_OUT_OF_RANGE)
    if flagged.size:  # name the leaves, on the host, from the flagged points' own values
        varying = plan.touched(flagged)
        leaves = [varying.get(i, x) for i, x in enumerate(plan.base_leaves)]
        out_of_range_lines = _out_of_range(*jax.tree.unflatten(plan.treedef, leaves))
    n_chunks = math.ceil(n_points / C)
    temp = measured_temp(fn, compiler_options) or TEMP_BYTES_PER_POINT
    info = {
        "n_points": n_points,
        "chunk_size": C,
        "n_chunks": n_chunks,
        "specialised": n_points > C,
        "padded_points": n_chunks * C - n_points,
        "devices": [str(d) for d in plan.mesh.devices.flat],
        "n_devices": plan.n_devices,
        "memory_budget_bytes": plan.memory_budget_bytes,
        "result_bytes": int(plan.result_bytes),
        "input_bytes_per_point": plan.in_bytes,
        "output_bytes_per_point": plan.out_bytes,
        "temp_bytes_per_point": temp,
        "chunk_bytes": int(C * plan.per_point_bytes(temp)),
        "n_params": len(plan.names),
        "compile_s": compile_s,
        "compiler_options": dict(compiler_options or {}),
        "run_s": run_s,
        "points_per_s": n_points / run_s if run_s > 0 else float("inf"),
        "n_invalid": int(n_points - np.count_nonzero(valid)),
        "reason_counts": _count_reasons(codes),
        "out_of_range": out_of_range_lines,
    }
    return SweepResult(plan.axes, plan.coords, values, valid.reshape(shape), plan.mode, info,
                       codes.reshape(shape))  # fmt: skip
