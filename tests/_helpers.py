"""Helpers shared by several test files (float64 is set once, in conftest.py)."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
from scipy.optimize import linear_sum_assignment

from jaxheli import presets


def sorted_roots(ev, decimals: int | None = 9) -> np.ndarray:
    """Roots in ascending (real, imaginary) order; ``decimals`` rounds the sort keys so that
    roots equal to rounding keep a fixed order (None: exact keys)."""
    ev = np.asarray(ev)
    if decimals is None:
        return ev[np.lexsort((ev.imag, ev.real))]
    return ev[np.lexsort((np.round(ev.imag, decimals), np.round(ev.real, decimals)))]


def assignment_error(a, b) -> float:
    """Largest distance between two root sets matched one to one (minimum-cost assignment)."""
    C = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    i, j = linear_sum_assignment(C)
    return float(C[i, j].max())


def relative_match_error(got, want) -> float:
    """Largest relative distance from each wanted root to a distinct nearest got root."""
    got, worst = list(got), 0.0
    for z in want:
        k = int(np.argmin([abs(z - g) for g in got]))
        worst = max(worst, abs(z - got.pop(k)) / max(1.0, abs(z)))
    return worst


def preset_toml(name: str = "generic_hingeless") -> dict:
    """The raw TOML mapping of a preset file (a fresh deep copy, safe to edit)."""
    with presets.path(name).open("rb") as fh:
        return copy.deepcopy(tomllib.load(fh))


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    """Run the ``jaxheli`` command in this process: ``(exit code, stdout, stderr)``, the
    output read through pytest's ``capsys``."""
    from jaxheli import cli

    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def assert_same_fields(one, two) -> None:
    """Two tuples of NamedTuples (a trim and its derivatives) field by field: equal flags,
    values within 1e-12 relative, and residuals both at the rounding floor (below 1e-12)."""
    for part_one, part_two in zip(one, two, strict=True):
        for field in part_one._fields:
            a, b = np.asarray(getattr(part_one, field)), np.asarray(getattr(part_two, field))
            if field == "residual":
                # the rounding floor of the balance, from another program's arithmetic
                assert a < 1e-12 and b < 1e-12, (field, a, b)
            elif a.dtype == bool:
                np.testing.assert_array_equal(a, b, err_msg=field)
            else:
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max(),
                                           err_msg=field)  # fmt: skip


def while_loop_count(fn, *args) -> int:
    """How many while loops the jaxpr of ``fn(*args)`` holds (nested ones included)."""
    import jax

    return str(jax.make_jaxpr(fn)(*args)).count("while[")


def assert_unconverged_in_both(monkeypatch, pairs) -> None:
    """For each ``(one_loop, two_passes)`` of :mod:`jaxheli.linear._trimmed`: a start far from
    the trim and one Newton step (bo105 at 60 m/s), after which both say the trim did not
    converge, with the same controls and residual."""
    import jax

    import jaxheli
    from jaxheli.linear import _trim, _trimmed

    heli = jaxheli.presets.load("bo105")
    flight = jaxheli.Flight(speed=60.0)
    far = _trim.initial_guess
    # a start far from the trim and one step: neither reaches the tolerance
    for module in (_trim, _trimmed):
        monkeypatch.setattr(module, "TRIM_ITERATIONS", 1)
        monkeypatch.setattr(module, "initial_guess", lambda h, f: 1.5 * far(h, f))
    # (new functions: JAX keeps the traces of the module's own, made with the constants)
    for one_loop, two_passes in pairs:
        a = jax.jit(lambda h, f, fn=one_loop: fn(h, f))(heli, flight)
        b = jax.jit(lambda h, f, fn=two_passes: fn(h, f))(heli, flight)
        assert not bool(a[0].converged) and not bool(b[0].converged)
        np.testing.assert_allclose(float(a[0].theta0), float(b[0].theta0), rtol=1e-12)
        np.testing.assert_allclose(float(a[0].residual), float(b[0].residual), rtol=1e-9)
        assert float(a[0].residual) > 1e-6
