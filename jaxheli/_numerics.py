"""Small numerical pieces shared by the model and the objectives."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def smooth_abs(x: jax.Array, eps: float) -> jax.Array:
    """``sqrt(x^2 + eps^2)``: ``|x|`` away from zero, smooth and positive at zero (``eps`` in
    the units of ``x``); the airframe smooths its speeds with it (``V_EPS``), the goals their
    control margins."""
    return jnp.sqrt(x * x + eps * eps)


def format_number(x, spec: str, width: int = 0) -> str:
    """``x`` formatted with ``spec`` and right-aligned in ``width``: ``"-"`` where it is not
    finite, and never ``"-0"`` (a value that rounds to zero prints as zero), so that a zero
    root or angle reads as zero in every table."""
    x = float(x)
    if x != x or x in (float("inf"), float("-inf")):
        return f"{'-':>{width}}"
    text = format(x, spec)
    if float(text) == 0.0:
        text = format(0.0, spec)
    return f"{text:>{width}}"
