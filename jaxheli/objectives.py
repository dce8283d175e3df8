"""Smooth objectives on the roots for design optimisation (root placement by gradient descent).

Everything here is a symmetric function of the eigenvalues (no root is picked out of a sorted
list, whose order jumps where roots cross), smooth where the hard version has a kink, and
finite with finite gradients at repeated, defective and splitting roots when the roots come
from :func:`jaxheli.roots` (see its regularisation). Units: ``temperature`` arguments are in the
units of the margin they smooth (1/s for real parts and frequencies, none for damping ratios).

* :func:`smooth_spectral_abscissa`: ``t log sum exp(Re(lambda)/t)``, an upper bound on the
  spectral abscissa within ``t log n``. Near a Jordan block the spectral abscissa's derivative
  grows like ``1/sqrt(gap)``; this one stays bounded (by ``1/(2t)`` times the splitting rate).
* Region penalties, each ``sum_i w_i t softplus(-m_i / t)`` of a margin ``m_i`` that is
  positive inside the region: :func:`real_part_penalty` (``Re(lambda) <= -sigma_min``),
  :func:`damping_penalty` (``zeta >= zeta_min``), :func:`sector_penalty` (the same cone written
  as ``-Re(lambda) - zeta_min |lambda| >= 0``, whose gradient does not grow near the origin),
  :func:`frequency_penalty` (``omega_min <= |lambda| <= omega_max``) and :func:`region_penalty`
  (their sum).
* Root matching with no ordering: :func:`coefficient_distance` compares the characteristic
  polynomial of ``A`` with the polynomial of the target roots, coefficient by coefficient in
  units of a frequency scale; :func:`root_set_distance` does the same from a set of roots.
* No roots at all: :func:`shift_polynomial` (``p(s - sigma)``), :func:`hurwitz_determinants`,
  :func:`routh_hurwitz_margins` (the Routh array's first column of ``p(s - sigma)``: all
  positive iff every root has ``Re(lambda) < -sigma``) and :func:`hurwitz_penalty`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax
from jax.typing import ArrayLike

from jaxheli._numerics import smooth_abs
from jaxheli.eig import characteristic_polynomial, damping_ratio, natural_frequency

__all__ = [
    "coefficient_distance",
    "damping_margin",
    "damping_penalty",
    "frequency_margins",
    "frequency_penalty",
    "hurwitz_determinants",
    "hurwitz_penalty",
    "poly_from_roots",
    "real_part_margin",
    "real_part_penalty",
    "region_penalty",
    "root_set_distance",
    "routh_hurwitz_margins",
    "sector_margin",
    "sector_penalty",
    "shift_polynomial",
    "smooth_abs",
    "smooth_max",
    "smooth_spectral_abscissa",
    "soft_hinge",
]


def soft_hinge(x: jax.Array, temperature: float) -> jax.Array:
    """``t softplus(x / t)``: a smooth ``max(x, 0)``, above it by at most ``t log 2``.

    Args:
        x: the values, any shape.
        temperature: ``t`` (> 0), in the units of ``x``.

    Returns:
        ``x``'s shape.
    """
    return temperature * jax.nn.softplus(x / temperature)


def smooth_max(x: jax.Array, temperature: float, axis: int = -1) -> jax.Array:
    """``t log sum exp(x / t)`` along ``axis``: ``max(x) <= smooth_max <= max(x) + t log n``.

    Args:
        x: the values, real.
        temperature: ``t`` (> 0), in the units of ``x``.
        axis: the axis reduced.

    Returns:
        ``x``'s shape without ``axis``.
    """
    return temperature * jax.nn.logsumexp(x / temperature, axis=axis)


def smooth_spectral_abscissa(
    lam: jax.Array, temperature: float = 0.05, axis: int = -1
) -> jax.Array:
    """Smooth spectral abscissa ``t log sum_i exp(Re(lambda_i) / t)``.

    An upper bound on ``max Re(lambda)``, tight to within ``t log n``; its gradient is a
    softmax-weighted mean of the roots' real-part gradients, so it is shared between roots
    that coincide and stays bounded through a pair splitting.

    Args:
        lam: roots, complex (1/s).
        temperature: ``t`` (1/s).
        axis: the axis of the roots of one matrix.

    Returns:
        The smooth abscissa (1/s), ``lam``'s shape without ``axis``.
    """
    return smooth_max(jnp.real(lam), temperature, axis=axis)


def real_part_margin(lam: jax.Array, sigma_min: float) -> jax.Array:
    """Real-part margin ``-sigma_min - Re(lambda)``: positive where ``Re(lambda) < -sigma_min``.

    Args:
        lam: roots, complex (1/s), any shape.
        sigma_min: the required decay rate (1/s).

    Returns:
        The margin (1/s), ``lam``'s shape.
    """
    return -sigma_min - jnp.real(lam)


def damping_margin(lam: jax.Array, zeta_min: float) -> jax.Array:
    """Damping margin ``zeta - zeta_min``.

    Args:
        lam: roots, complex, any shape.
        zeta_min: the required damping ratio.

    Returns:
        The margin (dimensionless), ``lam``'s shape; ``zeta`` as :func:`jaxheli.damping_ratio`
        (-1 for an unstable real root, 0 at ``lambda = 0``).
    """
    return damping_ratio(lam) - zeta_min


def sector_margin(lam: jax.Array, zeta_min: float) -> jax.Array:
    """Damping cone as a margin in frequency units: ``-Re(lambda) - zeta_min |lambda|``.

    Equal to ``|lambda| (zeta - zeta_min)``; smooth except at 0 and with a bounded gradient.

    Args:
        lam: roots, complex (1/s), any shape.
        zeta_min: the required damping ratio.

    Returns:
        The margin (1/s), ``lam``'s shape: positive inside the cone.
    """
    return -jnp.real(lam) - zeta_min * natural_frequency(lam)


def frequency_margins(
    lam: jax.Array, omega_min: float, omega_max: float
) -> tuple[jax.Array, jax.Array]:
    """Natural-frequency margins ``(|lambda| - omega_min, omega_max - |lambda|)``.

    Args:
        lam: roots, complex (1/s), any shape.
        omega_min: lower bound on the natural frequency (rad/s).
        omega_max: upper bound on the natural frequency (rad/s).

    Returns:
        The two margins (rad/s), each ``lam``'s shape, positive inside the band.
    """
    wn = natural_frequency(lam)
    return wn - omega_min, omega_max - wn


def _penalty(margin, temperature, weights, axis=-1):
    p = soft_hinge(-margin, temperature)
    if weights is not None:
        p = p * weights
    return jnp.sum(p, axis=axis)


def real_part_penalty(
    lam: jax.Array,
    sigma_min: float = 0.0,
    temperature: float = 0.02,
    weights: ArrayLike | None = None,
) -> jax.Array:
    """``sum_i w_i soft_hinge(Re(lambda_i) + sigma_min)``: pushes every root left of ``-sigma_min``.

    Args:
        lam: roots, complex (1/s), shape ``(..., n)``: the last axis holds the roots of one matrix.
        sigma_min: the required decay rate (1/s).
        temperature: the hinge's ``t`` (1/s).
        weights: a weight per root (broadcast to ``lam``), to restrict it to some modes;
            ``None`` for 1.

    Returns:
        The penalty (1/s), ``lam``'s shape without the last axis.
    """
    return _penalty(real_part_margin(lam, sigma_min), temperature, weights)


def damping_penalty(
    lam: jax.Array, zeta_min: float, temperature: float = 0.02, weights: ArrayLike | None = None
) -> jax.Array:
    """``sum_i w_i soft_hinge(zeta_min - zeta_i)``.

    Real stable roots have zeta = 1; a root at exactly 0 has zeta = 0 (and zero gradient).

    Args:
        lam: roots, complex (1/s), shape ``(..., n)``: the last axis holds the roots of one matrix.
        zeta_min: the required damping ratio.
        temperature: the hinge's ``t`` (dimensionless).
        weights: a weight per root (broadcast to ``lam``); ``None`` for 1.

    Returns:
        The penalty (dimensionless), ``lam``'s shape without the last axis.
    """
    return _penalty(damping_margin(lam, zeta_min), temperature, weights)


def sector_penalty(
    lam: jax.Array, zeta_min: float, temperature: float = 0.02, weights: ArrayLike | None = None
) -> jax.Array:
    """``sum_i w_i soft_hinge(-sector_margin)``: the damping requirement in frequency units.

    Args:
        lam: roots, complex (1/s), shape ``(..., n)``: the last axis holds the roots of one matrix.
        zeta_min: the required damping ratio.
        temperature: the hinge's ``t`` (1/s).
        weights: a weight per root (broadcast to ``lam``); ``None`` for 1.

    Returns:
        The penalty (1/s), ``lam``'s shape without the last axis.
    """
    return _penalty(sector_margin(lam, zeta_min), temperature, weights)


def frequency_penalty(
    lam: jax.Array,
    omega_min: float | None = None,
    omega_max: float | None = None,
    temperature: float = 0.02,
    weights: ArrayLike | None = None,
) -> jax.Array:
    """``sum_i w_i [soft_hinge(omega_min - |lambda_i|) + soft_hinge(|lambda_i| - omega_max)]``.

    Args:
        lam: roots, complex (1/s), shape ``(..., n)``: the last axis holds the roots of one matrix.
        omega_min: lower bound on the natural frequency (rad/s); ``None``: off.
        omega_max: upper bound on the natural frequency (rad/s); ``None``: off.
        temperature: the hinges' ``t`` (rad/s).
        weights: a weight per root (broadcast to ``lam``); ``None`` for 1.

    Returns:
        The penalty (rad/s), ``lam``'s shape without the last axis.
    """
    wn = natural_frequency(lam)
    total = jnp.zeros_like(jnp.sum(wn, axis=-1))
    if omega_min is not None:
        total = total + _penalty(wn - omega_min, temperature, weights)
    if omega_max is not None:
        total = total + _penalty(omega_max - wn, temperature, weights)
    return total


def region_penalty(
    lam: jax.Array,
    *,
    sigma_min: float | None = None,
    zeta_min: float | None = None,
    omega_min: float | None = None,
    omega_max: float | None = None,
    temperature: float = 0.02,
    zeta_temperature: float | None = None,
    weights: ArrayLike | None = None,
) -> jax.Array:
    """The sum of the penalties for a target region of the roots.

    The region is ``Re(lambda) <= -sigma_min``, ``zeta >= zeta_min``, ``omega_min <=
    |lambda| <= omega_max`` (terms left ``None`` are off). Zero (to within ``t log 2`` per
    root and term) inside the region, growing linearly outside it.

    Args:
        lam: roots, complex (1/s), shape ``(..., n)``: the last axis holds the roots of one matrix.
        sigma_min: the required decay rate (1/s).
        zeta_min: the required damping ratio.
        omega_min: lower bound on the natural frequency (rad/s).
        omega_max: upper bound on the natural frequency (rad/s).
        temperature: smooths the real-part and frequency hinges (1/s).
        zeta_temperature: smooths the damping hinge (dimensionless); ``None`` for
            ``temperature``.
        weights: a weight per root (broadcast to ``lam``); ``None`` for 1.

    Returns:
        The penalty, ``lam``'s shape without the last axis (0 with every term off).
    """
    total = 0.0 * jnp.sum(jnp.real(lam), axis=-1)
    if sigma_min is not None:
        total = total + real_part_penalty(lam, sigma_min, temperature, weights)
    if zeta_min is not None:
        zt = temperature if zeta_temperature is None else zeta_temperature
        total = total + damping_penalty(lam, zeta_min, zt, weights)
    if omega_min is not None or omega_max is not None:
        total = total + frequency_penalty(lam, omega_min, omega_max, temperature, weights)
    return total


# ---------------------------------------------------------------------------------------------
# Root matching without an ordering
# ---------------------------------------------------------------------------------------------


def poly_from_roots(roots: ArrayLike) -> jax.Array:
    """Monic polynomial with the given roots. Batched over leading axes.

    Args:
        roots: the roots, shape ``(..., n)``.

    Returns:
        The ``n + 1`` coefficients, highest power first, complex (at least complex64); their
        imaginary parts vanish (to rounding) when the root set is conjugate-symmetric.
    """
    roots = jnp.asarray(roots)
    n = roots.shape[-1]
    dt = jnp.result_type(roots.dtype, jnp.complex64)
    c = jnp.zeros(roots.shape[:-1] + (n + 1,), dt).at[..., 0].set(1.0)
    for k in range(n):
        r = roots[..., k : k + 1]
        c = c - r * jnp.concatenate([jnp.zeros_like(c[..., :1]), c[..., :-1]], axis=-1)
    return c


def _scaled_coefficient_distance(c, target, scale):
    n = c.shape[-1] - 1
    w = scale ** -jnp.arange(n + 1, dtype=jnp.real(c).dtype)
    d = (c - target) * w
    return jnp.sum(jnp.real(d) ** 2 + jnp.imag(d) ** 2, axis=-1)


def coefficient_distance(
    A: ArrayLike, target_roots: ArrayLike, scale: float | None = None
) -> jax.Array:
    """``sum_k |(c_k(A) - c_k*) / scale^k|^2``: how far the roots of ``A`` are from a target set.

    The characteristic polynomial of ``A`` (:func:`jaxheli.characteristic_polynomial`, exact
    gradients at multiple and defective roots) against the monic polynomial of
    ``target_roots``, in units of a frequency ``scale`` so that every coefficient counts.
    Zero iff the two root sets coincide; needs no pairing of roots, so it is smooth where
    roots cross, merge or split.

    Args:
        A: real state matrix, ``(..., n, n)`` (1/s).
        target_roots: a conjugate-symmetric set of ``n`` roots (1/s).
        scale: the frequency scale (1/s); ``None``: the target's largest ``|root|``.

    Returns:
        The distance (dimensionless), ``A``'s batch shape.
    """
    target = jnp.real(poly_from_roots(target_roots))
    if scale is None:
        scale = jnp.maximum(jnp.max(jnp.abs(target_roots)), 1e-12)
    return _scaled_coefficient_distance(characteristic_polynomial(A), target, scale)


def root_set_distance(
    lam: ArrayLike, target_roots: ArrayLike, scale: float | None = None
) -> jax.Array:
    """The coefficient distance of :func:`coefficient_distance` from a set of roots instead of a
    matrix: symmetric in ``lam``, zero iff the sets coincide.

    Args:
        lam: roots, complex (1/s), shape ``(..., n)``, in any order.
        target_roots: ``n`` target roots (1/s).
        scale: the frequency scale (1/s); ``None``: the target's largest ``|root|``.

    Returns:
        The distance (dimensionless), ``lam``'s shape without the last axis.
    """
    target = poly_from_roots(target_roots)
    if scale is None:
        scale = jnp.maximum(jnp.max(jnp.abs(target_roots)), 1e-12)
    return _scaled_coefficient_distance(poly_from_roots(lam), target, scale)


# ---------------------------------------------------------------------------------------------
# Coefficient-side stability conditions (no roots)
# ---------------------------------------------------------------------------------------------


def shift_polynomial(coeffs: ArrayLike, sigma: ArrayLike) -> jax.Array:
    """Coefficients of ``q(s) = p(s - sigma)``.

    The roots of ``q`` are those of ``p`` moved right by ``sigma``, so ``q`` is Hurwitz iff
    every root of ``p`` has ``Re(lambda) < -sigma``. Repeated synthetic division (Taylor
    shift), differentiable in both arguments.

    Args:
        coeffs: coefficients of ``p``, shape ``(..., n + 1)``, highest power first; batched
            over leading axes.
        sigma: the shift (1/s), a scalar (or broadcast against the batch shape).

    Returns:
        The coefficients of ``q``, ``coeffs``' shape, highest power first.
    """
    c = jnp.asarray(coeffs)
    n = c.shape[-1] - 1
    sigma = jnp.asarray(sigma, dtype=c.dtype)
    rows = [c[..., k] for k in range(n + 1)]
    # Taylor coefficients of p at -sigma: q(s) = p(s - sigma) = sum_k b_k s^k.
    for i in range(n):
        for k in range(1, n + 1 - i):
            rows[k] = rows[k] - sigma * rows[k - 1]
    return jnp.stack(rows, axis=-1)


def hurwitz_determinants(coeffs: ArrayLike) -> jax.Array:
    """The leading principal minors ``Delta_1 .. Delta_n`` of the Hurwitz matrix of ``p``.

    All positive iff ``p`` is Hurwitz (every root in the open left half-plane). Polynomials in
    the coefficients, so smooth everywhere (orders 1-3 written out, larger ones by
    ``jnp.linalg.det``, whose derivative JAX computes by cofactors, finite at singular minors).

    Args:
        coeffs: coefficients of ``p``, shape ``(..., n + 1)``, highest power first,
            ``c_0 > 0``.

    Returns:
        ``(..., n)``: ``Delta_1 .. Delta_n``.
    """
    c = jnp.asarray(coeffs)
    n = c.shape[-1] - 1
    # Hurwitz matrix H_ij = c_(2j - i) (1-based), zero outside 0..n.
    idx = 2 * jnp.arange(1, n + 1)[None, :] - jnp.arange(1, n + 1)[:, None]
    valid = (idx >= 0) & (idx <= n)
    Hm = jnp.where(valid, jnp.take(c, jnp.clip(idx, 0, n), axis=-1), 0.0)
    dets = [_det_small(Hm[..., :k, :k]) for k in range(1, n + 1)]
    return jnp.stack(dets, axis=-1)


def _det_small(M):
    k = M.shape[-1]
    if k == 1:
        return M[..., 0, 0]
    if k == 2:
        return M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    if k == 3:
        return (
            M[..., 0, 0] * (M[..., 1, 1] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 1])
            - M[..., 0, 1] * (M[..., 1, 0] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 0])
            + M[..., 0, 2] * (M[..., 1, 0] * M[..., 2, 1] - M[..., 1, 1] * M[..., 2, 0])
        )
    return jnp.linalg.det(M)


def _scaled(coeffs, sigma, scale):
    """``q(s) = p(s - sigma)`` (monic) in units of the frequency ``scale``: coefficients
    ``q_k / scale^k``. Default scale (not differentiated): the geometric mean of the root
    magnitudes of ``q``, ``|q_n|^(1/n)``, floored at 1e-3 of the root-size bound
    ``max_k |q_k|^(1/k)``, so that the margins are of order one for stable polynomials
    whose roots spread over decades."""
    c = jnp.asarray(coeffs)
    q = shift_polynomial(c / c[..., :1], sigma)
    n = q.shape[-1] - 1
    if scale is None:
        k = jnp.arange(1, n + 1)
        bound = jnp.max(jnp.abs(q[..., 1:]) ** (1.0 / k), axis=-1)
        scale = jnp.maximum(jnp.abs(q[..., -1]) ** (1.0 / n), 1e-3 * bound)
        scale = lax.stop_gradient(jnp.where(scale > 0, scale, 1.0))
    scale = jnp.asarray(scale, dtype=q.dtype)
    return q / scale[..., None] ** jnp.arange(n + 1)


def routh_hurwitz_margins(
    coeffs: ArrayLike, sigma: ArrayLike = 0.0, scale: float | None = None
) -> jax.Array:
    """First column ``r_1 .. r_n`` of the Routh array of ``q(s) = p(s - sigma)``.

    All positive iff every root of ``p`` has ``Re(lambda) < -sigma``; ``r_k =
    Delta_k / Delta_(k-1)`` (:func:`hurwitz_determinants`). Rational in the coefficients:
    where an entry vanishes the next one is not defined (here: 0); optimise
    :func:`hurwitz_penalty` instead.

    Args:
        coeffs: coefficients of ``p``, shape ``(..., n + 1)``, highest power first (made
            monic here).
        sigma: the shift (1/s).
        scale: the frequency unit: ``r_k`` is in units of ``scale^k`` (it scales as a
            frequency to the power ``k``). ``None``: the geometric mean of the root magnitudes
            of ``q`` (see ``_scaled``), not differentiated.

    Returns:
        ``(..., n)``: ``r_1 .. r_n``, dimensionless.
    """
    d = hurwitz_determinants(_scaled(coeffs, sigma, scale))
    prev = jnp.concatenate([jnp.ones_like(d[..., :1]), d[..., :-1]], axis=-1)
    ok = prev != 0
    return jnp.where(ok, d / jnp.where(ok, prev, 1.0), 0.0)


def hurwitz_penalty(
    coeffs: ArrayLike,
    sigma: ArrayLike = 0.0,
    temperature: float = 1e-2,
    scale: float | None = None,
) -> jax.Array:
    """``sum_k soft_hinge(-Delta_k(q), t)`` for ``q(s) = p(s - sigma)``: a root-free penalty.

    Smooth (polynomial in the coefficients), small iff every root has ``Re(lambda) < -sigma``
    with some margin. With the default scale the determinants of a comfortably stable
    polynomial are of order one or more. The margins themselves are
    :func:`routh_hurwitz_margins`.

    Args:
        coeffs: coefficients of ``p``, shape ``(..., n + 1)``, highest power first.
        sigma: the shift (1/s).
        temperature: sets how close to the boundary the penalty starts (dimensionless, as the
            scaled determinants).
        scale: the frequency unit of the coefficients, as :func:`routh_hurwitz_margins`.

    Returns:
        The penalty (dimensionless), ``coeffs``' shape without the last axis.
    """
    d = hurwitz_determinants(_scaled(coeffs, sigma, scale))
    return jnp.sum(soft_hinge(-d, temperature), axis=-1)
