"""Validity codes: every leaf's documented range is a traced check (``parameter_out_of_range``),
named on the host, flagged in sweeps."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli import Flight, presets, validity, with_params
from jaxheli.pytree import leaf_fields

HELI = presets.load("generic_hingeless")
FLIGHT = Flight(speed=40.0)
BIT = validity.PARAMETER_OUT_OF_RANGE


def _outside(meta) -> float:
    """A value just outside a leaf's documented range."""
    if meta.get("gt") is not None:
        return meta["gt"] - 0.5
    if meta.get("ge") is not None:
        return meta["ge"] - 0.5
    if meta.get("lt") is not None:
        return meta["lt"] + 0.5
    return meta["le"] + 0.5


RANGED = [
    (path, meta)
    for path, _, meta in leaf_fields(HELI)
    if any(meta.get(k) is not None for k in ("gt", "ge", "lt", "le"))
]


@pytest.fixture(scope="module")
def code_of():
    # one compiled program for every helicopter of this structure
    return jax.jit(validity.point_code)


def test_every_ranged_leaf_out_of_range_is_flagged_and_named(code_of):
    assert len(RANGED) > 30
    assert int(code_of(HELI, FLIGHT)) == 0
    for path, meta in RANGED:
        bad = with_params(HELI, {path: _outside(meta)})  # no validation: as under jit
        assert int(code_of(bad, FLIGHT)) & BIT, path
        lines = validity.out_of_range(bad, FLIGHT)
        assert lines and lines[0].startswith(f"{path} = "), (path, lines)


def test_flight_leaves_and_cross_constraints_are_checked(code_of):
    fast = dataclasses.replace(FLIGHT, speed=40.0)
    thin = jaxheli.pytree.replace(FLIGHT, density=0.1)  # unvalidated, as a traced value
    assert int(code_of(HELI, thin)) & BIT
    assert validity.out_of_range(HELI, thin)[0].startswith("flight.density = 0.1")
    assert int(code_of(HELI, fast)) & BIT == 0
    # solidity >= 1 and an indefinite inertia tensor: in range leaf by leaf, not together
    wide = with_params(HELI, {"rotor.chord": 0.99 * np.pi * float(HELI.rotor.radius) / 4 * 1.2})
    assert int(code_of(wide, FLIGHT)) & BIT
    assert "solidity" in " ".join(validity.out_of_range(wide))
    skew = with_params(HELI, {"mass.Ixz": 2.0 * float(HELI.mass.Izz)})
    assert int(code_of(skew, FLIGHT)) & BIT
    assert "Ixz^2 < Ixx Izz" in " ".join(validity.out_of_range(skew))


def test_the_reported_case_under_jit():
    # with_params(heli, {"rotor.radius": -6.4}) under jit trims "converged"; it is flagged
    @jax.jit
    def code(radius, stiffness):
        h = with_params(HELI, {"rotor.radius": radius, "rotor.hub_stiffness": stiffness})
        return validity.point_code(h, FLIGHT)

    assert int(code(-6.4, float(HELI.rotor.hub_stiffness))) & BIT
    assert int(code(float(HELI.rotor.radius), -1.0)) & BIT
    assert int(code(float(HELI.rotor.radius), float(HELI.rotor.hub_stiffness))) == 0
    assert validity.reason_names(BIT) == ["parameter_out_of_range"]


def _cheap(heli, flight):
    r = heli.rotor
    return {"x": r.hub_stiffness * flight.speed + r.radius, "roots": jnp.zeros(2, complex)}


def test_sweep_flags_and_names_out_of_range_leaves():
    bad = with_params(HELI, {"rotor.hub_stiffness": -5.0})
    res = jaxheli.sweep(_cheap, bad, {"tailplane.volume_ratio": [0.05, 0.1]}, speeds=[0.0, 10.0])
    assert res.n_invalid == res.n_points
    assert res.reason_counts()["parameter_out_of_range"] == res.n_points
    assert res.info["out_of_range"] == ["rotor.hub_stiffness = -5 N m/rad (must be >= 0 N m/rad)"]
    assert "rotor.hub_stiffness = -5" in res.validity_summary()
    good = jaxheli.sweep(_cheap, HELI, {"tailplane.volume_ratio": [0.05, 0.1]}, speeds=[0.0, 10.0])
    assert good.n_invalid == 0 and good.info["out_of_range"] == []
