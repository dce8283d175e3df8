"""Newton solves, each point stopping once converged, with implicit-function derivatives.

The solution ``x*(params)`` of ``residual(x, params) = 0`` is computed by Newton steps, at
most a fixed number, each point stopping on its own once converged (a ``while_loop``, so it
runs under ``jit``/``vmap``; under ``vmap`` a converged point is held while the others go on,
so a point's result does not depend on the batch it is in), and its derivative is defined by
the implicit-function theorem,
``dx* = -(dr/dx)^-1 (dr/dparams . dparams)``, never by differentiating the iterations.
The rule is itself differentiable, so second derivatives (gradients of stability derivatives
with respect to design parameters) are exact too.

The implicit-function derivative is the derivative of the *solution*; at a point where the
iterations stopped short of it, it is the derivative of nothing that was computed, and a finite
number there would be taken for a gradient. Given a ``tolerance``, :func:`newton_solve` makes
it NaN at such a point: every component of the tangent (``jvp``, ``jacfwd``) and of the
cotangent (``grad``, ``vjp``), while the value is the same as without one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import jax
import jax.numpy as jnp


def inverse_small(J: jax.Array) -> jax.Array:
    """Inverse of a 1x1, 2x2 or 3x3 matrix by cofactors (no LAPACK call); larger: LU."""
    n = J.shape[-1]
    if n == 1:
        return 1.0 / J
    if n == 2:
        a, b, c, d = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
        det = a * d - b * c
        return jnp.array([[d, -b], [-c, a]]) / det
    if n == 3:
        return jnp.array(inverse3(J))
    return jnp.linalg.inv(J)


def inverse3(J) -> list[list]:
    """Inverse of a 3x3 matrix by cofactors, entry by entry: ``J[i][j]`` may be an array or a
    nested sequence of scalars (arrays), and so is the result (``list`` of rows).

    Kept as separate entries, a constant entry (an exact zero) stays a constant: no tangent
    under differentiation, unbatched under ``vmap``, nothing stacked and sliced again.
    """
    c00 = J[1][1] * J[2][2] - J[1][2] * J[2][1]
    c01 = J[1][2] * J[2][0] - J[1][0] * J[2][2]
    c02 = J[1][0] * J[2][1] - J[1][1] * J[2][0]
    c10 = J[0][2] * J[2][1] - J[0][1] * J[2][2]
    c11 = J[0][0] * J[2][2] - J[0][2] * J[2][0]
    c12 = J[0][1] * J[2][0] - J[0][0] * J[2][1]
    c20 = J[0][1] * J[1][2] - J[0][2] * J[1][1]
    c21 = J[0][2] * J[1][0] - J[0][0] * J[1][2]
    c22 = J[0][0] * J[1][1] - J[0][1] * J[1][0]
    det = J[0][0] * c00 + J[0][1] * c01 + J[0][2] * c02
    adj = ((c00, c10, c20), (c01, c11, c21), (c02, c12, c22))
    return [[a / det for a in row] for row in adj]


def matvec3(M, v) -> jax.Array:
    """``M @ v`` for a 3x3 ``M`` and a 3-vector ``v`` given entry by entry (nested sequences,
    as :func:`inverse3` returns); the sum in the order of :func:`matvec`."""
    return jnp.stack([(M[i][0] * v[0] + M[i][1] * v[1]) + M[i][2] * v[2] for i in range(3)])


def matvec(M: jax.Array, v: jax.Array) -> jax.Array:
    """``M @ v`` for tiny matrices as an elementwise product and sum.

    Under ``vmap`` a 3x3 ``@`` becomes a batched ``dot_general``, which XLA on CPU runs one
    tiny matrix at a time; the elementwise form vectorises over the batch.
    """
    return jnp.sum(M * v[None, :], axis=-1)


def solve_small(J: jax.Array, b: jax.Array) -> jax.Array:
    """Solve ``J x = b`` for small square ``J``: cofactors up to 3x3 (see
    :func:`inverse_small`), LU beyond."""
    if J.shape[-1] == 3:
        return matvec3(inverse3(J), b)
    if J.shape[-1] < 3:
        return matvec(inverse_small(J), b)
    return jnp.linalg.solve(J, b)


def value_and_jacobian(residual: Callable, x: jax.Array, params) -> tuple[jax.Array, jax.Array]:
    """``(residual(x, params), d residual / dx)`` from one forward-mode pass.

    The same numbers as ``residual(x, params)`` and ``jax.jacfwd(residual)(x, params)``, but
    the residual (with any solve inside it) is evaluated once, not once more for the value.
    """

    def value_twice(x):
        r = residual(x, params)
        return r, r

    J, r = jax.jacfwd(value_twice, has_aux=True)(x)
    return r, J


#: Residual, relative to its typical magnitude, that :func:`newton_solve` aims for (or the
#: rounding floor, ``eps``, where that is coarser: float32).
RELATIVE_ACCURACY = 1e-12


def polish_threshold(dtype, scale: float = 1.0) -> float:
    """Residual from which one more Newton step reaches the target accuracy: the square root
    of ``max(RELATIVE_ACCURACY, eps) * scale**2`` (a step from ``r`` lands near ``C r^2``),
    ``scale`` the residual's typical magnitude."""
    return math.sqrt(max(RELATIVE_ACCURACY, float(jnp.finfo(dtype).eps))) * scale


def converged_factor(r: jax.Array, tolerance: float | None) -> jax.Array:
    """1 where the residual ``r`` is finite with ``max|r| < tolerance``, NaN elsewhere (a
    scalar of ``r``'s dtype; exactly 1 for ``tolerance=None``).

    A derivative multiplied by it is unchanged (bit for bit) where the solve converged and NaN
    where it did not. It is a factor of the primal alone, so the product stays linear in the
    tangent and its transpose (reverse mode) carries the NaN as well; a ``where`` choosing a
    NaN constant instead would not survive transposition, which drops constant operands and
    would give a zero cotangent.
    """
    one = jnp.ones((), dtype=r.dtype)
    if tolerance is None:
        return one
    err = jnp.max(jnp.abs(r))
    ok = jnp.isfinite(err) & (err < tolerance)
    return jnp.where(ok, one, jnp.full((), jnp.nan, dtype=r.dtype))


@partial(jax.custom_jvp, nondiff_argnums=(0, 3, 4, 5))
def newton_solve(
    residual: Callable,
    x0: jax.Array,
    params,
    iterations: int,
    scale: float = 1.0,
    tolerance: float | None = None,
) -> jax.Array:
    """The solution ``x`` of ``residual(x, params) = 0`` by at most ``iterations`` Newton steps
    from ``x0``, differentiated by the implicit-function theorem; see :func:`newton`.

    A point stops after the step taken from a residual ``max|r| <= polish_threshold(dtype,
    scale)``: that step lands near ``RELATIVE_ACCURACY * scale`` (float64; float32 at its
    rounding floor), and further steps would only refine the solution below that.

    ``tolerance`` (static, in the residual's units, or ``None``): the residual at the returned
    ``x`` that counts as converged. Where ``max|residual(x, params)|`` is not below it (or not
    finite), the derivative of ``x`` is NaN in every component, forward and reverse mode (see
    :func:`converged_factor`); the value of ``x`` does not depend on it. ``None`` (default):
    the implicit-function derivative everywhere, as if converged.
    """
    x0 = jax.lax.stop_gradient(x0)
    tol = polish_threshold(x0.dtype, scale)

    def cond(state):
        i, _, done = state
        return (i < iterations) & ~done

    def step(state):
        i, x, _ = state
        r, J = value_and_jacobian(residual, x, params)
        return i + 1, x - solve_small(J, r), jnp.max(jnp.abs(r)) <= tol

    _, x, _ = jax.lax.while_loop(cond, step, (0, x0, jnp.array(False)))
    return x


@newton_solve.defjvp
def _newton_solve_jvp(residual, iterations, scale, tolerance, primals, tangents):
    x0, params = primals
    _, dparams = tangents
    x = newton_solve(residual, x0, params, iterations, scale, tolerance)
    _, dr = jax.jvp(lambda p: residual(x, p), (params,), (dparams,))
    if tolerance is None:
        J = jax.jacfwd(residual)(x, params)
        return x, -solve_small(J, dr)
    # The residual at x comes with the Jacobian from the same pass (the same J as jacfwd).
    r, J = value_and_jacobian(residual, x, params)
    return x, -solve_small(J, dr) * converged_factor(jax.lax.stop_gradient(r), tolerance)


def newton(
    residual: Callable,
    x0: jax.Array,
    params,
    iterations: int,
    scale: float = 1.0,
    tolerance: float | None = None,
) -> tuple[jax.Array, jax.Array]:
    """Solve ``residual(x, params) = 0`` from ``x0``; return ``(x, |residual|_inf)``.

    ``residual`` maps a 1-D array and a pytree to a 1-D array of the same length. ``x0`` is
    a starting guess whose own derivative is ignored (the solution does not depend on it).
    ``x`` is differentiable (implicit function, to any order; NaN where the residual is not
    below ``tolerance``, see :func:`newton_solve`); the residual norm is not (its derivative
    is zero).
    """
    x = newton_solve(residual, x0, params, iterations, scale, tolerance)
    x_, params_ = jax.lax.stop_gradient((x, params))
    return x, jnp.max(jnp.abs(residual(x_, params_)))
