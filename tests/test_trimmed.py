"""The trims and their derivatives in one Newton loop (single points) against the two passes
(the trim, then the derivatives) that batched and differentiated programs run: the symmetric
trim with the longitudinal derivatives, and the full trim with the body-axis derivatives; the
same numbers, the same convergence, and the two passes chosen under vmap and
differentiation."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli import pytree
from jaxheli.linear import _trimmed

jax.config.update("jax_enable_x64", True)

# (preset, inflow, speeds m/s): a hingeless rotor from hover up, and the Pitt-Peters inflow
CASES = [("bo105", "uniform", (0.0, 20.0, 60.0)), ("lynx", "pitt_peters", (20.0,))]


# the full trim and the body-axis derivatives: one structure (each is a large program)
BODY_CASES = [("bo105", "uniform", (0.0, 20.0, 60.0))]


@pytest.fixture(scope="module")
def programs():
    return jax.jit(_trimmed._one_loop), jax.jit(_trimmed._two_passes)


@pytest.fixture(scope="module")
def body_programs():
    return jax.jit(_trimmed._one_loop_body), jax.jit(_trimmed._two_passes_body)


def _heli(name, inflow):
    heli = jaxheli.presets.load(name)
    if inflow != heli.rotor.inflow:
        heli = pytree.replace(heli, rotor=pytree.replace(heli.rotor, inflow=inflow))
    return heli


def _assert_same(one, two):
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


@pytest.mark.parametrize(("name", "inflow", "speeds"), CASES)
def test_one_loop_gives_the_two_passes_numbers(programs, name, inflow, speeds):
    one_loop, two_passes = programs
    heli = _heli(name, inflow)
    for speed in speeds:
        flight = jaxheli.Flight(speed=speed)
        _assert_same(one_loop(heli, flight), two_passes(heli, flight))


@pytest.mark.parametrize(("name", "inflow", "speeds"), BODY_CASES)
def test_one_loop_gives_the_two_passes_body_derivatives(body_programs, name, inflow, speeds):
    one_loop, two_passes = body_programs
    heli = _heli(name, inflow)
    for speed in speeds:
        flight = jaxheli.Flight(speed=speed)
        one, two = one_loop(heli, flight), two_passes(heli, flight)
        _assert_same(one, two)
        assert bool(one[0].converged)
        assert float(jnp.abs(one[1].Nr)) > 0.0  # a filled table, not zeros on both sides


def test_a_trim_that_does_not_converge_says_so_in_both(monkeypatch):
    from jaxheli.linear import _trim

    heli = jaxheli.presets.load("bo105")
    flight = jaxheli.Flight(speed=60.0)
    far = _trim.initial_guess
    # a start far from the trim and one step: neither reaches the tolerance
    for module in (_trim, _trimmed):
        monkeypatch.setattr(module, "TRIM_ITERATIONS", 1)
        monkeypatch.setattr(module, "initial_guess", lambda h, f: 1.5 * far(h, f))
    # (new functions: JAX keeps the traces of the module's own, made with the constants)
    pairs = ((_trimmed._one_loop, _trimmed._two_passes),
             (_trimmed._one_loop_body, _trimmed._two_passes_body))  # fmt: skip
    for one_loop, two_passes in pairs:
        a = jax.jit(lambda h, f, fn=one_loop: fn(h, f))(heli, flight)
        b = jax.jit(lambda h, f, fn=two_passes: fn(h, f))(heli, flight)
        assert not bool(a[0].converged) and not bool(b[0].converged)
        np.testing.assert_allclose(float(a[0].theta0), float(b[0].theta0), rtol=1e-12)
        np.testing.assert_allclose(float(a[0].residual), float(b[0].residual), rtol=1e-9)
        assert float(a[0].residual) > 1e-6


def _loop_count(fn, *args) -> int:
    return str(jax.make_jaxpr(fn)(*args)).count("while[")


def test_an_eager_call_runs_one_loop_and_everything_else_the_two_passes():
    heli = jaxheli.presets.load("generic_hingeless")
    flight = jaxheli.Flight(speed=30.0)
    eager = _loop_count(jaxheli.longitudinal.jitted, heli, flight)
    users_jit = _loop_count(lambda h, f: jaxheli.longitudinal(h, f), heli, flight)
    speeds = jnp.array([0.0, 30.0, 60.0])
    users_vmap = _loop_count(
        jax.vmap(lambda v: jaxheli.longitudinal(heli, jaxheli.Flight(speed=v))), speeds
    )
    two_passes = _loop_count(_trimmed._two_passes, heli, flight)
    assert eager < users_jit and users_jit >= two_passes and users_vmap >= two_passes
    # and the eager program gives the user's program's numbers
    a = jaxheli.longitudinal(heli, flight)
    b = jax.jit(lambda h, f: jaxheli.longitudinal(h, f))(heli, flight)
    for x, y in ((a.A, b.A), (a.B, b.B), (a.derivatives.Mq, b.derivatives.Mq)):
        y = np.asarray(y)
        np.testing.assert_allclose(np.asarray(x), y, rtol=1e-12, atol=1e-12 * np.abs(y).max())


def test_an_eager_coupled_model_runs_one_loop_and_the_users_jit_two_passes():
    heli = jaxheli.presets.load("bo105")
    flight = jaxheli.Flight(speed=30.0)
    eager = _loop_count(jaxheli.coupled.jitted, heli, flight)
    users_jit = _loop_count(lambda h, f: jaxheli.coupled(h, f), heli, flight)
    assert eager < users_jit and users_jit >= _loop_count(_trimmed._two_passes_body, heli, flight)
    tail_less = pytree.replace(heli, tail_rotor=pytree.replace(heli.tail_rotor, absent=True))
    with pytest.raises(ValueError, match="tail_rotor"):
        jaxheli.coupled(tail_less, flight)


def test_the_body_loops_derivative_is_that_of_the_two_passes(body_programs):
    one_loop, _ = body_programs
    heli = jaxheli.presets.load("bo105")  # the structure the fixture's programs have
    flight = jaxheli.Flight(speed=30.0)

    def lu(k, fn):  # the hingeless hub's speed-to-rolling-moment derivative
        return fn(jaxheli.with_params(heli, {"rotor.hub_stiffness": k}), flight)[1].Lu

    k = jnp.asarray(float(heli.rotor.hub_stiffness) + 5.0e4)
    _, g = jax.jit(lambda k: jax.jvp(lambda k: lu(k, _trimmed._fused_body), (k,), (1.0,)))(k)
    h = 1e-4 * float(k)
    fd = (lu(k + h, one_loop) - lu(k - h, one_loop)) / (2 * h)
    assert abs(float(g)) > 1e-12
    np.testing.assert_allclose(float(g), float(fd), rtol=1e-6)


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
