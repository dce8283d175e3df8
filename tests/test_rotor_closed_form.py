"""The generated closed forms against an exact quadrature of the same blade-element integrals.

The reference below samples the integrands on a 3-point Gauss-Legendre rule in r and an
8-point rule in psi: exact for the polynomial degrees involved (<= 5 in r and in psi), so any
difference beyond rounding is an error in the derivation or the code generation.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli.model import _rotor_closed_form as cf
from jaxheli.model import flapping, rotor_loads

_X, _W = np.polynomial.legendre.leggauss(3)
R = 0.5 * (_X + 1.0)[:, None]
W = 0.5 * _W[:, None]
PSI = 2 * np.pi * np.arange(8) / 8
C, S = np.cos(PSI), np.sin(PSI)


def mean(f):
    return float(np.sum(f * W) / PSI.size)


def reference(mux, muy, lam, p, q, th0, tw, A1, B1, gamma, nu2, dla):
    """Flapping by harmonic balance and the load integrals, sampled (NumPy)."""
    uT = R + mux * S + muy * C
    uR = -mux * C + muy * S
    theta = th0 + tw * R - A1 * C - B1 * S
    basis = [np.ones_like(C), -C, -S]
    dbasis = [np.zeros_like(C), S, -C]
    harm = [np.ones_like(C), 2 * C, 2 * S]

    def uP_of(coef):
        beta = sum(k * b for k, b in zip(coef, basis, strict=True))
        dbeta = sum(k * b for k, b in zip(coef, dbasis, strict=True))
        return lam + R * dbeta - beta * uR - R * (p * S + q * C), beta

    def residual(coef):
        uP, _ = uP_of(coef)
        fL = uT**2 * theta - uT * uP
        aero = np.array([gamma * mean(0.5 * R * fL * h) for h in harm]) + [0, 2 * p, -2 * q]
        inertia = np.array([nu2 * coef[0], -(nu2 - 1) * coef[1], -(nu2 - 1) * coef[2]])
        return aero - inertia

    r0 = residual(np.zeros(3))
    J = np.stack([residual(np.eye(3)[k]) - r0 for k in range(3)], axis=1)
    coef = np.linalg.solve(J, -r0)
    uP, beta = uP_of(coef)
    fL = uT**2 * theta - uT * uP
    f_in = uT * theta * uP - uP**2 + dla * uT**2
    return (
        coef,
        mean(fL),
        (
            mean(fL * beta * C - f_in * S),
            mean(-fL * beta * S - f_in * C),
            mean(R * f_in),
        ),
    )


@pytest.mark.parametrize("seed", range(6))
def test_closed_forms_match_exact_quadrature(seed):
    rng = np.random.default_rng(seed)
    mux, muy = rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.2)
    lam, p, q = rng.uniform(-0.05, 0.1), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05)
    th0, tw, A1, B1 = rng.uniform(0, 0.3), rng.uniform(-0.3, 0), *rng.uniform(-0.1, 0.1, 2)
    gamma, nu2, dla = rng.uniform(4, 10), rng.uniform(1, 1.4), rng.uniform(0, 0.003)

    coef_ref, T_ref, loads_ref = reference(mux, muy, lam, p, q, th0, tw, A1, B1, gamma, nu2, dla)
    f0, f_lam = flapping((mux, muy), (p, q), (th0, A1, B1), tw, gamma, nu2)
    coef = np.asarray(f0 + lam * f_lam)
    np.testing.assert_allclose(coef, coef_ref, rtol=1e-11, atol=1e-13)
    T0, T_lam, *T_flap = cf.thrust_terms(mux, muy, p, q, th0, tw, A1, B1)
    T = T0 + T_lam * lam + float(np.dot(np.asarray(T_flap, float), coef))
    assert T == pytest.approx(T_ref, rel=1e-12, abs=1e-14)
    loads = cf.inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, *coef, dla)
    np.testing.assert_allclose(np.asarray(loads, float), loads_ref, rtol=1e-11, atol=1e-14)


def test_closed_forms_vectorise():
    mux = jnp.linspace(0.0, 0.4, 5)
    out = jax.vmap(lambda m: flapping((m, 0.0), (0.0, 0.0), (0.2, 0.0, 0.0), -0.1, 6.0, 1.1))(mux)
    assert out[0].shape == (5, 3)


@pytest.mark.parametrize("seed", range(3))
def test_symmetric_flight_forms_are_the_general_ones_without_lateral_terms(seed):
    """The symmetric-flight closed forms (mu_y = p = A1 = 0) against the general ones there,
    and the rotor's loads through either path (the longitudinal trim and derivatives use the
    symmetric one)."""
    rng = np.random.default_rng(100 + seed)
    mux, lam, q = rng.uniform(-0.4, 0.4), rng.uniform(-0.05, 0.1), rng.uniform(-0.05, 0.05)
    th0, tw, B1 = rng.uniform(0, 0.3), rng.uniform(-0.3, 0), rng.uniform(-0.1, 0.1)
    a0, a1, b1, dla = *rng.uniform(-0.1, 0.1, 3), rng.uniform(0, 0.003)
    pairs = [
        (cf.flap_harmonics(mux, 0.0, 0.0, q, th0, tw, 0.0, B1),
         cf.flap_harmonics_symmetric(mux, q, th0, tw, B1)),
        (cf.thrust_terms(mux, 0.0, 0.0, q, th0, tw, 0.0, B1),
         cf.thrust_terms_symmetric(mux, q, th0, tw, B1)),
        (cf.inplane_loads(mux, 0.0, lam, 0.0, q, th0, tw, 0.0, B1, a0, a1, b1, dla),
         cf.inplane_loads_symmetric(mux, lam, q, th0, tw, B1, a0, a1, b1, dla)),
    ]  # fmt: skip
    for general, symmetric in pairs:
        np.testing.assert_allclose(
            np.asarray(symmetric, float), np.asarray(general, float), rtol=1e-13, atol=1e-16
        )

    rotor = jaxheli.presets.load("bo105").rotor
    v_hub = jnp.array([rng.uniform(0, 80), 0.0, rng.uniform(-5, 5)])
    # symmetric flight: no side velocity, roll rate, yaw rate or lateral cyclic
    omega = jnp.array([0.0, rng.uniform(-0.3, 0.3), 0.0])
    controls = jnp.array([th0, 0.0, B1])
    general = rotor_loads(rotor, 1.225, v_hub, omega, controls)
    symmetric = rotor_loads(rotor, 1.225, v_hub, omega, controls, symmetric=True)
    for g, s in zip(general, symmetric, strict=True):
        np.testing.assert_allclose(np.asarray(s), np.asarray(g), rtol=1e-12, atol=1e-9)
    # ... and the general path does see a yaw rate (the main rotor turns relative to the air)
    yawing = rotor_loads(rotor, 1.225, v_hub, omega.at[2].set(0.2), controls)
    assert not np.allclose(np.asarray(yawing[0]), np.asarray(general[0]), rtol=1e-6)
