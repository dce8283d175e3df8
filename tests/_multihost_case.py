"""The sweep that tests/test_multihost.py runs on one process and on two."""

from types import SimpleNamespace

import jax.numpy as jnp
import numpy as np

import jaxheli


def _fn(heli, flight):
    # Rotor loads at fixed controls (no trim: the test is about the sharding, and this keeps
    # the three compilations short).
    v = jnp.stack([flight.speed, 0.0 * flight.speed, 0.05 * flight.speed])
    loads = jaxheli.rotor_loads(
        heli.rotor, flight.density, v, jnp.zeros(3), jnp.array([0.15, 0.01, -0.02])
    )
    return {"loads": jnp.stack([loads.thrust, loads.torque, loads.a1, loads.b1, loads.lambda_i])}


CASE = SimpleNamespace(
    fn=_fn,
    preset="generic_hingeless",
    params={"rotor.hub_stiffness": np.linspace(2e4, 3e5, 5)},
    speeds=np.array([0.0, 30.0, 60.0]),
)
