"""Derivatives through a trim that did not converge are NaN; the optimiser drops them.

The implicit-function derivative of :func:`jaxheli.trim` describes the equilibrium; where the
Newton iterations stop short of it, a finite number would pass for a gradient of what was
computed (and is far from it: the trim's value is not near any equilibrium there). So it is
NaN in every component, forward (``jacfwd``) and reverse (``grad``) mode, and unchanged where
the trim converged. The ``generic_hingeless`` longitudinal trim converges at 40 m/s and fails
at 102.9 and 120 m/s.

The optimiser charges a speed whose trim failed a fixed cost with zero gradient
(:mod:`optim.goals`): the NaN there must not reach the gradient of the other speeds, in either
of the solver's differentiation modes. The real model is checked in forward mode (the
solver's default) through the ``TWO_PARAM`` problem's compiled step of ``tests/test_optim.py``
(same design space, goal structure and batch; its last speed moved to 120 m/s), so that it
compiles nothing of its own in a run of both files; both modes are checked on a stand-in model
with the same failure, whose programs compile in seconds. Float64 throughout
(``tests/conftest.py``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
import optim
from jaxheli._solvers import newton, newton_solve
from jaxheli.model import KNOT
from optim.design import Design

HELI = jaxheli.presets.load("generic_hingeless")
K0 = float(HELI.rotor.hub_stiffness)
SPEEDS = (40.0, 102.9, 120.0)  # m/s: converged, failed, failed
CONVERGED = (True, False, False)


# --------------------------------------------------------------------------- the solver
def _sqrt_residual(x, c):
    return x**2 - c


@pytest.mark.parametrize("iterations, converged", [(2, False), (40, True)])
def test_newton_solve_derivative_is_nan_unless_converged(iterations, converged):
    """Two Newton steps from 300 leave the residual far above the tolerance: the value is
    the iterate reached, its derivative NaN in both modes (a NaN constant chosen by ``where``
    would give a zero cotangent instead). Converged: the implicit derivative, exactly as
    without a tolerance."""

    def f(c, tolerance):
        return newton_solve(_sqrt_residual, jnp.array([300.0]), c, iterations, 1.0, tolerance)[0]

    c = 2.0
    for mode in (jax.grad, jax.jacfwd):
        d = float(mode(f)(c, 1e-9))
        plain = float(mode(f)(c, None))
        assert np.isfinite(plain)
        if converged:
            assert d == plain == pytest.approx(0.5 / np.sqrt(c), rel=1e-14)
        else:
            assert np.isnan(d), (mode.__name__, d)
    assert float(f(c, 1e-9)) == float(f(c, None))


# --------------------------------------------------------------------------- the trim
def _trim_quantity(k, speed):
    """A combination of the longitudinal trim's outputs (rad) and its convergence flag, for
    hub stiffness ``k`` (N m/rad) and ``speed`` (m/s)."""
    h = jaxheli.with_params(HELI, {"rotor.hub_stiffness": k})
    t = jaxheli.trim(h, jaxheli.Flight(speed=speed), lateral=False)
    return t.theta0 + 2.0 * t.B1 - 3.0 * t.alpha + 5.0 * t.a1, t.converged


def _value_grad_jacfwd(k, speed):
    """Value, flag, reverse- and forward-mode derivative of :func:`_trim_quantity` in ``k``.

    One linearisation serves both modes: forward mode is the linearised function (the
    trim's JVP rule) applied to a unit tangent, reverse mode its transpose, which is what
    ``jax.grad`` evaluates; ``jax.grad`` and ``jax.jacfwd`` side by side would trace and
    compile the trim's Newton loop once more (about twice the compile time).
    """
    value, forward, converged = jax.linearize(lambda k: _trim_quantity(k, speed), k, has_aux=True)
    (reverse,) = jax.linear_transpose(forward, k)(jnp.ones_like(value))
    return value, converged, reverse, forward(jnp.ones_like(k))


#: Value, flag, reverse and forward derivative (rad / (N m/rad)) at each of :data:`SPEEDS`.
_trim_derivatives = jax.jit(jax.vmap(_value_grad_jacfwd, in_axes=(None, 0)))


def trim_derivatives(k):
    """:func:`_trim_derivatives` at hub stiffness ``k`` (N m/rad), with central differences
    of the value (relative step 1e-4), as NumPy arrays."""
    speeds = jnp.asarray(SPEEDS)
    value, converged, grad, fwd = map(np.asarray, _trim_derivatives(k, speeds))
    h = 1e-4 * k
    plus, minus = _trim_derivatives(k + h, speeds)[0], _trim_derivatives(k - h, speeds)[0]
    fd = (np.asarray(plus) - np.asarray(minus)) / (2 * h)
    return value, converged, grad, fwd, fd


def test_trim_derivatives_are_nan_where_it_failed_and_exact_where_it_converged():
    value, converged, grad, fwd, fd = trim_derivatives(K0)
    np.testing.assert_array_equal(converged, CONVERGED)
    assert np.all(np.isfinite(value))  # the value is what the iterations reached, as before
    failed = ~converged
    assert np.all(np.isnan(grad[failed])), grad
    assert np.all(np.isnan(fwd[failed])), fwd
    assert np.all(np.isfinite(fd[failed]))
    ok = converged
    scale = K0 / np.maximum(np.abs(value[ok]), 1e-3)  # relative sensitivities
    assert np.all(np.abs(fd[ok]) * scale > 1e-6)  # a derivative worth comparing
    np.testing.assert_allclose(grad[ok] * scale, fd[ok] * scale, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(fwd[ok] * scale, fd[ok] * scale, rtol=1e-6, atol=1e-9)


# --------------------------------------------------------------------------- the optimiser
K_FIXED = np.zeros((2, 4))
K_FIXED[0, 3] = 0.1
K_FIXED[0, 2] = 0.05
SPACE2 = optim.DesignSpace(
    params=[
        optim.Param("rotor.hub_stiffness", 2e4, 6e5, "log"),
        optim.Param("tailplane.volume_ratio", 0.02, 0.5),
    ],
    fixed_gains=K_FIXED,
)
COSTS2 = {"rotor.hub_stiffness": 0.02, "tailplane.volume_ratio": 0.02}
#: tests/test_optim.py's TWO_PARAM goal structure; its last speed (120 kt) moved to 120 m/s,
#: where the trim fails.
GOAL_FAILING = optim.Goal(
    speeds=[0.0, 60.0 * KNOT, 120.0], zeta_min=0.45, sigma_min=0.1, costs=COSTS2
)
S2 = 4
#: The design: hub stiffness (N m/rad) below the preset's, the preset's tailplane.
K_DESIGN = 8.0e4


@pytest.fixture(scope="module")
def failing_point():
    """The design, its forward-mode gradient and central differences (step 1e-5 in the raw
    variables) of the objective, from the solver's own step (batches of 4 designs)."""
    ev = optim.batch_evaluator(HELI, SPACE2, GOAL_FAILING, S2)
    d = SPACE2.init(HELI, {"rotor.hub_stiffness": K_DESIGN})
    out = ev(optim.stack([d] * S2))
    h = 1e-5
    pert = []
    for k in range(2):
        e = jnp.zeros(2).at[k].set(h)
        pert += [Design(SPACE2, d.params + e, d.gains), Design(SPACE2, d.params - e, d.gains)]
    out_fd = ev(optim.stack(pert))
    vals = np.asarray(out_fd.value)
    fd = np.array([(vals[0] - vals[1]) / (2 * h), (vals[2] - vals[3]) / (2 * h)])
    return d, out, out_fd, fd


def assert_nan_derivative_at_120():
    """The premise: the design's derivatives through the trim at 120 m/s are NaN."""
    _, converged, grad, fwd, _ = trim_derivatives(K_DESIGN)
    assert SPEEDS[-1] == GOAL_FAILING.speeds[-1] and not converged[-1]
    assert np.isnan(grad[-1]) and np.isnan(fwd[-1])


def test_optimiser_gradient_with_a_failed_trim_is_that_of_the_other_speeds(request):
    """Forward mode (the solver's default): one failed speed, with NaN derivatives, charged
    the fixed cost at every perturbed design too, leaves a finite gradient equal to the
    central differences, which see only the other speeds."""
    assert_nan_derivative_at_120()
    d, out, out_fd, fd = request.getfixturevalue("failing_point")
    conv = np.asarray(out.aux.report.converged)
    np.testing.assert_array_equal(conv, [[True, True, False]] * S2)
    np.testing.assert_array_equal(np.asarray(out_fd.aux.report.converged), conv)
    assert not np.any(np.asarray(out.nonfinite))
    g = np.asarray(out.grad.params[0])
    assert np.all(np.isfinite(g)) and np.all(np.abs(g) > 1e-4)
    np.testing.assert_allclose(g, fd, rtol=1e-5)


# A stand-in model with the real one's failure mode and a program that compiles in seconds:
# its "trim" solves x^2 = c by Newton steps with the trim's tolerance, c > 0 below 100 m/s
# and c < 0 (no root: the iterations wander, finite, and the derivative is NaN) above.
class ToyTrim(NamedTuple):
    theta0: jax.Array
    converged: jax.Array
    residual: jax.Array


class ToyModel(NamedTuple):
    A: jax.Array
    B: jax.Array
    trim: ToyTrim


def _toy_build(heli, flight):
    k = heli.rotor.hub_stiffness / K0
    v = heli.volume_ratio
    c = k * (1.0 - flight.speed / 100.0)
    x, err = newton(lambda x, c: x**2 - c, jnp.ones(1) + 0.0 * c, c, 30, 1.0, 1e-9)
    x = x[0]
    A = jnp.array([[-x, 1.0 + v], [-2.0 * v, -0.5 * x - v]])
    B = jnp.array([[0.0], [1.0]])
    return ToyModel(A, B, ToyTrim(0.1 * x, err < 1e-9, err))


optim.register_model(
    optim.ModelKind(
        name="test_toy_failing_trim",
        build=_toy_build,
        states=("a", "b"),
        inputs=("u",),
        controls=("theta0",),
    )
)
TOY_SPACE = optim.DesignSpace(
    params=[
        optim.Param("rotor.hub_stiffness", 2e4, 6e5, "log"),
        optim.Param("tailplane.volume_ratio", 0.02, 0.5),
    ],
    model="test_toy_failing_trim",
)
TOY_GOAL = optim.Goal(
    speeds=[0.0, 40.0, 120.0],
    model="test_toy_failing_trim",
    zeta_min=0.9,
    sigma_min=0.5,
    costs={"tailplane.volume_ratio": 0.1},
)


@pytest.mark.parametrize("jacobian", ["forward", "reverse"])
def test_optimiser_drops_a_failed_speed_in_both_modes(jacobian):
    """The stand-in model's derivatives at 120 m/s are NaN; the objective's gradient is
    finite and equal to central differences (which see the other speeds only: the failed one
    costs a constant), in forward and reverse mode."""
    d = TOY_SPACE.init(HELI)
    kind = optim.get_model(TOY_GOAL.model)
    dA = jax.jacfwd(
        lambda k: (
            kind.point(
                jaxheli.with_params(HELI, {"rotor.hub_stiffness": k}), jaxheli.Flight(speed=120.0)
            ).A
        )
    )(K0)
    assert np.isnan(dA[0, 0]) and np.isnan(dA[1, 1])  # the entries made of the trim
    np.testing.assert_array_equal(
        np.asarray(optim.open_loop(HELI, TOY_GOAL).converged), [True, True, False]
    )
    value, grad = optim.value_and_grad(HELI, d, TOY_GOAL, jacobian=jacobian)
    g = np.asarray(grad.params)
    assert np.isfinite(float(value)) and np.all(np.isfinite(g)), g
    h = 1e-6
    fd = []
    for k in range(2):
        e = jnp.zeros(2).at[k].set(h)
        plus = optim.value_and_grad(
            HELI, Design(TOY_SPACE, d.params + e, d.gains), TOY_GOAL, jacobian=jacobian
        )[0]
        minus = optim.value_and_grad(
            HELI, Design(TOY_SPACE, d.params - e, d.gains), TOY_GOAL, jacobian=jacobian
        )[0]
        fd.append((float(plus) - float(minus)) / (2 * h))
    assert np.all(np.abs(g) > 1e-3), g
    np.testing.assert_allclose(g, fd, rtol=1e-6)
