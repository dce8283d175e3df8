"""Small numerical pieces shared by the model and the objectives."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def smooth_abs(x: jax.Array, eps: float) -> jax.Array:
    """``sqrt(x^2 + eps^2)``: ``|x|`` away from zero, smooth and positive at zero (``eps`` in
    the units of ``x``); the airframe smooths its speeds with it (``V_EPS``), the goals their
    control margins."""
    return jnp.sqrt(x * x + eps * eps)
