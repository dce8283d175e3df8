"""The full trim with the body-axis or the lateral derivatives in one Newton loop (single
points) against the two passes (the trim, then the derivatives) that batched and
differentiated programs run: the same numbers, the same convergence, the loop in an eager
call's program only, and the two passes' derivative."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _helpers import assert_same_fields, assert_unconverged_in_both, while_loop_count

import jaxheli
from jaxheli import pytree
from jaxheli.linear import _trimmed

jax.config.update("jax_enable_x64", True)

# the full trim with the body-axis or the lateral derivatives: one structure (large programs)
FULL = {
    "body": (_trimmed._one_loop_body, _trimmed._two_passes_body, _trimmed._fused_body, "Lu"),
    "lateral": (
        _trimmed._one_loop_lateral, _trimmed._two_passes_lateral, _trimmed._fused_lateral, "Lv"
    ),
}  # fmt: skip


@pytest.fixture(scope="module", params=sorted(FULL))
def full_programs(request):
    one_loop, two_passes, fused, name = FULL[request.param]
    return jax.jit(one_loop), jax.jit(two_passes), fused, name


def test_one_loop_gives_the_two_passes_full_trim_derivatives(full_programs):
    one_loop, two_passes, _, name = full_programs
    heli = jaxheli.presets.load("bo105")
    for speed in (0.0, 20.0, 60.0):
        flight = jaxheli.Flight(speed=speed)
        one, two = one_loop(heli, flight), two_passes(heli, flight)
        assert_same_fields(one, two)
        assert bool(one[0].converged)
        assert float(jnp.abs(getattr(one[1], name))) > 0.0  # a filled table, not zeros


def test_a_full_trim_that_does_not_converge_says_so_in_both(monkeypatch):
    assert_unconverged_in_both(monkeypatch, [f[:2] for f in FULL.values()])


@pytest.mark.parametrize(
    ("model", "two_passes"),
    [("coupled", "body"), ("body_derivatives", "body"), ("lateral", "lateral"),
     ("lateral_derivatives", "lateral")],
)  # fmt: skip
def test_an_eager_full_trim_model_runs_one_loop_and_the_users_jit_two_passes(model, two_passes):
    fn = getattr(jaxheli, model)
    heli = jaxheli.presets.load("bo105")
    flight = jaxheli.Flight(speed=30.0)
    eager = while_loop_count(fn.jitted, heli, flight)
    users_jit = while_loop_count(lambda h, f: fn(h, f), heli, flight)
    assert eager < users_jit and users_jit >= while_loop_count(FULL[two_passes][1], heli, flight)
    tail_less = pytree.replace(heli, tail_rotor=pytree.replace(heli.tail_rotor, absent=True))
    with pytest.raises(ValueError, match="tail_rotor"):
        fn(tail_less, flight)


def test_the_full_trim_loops_derivative_is_that_of_the_two_passes(full_programs):
    one_loop, _, fused, name = full_programs
    heli = jaxheli.presets.load("bo105")  # the structure the fixture's programs have
    flight = jaxheli.Flight(speed=30.0)

    def value(k, fn):  # Lu (body) or Lv (lateral): hub stiffness moves the rolling moments
        return getattr(fn(jaxheli.with_params(heli, {"rotor.hub_stiffness": k}), flight)[1], name)

    k = jnp.asarray(float(heli.rotor.hub_stiffness) + 5.0e4)
    _, g = jax.jit(lambda k: jax.jvp(lambda k: value(k, fused), (k,), (1.0,)))(k)
    h = 1e-4 * float(k)
    fd = (value(k + h, one_loop) - value(k - h, one_loop)) / (2 * h)
    assert abs(float(g)) > 1e-12
    np.testing.assert_allclose(float(g), float(fd), rtol=1e-6)
