"""Complex arithmetic written for XLA's CPU backend (real operations on the parts), and the
roots' order (a sorting network)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jax import lax

LN2 = float(np.log(2.0))


#: Largest ``n`` sorted by a network of compare-exchanges (:func:`_sort`), beyond it XLA's sort.
_SORT_NETWORK_MAX = 16


def _complex_dtype(dtype):
    return jnp.result_type(dtype, jnp.complex64)


def _safe_abs(z):
    mag2 = z.real**2 + z.imag**2
    pos = mag2 > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, mag2, 1.0)), 0.0)


def _abs2(z):
    return z.real**2 + z.imag**2


def _cabs(z):
    """Plain modulus (no overflow guard: the polynomials here are scaled to size 1)."""
    return jnp.sqrt(_abs2(z))


def _cscale(z, r):
    """Complex times real, without promoting the real factor to complex."""
    return lax.complex(z.real * r, z.imag * r)


def _crecip(z):
    """``1 / z`` by real arithmetic (XLA's complex division is a long guarded expansion);
    0 where ``z = 0``."""
    d = _abs2(z)
    ok = d > 0
    inv = jnp.where(ok, 1.0 / jnp.where(ok, d, 1.0), 0.0)
    return lax.complex(z.real * inv, -z.imag * inv)


def _sort(ev):
    """``ev`` (..., n) in the order of :func:`roots`: real part descending, then imaginary part
    descending. A sorting network of compare-exchanges (odd-even transposition, ``n`` rounds)
    on the real and imaginary parts: elementwise selects, which ``vmap`` turns into passes
    over the batch, where XLA's sort of a short last axis is some 10x slower."""
    n = ev.shape[-1]
    if n > _SORT_NETWORK_MAX:
        order = jnp.lexsort((-ev.imag, -ev.real), axis=-1)
        return jnp.take_along_axis(ev, order, axis=-1)
    re = [ev[..., i].real for i in range(n)]
    im = [ev[..., i].imag for i in range(n)]
    for r in range(n):
        for i in range(r % 2, n - 1, 2):
            j = i + 1
            swap = (re[j] > re[i]) | ((re[j] == re[i]) & (im[j] > im[i]))
            re[i], re[j] = jnp.where(swap, re[j], re[i]), jnp.where(swap, re[i], re[j])
            im[i], im[j] = jnp.where(swap, im[j], im[i]), jnp.where(swap, im[i], im[j])
    return lax.complex(jnp.stack(re, axis=-1), jnp.stack(im, axis=-1))


def _sort_order(ev):
    return jnp.lexsort((-ev.imag, -ev.real), axis=-1)
