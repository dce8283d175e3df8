"""Shared, jit-compiled-once entry points for the validation tests.

All presets are given one common ``name`` (the only static field in which they differ), so
each function below compiles once per test session for every preset and flight condition.
"""

import jax
import numpy as np

import jaxheli
from jaxheli.pytree import replace

# also imported by tools/make_validation.py, outside the test run: float64 there too
jax.config.update("jax_enable_x64", True)

N_BATCH = 22  #: rows of the batched load evaluation (11 central-difference pairs)


def load(preset, **params):
    heli = jaxheli.presets.load(preset)
    if params:
        heli = jaxheli.with_params(heli, params)
    return replace(heli, name="validation")


def flight(speed, climb_angle=0.0):
    return jaxheli.Flight(speed=np.float64(speed), climb_angle=np.float64(climb_angle))


def _loads_batch(heli, flight, alpha, controls, dx, dc, dvi):
    def one(dx1, dc1, dvi1):
        f, m, _, v_i = jaxheli.wind_loads(heli, flight, alpha, controls, dx1, dc1, dvi1)
        return f, m, v_i

    return jax.vmap(one)(dx, dc, dvi)


loads_batch = jax.jit(_loads_batch)
trim = jax.jit(jaxheli.trim, static_argnames="lateral")
longitudinal_derivatives = jax.jit(jaxheli.derivatives)
lateral_derivatives = jax.jit(jaxheli.lateral_derivatives)
body_derivatives = jax.jit(jaxheli.body_derivatives)


def wind_loads(heli, flight, alpha, controls):
    """Undisturbed loads ``(force, moment)`` in wind axes as NumPy arrays (N, N m)."""
    z = np.zeros
    f, m, _ = loads_batch(
        heli, flight, np.float64(alpha), np.asarray(controls, float),
        z((N_BATCH, 6)), z((N_BATCH, 4)), z(N_BATCH),
    )  # fmt: skip
    return np.asarray(f[0]), np.asarray(m[0])
