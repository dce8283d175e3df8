"""Gradients of trim, derivatives, roots and damping against central finite differences.

Design parameters: hub stiffness K_beta (N m/rad), tailplane volume ratio V_T, speed V (m/s)
and mass m (kg). Float64 throughout; the trim residual is ~1e-16, far below the square of
the relative step (1e-6)^2 = 1e-12, so the finite differences are accurate to about
h^2 |f'''| + eps |f| / h ~ 1e-10 relative. The check is on relative sensitivities
``(df/dp) p / scale(f)`` with an absolute tolerance of 1e-6.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli._solvers import value_and_jacobian
from jaxheli.linear import LONGITUDINAL_NAMES

HELI = jaxheli.presets.load("generic_hingeless")
PARAM_NAMES = ("rotor.hub_stiffness", "tailplane.volume_ratio", "speed", "mass.mass")


def outputs(p):
    """All differentiable outputs as one real vector, for parameters p = (K, V_T, V, m)."""
    heli = jaxheli.with_params(
        HELI, {"rotor.hub_stiffness": p[0], "tailplane.volume_ratio": p[1], "mass.mass": p[3]}
    )
    flight = jaxheli.Flight(speed=p[2])
    model = jaxheli.longitudinal(heli, flight)
    t, d = model.trim, model.derivatives
    lam = jaxheli.roots(model.A)
    trim_out = jnp.stack([t.theta0, t.B1, t.alpha, t.a1, t.b1, t.lambda_i, t.thrust])
    deriv_out = jnp.stack([getattr(d, n) for n in LONGITUDINAL_NAMES])
    return jnp.concatenate(
        [
            trim_out,
            deriv_out,
            lam.real,
            lam.imag,
            jaxheli.damping_ratio(lam),
            jaxheli.natural_frequency(lam),
        ]
    )


# One program gives the values and the forward-mode Jacobian (the finite differences below
# call it too, and ignore its Jacobian): a second program for the values alone would compile
# for almost as long again.
_values_and_jac = jax.jit(lambda p: value_and_jacobian(lambda x, _: outputs(x), p, None))


def _outputs(p):
    return _values_and_jac(p)[0]


def _jac_fwd(p):
    return _values_and_jac(p)[1]


def _p0(speed):
    return jnp.array(
        [float(HELI.rotor.hub_stiffness), float(HELI.volume_ratio), speed, HELI.mass.mass]
    )


def _central_difference(p, rel=1e-6):
    cols = []
    for j in range(p.size):
        h = rel * max(abs(float(p[j])), 1.0 if j == 2 else 1e-3)
        e = jnp.zeros_like(p).at[j].set(h)
        cols.append((np.asarray(_outputs(p + e)) - np.asarray(_outputs(p - e))) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.fixture(scope="module", params=[0.0, 35.0], ids=["hover", "35mps"])
def jacobians(request):
    p = _p0(request.param)
    return p, np.asarray(_outputs(p)), np.asarray(_jac_fwd(p)), _central_difference(p)


def test_jacobian_matches_central_differences(jacobians):
    p, f, J_ad, J_fd = jacobians
    assert np.all(np.isfinite(J_ad))
    scale_in = np.maximum(np.abs(np.asarray(p)), [1.0, 1e-3, 1.0, 1.0])
    scale_out = np.maximum(np.abs(f), 1e-3 * np.max(np.abs(f)) + 1e-6)[:, None]
    err = np.abs(J_ad - J_fd) * scale_in[None, :] / scale_out
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < 1e-6, f"worst relative error {err.max():.2e} at output/param {worst}"


def test_reverse_mode_matches_forward_mode(jacobians):
    """Optimisers use reverse mode: the gradient of a scalar of the roots and derivatives."""
    p, _, J_ad, _ = jacobians

    def scalar(q):
        out = outputs(q)
        return jnp.sum(jnp.sin(out[:30]))

    g = np.asarray(jax.jit(jax.grad(scalar))(p))
    f = np.asarray(_outputs(p))
    want = np.cos(f[:30]) @ J_ad[:30]
    np.testing.assert_allclose(g, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
