"""Uniform momentum inflow (Glauert), the inflow model of Bramwell's chapter 5 (MODEL.md 4).

The induced inflow ``lambda_i`` (induced velocity / Omega R, positive down through the disc)
solves ``C_T = 2 lambda_i sqrt(mu^2 + lambda^2)`` with ``lambda = lambda_i - mu_z``, where the
blade-element thrust ``C_T = c0 + c1 lambda`` is affine in the total inflow. Solved by Newton
steps and differentiated by the implicit-function theorem (:func:`jaxheli._solvers.newton`),
so the rotor re-solves it at every perturbed state of the derivative engine.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxheli._solvers import newton

INFLOW_ITERATIONS = 8


#: Typical magnitude of the momentum residual's terms (thrust-coefficient units), which sets
#: the inflow solve's stopping threshold (:func:`jaxheli._solvers.polish_threshold`).
INFLOW_RESIDUAL_SCALE = 0.01


def _momentum_residual(lam_i, params):
    """Glauert: 2 lambda_i sqrt(mu^2 + lambda^2) - C_T(lambda), C_T affine in lambda."""
    c0, c1, mu2, mu_z = params
    lam = lam_i - mu_z
    # At a zero-thrust hover (mu = lambda = 0, e.g. an unloaded tail rotor) the derivative of
    # sqrt is inf * 0 = NaN; the double where gives there the exact limit, 0, of
    # d(lambda_i |lambda|), and changes nothing elsewhere.
    s = mu2 + lam**2
    positive = s > 0.0
    speed = jnp.where(positive, jnp.sqrt(jnp.where(positive, s, 1.0)), 0.0)
    return 2.0 * lam_i * speed - (c0 + c1 * lam)


def solve_inflow(c0, c1, mu2, mu_z):
    """Induced inflow lambda_i for a thrust coefficient ``C_T = c0 + c1 lambda``.

    ``mu2`` is the squared in-plane advance ratio, ``mu_z`` the velocity along the shaft
    (down +) over the tip speed. Differentiated by the implicit-function theorem.
    """
    guess = jnp.sqrt(jnp.abs(c0) / 2.0 + 1e-8) + jnp.abs(mu_z)
    x, _ = newton(
        _momentum_residual,
        jnp.atleast_1d(guess),
        (c0, c1, mu2, mu_z),
        INFLOW_ITERATIONS,
        INFLOW_RESIDUAL_SCALE,
    )
    return x[0]
