"""The symmetric trim and the longitudinal derivatives in one Newton loop (single points)
against the two passes (the trim, then the derivatives) that batched and differentiated
programs run: the same numbers, the same convergence, and the two passes chosen under vmap
and differentiation. The full trim's loops: test_trimmed_full.py."""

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

# (preset, inflow, speeds m/s): a hingeless rotor from hover up, and the Pitt-Peters inflow
CASES = [("bo105", "uniform", (0.0, 20.0, 60.0)), ("lynx", "pitt_peters", (20.0,))]


@pytest.fixture(scope="module")
def programs():
    return jax.jit(_trimmed._one_loop), jax.jit(_trimmed._two_passes)


def _heli(name, inflow):
    heli = jaxheli.presets.load(name)
    if inflow != heli.rotor.inflow:
        heli = pytree.replace(heli, rotor=pytree.replace(heli.rotor, inflow=inflow))
    return heli


@pytest.mark.parametrize(("name", "inflow", "speeds"), CASES)
def test_one_loop_gives_the_two_passes_numbers(programs, name, inflow, speeds):
    one_loop, two_passes = programs
    heli = _heli(name, inflow)
    for speed in speeds:
        flight = jaxheli.Flight(speed=speed)
        assert_same_fields(one_loop(heli, flight), two_passes(heli, flight))


def test_a_trim_that_does_not_converge_says_so_in_both(monkeypatch):
    assert_unconverged_in_both(monkeypatch, [(_trimmed._one_loop, _trimmed._two_passes)])


def test_an_eager_call_runs_one_loop_and_everything_else_the_two_passes():
    heli = jaxheli.presets.load("generic_hingeless")
    flight = jaxheli.Flight(speed=30.0)
    eager = while_loop_count(jaxheli.longitudinal.jitted, heli, flight)
    users_jit = while_loop_count(lambda h, f: jaxheli.longitudinal(h, f), heli, flight)
    speeds = jnp.array([0.0, 30.0, 60.0])
    users_vmap = while_loop_count(
        jax.vmap(lambda v: jaxheli.longitudinal(heli, jaxheli.Flight(speed=v))), speeds
    )
    two_passes = while_loop_count(_trimmed._two_passes, heli, flight)
    assert eager < users_jit and users_jit >= two_passes and users_vmap >= two_passes
    # and the eager program gives the user's program's numbers
    a = jaxheli.longitudinal(heli, flight)
    b = jax.jit(lambda h, f: jaxheli.longitudinal(h, f))(heli, flight)
    for x, y in ((a.A, b.A), (a.B, b.B), (a.derivatives.Mq, b.derivatives.Mq)):
        y = np.asarray(y)
        np.testing.assert_allclose(np.asarray(x), y, rtol=1e-12, atol=1e-12 * np.abs(y).max())


def test_the_loops_derivative_is_that_of_the_two_passes(programs):
    one_loop, _ = programs
    heli = jaxheli.presets.load("bo105")  # the structure the fixture's programs have
    flight = jaxheli.Flight(speed=30.0)

    def mq(k, fn):
        return fn(jaxheli.with_params(heli, {"rotor.hub_stiffness": k}), flight)[1].Mq

    k = jnp.asarray(float(heli.rotor.hub_stiffness) + 5.0e4)
    g = jax.jit(jax.grad(mq), static_argnums=1)(k, _trimmed._fused)
    h = 1e-4 * float(k)
    fd = (mq(k + h, one_loop) - mq(k - h, one_loop)) / (2 * h)
    assert abs(float(g)) > 1e-9
    np.testing.assert_allclose(float(g), float(fd), rtol=1e-6)
