"""The points of a sweep: grids, random samples, Latin hypercubes, given points; checks of the
parameter paths and values."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from jaxheli.model._flight import Flight
from jaxheli.model._helicopter import PART_TYPES, Helicopter, with_params
from jaxheli.pytree import check_value

#: Axis name of the ``speeds`` argument (m/s) and of scattered (random, LHS) points.
SPEED_AXIS = "speed"


POINT_AXIS = "point"


FLIGHT_PATHS = ("flight.speed", "flight.climb_angle", "flight.density")


MODES = ("grid", "random", "lhs", "points")


_DERIVED_RANGES = {
    "tailplane.volume_ratio": {"ge": 0.0, "unit": "-"},
    "rotor.lambda_beta": {"ge": 1.0, "lt": 3.0, "unit": "-"},
}


# ------------------------------------------------------------------------------- points
def make_points(
    params: Mapping[str, Any] | None,
    speeds: ArrayLike | None = None,
    *,
    mode: str = "grid",
    n: int | None = None,
    seed: int | None = 0,
) -> tuple[tuple[str, ...], dict[str, np.ndarray], dict[str, np.ndarray], tuple[int, ...]]:
    """The points of a sweep.

    A grid is the Cartesian product of the given 1-D values (axes in the order given,
    ``speed`` last); ``"random"`` draws ``n`` points uniformly and ``"lhs"`` a Latin
    hypercube of ``n`` points, both within the range (min to max) of each given array;
    ``"points"`` takes the arrays (all of one length) as the points themselves.

    Args:
        params: dotted parameter paths (``"rotor.radius"``, ``"flight.density"``) mapped to
            1-D arrays of values, in the paths' units; ``None``: none.
        speeds: flight speeds (m/s), 1-D, the ``"speed"`` axis; ``None``: none.
        mode: one of :data:`MODES`: ``"grid"``, ``"random"``, ``"lhs"``, ``"points"``.
        n: the number of points of ``"random"`` and ``"lhs"`` (``None`` otherwise, or the
            length of the ``"points"`` arrays).
        seed: the seed of NumPy's generator for ``"random"`` and ``"lhs"``.

    Returns:
        ``(axes, coords, flat, shape)``: the axis names of the result (``("point",)`` for
        scattered points and for a grid of no parameters), the values along each axis, each
        parameter (``"speed"`` for ``speeds``) mapped to its ``(n_points,)`` values in C order
        of ``shape``, and the shape of the result.

    Raises:
        ValueError: an unknown ``mode``; ``speeds`` given with ``params["flight.speed"]``;
            arrays that are not 1-D, empty or not finite; arrays of different lengths for
            ``"points"``; ``n`` missing or below 1 for ``"random"``/``"lhs"``, given for a grid
            or different from the number of ``"points"``.
        TypeError: a parameter name that is not a string, or values that are not numbers.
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
    """Check the paths and values of a sweep's parameters against the helicopter's ranges.

    Args:
        heli: the helicopter whose paths are swept.
        values: dotted paths, ``"speed"`` or ``"flight.*"``, mapped to arrays of values.

    Raises:
        KeyError: an unknown parameter path.
        ValueError: a value out of range, naming the path (as the part's constructor says).
        TypeError: a value that is not a real number.
    """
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
