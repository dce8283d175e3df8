"""Validity of computed points: reason codes that survive ``jit`` and ``vmap``, and a checked mode.

Inside ``jit``/``vmap`` a computation cannot raise, so a failed trim or a NaN would flow
silently into an optimiser or a sweep. Every point therefore gets an integer *reason code*, a
bit set of the reasons below (0 = valid), computed inside the compiled program from the
helicopter, the flight condition and what the function returned:

======================  =====  ============================================================
reason                  bit    meaning
======================  =====  ============================================================
``trim_failed``         1      a ``converged`` output is False (trim residual above tolerance)
``nonfinite``           2      some floating-point output is NaN or infinite
``high_advance_ratio``  4      ``|mu| = |V| / (Omega R) >`` :data:`MU_MAX` (0.5): beyond the
                               small-mu expansions of the rotor model (MODEL.md 4)
``reversed_flow``       8      ``|mu| >`` :data:`MU_REVERSED` (1.0): the reversed-flow circle
                               (diameter mu R) covers the whole retreating blade
``flap_bandwidth``      16     a root in a ``roots`` output is faster than
                               :data:`BANDWIDTH_FRACTION` gamma Omega / 16 (1/s), the flap
                               regressing mode: quasi-static flapping is invalid (MODEL.md 8)
``blade_stall``         64     a ``thrust`` output (N) gives a blade loading ``C_T / s``
                               above :data:`CT_SOLIDITY_MAX` (0.2, a mean blade lift
                               coefficient ``6 C_T / s`` of 1.2): the blades would stall, so
                               the rotor's linear aerodynamics do not hold
``parameter_out_of_``   32     a leaf of the helicopter or the flight condition is outside
``range``                      its documented range (the range a part's constructor checks;
                               traced values built by :func:`jaxheli.with_params` are not
                               checked there): :func:`out_of_range` names the leaves
======================  =====  ============================================================

:func:`point_code` computes the code (traceable); :func:`reason_names` and :func:`describe`
decode it on the host; :func:`count_reasons` counts points per reason. :func:`checked` wraps a
function of ``(heli, flight)`` so that it raises :class:`InvalidPointError` (a ``ValueError``)
on an invalid point, through :mod:`jax.experimental.checkify`; :func:`jaxheli.sweep` has
``checked=True``, which stops at the first chunk with an invalid point and names it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from numpy.typing import ArrayLike

from jaxheli.linear._trim import Trim, trim_tolerance
from jaxheli.model._flight import Flight
from jaxheli.model._helicopter import Helicopter
from jaxheli.pytree import key_name, leaf_fields, range_text

__all__ = [
    "BANDWIDTH_FRACTION",
    "BLADE_STALL",
    "CT_SOLIDITY_MAX",
    "FLAP_BANDWIDTH",
    "HIGH_ADVANCE_RATIO",
    "InvalidPointError",
    "MU_MAX",
    "MU_REVERSED",
    "NONFINITE",
    "PARAMETER_OUT_OF_RANGE",
    "REVERSED_FLOW",
    "TRIM_FAILED",
    "checked",
    "count_reasons",
    "describe",
    "out_of_range",
    "parameters_in_range",
    "point_code",
    "reason_names",
    "summary",
    "trim_converged",
]


#: Reason bits, in the order they are reported.
TRIM_FAILED = 1
NONFINITE = 2
HIGH_ADVANCE_RATIO = 4
REVERSED_FLOW = 8
FLAP_BANDWIDTH = 16
PARAMETER_OUT_OF_RANGE = 32
BLADE_STALL = 64
REASONS: dict[str, int] = {
    "trim_failed": TRIM_FAILED,
    "nonfinite": NONFINITE,
    "high_advance_ratio": HIGH_ADVANCE_RATIO,
    "reversed_flow": REVERSED_FLOW,
    "flap_bandwidth": FLAP_BANDWIDTH,
    "parameter_out_of_range": PARAMETER_OUT_OF_RANGE,
    "blade_stall": BLADE_STALL,
}
#: One line per reason, for reports and error messages.
REASON_TEXT: dict[str, str] = {
    "trim_failed": "trim did not converge (scaled residual above tolerance)",
    "nonfinite": "an output is NaN or infinite",
    "high_advance_ratio": "advance ratio |mu| > 0.5: outside the rotor model's validity",
    "reversed_flow": "advance ratio |mu| > 1: reversed flow covers the retreating blade",
    "flap_bandwidth": "a root is faster than the flap regressing mode (gamma Omega / 16): "
    "quasi-static flapping invalid",
    "parameter_out_of_range": "a helicopter or flight parameter is outside its documented range",
    "blade_stall": "blade loading C_T/s above 0.2: the blades would stall (linear aerodynamics "
    "invalid)",
}
#: Advance ratio beyond which a point is flagged ``high_advance_ratio``.
MU_MAX = 0.5
#: Advance ratio beyond which a point is flagged ``reversed_flow``.
MU_REVERSED = 1.0
#: A root with ``|lambda| > BANDWIDTH_FRACTION gamma Omega / 16`` is flagged ``flap_bandwidth``.
BANDWIDTH_FRACTION = 1.0
#: Largest blade loading ``C_T / s`` (thrust coefficient over solidity) before ``blade_stall``:
#: a mean blade lift coefficient ``6 C_T / s`` of 1.2, about the stall of the sections a
#: constant lift slope describes; real rotors stay below about 0.12-0.15 in forward flight.
CT_SOLIDITY_MAX = 0.2


def trim_converged(t: Trim) -> jax.Array:
    """Whether a trim converged, with the tolerance of its precision.

    Identical to ``t.converged``; traceable.

    Args:
        t: a :class:`~jaxheli.Trim` (or anything with its ``residual``, the scaled residual
            norm, possibly batched).

    Returns:
        Boolean, ``t.residual``'s shape: the residual is finite and below the tolerance of its
        dtype.
    """
    res = jnp.asarray(t.residual)
    return jnp.isfinite(res) & (res < trim_tolerance(res.dtype))


class InvalidPointError(ValueError):
    """Raised by checked mode (:func:`checked`, ``sweep(checked=True)``) on an invalid point."""


def _range_checks(heli, flight) -> list[tuple[str, str, Any]]:
    """``(path, what it must satisfy, ok)`` of every leaf of ``heli`` and ``flight`` with a
    documented range, and of the constraints between leaves (solidity, inertia); ``ok`` is a
    boolean array (NumPy for concrete leaves, traced inside ``jit``)."""
    items = _leaves(heli, flight)
    xp = np if all(_concrete(v) for _, v, _ in items) else jnp
    checks = []
    for path, value, meta in items:
        v = xp.asarray(value)
        ok = xp.isfinite(v)
        for key, op in (("gt", xp.greater), ("ge", xp.greater_equal), ("lt", xp.less),
                        ("le", xp.less_equal)):  # fmt: skip
            if meta.get(key) is not None:
                ok = ok & op(v, meta[key])
        checks.append((path, range_text(meta), ok))
    r, m = heli.rotor, heli.mass
    solidity = r.blades * xp.asarray(r.chord) / (np.pi * xp.asarray(r.radius))
    checks.append(("rotor.chord", "solidity b c / (pi R) < 1", solidity < 1.0))
    ixz2 = xp.asarray(m.Ixz) ** 2
    checks.append(("mass.Ixz", "Ixz^2 < Ixx Izz", ixz2 < xp.asarray(m.Ixx) * xp.asarray(m.Izz)))
    return checks


def _leaves(heli, flight) -> list[tuple[str, Any, dict]]:
    return leaf_fields(heli) + (leaf_fields(flight, "flight.") if flight is not None else [])


def _concrete(v) -> bool:
    return not isinstance(v, jax.core.Tracer)


def parameters_in_range(heli: Helicopter, flight: Flight | None = None) -> jax.Array:
    """Whether every leaf of ``heli`` (and ``flight``) is inside its documented range.

    The range is the one its part's constructor checks, plus the constraints between leaves
    (solidity ``b c / (pi R) < 1``, ``Ixz^2 < Ixx Izz``). Traceable: the check for values
    that :func:`jaxheli.with_params` set without validation, inside ``jit``/``vmap``.

    Args:
        heli: the helicopter.
        flight: the flight condition; ``None`` checks the helicopter alone.

    Returns:
        A boolean scalar: True when every leaf (every element of an array leaf) is in range.
    """
    ok = jnp.asarray(True)
    for _, _, leaf_ok in _range_checks(heli, flight):
        ok = ok & jnp.all(jnp.asarray(leaf_ok))
    return ok


def out_of_range(heli: Helicopter, flight: Flight | None = None) -> list[str]:
    """Lines naming each leaf of ``heli`` (and ``flight``) outside its documented range.

    Concrete values only (call it outside ``jit``).

    Args:
        heli: the helicopter.
        flight: the flight condition; ``None`` checks the helicopter alone.

    Returns:
        One line a leaf out of range, with its value (the first offending one for arrays),
        unit and range; ``[]`` when all are in range.
    """
    lines = []
    leaves = {p: (v, m) for p, v, m in _leaves(heli, flight)}
    for path, text, ok in _range_checks(heli, flight):
        ok = np.asarray(ok)
        if np.all(ok):
            continue
        value, meta = leaves[path]
        v = np.broadcast_to(np.asarray(value, dtype=float), ok.shape)[~ok].ravel()[0]
        lines.append(f"{path} = {v:g} {meta.get('unit', '')}".rstrip() + f" (must be {text})")
    return lines


def point_code(heli: Helicopter, flight: Flight, out: Any = None) -> jax.Array:
    """The reason code of one point; traceable (jit, vmap, grad-free).

    Leaves of ``out`` named ``converged`` (last key of their path) are trim flags, a leaf
    named ``roots`` (complex, 1/s) is checked against the flap bandwidth, one named
    ``thrust`` (main-rotor thrust, N) against the blade loading, every floating-point leaf
    must be finite; the leaves of ``heli`` and ``flight`` must be inside their documented
    ranges, and the advance ratio below :data:`MU_MAX` and :data:`MU_REVERSED`.

    Args:
        heli: the point's helicopter (scalar leaves).
        flight: the point's flight condition (scalar leaves).
        out: what was computed there, a pytree; ``None`` checks the inputs alone.

    Returns:
        The code, an int32 scalar: the bits of the reasons found, 0 = valid.
    """
    code = jnp.zeros((), jnp.int32)
    omega_r = heli.rotor.omega * heli.rotor.radius
    mu = jnp.abs(flight.speed) / omega_r
    code = code | jnp.where(mu > MU_MAX, HIGH_ADVANCE_RATIO, 0)
    code = code | jnp.where(mu > MU_REVERSED, REVERSED_FLOW, 0)
    code = code | jnp.where(parameters_in_range(heli, flight), 0, PARAMETER_OUT_OF_RANGE)
    if out is None:
        return code
    flat, _ = jax.tree_util.tree_flatten_with_path(out)
    for path, leaf in flat:
        leaf = jnp.asarray(leaf)
        name = key_name(path[-1]) if path else ""
        if name == "converged":
            code = code | jnp.where(jnp.all(leaf), 0, TRIM_FAILED)
            continue
        if jnp.issubdtype(leaf.dtype, jnp.inexact):
            code = code | jnp.where(jnp.all(jnp.isfinite(leaf)), 0, NONFINITE)
        if name == "thrust":
            r = heli.rotor
            c_t = leaf / (flight.density * r.disc_area * r.tip_speed**2)
            code = code | jnp.where(jnp.all(c_t / r.solidity <= CT_SOLIDITY_MAX), 0, BLADE_STALL)
        if name == "roots" and jnp.issubdtype(leaf.dtype, jnp.inexact):
            bound = BANDWIDTH_FRACTION * heli.rotor.lock_number(flight.density) * heli.rotor.omega
            bound = bound / 16.0
            fast = jnp.any(jnp.abs(leaf) > bound)
            code = code | jnp.where(fast, FLAP_BANDWIDTH, 0)
    return code.astype(jnp.int32)


def reason_names(code: int) -> list[str]:
    """The reason names set in one ``code``.

    Args:
        code: a reason code (:func:`point_code`).

    Returns:
        The names (keys of ``REASONS``) in the order they are reported; empty for a valid point.
    """
    code = int(code)
    return [name for name, bit in REASONS.items() if code & bit]


def describe(code: int) -> str:
    """A readable line for one ``code``.

    Args:
        code: a reason code (:func:`point_code`).

    Returns:
        ``"valid"`` or the reasons, each with its one-line meaning, joined by ``"; "``.
    """
    names = reason_names(code)
    if not names:
        return "valid"
    return "; ".join(f"{n} ({REASON_TEXT[n]})" for n in names)


def count_reasons(codes: ArrayLike) -> dict[str, int]:
    """Number of points flagged with each reason (a point may have several).

    Args:
        codes: reason codes, any shape; a negative code (invalid without a recorded reason)
            counts for no reason.

    Returns:
        Every reason name (zeros included) mapped to its number of points.
    """
    codes = np.asarray(codes).astype(np.int64)
    codes = np.where(codes > 0, codes, 0)  # negative: invalid without a recorded reason
    return {name: int(np.count_nonzero(codes & bit)) for name, bit in REASONS.items()}


def summary(
    codes: ArrayLike,
    coords: Mapping[str, np.ndarray] | None = None,
    max_examples: int = 3,
    out_of_range_lines: list[str] | None = None,
) -> str:
    """Text report: how many points are invalid, per reason, and where.

    Args:
        codes: reason codes, any shape; negative codes are counted as invalid without a
            recorded reason.
        coords: names mapped to arrays of the shape of ``codes``: the coordinates printed for
            each example point; ``None`` prints its index.
        max_examples: how many points of each reason are shown.
        out_of_range_lines: lines from :func:`out_of_range`, naming the leaves behind
            ``parameter_out_of_range``.

    Returns:
        The report, several lines.
    """
    codes = np.asarray(codes).astype(np.int64)
    n = codes.size
    bad = int(np.count_nonzero(codes))
    lines = [f"{bad:,} of {n:,} points invalid"]
    unknown = int(np.count_nonzero(codes < 0))
    if unknown:
        lines.append(f"  {unknown:,} without a recorded reason (e.g. a file written before codes)")
    codes = np.where(codes > 0, codes, 0)
    for name, count in count_reasons(codes).items():
        if not count:
            continue
        lines.append(f"  {name}: {count:,} ({REASON_TEXT[name]})")
        if name == "parameter_out_of_range":
            lines += [f"    {line}" for line in out_of_range_lines or []]
        where = np.flatnonzero(codes.ravel() & REASONS[name])[:max_examples]
        for i in where:
            if coords:
                at = ", ".join(f"{k}={np.asarray(v).ravel()[i]:.6g}" for k, v in coords.items())
            else:
                at = f"index {np.unravel_index(i, codes.shape)}"
            lines.append(f"    e.g. {at}")
    return "\n".join(lines)


def checked(fn: Callable, *, vmap: bool = False, jit: bool = True) -> Callable:
    """``fn(heli, flight)`` that raises :class:`InvalidPointError` on an invalid point.

    The returned function computes ``out = fn(heli, flight)`` and :func:`point_code` of it
    under :func:`jax.experimental.checkify.checkify` (so it works inside the compiled
    program, one check per reason) and raises, naming the reason, when any point is invalid;
    otherwise it returns ``out``.

    Args:
        fn: a function of ``(heli, flight)`` returning a pytree of arrays.
        vmap: map over a leading batch axis of every leaf of ``heli`` and ``flight`` (build
            the batch with :func:`jaxheli.with_params`, which does not validate).
        jit: compile it (once per input shapes).

    Returns:
        The checked function of ``(heli, flight)``; it raises :class:`InvalidPointError` (a
        ``ValueError``) with the first reason found.
    """
    from jax.experimental import checkify

    def one(heli, flight):
        out = fn(heli, flight)
        code = point_code(heli, flight, out)
        for name, bit in REASONS.items():
            checkify.check((code & bit) == 0, f"invalid point: {name}: {REASON_TEXT[name]}")
        return out

    body = jax.vmap(one) if vmap else one
    run = checkify.checkify(body)
    if jit:
        run = jax.jit(run)

    def wrapper(heli, flight):
        err, out = run(heli, flight)
        msg = err.get()
        if msg is not None:
            raise InvalidPointError(msg.split(" (`check` failed)")[0].split("\n")[0])
        return out

    wrapper.__doc__ = f"Checked version of {getattr(fn, '__name__', 'fn')} (raises on invalid)."
    return wrapper
