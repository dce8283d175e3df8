"""The trims and the derivatives about them in one Newton loop, for single points.

The trim (:func:`jaxheli.linear._trim.trim`) takes Newton steps whose Jacobian is a
forward-mode pass through the force model, and the derivatives (:func:`jaxheli.derivatives`,
:func:`jaxheli.body_derivatives`, :func:`jaxheli.lateral_derivatives`) are a second
forward-mode pass at the solution. Compiled, each pass is a copy of the force model's code,
and XLA's compilation time grows with the code.
Here one pass carries the tangents of both: the trim unknowns and the states of the
derivatives. The loop takes the trim's Newton steps (the same steps, from the same start, to
the same stop) and evaluates the pass once more at the solution, without a step. The
derivatives are the columns of that last Jacobian (the trim unknowns that are controls give
the control derivatives), so the program holds one copy of the force model, not two.

Three such loops:

* the symmetric trim ``(theta0, B1, alpha)`` with the longitudinal derivatives (wind-axis
  states ``u, w, q`` and ``dv_i`` at the tailplane): :func:`trimmed_derivatives`;
* the full trim ``(theta0, B1, alpha, A1, theta_t, bank)`` with the body-axis derivatives
  (body velocities, rates and ``dv_i`` at the tailplane; the residual is the body loads
  rotated into wind axes): :func:`trimmed_body_derivatives`;
* the full trim with the lateral derivatives (wind-axis states ``v, p, r``):
  :func:`trimmed_lateral_derivatives`.

That program compiles faster but runs slower: every Newton step carries all the tangents.
A batched program runs the steps for many points, where the two passes are faster. So the loop
serves the program of an eager call of a public function (a single point: the README's usage,
the command line; :func:`jaxheli._compile.tracing_single_point`), and everything else (the
user's ``jit``, ``vmap``, sweeps, the optimiser) gets the two passes. Differentiated, the
loop's derivative is that of the two passes (a ``custom_jvp`` rule): exact by the
implicit-function theorem as the trim's own, and NaN where the trim did not converge.

The two give the same numbers to rounding.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp

from jaxheli._compile import tracing_single_point
from jaxheli._solvers import polish_threshold, solve_small
from jaxheli.linear._derivatives import (
    BodyDerivatives,
    LateralDerivatives,
    LongitudinalDerivatives,
    _body_from_jacobians,
    _body_load_rows,
    _lateral_from_jacobian,
    _longitudinal_from_jacobian,
    _symmetric_derivatives,
    _trim_body_velocity,
    body_derivatives,
    lateral_derivatives,
)
from jaxheli.linear._trim import (
    TRIM_ITERATIONS,
    TRIM_RESIDUAL_SCALE,
    Trim,
    _balance,
    _controls,
    initial_guess,
    require_tail_rotor,
    trim,
    trim_state_at,
)
from jaxheli.model._flight import Flight
from jaxheli.model._forces import wind_loads
from jaxheli.model._frames import rotate_y
from jaxheli.model._helicopter import Helicopter


def _two_passes(heli: Helicopter, flight: Flight) -> tuple[Trim, LongitudinalDerivatives]:
    t = trim(heli, flight, lateral=False)
    return t, _symmetric_derivatives(heli, flight, t)


def _newton_with_tangents(x0: jax.Array, loads, n_states: int):
    """The trim's Newton steps on the first ``len(x0)`` rows of ``loads(x, states)`` (the
    scaled residual; the rows after it are loads to differentiate), then one more evaluation
    at the point reached, without a step: ``(x, loads, d loads/d x, d loads/d states, aux)``
    there, the Jacobians from the forward pass of the steps, at zero states. ``loads`` returns
    ``(rows, (rows, aux))``."""
    n = x0.shape[0]
    polish = polish_threshold(x0.dtype, TRIM_RESIDUAL_SCALE)  # where the trim's steps stop
    states0 = jnp.zeros(n_states, x0.dtype)

    def evaluate(x):
        (J_x, J_states), (out, aux) = jax.jacfwd(loads, argnums=(0, 1), has_aux=True)(x, states0)
        return out, J_x, J_states, aux

    def step(state):
        i, x, polished, _, _ = state
        out, J_x, J_states, aux = evaluate(x)
        r = out[:n]
        # newton_solve's steps: at most TRIM_ITERATIONS, the last one from a residual below
        # the polish threshold; then one more evaluation at the point reached, without a step
        stop = polished | (i >= TRIM_ITERATIONS)
        x_next = jnp.where(stop, x, x - solve_small(J_x[:n], r))
        return i + 1, x_next, jnp.max(jnp.abs(r)) <= polish, stop, (out, J_x, J_states, aux)

    shapes = jax.eval_shape(evaluate, x0)
    first = jax.tree.map(lambda a: jnp.zeros(a.shape, a.dtype), shapes)
    state = (0, x0, jnp.array(False), jnp.array(False), first)
    _, x, _, _, (out, J_x, J_states, aux) = jax.lax.while_loop(lambda s: ~s[3], step, state)
    return x, out, J_x, J_states, aux


def _trim_by_loop(heli: Helicopter, flight: Flight, loads, n_states: int, lateral: bool):
    """The trim (full with ``lateral``, else symmetric) by :func:`_newton_with_tangents` on
    ``loads``, and the Jacobians of the loads' rows after the residual: ``(trim, d rows/d x,
    d rows/d states)``. The full trim raises, as :func:`trim` does, for a helicopter without
    a tail rotor."""
    if lateral:
        require_tail_rotor(heli)
    x0 = initial_guess(heli, flight)
    x0 = jax.lax.stop_gradient(x0 if lateral else x0[:3])
    n = x0.shape[0]
    x, out, J_x, J_states, rl = _newton_with_tangents(x0, loads, n_states)
    t = trim_state_at(x, heli, flight, rl, jnp.max(jnp.abs(out[:n])), lateral=lateral)
    return t, J_x[n:], J_states[n:]


def _one_loop(heli: Helicopter, flight: Flight) -> tuple[Trim, LongitudinalDerivatives]:
    def loads(x, states):
        # trim residual (3) and the wind-axes (X, Z, M, v_i) of the derivatives (4)
        zero = jnp.zeros_like(states[0])
        dx = jnp.stack([states[0], zero, states[1], zero, states[2], zero])
        force, moment, rl, v_i = wind_loads(
            heli, flight, x[2], _controls(x), dx, None, states[3], True
        )
        out = jnp.concatenate(
            [
                _balance(x, heli, flight, force, moment),
                jnp.stack([force[0], force[2], moment[1], v_i]),
            ]
        )
        return out, (out, rl)

    t, J_x, J_states = _trim_by_loop(heli, flight, loads, 4, lateral=False)
    # columns (u, w, q, B1, theta0, dv_i at the tailplane) of the loads' rows
    J = jnp.concatenate([J_states[:, :3], J_x[:, 1:2], J_x[:, 0:1], J_states[:, 3:]], axis=1)
    return t, _longitudinal_from_jacobian(J, heli, flight, t)


def _with_the_two_passes_derivative(one_loop, two_passes):
    """``one_loop`` whose derivative (forward and reverse mode) is that of ``two_passes``."""
    fused = jax.custom_jvp(one_loop)
    fused.defjvp(lambda primals, tangents: jax.jvp(two_passes, primals, tangents))
    return fused


_fused = _with_the_two_passes_derivative(_one_loop, _two_passes)


def _two_passes_body(heli: Helicopter, flight: Flight) -> tuple[Trim, BodyDerivatives]:
    t = trim(heli, flight)
    return t, body_derivatives(heli, flight, t)


def _one_loop_body(heli: Helicopter, flight: Flight) -> tuple[Trim, BodyDerivatives]:
    def loads(x, states):
        # full-trim residual (6, wind axes) and the body loads of the derivatives (force,
        # moment, v_i) at the body velocity and rate increments and dv_i at the tailplane
        vel0 = _trim_body_velocity(flight, x[2])
        rows, rotor = _body_load_rows(heli, flight.density, vel0, states, _controls(x))
        ca, sa = jnp.cos(x[2]), jnp.sin(x[2])  # body to wind axes, as wind_loads rotates
        force, moment = rotate_y(ca, sa, rows[0:3]), rotate_y(ca, sa, rows[3:6])
        out = jnp.concatenate([_balance(x, heli, flight, force, moment), rows])
        return out, (out, rotor)

    t, J_x, J_states = _trim_by_loop(heli, flight, loads, 7, lateral=True)
    # the controls (theta0, A1, B1, theta_t) are the trim unknowns x[0], x[3], x[1], x[4]
    J_inputs = J_x[:, jnp.array([0, 3, 1, 4])]
    return t, _body_from_jacobians(J_states, J_inputs, heli, flight, t)


_fused_body = _with_the_two_passes_derivative(_one_loop_body, _two_passes_body)


def _two_passes_lateral(heli: Helicopter, flight: Flight) -> tuple[Trim, LateralDerivatives]:
    t = trim(heli, flight)
    return t, lateral_derivatives(heli, flight, t)


def _one_loop_lateral(heli: Helicopter, flight: Flight) -> tuple[Trim, LateralDerivatives]:
    def loads(x, states):
        # full-trim residual (6) and the wind-axes (Y, L, N) at the increments (v, p, r)
        zero = jnp.zeros_like(states[0])
        dx = jnp.stack([zero, states[0], zero, states[1], zero, states[2]])
        force, moment, rl, _ = wind_loads(heli, flight, x[2], _controls(x), dx)
        residual = _balance(x, heli, flight, force, moment)
        out = jnp.concatenate([residual, jnp.stack([force[1], moment[0], moment[2]])])
        return out, (out, rl)

    t, J_x, J_states = _trim_by_loop(heli, flight, loads, 3, lateral=True)
    # columns (v, p, r, A1, theta_t): the lateral controls are the trim unknowns x[3], x[4]
    J = jnp.concatenate([J_states, J_x[:, 3:5]], axis=1)
    return t, _lateral_from_jacobian(J, heli, t)


_fused_lateral = _with_the_two_passes_derivative(_one_loop_lateral, _two_passes_lateral)


def trimmed_derivatives(heli: Helicopter, flight: Flight) -> tuple[Trim, LongitudinalDerivatives]:
    """The symmetric trim of ``heli`` in ``flight`` and the longitudinal derivatives about it:
    ``trim(heli, flight, lateral=False)`` and ``derivatives`` about it; one Newton loop in the
    program of an eager call (a single point), the two passes elsewhere (module notes).

    Args:
        heli: the helicopter.
        flight: the flight condition.

    Returns:
        ``(trim, derivatives)`` as :func:`jaxheli.trim` and :func:`jaxheli.derivatives` give
        them.
    """
    # Chosen while tracing, outside any traced function: the two are different functions, so
    # no cache of JAX's keyed by a function can hand one's trace to the other.
    if tracing_single_point():
        return _fused(heli, flight)
    return _two_passes(heli, flight)


def trimmed_body_derivatives(heli: Helicopter, flight: Flight) -> tuple[Trim, BodyDerivatives]:
    """The full trim of ``heli`` in ``flight`` and the body-axis derivatives about it:
    ``trim(heli, flight)`` and ``body_derivatives`` about it; one Newton loop in the program
    of an eager call (a single point), the two passes elsewhere (module notes).

    Args:
        heli: the helicopter.
        flight: the flight condition.

    Returns:
        ``(trim, derivatives)`` as :func:`jaxheli.trim` and :func:`jaxheli.body_derivatives`
        give them.

    Raises:
        ValueError: from :func:`jaxheli.trim` (a helicopter without a tail rotor).
    """
    if tracing_single_point():
        return _fused_body(heli, flight)
    return _two_passes_body(heli, flight)


def trimmed_lateral_derivatives(
    heli: Helicopter, flight: Flight
) -> tuple[Trim, LateralDerivatives]:
    """The full trim of ``heli`` in ``flight`` and the lateral derivatives about it:
    ``trim(heli, flight)`` and ``lateral_derivatives`` about it; one Newton loop in the
    program of an eager call (a single point), the two passes elsewhere (module notes).

    Args:
        heli: the helicopter.
        flight: the flight condition.

    Returns:
        ``(trim, derivatives)`` as :func:`jaxheli.trim` and
        :func:`jaxheli.lateral_derivatives` give them.

    Raises:
        ValueError: from :func:`jaxheli.trim` (a helicopter without a tail rotor).
    """
    if tracing_single_point():
        return _fused_lateral(heli, flight)
    return _two_passes_lateral(heli, flight)


def loop_for_its_own_trim[D](
    fn: Callable[..., D], trimmed: Callable[[Helicopter, Flight], tuple[Trim, D]]
) -> Callable[..., D]:
    """``fn(heli, flight, trim_state=None)`` (a derivative function that solves the trim
    itself when none is given) that, without a given trim, is ``trimmed``: the one loop in
    the program of an eager call, the same trim and ``fn`` about it everywhere else.

    Args:
        fn: :func:`jaxheli.derivatives`, :func:`jaxheli.lateral_derivatives` or
            :func:`jaxheli.body_derivatives` (undecorated).
        trimmed: the matching ``trimmed_*`` function of this module.

    Returns:
        The function, with ``fn``'s name, signature and docstring.
    """

    @functools.wraps(fn)
    def about_its_trim(heli: Helicopter, flight: Flight, trim_state: Trim | None = None) -> D:
        if trim_state is None:  # (trimmed chooses the loop or the two passes)
            return trimmed(heli, flight)[1]
        return fn(heli, flight, trim_state)

    return about_its_trim
