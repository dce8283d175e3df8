"""The Newton solver: per-point early stop, batch independence, implicit-function derivative."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxheli._solvers import newton, newton_solve, polish_threshold


def _sqrt_residual(x, c):
    return x**2 - c


def test_solver_stops_once_converged_and_counts_its_evaluations():
    calls = []

    def residual(x, c):
        jax.debug.callback(lambda v: calls.append(1), x)
        return _sqrt_residual(x, c)

    x = jax.jit(lambda c: newton_solve(residual, jnp.array([1.0]), c, 50))(2.0)
    np.testing.assert_allclose(x[0], np.sqrt(2.0), rtol=1e-12)
    # Newton from 1 reaches sqrt(2) to 1e-12 in 4 steps (residuals 1, 0.25, 6e-3, 4e-6,
    # 5e-11); with the early stop the cap of 50 is never reached.
    assert 3 <= len(calls) <= 6, len(calls)


def test_a_batched_point_gets_the_numbers_it_gets_alone():
    # The first point converges in a few steps, the second (far start) needs many more:
    # under vmap the loop runs for the slow one, but the converged one is held.
    cs = jnp.array([2.0, 3.0, 5.0])
    x0 = jnp.array([[1.0], [300.0], [2.0]])
    solve = jax.jit(lambda x0, c: newton_solve(_sqrt_residual, x0, c, 40))
    batched = jax.jit(jax.vmap(lambda x0, c: newton_solve(_sqrt_residual, x0, c, 40)))(x0, cs)
    for i in range(3):
        assert np.array_equal(np.asarray(batched[i]), np.asarray(solve(x0[i], cs[i]))), i
    np.testing.assert_allclose(batched[:, 0], np.sqrt(cs), rtol=1e-12)


def test_cap_is_respected_and_residual_reported():
    # Three steps from a far start are not enough: the residual says so.
    x, err = newton(_sqrt_residual, jnp.array([300.0]), 2.0, 3)
    assert float(err) > 1.0
    x, err = newton(_sqrt_residual, jnp.array([300.0]), 2.0, 40)
    assert float(err) < 1e-14


def test_implicit_derivative_against_central_differences():
    f = jax.jit(lambda c: newton_solve(_sqrt_residual, jnp.array([1.0]), c, 40)[0])
    c, h = 2.0, 1e-6
    fd = (f(c + h) - f(c - h)) / (2 * h)
    np.testing.assert_allclose(jax.grad(f)(c), 0.5 / np.sqrt(c), rtol=1e-14)
    np.testing.assert_allclose(jax.grad(f)(c), fd, rtol=1e-8)
    np.testing.assert_allclose(jax.grad(jax.grad(f))(c), -0.25 * c**-1.5, rtol=1e-12)


def test_polish_threshold_is_the_square_root_of_the_target_accuracy():
    # float64: one step from 1e-6 lands near 1e-12; float32: the rounding floor, eps
    assert polish_threshold(jnp.float64) == pytest.approx(1e-6, rel=1e-12)
    expected = np.sqrt(float(np.finfo(np.float32).eps)) * 0.01
    np.testing.assert_allclose(polish_threshold(jnp.float32, 0.01), expected, rtol=1e-12)
