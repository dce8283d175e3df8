"""jaxheli.responses: closed forms on small systems, batching, and gradients (through a design
parameter of the helicopter and through a feedback gain) against central differences."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli import handling
from jaxheli import responses as jr

HELI = jaxheli.presets.load("generic_hingeless")
T2 = jnp.array([0.0, 0.5, 2.0])  # s: the quantities are read at t = 2 s
W1 = jnp.array([1.0])  # rad/s


def _scalar(a=-2.0, b=3.0, c=1.5, d=0.5):
    return (jnp.array([[a]]), jnp.array([[b]]), jnp.array([[c]]), jnp.array([[d]]))


def test_scalar_system_closed_forms_on_an_uneven_grid():
    a, b, c, d = -2.0, 3.0, 1.5, 0.5
    A, B, C, D = _scalar(a, b, c, d)
    t = jnp.array([0.0, 0.01, 0.3, 0.31, 2.0, 7.5])
    y = jr.step_response(A, B, C, D, t)
    assert y.shape == (6, 1, 1)
    np.testing.assert_allclose(
        y[:, 0, 0], c * b / a * (np.exp(a * t) - 1) + d, rtol=1e-13, atol=1e-15
    )
    h = jr.impulse_response(A, B, C, D, t)
    np.testing.assert_allclose(h[:, 0, 0], c * b * np.exp(a * t), rtol=1e-13, atol=1e-13)
    x0 = jnp.array([0.7])
    y0 = jr.initial_response(A, C, x0, t)
    assert y0.shape == (6, 1)
    np.testing.assert_allclose(y0[:, 0], c * 0.7 * np.exp(a * t), rtol=1e-13, atol=1e-13)
    w = jnp.array([0.1, 1.0, 10.0])
    G = jr.frequency_response(A, B, C, D, w)
    assert G.shape == (3, 1, 1) and jnp.iscomplexobj(G)
    np.testing.assert_allclose(G[:, 0, 0], c * b / (1j * w - a) + d, rtol=1e-13)


def test_phase_is_unwrapped_along_omega():
    # 1 / (s + 1)^3: the phase runs continuously from 0 to -270 deg
    A = jnp.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, -1.0]])
    B, C, D = jnp.array([[0.0], [0.0], [1.0]]), jnp.array([[1.0, 0.0, 0.0]]), jnp.zeros((1, 1))
    w = jnp.logspace(-2, 2, 41)
    G = jr.frequency_response(A, B, C, D, w)
    ph = jr.phase_deg(G)[:, 0, 0]
    np.testing.assert_allclose(ph, -3 * np.degrees(np.arctan(w)), atol=1e-10)
    assert float(ph[-1]) < -260
    np.testing.assert_allclose(jr.magnitude_db(G)[:, 0, 0], -30 * np.log10(1 + w**2))


def test_leading_batch_axes_broadcast():
    rng = np.random.default_rng(2)
    A = jnp.asarray(rng.normal(size=(3, 4, 4)) - 2 * np.eye(4))
    B = jnp.asarray(rng.normal(size=(4, 2)))  # shared by the batch
    C = jnp.asarray(rng.normal(size=(3, 3, 4)))
    D = jnp.zeros((3, 2))
    t, w = jnp.linspace(0.0, 2.0, 5), jnp.array([0.5, 2.0])
    step, freq, free = (
        jax.jit(f) for f in (jr.step_response, jr.frequency_response, jr.initial_response)
    )
    y = step(A, B, C, D, t)
    G = freq(A, B, C, D, w)
    x0 = jnp.ones(4)
    y0 = free(A, C, x0, t)
    assert y.shape == (3, 5, 3, 2) and G.shape == (3, 2, 3, 2) and y0.shape == (3, 5, 3)
    for i in range(3):
        np.testing.assert_allclose(y[i], step(A[i], B, C[i], D, t), rtol=1e-12)
        np.testing.assert_allclose(G[i], freq(A[i], B, C[i], D, w), rtol=1e-12)
        np.testing.assert_allclose(y0[i], free(A[i], C[i], x0, t), rtol=1e-12)


def test_bad_shapes_are_refused():
    A, B, C, D = _scalar()
    with pytest.raises(ValueError, match="A must be square"):
        jr.step_response(jnp.ones((2, 3)), B, C, D, T2)
    with pytest.raises(ValueError, match="D must be"):
        jr.step_response(A, B, C, jnp.zeros((2, 1)), T2)
    with pytest.raises(ValueError, match="1-D time grid"):
        jr.step_response(A, B, C, D, jnp.zeros((2, 2)))
    with pytest.raises(TypeError, match=r"takes \(A, B, C, D, \.\.\.\) or \(model, \.\.\.\)"):
        jr.frequency_response(A, B, W1)
    with pytest.raises(ValueError, match="x0 must be"):
        jr.initial_response(A, C, jnp.ones(2), T2)


# ----------------------------------------------------------- gradients through the model
# A pitch autostabiliser B1 = 0.1 (q + theta) (rad per rad/s, rad per rad), stable at both
# speeds of the fixture, so that the attitude response has an ADS-33 phase bandwidth.
K_PITCH = jnp.array([[0.0, 0.0, 0.1, 0.1], [0.0, 0.0, 0.0, 0.0]])


def _quantities(k, flight):
    """q at 2 s after a unit B1 step (rad/s per rad), |q/B1| and |a_z/theta0| at 1 rad/s (dB),
    and of the stabilised pitch attitude response theta/B1 (0.1 s delay) the ADS-33 bandwidth
    (rad/s) and phase delay (s), each through the trim; the model's A, B beside them."""
    m = jaxheli.longitudinal(jaxheli.with_params(HELI, {"rotor.hub_stiffness": k}), flight)
    y = jr.step_response(m, T2, outputs=("q",))
    mag = jr.magnitude_db(jr.frequency_response(m, W1, outputs=("q", "a_z")))
    bw = handling.bandwidth(m.A + m.B @ K_PITCH, m.B[:, 0], jnp.eye(4)[3], delay=0.1)
    quantities = [y[-1, 0, 0], mag[0, 0, 0], mag[0, 1, 1], bw.omega_bw, bw.tau_p]
    return jnp.stack(quantities), (m.A, m.B, bw.phase_found)


@jax.jit
def _value_and_derivative(k, flight):
    # one compiled program for the values (central differences) and the derivative
    f, df, aux = jax.jvp(lambda k: _quantities(k, flight), (k,), (jnp.ones_like(k),), has_aux=True)
    return f, df, aux


K0 = jnp.asarray(float(HELI.rotor.hub_stiffness))  # N m/rad


@pytest.fixture(scope="module", params=[0.0, 40.0], ids=["hover", "40mps"])
def at_speed(request):
    flight = jaxheli.Flight(speed=request.param)
    return flight, _value_and_derivative(K0, flight)


def test_gradient_wrt_hub_stiffness_matches_central_differences(at_speed):
    flight, (f, g, _) = at_speed
    f, g = np.asarray(f), np.asarray(g)
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(g))
    h = 1e-5 * float(K0)
    up = np.asarray(_value_and_derivative(K0 + h, flight)[0])
    down = np.asarray(_value_and_derivative(K0 - h, flight)[0])
    fd = (up - down) / (2 * h)
    scale = np.maximum(np.abs(f), 1e-3) / float(K0)  # per relative change of the stiffness
    assert np.max(np.abs(g - fd) / scale) < 1e-6, (g, fd)
    assert np.max(np.abs(g) / scale) > 1e-4  # the quantities do depend on the stiffness
    # the bandwidth is a real crossing (not the grid's edge) and moves with the stiffness
    assert bool(at_speed[1][2][2]) and np.all(np.abs(g[3:]) / scale[3:] > 1e-4)


# ------------------------------------------------------ gradients through a feedback gain
def _loop_quantities(K, A, B):
    """Closed loop ``A + B K`` (full-state feedback ``u = K x``): q at 2 s after a B1 step,
    |theta/B1| at 1 rad/s (dB), phase of u/theta0 there (deg)."""
    n = A.shape[-1]
    C, D = jnp.eye(n), jnp.zeros((n, B.shape[-1]))
    Acl = A + B @ K
    y = jr.step_response(Acl, B, C, D, T2)
    G = jr.frequency_response(Acl, B, C, D, W1)
    return jnp.stack([y[-1, 2, 0], jr.magnitude_db(G)[0, 3, 0], jr.phase_deg(G)[0, 0, 1]])


_loop = jax.jit(_loop_quantities)
_loop_jac = jax.jit(jax.jacrev(_loop_quantities))


def _central(fun, K, *args, h=1e-6):
    cols = np.zeros(np.shape(fun(K, *args)) + K.shape)
    for idx in np.ndindex(*K.shape):
        e = jnp.zeros_like(K).at[idx].set(h)
        cols[(...,) + idx] = (np.asarray(fun(K + e, *args)) - np.asarray(fun(K - e, *args))) / (
            2 * h
        )
    return cols


def test_gradient_wrt_feedback_gain_matches_central_differences(at_speed):
    A, B, _ = at_speed[1][2]
    # pitch-rate and attitude feedback to the cyclic (rad per rad/s, rad per rad)
    K = jnp.array([[0.0, 0.0, 0.2, 0.4], [0.0, -0.005, 0.0, 0.0]])
    f = np.asarray(_loop(K, A, B))
    J = np.asarray(_loop_jac(K, A, B))
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(J))
    fd = _central(_loop, K, A, B)
    # per output, relative to its largest sensitivity (the w gain's is 1e3 times the others)
    scale = np.max(np.abs(J), axis=(1, 2), keepdims=True)
    assert np.max(np.abs(J - fd) / scale) < 1e-6
    assert np.all(scale > 1e-3)


def test_gradient_at_repeated_roots():
    # a Jordan block (double root -1) and a double integrator (double root 0)
    for A in (jnp.array([[-1.0, 1.0], [0.0, -1.0]]), jnp.array([[0.0, 1.0], [0.0, 0.0]])):
        B, C, D = jnp.array([[0.0], [1.0]]), jnp.eye(2), jnp.zeros((2, 1))

        def q(A, B=B, C=C, D=D):
            y = jr.step_response(A, B, C, D, T2)
            G = jr.frequency_response(A, B, C, D, W1)
            return jnp.stack([y[-1, 0, 0], jr.magnitude_db(G)[0, 0, 0]])

        J = np.asarray(jax.jit(jax.jacrev(q))(A))
        assert np.all(np.isfinite(J))
        np.testing.assert_allclose(J, _central(jax.jit(q), A), rtol=1e-6, atol=1e-8)
