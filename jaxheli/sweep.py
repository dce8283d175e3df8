"""Sweeps at scale: any function of (helicopter, flight) over many design points.

:func:`sweep` evaluates ``fn(heli, flight) -> pytree of arrays`` (roots, derivatives, margins, a
user's own function) over a grid, a random sample or a Latin hypercube of named parameters
(dotted paths of :func:`jaxheli.with_params`, plus ``flight.speed``, ``flight.climb_angle``,
``flight.density``) and speeds. The points are evaluated by one compiled
``jax.jit(jax.vmap(fn))`` program in chunks of a fixed size (the last chunk padded), so memory
stays bounded for any number of points and one compilation serves every chunk; results come
back as NumPy arrays with named axes (:class:`SweepResult`).

The compiled program takes the helicopter's and the flight's leaves as one base vector and,
per point, only the values of the leaves the swept parameters touch (derived parameters such as
``tailplane.volume_ratio`` are converted to stored leaves on the host by ``with_params``), padded
to at least four columns. A sweep that fits in one chunk runs a program that takes which leaves
are swept as an argument, so it serves every small sweep of the same function over up to four
parameters (speed included) of helicopters of the same layout (blade count, rotation direction
and name are static): only the chunk size, the number of parameters (by powers of two) and the
devices recompile. A sweep of several chunks, where run time dominates, compiles a program
specialised to its swept leaves (``info["specialised"]``): only those vary along the batch, so
what depends on the others alone is computed once per chunk, not once per point (measured on a
2-core CPU, longitudinal roots at 8192 points a chunk: 12-14% less time a point). The two agree
to rounding (the tests' cheap function bit for bit, the longitudinal roots to 5e-14 1/s,
measured). Chunk sizes are powers of two (times the number of devices), at least
:data:`MIN_CHUNK` when the budget allows, so small sweeps share one, and on a CPU at most
:data:`CPU_MAX_CHUNK` per device.

**Validity.** Every point gets a reason code, computed inside the compiled program
(:func:`jaxheli.validity.point_code`: failed trim, non-finite output, advance ratio beyond 0.5
or 1, roots faster than the flap regressing mode); ``SweepResult.valid`` is ``reasons == 0``,
``reason_counts()`` counts each reason, ``invalid_points()`` says where, and ``checked=True``
raises :class:`jaxheli.validity.InvalidPointError` at the first invalid point.

**Memory.** ``memory_budget_bytes`` bounds what the sweep itself allocates: the result arrays
(``n_points x`` the output bytes of one point) plus, for the chunks in flight, their inputs,
outputs and XLA temporaries (:func:`chunk_bytes_per_point`). The chunk size is the largest power
of two (times the number of devices) that fits. The temporaries per point are first guessed
(:data:`TEMP_BYTES_PER_POINT`, or the value measured by an earlier sweep of the same function),
then measured from the compiled program (``compiled.memory_analysis()``); when the measurement
shows the chunk does not fit, the chunk is made smaller and recompiled. The Python interpreter,
JAX and the XLA compiler (a few hundred MB while compiling) and a few tens of MB of runtime
overhead come on top of the budget.

**Devices.** The batch axis is split over all devices of ``jax.devices()`` (or ``devices=``)
with a one-dimensional :class:`jax.sharding.Mesh` (axis ``"batch"``), inputs placed with
:class:`jax.sharding.NamedSharding` and the per-device work written with :func:`jax.shard_map`.
On one CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=4`` (set before JAX starts)
gives four host devices. For several hosts, start every process with the same script and::

    import jax
    jax.distributed.initialize()  # coordinator address, process count and id from the
                                  # cluster environment (SLURM, Open MPI...) or as arguments:
    # jax.distributed.initialize("host0:1234", num_processes=2, process_id=int(os.environ["ID"]))
    result = jaxheli.sweep(fn, heli, params, speeds, mode="lhs", n=10**8, seed=1)

Every process must call ``sweep`` with the same arguments (and seed): each builds the same
list of points, feeds the shards of its own devices (``jax.make_array_from_callback``), and
receives all results (``multihost_utils.process_allgather``); write files from process 0 only
(``jax.process_index() == 0``).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from jaxheli._pytree import check_value, replace
from jaxheli.flight import Flight
from jaxheli.helicopter import PART_TYPES, Helicopter, with_params
from jaxheli.validity import (
    PARAMETER_OUT_OF_RANGE,
    InvalidPointError,
    point_code,
    reason_names,
    trim_converged,
)
from jaxheli.validity import count_reasons as _count_reasons
from jaxheli.validity import describe as _describe_code
from jaxheli.validity import out_of_range as _out_of_range
from jaxheli.validity import summary as _validity_summary

#: Default memory budget of a sweep (bytes): results plus the chunks in flight.
DEFAULT_MEMORY_BUDGET = 1 << 30
#: Guess of the XLA temporaries per point before a program has been measured (bytes). Measured
#: for the longitudinal pipeline (trim, derivatives, two sets of roots): about 6.3 kB.
TEMP_BYTES_PER_POINT = 16 * 1024
#: Smallest chunk the budget rule picks (points), so that small sweeps share one compilation.
MIN_CHUNK = 256
#: Largest chunk per device on a CPU (points). Measured (2-core CPU, longitudinal roots of
#: generic_hingeless, chunk sizes timed alternately in one process, best of 2-3 sweeps):
#: 2 x 10^5 points at 206k / 208k / 204k / 147k points/s with chunks of 4096 / 8192 / 16384 /
#: 65536; 4 x 10^5 points at 230k / 224k / 205k with 8192 / 16384 / 32768. Larger chunks'
#: temporaries outgrow the caches. GPUs want large batches: no cap there.
CPU_MAX_CHUNK = 8192
#: Chunks in flight at once: the next chunk is dispatched before the last one is copied back.
PIPELINE_DEPTH = 2
#: Axis name of the ``speeds`` argument (m/s) and of scattered (random, LHS) points.
SPEED_AXIS = "speed"
POINT_AXIS = "point"
FLIGHT_PATHS = ("flight.speed", "flight.climb_angle", "flight.density")
MODES = ("grid", "random", "lhs", "points")
_DERIVED_RANGES = {
    "tailplane.volume_ratio": {"ge": 0.0, "unit": "-"},
    "rotor.lambda_beta": {"ge": 1.0, "lt": 3.0, "unit": "-"},
}


# ------------------------------------------------------------------------------- ready-made fns
#: Eigenvalue backend of the ready-made functions below: their matrices are 4x4, where the
#: closed form is about 10x faster than LAPACK (0.2 against 2.8 us a matrix at 1e5) at about
#: 1e-12 ||A||_F (module :mod:`jaxheli.roots`), far inside the model's own accuracy.
READY_MADE_ROOTS_METHOD = "closed"


def _roots_and_nondimensional(m) -> dict:
    from jaxheli.roots import roots

    lam = roots(m.A, method=READY_MADE_ROOTS_METHOD)
    # Bramwell's A_hat is t_hat D A D^-1 (D scales the states), so its roots are t_hat times
    # those of A, in the same order: no second eigenvalue solve.
    return {"roots": lam, "roots_hat": lam * m.t_hat}


def longitudinal_roots(heli: Helicopter, flight: Flight) -> dict:
    """Roots of the longitudinal model: ``roots`` (of ``A``, 1/s), ``roots_hat`` (of Bramwell's
    ``A_hat``, per unit of ``tau = t/t_hat``), ``t_hat`` (s), ``A`` (4x4, states u, w, q,
    theta), ``B`` (4x2, inputs B1, theta0, per rad) and the trim's ``converged``."""
    from jaxheli.statespace import longitudinal

    m = longitudinal(heli, flight)
    return {
        **_roots_and_nondimensional(m),
        "t_hat": m.t_hat,
        "A": m.A,
        "B": m.B,
        "converged": trim_converged(m.trim),
    }


def lateral_roots(heli: Helicopter, flight: Flight) -> dict:
    """Roots of the lateral model without heading (as :func:`longitudinal_roots`; ``A`` 4x4,
    states v, p, r, phi; ``B`` 4x2, inputs A1, theta_t)."""
    from jaxheli.statespace import lateral

    m = lateral(heli, flight, heading=False)
    return {
        **_roots_and_nondimensional(m),
        "t_hat": m.t_hat,
        "A": m.A,
        "B": m.B,
        "converged": trim_converged(m.trim),
    }


# ------------------------------------------------------------------------------- result
@dataclasses.dataclass
class SweepResult:
    """Results of :func:`sweep` as NumPy arrays with named axes.

    ``axes``: names of the leading axes of every array in ``values`` (a grid: the parameter
    names then ``"speed"``; random and LHS samples: ``("point",)``). ``coords``: for a grid,
    each axis name to its 1-D values; for a sample, each parameter name to its ``(n,)`` values
    along ``"point"``. ``values``: what ``fn`` returned, a pytree of arrays of shape
    ``shape + (per-point shape)``. ``valid``: boolean array of ``shape``, False where a point
    has any reason code. ``reasons``: int32 array of ``shape``, the bit set of
    :mod:`jaxheli.validity` reasons of each point (0 = valid: ``trim_failed``, ``nonfinite``,
    ``high_advance_ratio``, ``reversed_flow``, ``flap_bandwidth``); see :meth:`reason_counts`,
    :meth:`invalid_points` and :meth:`validity_summary`. ``info``: chunk size, devices,
    timings, bytes per point, and ``reason_counts``.
    """

    axes: tuple[str, ...]
    coords: dict[str, np.ndarray]
    values: Any
    valid: np.ndarray
    mode: str = "grid"
    info: dict = dataclasses.field(default_factory=dict)
    reasons: np.ndarray | None = None

    def __post_init__(self):
        self.valid = np.asarray(self.valid, bool)
        if self.reasons is None:  # results built by hand or read from an older file
            self.reasons = np.where(self.valid, 0, -1).astype(np.int32)
        self.reasons = np.asarray(self.reasons, np.int32)
        if self.reasons.shape != self.valid.shape:
            raise ValueError(
                f"SweepResult: reasons of shape {self.reasons.shape} != valid {self.valid.shape}"
            )

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.valid.shape)

    @property
    def n_points(self) -> int:
        return int(self.valid.size)

    @property
    def n_invalid(self) -> int:
        """Points with any reason code (failed trim, non-finite output, outside the model)."""
        return int(self.valid.size - np.count_nonzero(self.valid))

    def reason_counts(self) -> dict[str, int]:
        """Invalid points per reason (a point may count under several); ``"unknown"`` counts
        invalid points without a recorded code (results from files written before codes)."""
        counts = _count_reasons(self.reasons)
        unknown = int(np.count_nonzero(self.reasons < 0))
        if unknown:
            counts["unknown"] = unknown
        return counts

    def invalid_points(self, reason: str | None = None) -> dict[str, np.ndarray]:
        """Where the invalid points are: ``index`` (``(m, ndim)`` indices into :attr:`shape`),
        every parameter's value there and their ``reasons`` codes; only points with ``reason``
        (a :data:`jaxheli.validity.REASONS` name) when given."""
        from jaxheli.validity import REASONS

        if reason is None:
            mask = ~self.valid
        else:
            if reason not in REASONS:
                raise ValueError(f"unknown reason {reason!r}: expected one of {list(REASONS)}")
            mask = (self.reasons > 0) & ((self.reasons & REASONS[reason]) != 0)
        out = {"index": np.argwhere(mask)}
        for k, v in self.point_coords().items():
            out[k] = np.asarray(v)[mask]
        out["reasons"] = self.reasons[mask]
        return out

    def validity_summary(self, max_examples: int = 3) -> str:
        """Text: how many points are invalid, per reason, with example coordinates (and the
        leaves outside their range, ``info["out_of_range"]``)."""
        return _validity_summary(
            self.reasons, self.point_coords(), max_examples, self.info.get("out_of_range")
        )

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(self.coords)

    def __getitem__(self, key):
        """``result["roots"]``: an entry of a dict / NamedTuple output."""
        if isinstance(self.values, Mapping):
            return self.values[key]
        if hasattr(self.values, "_fields") and isinstance(key, str):
            return getattr(self.values, key)
        return self.values[key]

    def point_coords(self) -> dict[str, np.ndarray]:
        """Each parameter's value at every point, arrays of :attr:`shape`."""
        if self.mode != "grid":
            return dict(self.coords)
        grids = np.meshgrid(*(self.coords[a] for a in self.axes), indexing="ij")
        return dict(zip(self.axes, grids, strict=True))

    def columns(self) -> dict[str, np.ndarray]:
        """Flat columns, one row per point: the parameters, then every output component
        (``roots[0]``...; complex values stay complex), then ``valid``."""
        cols = {k: np.ravel(v) for k, v in self.point_coords().items()}
        n = self.n_points
        for name, leaf in _named_leaves(self.values):
            flat = np.asarray(leaf).reshape(n, -1)
            if flat.shape[1] == 1 and np.ndim(leaf) == len(self.shape):
                cols[name] = flat[:, 0]
            else:
                per = np.asarray(leaf).shape[len(self.shape) :]
                for j, idx in enumerate(np.ndindex(*per)):
                    cols[f"{name}[{','.join(map(str, idx))}]"] = flat[:, j]
        cols["valid"] = np.ravel(self.valid)
        cols["reasons"] = np.ravel(self.reasons)
        return cols

    def to_dataframe(self):
        """A pandas DataFrame, one row per point (pandas is imported here; not a dependency)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "SweepResult.to_dataframe needs pandas (pip install pandas); "
                "or use .columns(), .to_npz() or .to_csv()"
            ) from None
        return pd.DataFrame(self.columns())

    def to_csv(self, path) -> None:
        """Write :meth:`columns` as CSV, one row per point, atomically.

        RFC 4180 CSV through the :mod:`csv` module: names such as ``A[0,1]`` are quoted, so a
        reader that goes by column name (``csv.DictReader``, ``pandas.read_csv``) finds every
        column. Complex columns are split into ``NAME_re`` / ``NAME_im``; floats are written
        with 17 significant digits (exact round trip); ``valid`` is 1 or 0, ``reasons`` the
        reason code and ``reason_names`` its names joined by ``;`` (empty when valid, see
        :mod:`jaxheli.validity`)."""
        from jaxheli.io import atomic_write_text

        names, data = [], []
        for k, v in self.columns().items():
            if np.iscomplexobj(v):
                names += [f"{k}_re", f"{k}_im"]
                data += [v.real, v.imag]
            else:
                names.append(k)
                data.append(v.astype(int) if v.dtype == bool else v)
        names.append("reason_names")
        data.append(np.array([";".join(reason_names(c)) for c in np.ravel(self.reasons)]))
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(names)
        for row in zip(*data, strict=True):
            writer.writerow([_csv_cell(x) for x in row])
        atomic_write_text(path, buf.getvalue())

    def to_npz(self, path) -> None:
        """Write an ``.npz`` (``coord:NAME``, ``value:PATH``, ``valid``, ``meta`` as JSON),
        atomically; :meth:`from_npz` reads it back."""
        from jaxheli.io import atomic_write_bytes

        arrays = {f"coord:{k}": np.asarray(v) for k, v in self.coords.items()}
        leaves = _named_leaves(self.values)
        for name, leaf in leaves:
            arrays[f"value:{name}"] = np.asarray(leaf)
        arrays["valid"] = self.valid
        arrays["reasons"] = self.reasons
        meta = {
            "axes": list(self.axes),
            "mode": self.mode,
            "coords": list(self.coords),
            "values": [n for n, _ in leaves],
            "structure": _structure_kind(self.values),
            "info": _jsonable(self.info),
        }
        arrays["meta"] = np.array(json.dumps(meta))
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def from_npz(cls, path) -> SweepResult:
        """Read a file written by :meth:`to_npz` (values as a dict, or one array)."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            coords = {k: z[f"coord:{k}"] for k in meta["coords"]}
            vals = {k: z[f"value:{k}"] for k in meta["values"]}
            valid = z["valid"]
            reasons = z["reasons"] if "reasons" in z.files else None
        values: Any = vals
        if meta["structure"] == "array":
            values = vals["value"]
        return cls(tuple(meta["axes"]), coords, values, valid, meta["mode"], meta["info"], reasons)


def _csv_cell(x) -> str:
    if isinstance(x, (np.floating, float)):
        return repr(float(x))  # shortest exact round trip; nan, inf as Python writes them
    return str(x)


def _named_leaves(values) -> list[tuple[str, Any]]:
    """``(name, leaf)`` of a pytree: ``"roots"``, ``"trim.converged"``; one array: ``"value"``."""
    flat, _ = jax.tree_util.tree_flatten_with_path(values)
    out = []
    for path, leaf in flat:
        name = ".".join(_key_name(k) for k in path) or "value"
        out.append((name, leaf))
    return out


def _key_name(k) -> str:
    for attr in ("name", "key", "idx"):
        if hasattr(k, attr):
            return str(getattr(k, attr))
    return str(k)


def _structure_kind(values) -> str:
    return "array" if not jax.tree_util.tree_flatten_with_path(values)[0][0][0] else "tree"


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return str(obj)


# ------------------------------------------------------------------------------- points
def make_points(
    params: Mapping[str, Any] | None,
    speeds=None,
    *,
    mode: str = "grid",
    n: int | None = None,
    seed: int | None = 0,
) -> tuple[tuple[str, ...], dict[str, np.ndarray], dict[str, np.ndarray], tuple[int, ...]]:
    """The points of a sweep: ``(axes, coords, flat, shape)``.

    ``flat`` maps each parameter (``"speed"`` for ``speeds``) to its ``(n_points,)`` values in
    C order of ``shape``. A grid is the Cartesian product of the given 1-D values (axes in the
    order given, ``speed`` last); ``"random"`` draws ``n`` points uniformly and ``"lhs"`` a Latin
    hypercube of ``n`` points, both within the range (min to max) of each given array;
    ``"points"`` takes the arrays (all of one length) as the points themselves.
    """
    if mode not in MODES:
        raise ValueError(f"sweep: unknown mode {mode!r}, expected one of {MODES}")
    spec: dict[str, np.ndarray] = {}
    for name, value in (params or {}).items():
        if not isinstance(name, str):
            raise TypeError(f"sweep: parameter names must be strings, got {name!r}")
        spec[name] = _as_values(name, value)
    if speeds is not None:
        if "flight.speed" in spec or SPEED_AXIS in spec:
            raise ValueError("sweep: give speeds or params['flight.speed'], not both")
        spec[SPEED_AXIS] = _as_values(SPEED_AXIS, speeds)
    if mode == "points":
        lengths = {k: len(v) for k, v in spec.items()}
        if not spec or len(set(lengths.values())) != 1:
            raise ValueError(
                f"sweep: mode='points' needs parameter arrays of one length (the points), got "
                f"lengths {lengths}"
            )
        m = next(iter(lengths.values()))
        if n is not None and n != m:
            raise ValueError(f"sweep: mode='points' has {m} points, but n = {n!r}")
        return (POINT_AXIS,), dict(spec), dict(spec), (m,)
    if mode == "grid":
        if n is not None:
            raise ValueError("sweep: n is for mode='random' or 'lhs'; a grid's size is its axes'")
        axes = tuple(spec)
        shape = tuple(len(v) for v in spec.values())
        if axes:
            grids = np.meshgrid(*spec.values(), indexing="ij")
            flat = {k: g.ravel() for k, g in zip(axes, grids, strict=True)}
        else:
            flat = {}
            shape = (1,)
            axes = (POINT_AXIS,)
        return axes, dict(spec), flat, shape
    if n is None or isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"sweep: mode={mode!r} needs a number of points n >= 1, got {n!r}")
    n = int(n)
    rng = np.random.default_rng(seed)
    flat = {}
    for name, v in spec.items():
        lo, hi = float(np.min(v)), float(np.max(v))
        if mode == "random":
            u = rng.uniform(size=n)
        else:  # Latin hypercube: one point in each of n strata, strata shuffled per axis
            u = (rng.permutation(n) + rng.uniform(size=n)) / n
        flat[name] = lo + (hi - lo) * u
    return (POINT_AXIS,), dict(flat), flat, (n,)


def _as_values(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"sweep: {name} = {value!r}: expected numbers") from None
    arr = np.atleast_1d(arr)
    if arr.ndim != 1:
        raise ValueError(f"sweep: {name}: expected a 1-D array of values, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"sweep: {name}: no values")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"sweep: {name}: values must be finite")
    return arr


def _split_paths(names) -> tuple[list[str], dict[str, str]]:
    """Helicopter paths and flight paths (flight field name by axis name)."""
    heli_paths, flight_fields = [], {}
    for name in names:
        if name == SPEED_AXIS:
            flight_fields[name] = "speed"
        elif name.startswith("flight."):
            if name not in FLIGHT_PATHS:
                raise KeyError(f"unknown parameter path {name!r}: flight has {list(FLIGHT_PATHS)}")
            flight_fields[name] = name.partition(".")[2]
        else:
            heli_paths.append(name)
    return heli_paths, flight_fields


def check_params(heli: Helicopter, values: Mapping[str, Any]) -> None:
    """Raise KeyError for unknown parameter paths and ValueError for values out of range,
    naming the path (``values`` maps paths, ``"speed"`` or ``"flight.*"``, to arrays)."""
    flat = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in values.items()}
    heli_paths, flight_fields = _split_paths(flat)
    if heli_paths:
        with_params(heli, {p: float(flat[p][0]) for p in heli_paths})  # path errors
    for p in heli_paths:
        if p in _DERIVED_RANGES:
            check_value(p, flat[p], _DERIVED_RANGES[p])
            continue
        sec, _, key = p.partition(".")
        meta = next(f.metadata for f in dataclasses.fields(PART_TYPES[sec]) if f.name == key)
        check_value(p, flat[p], meta)
    if flight_fields:
        Flight(**{f: flat[a] for a, f in flight_fields.items()})  # range checks


# ------------------------------------------------------------------------------- compilation
_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 16
#: Measured temporaries per point (bytes) of each function, by function.
_MEASURED: dict = {}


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


def _compile(fn, treedef, mesh: Mesh, args, columns: tuple[int, ...] | None = None):
    key = (
        fn,
        treedef,
        columns,
        tuple(d.id for d in mesh.devices.flat),
        tuple((np.shape(x), np.dtype(x.dtype).str) for x in args),
    )
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit, 0.0
    t0 = time.perf_counter()
    compiled = _program(fn, treedef, mesh, columns).lower(*args).compile()
    seconds = time.perf_counter() - t0
    _CACHE[key] = compiled
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return compiled, seconds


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


# ------------------------------------------------------------------------------- chunking
def _nbytes_per_point(tree) -> int:
    return int(sum(np.dtype(x.dtype).itemsize * math.prod(x.shape) for x in jax.tree.leaves(tree)))


def chunk_bytes_per_point(in_bytes: int, out_bytes: int, temp_bytes: int, n_params: int = 1) -> int:
    """Bytes one point of a chunk needs while in flight: device inputs, outputs and XLA
    temporaries of :data:`PIPELINE_DEPTH` chunks (the next chunk is dispatched before the last
    is copied back), the host copy of its inputs, and the host's transient index and
    per-parameter arrays (8 bytes each: 2 + 3 per swept parameter)."""
    device = PIPELINE_DEPTH * (temp_bytes + in_bytes + out_bytes)
    return int(device + in_bytes + 8 * (2 + 3 * n_params))


def choose_chunk_size(
    n_points: int,
    per_point_bytes: int,
    budget_bytes: int,
    n_devices: int = 1,
    max_per_device: int | None = None,
) -> int:
    """The chunk size for ``n_points`` points of ``per_point_bytes`` each within
    ``budget_bytes``: ``n_devices`` times a power of two, at most the budget allows, at most
    what ``n_points`` needs (but at least :data:`MIN_CHUNK` when the budget allows), at most
    ``max_per_device`` per device (:data:`CPU_MAX_CHUNK` on CPUs) when given."""
    per_dev_fit = budget_bytes // max(per_point_bytes * n_devices, 1)
    if per_dev_fit < 1:
        raise ValueError(
            f"sweep: memory budget {budget_bytes:,} bytes is too small for one point on each of "
            f"{n_devices} device(s) ({per_point_bytes:,} bytes per point)"
        )
    if max_per_device is not None:
        per_dev_fit = min(per_dev_fit, max(int(max_per_device), 1))
    fit = 1 << (int(per_dev_fit).bit_length() - 1)  # power of two <= per_dev_fit
    need = max(math.ceil(n_points / n_devices), math.ceil(MIN_CHUNK / n_devices), 1)
    need = 1 << (need - 1).bit_length()  # power of two >= need
    return n_devices * min(fit, need)


# ------------------------------------------------------------------------------- progress
class _Progress:
    """A one-line text progress bar on stderr, redrawn at most every 0.2 s."""

    def __init__(self, total: int, enabled: bool, stream=None, width: int = 30):
        self.total, self.enabled, self.width = total, enabled, width
        self.stream = sys.stderr if stream is None else stream
        self.t0 = time.perf_counter()
        self.last = -1.0

    def update(self, done: int, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self.last < 0.2:
            return
        self.last = now
        frac = done / self.total if self.total else 1.0
        filled = int(round(self.width * frac))
        elapsed = now - self.t0
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        eta_text = _hms(eta) if math.isfinite(eta) else "?"
        self.stream.write(
            f"\rsweep [{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:5.1f}% "
            f"{done:,}/{self.total:,} points, {rate:,.0f} points/s, ETA {eta_text}  "
        )
        self.stream.flush()

    def close(self, done: int) -> None:
        if self.enabled:
            self.update(done, force=True)
            self.stream.write("\n")
            self.stream.flush()


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


# ------------------------------------------------------------------------------- sweep
def sweep(
    fn: Callable,
    heli: Helicopter,
    params: Mapping[str, Any] | None = None,
    speeds=None,
    *,
    mode: str = "grid",
    n: int | None = None,
    seed: int | None = 0,
    flight: Flight | None = None,
    chunk_size: int | None = None,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET,
    progress: bool | None = None,
    devices: Sequence | None = None,
    checked: bool = False,
) -> SweepResult:
    """Evaluate ``fn(heli, flight)`` over a set of points; see the module docstring.

    ``fn`` takes a :class:`~jaxheli.Helicopter` and a :class:`~jaxheli.Flight` with scalar
    leaves and returns a pytree of arrays (e.g. :func:`longitudinal_roots`); it is compiled once
    per chunk size and helicopter layout (keep the same function object to reuse it).
    ``params`` maps dotted paths (``"rotor.hub_stiffness"``, ``"tailplane.volume_ratio"``,
    ``"flight.density"``...) to values (SI); ``speeds`` are airspeeds in m/s (axis
    ``"speed"``). ``mode="grid"``: every combination, axes in the order given then ``speed``;
    ``"random"`` / ``"lhs"``: ``n`` points drawn (uniform / Latin hypercube, ``seed``) within
    the range of each array; ``"points"``: the given arrays (one length) are the points.
    ``flight`` gives the leaves not swept (default level flight at sea
    level). ``chunk_size`` (rounded up to a multiple of the number of devices) overrides the
    choice from ``memory_budget_bytes``. ``progress``: a text bar on stderr (default: when
    stderr is a terminal and there is more than one chunk). ``devices``: default
    ``jax.devices()``.

    Returns a :class:`SweepResult`; ``n_invalid`` counts points with a reason code
    (:mod:`jaxheli.validity`): an output not finite, a ``converged`` output (if ``fn`` returns
    one, e.g. a trim's) False, an advance ratio beyond the model, a ``roots`` output faster
    than the flap regressing mode. ``reasons`` holds the codes, ``reason_counts()`` the counts
    per reason, ``invalid_points()`` where they are. ``checked=True`` raises
    :class:`jaxheli.validity.InvalidPointError` (a ``ValueError``) at the first invalid point
    (in order), naming its parameters and reasons, instead of returning.
    """
    base_flight = Flight() if flight is None else flight
    axes, coords, flat, shape = make_points(params, speeds, mode=mode, n=n, seed=seed)
    names = [k for k in flat]
    heli_paths, flight_fields = _split_paths(names)
    check_params(heli, flat)
    n_points = math.prod(shape)
    mesh = _mesh(devices)
    n_dev = mesh.size
    fdtype = np.dtype(jnp.result_type(float))

    # The helicopter and flight leaves as one base vector; per point only the leaves that the
    # swept parameters touch (derived ones converted on the host by with_params) travel.
    base_leaves, treedef = jax.tree.flatten((heli, base_flight))
    if any(np.ndim(x) != 0 for x in base_leaves):
        raise TypeError("sweep: the helicopter and flight must have scalar leaves")
    base = np.append(np.asarray(base_leaves, dtype=fdtype), 0.0).astype(fdtype)  # + spare

    def touched(idx):
        """Leaves at the points ``idx``: {leaf index: (len(idx),) values}."""
        h = with_params(heli, {p: flat[p][idx] for p in heli_paths}) if heli_paths else heli
        f = replace(base_flight, **{f: flat[a][idx] for a, f in flight_fields.items()})
        leaves = jax.tree.leaves((h, f))
        return {i: np.asarray(x, fdtype) for i, x in enumerate(leaves) if np.ndim(x) > 0}

    columns = sorted(touched(np.zeros(1, int)))
    K = max(4, 1 << max(len(columns) - 1, 0).bit_length())  # padded: fewer compilations
    idx_vec = np.array(columns + [len(base_leaves)] * (K - len(columns)), dtype=np.int32)

    h1, f1 = jax.tree.unflatten(treedef, list(base[:-1]))
    out1 = jax.eval_shape(fn, h1, f1)
    in_bytes = K * fdtype.itemsize
    out_bytes = _nbytes_per_point(out1) + 4  # + the int32 reason code
    result_bytes = n_points * (out_bytes + 1)  # + the valid mask
    temp_guess = _MEASURED.get(fn, TEMP_BYTES_PER_POINT)
    on_cpu = all(d.platform == "cpu" for d in mesh.devices.flat)
    cap = CPU_MAX_CHUNK if on_cpu else None
    chunk_budget = memory_budget_bytes - result_bytes
    if chunk_size is None:
        if chunk_budget <= 0:
            raise ValueError(
                f"sweep: the results alone need {result_bytes:,} bytes "
                f"({n_points:,} points x {out_bytes:,} bytes), more than memory_budget_bytes = "
                f"{memory_budget_bytes:,}: raise the budget, return less from fn or sweep in parts"
            )
        per_point = chunk_bytes_per_point(in_bytes, out_bytes, temp_guess, len(names))
        C = choose_chunk_size(n_points, per_point, chunk_budget, n_dev, cap)
    else:
        if isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1:
            raise ValueError(f"sweep: chunk_size must be a positive integer, got {chunk_size!r}")
        C = n_dev * math.ceil(int(chunk_size) / n_dev)

    replicated = NamedSharding(mesh, P())
    batch_sharding = NamedSharding(mesh, P("batch"))

    def put(x, sharding):
        return jax.make_array_from_callback(x.shape, sharding, lambda i: x[i])

    base_dev, idx_dev = put(base, replicated), put(idx_vec, replicated)

    def chunk_args(start: int, size: int):
        idx = np.minimum(np.arange(start, start + size), n_points - 1)  # pad: repeat the last
        vals = np.zeros((size, K), fdtype)
        leaves = touched(idx)
        assert sorted(leaves) == columns, (sorted(leaves), columns)
        for j, i in enumerate(columns):
            vals[:, j] = leaves[i]
        return base_dev, put(vals, batch_sharding), idx_dev

    compile_s = 0.0
    for _ in range(8):
        args0 = chunk_args(0, C)
        # One chunk: the program shared by every sweep of fn over up to K parameters (compile
        # time dominates). Several: one specialised to these parameters (run time dominates).
        specialised = tuple(columns) if n_points > C else None
        compiled, secs = _compile(fn, treedef, mesh, args0, specialised)
        compile_s += secs
        stats = _memory_stats(compiled)
        if stats is None:
            break
        temp_pp = math.ceil(stats["temp"] * n_dev / C)
        _MEASURED[fn] = max(temp_pp, 1)
        if chunk_size is not None:
            break
        per_point = chunk_bytes_per_point(in_bytes, out_bytes, temp_pp, len(names))
        if C * per_point <= chunk_budget or C <= n_dev:
            break
        C = choose_chunk_size(n_points, per_point, chunk_budget, n_dev, cap)

    n_chunks = math.ceil(n_points / C)
    out_leaves, out_treedef = jax.tree.flatten(out1)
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
                at = ", ".join(f"{k} = {flat[k][i]:.6g}" for k in names) or "the only point"
                bar.close(stop)
                raise InvalidPointError(
                    f"sweep: point {i} ({at}) is invalid: {_describe_code(codes[i])}"
                )

    t0 = time.perf_counter()
    pending = None
    for k in range(n_chunks):
        start = k * C
        if k == 0:
            args, args0 = args0, None
        else:
            args = chunk_args(start, C)
        out = compiled(*args)  # dispatched asynchronously
        del args
        if pending is not None:
            collect(*pending)
        pending = (out, start)
        del out
    if pending is not None:
        collect(*pending)
    run_s = time.perf_counter() - t0
    bar.close(n_points)

    values = jax.tree.unflatten(out_treedef, [r.reshape(shape + r.shape[1:]) for r in results])
    valid = codes == 0
    out_of_range_lines = []
    flagged = np.flatnonzero(codes & PARAMETER_OUT_OF_RANGE)
    if flagged.size:  # name the leaves, on the host, from the flagged points' own values
        varying = touched(flagged)
        leaves = [varying.get(i, x) for i, x in enumerate(base_leaves)]
        out_of_range_lines = _out_of_range(*jax.tree.unflatten(treedef, leaves))
    info = {
        "n_points": n_points,
        "chunk_size": C,
        "n_chunks": n_chunks,
        "specialised": specialised is not None,
        "padded_points": n_chunks * C - n_points,
        "devices": [str(d) for d in mesh.devices.flat],
        "n_devices": n_dev,
        "memory_budget_bytes": int(memory_budget_bytes),
        "result_bytes": int(result_bytes),
        "input_bytes_per_point": in_bytes,
        "output_bytes_per_point": out_bytes,
        "temp_bytes_per_point": _MEASURED.get(fn, temp_guess),
        "chunk_bytes": int(C * chunk_bytes_per_point(in_bytes, out_bytes,
                                                     _MEASURED.get(fn, temp_guess), len(names))),
        "n_params": len(names),
        "compile_s": compile_s,
        "run_s": run_s,
        "points_per_s": n_points / run_s if run_s > 0 else float("inf"),
        "n_invalid": int(n_points - np.count_nonzero(valid)),
        "reason_counts": _count_reasons(codes),
        "out_of_range": out_of_range_lines,
    }  # fmt: skip
    return SweepResult(axes, coords, values, valid.reshape(shape), mode, info, codes.reshape(shape))


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
