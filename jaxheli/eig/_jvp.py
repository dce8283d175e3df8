"""The eigenvalues' derivative rules (``custom_jvp``): the first-order perturbation
``(w^H dB v) / (w^H v)`` from LAPACK's eigenvectors, the Hessenberg null vectors or the
adjugate polynomial, regularised where eigenvalues coincide (``docs/EIGENVALUES.md``)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
from jax import lax
from jax.typing import DTypeLike

from jaxheli.eig._complex import _abs2, _cabs, _crecip, _cscale, _sort, _sort_order
from jaxheli.eig._hessenberg import (
    _balance,
    _balance_small,
    _charpoly_low,
    _fro,
    _hessenberg,
    _hessenberg_null_vectors,
    _labudde,
    _pow2,
)
from jaxheli.eig._polynomial import (
    _charpoly_minors,
    _closed_zeros,
    _entries,
    _horner,
    _polynomial_zeros,
    _scale_poly,
)

#: Safety factor on the inclusion radius of polynomial roots (see :func:`_regularise`).
_RADIUS_MARGIN = 100.0


def _forward(A, method: str):
    """Sorted eigenvalues of ``A`` (through its balanced form)."""
    if method == "closed":
        return _sort(_closed_zeros(A))
    B, _ = _balance(A)
    if method == "lapack":
        lam = lax.linalg.eig(B, compute_left_eigenvectors=False, compute_right_eigenvectors=False)
        return _sort(lam[0])
    return _sort(_polynomial_zeros(_charpoly_low(B), method, _fro(B)))


@partial(jax.custom_jvp, nondiff_argnums=(1, 2))
def _roots_matrix(A, method: str, eps: float | None):
    return _forward(A, method)


@_roots_matrix.defjvp
def _roots_matrix_jvp(method, eps, primals, tangents):
    (A,), (dA,) = primals, tangents
    if method == "closed":
        # Through the custom rule again, so that this rule is differentiable (2nd order).
        lam = _roots_matrix(A, method, eps)
        raw, cos, radius, scale = _closed_derivative_parts(A, dA, lam)
        return lam, _regularise(lam, raw, cos, radius, jnp.trace(dA), scale, eps)
    if method == "aberth":
        # One balancing and Hessenberg reduction for the roots and their derivative.
        parts = _aberth_parts(A)
        # The roots through a custom rule of their own, given them: the derivative below is
        # then differentiable again (2nd order) without computing the roots a second time.
        lam = _roots_known(A, lax.stop_gradient(parts[-1]), eps)
        return lam, _aberth_derivative(dA, lam, parts[:-1], eps)
    B, D = _balance(A)
    dB = dA / D[:, None] * D[None, :]
    lam, vl, vr = lax.linalg.eig(B)
    order = _sort_order(lam)
    lam, vl, vr = lam[order], vl[:, order], vr[:, order]
    raw, cos = _raw_from_vectors(vl, vr, dB)
    return lam, _regularise(lam, raw, cos, None, jnp.trace(dA), _fro(B), eps)


def _aberth_parts(A, lam=None):
    """``(B, D, H, Q, a, lam)`` for the ``"aberth"`` backend: balanced ``B = D^-1 A D``, its
    Hessenberg form ``H = Q^T B Q``, the characteristic polynomial ``a`` of ``H`` (lowest power
    first) and, unless given, its sorted roots ``lam`` (as :func:`_forward`'s: the reduction of
    ``H`` does not depend on the accumulation of ``Q``)."""
    B, D = _balance(A)
    H, Q = _hessenberg(B, with_q=True)
    a = _labudde(H)
    if lam is None:
        lam = _sort(_polynomial_zeros(a, "aberth", _fro(B)))
    return B, D, H, Q, a, lam


@partial(jax.custom_jvp, nondiff_argnums=(2,))
def _roots_known(A, lam, eps: float | None):
    """``lam``, the ``"aberth"`` roots of ``A`` computed already, with their derivative."""
    del A, eps
    return lam


@_roots_known.defjvp
def _roots_known_jvp(eps, primals, tangents):
    (A, lam), (dA, _) = primals, tangents
    parts = _aberth_parts(A, lam)
    lam = _roots_known(A, lam, eps)  # differentiable again
    return lam, _aberth_derivative(dA, lam, parts[:-1], eps)


def _aberth_derivative(dA, lam, parts, eps: float | None):
    """The regularised derivative of the ``"aberth"`` roots ``lam`` in the direction ``dA``,
    from ``parts = (B, D, H, Q, a)`` of :func:`_aberth_parts`.

    In Hessenberg coordinates: with ``H x = lambda x`` and ``u H = lambda u`` (``u`` a row,
    both from one pivoted LU of ``H - lambda I``, :func:`_hessenberg_null_vectors`), ``v = Q x``
    and ``w^H = u Q^T``, so ``w^H dB v = u dH x`` with the real ``dH = Q^T dB Q`` and ``w^H v =
    u x``, ``|v| = |x|``, ``|w| = |u|``: no complex products with ``Q``."""
    B, D, H, Q, a = parts
    radius = _inclusion_radius(a, lam)
    x, u = _hessenberg_null_vectors(H, lam)  # (shifts, n) each
    dB = dA / D[:, None] * D[None, :]
    dH = Q.T @ dB @ Q
    raw, cos = _raw_from_hessenberg_vectors(u, x, dH)
    return _regularise(lam, raw, cos, radius, jnp.trace(dA), _fro(B), eps)


def _raw_from_hessenberg_vectors(u, x, dH):
    """``(u_i dH x_i) / (u_i x_i)`` and ``|u_i x_i| / (|u_i| |x_i|)`` for rows ``u_i``, ``x_i``
    (``(shifts, n)``, complex) and a real ``dH``; 0 where ``u_i x_i = 0`` exactly."""
    x = _cscale(x, 1.0 / jnp.sqrt(jnp.sum(_abs2(x), axis=1, keepdims=True)))
    u = _cscale(u, 1.0 / jnp.sqrt(jnp.sum(_abs2(u), axis=1, keepdims=True)))
    # (real products: dH is real, the complex ones would be four times the work)
    yr, yi = x.real @ dH.T, x.imag @ dH.T  # rows of dH x_i
    num = lax.complex(
        jnp.sum(u.real * yr - u.imag * yi, axis=1),
        jnp.sum(u.real * yi + u.imag * yr, axis=1),
    )
    c = jnp.sum(u * x, axis=1)
    return _safe_div(num, c), _cabs(c)


def _inclusion_radius(a, lam):
    """Inclusion radii ``n |p(lambda_i)| / |prod_(j != i) (lambda_i - lambda_j)|`` of the roots
    of the monic ``p`` (lowest power first): each disc holds a root, and overlapping discs mark
    roots that the polynomial cannot resolve (a semisimple multiple eigenvalue, say)."""
    a_s, rho = _scale_poly(a)
    n = a.shape[-1] - 1
    x = _cscale(lam, 1.0 / rho)
    p, _ = _horner(a_s, x)
    eye = jnp.eye(n, dtype=bool)
    den = jnp.prod(jnp.where(eye, 1.0, x[:, None] - x[None, :]), axis=1)
    return rho * n * _cabs(p) / jnp.maximum(_cabs(den), jnp.finfo(rho.dtype).tiny)


def _raw_from_vectors(vl, vr, dB):
    """``(w_i^H dB v_i) / (w_i^H v_i)`` for unit columns ``vl = w``, ``vr = v`` (0 where
    ``w^H v = 0`` exactly, a case the regularisation weight covers), and ``|w_i^H v_i|``."""
    vl = _cscale(vl, 1.0 / jnp.sqrt(jnp.sum(_abs2(vl), axis=0, keepdims=True)))
    vr = _cscale(vr, 1.0 / jnp.sqrt(jnp.sum(_abs2(vr), axis=0, keepdims=True)))
    num = jnp.einsum("ji,jk,ki->i", jnp.conj(vl), dB.astype(vl.dtype), vr)
    c = jnp.sum(jnp.conj(vl) * vr, axis=0)
    return _safe_div(num, c), _cabs(c)


def _safe_div(num, den):
    """``num / den``, 0 where ``den = 0``."""
    return num * _crecip(den)


def _closed_derivative_parts(A, dA, lam):
    """For the ``"closed"`` backend (n <= 4): the raw derivatives ``trace(adj(lambda_i I - B)
    dB) / p'(lambda_i)`` (the implicit-function theorem on ``p(lambda) = det(lambda I - B)``),
    ``|w^H v| = |p'(lambda_i)| / ||adj(lambda_i I - B)||_F``, the inclusion radii ``n
    |p(lambda_i)| / |p'(lambda_i)|`` and ``||B||_F``, for the balanced ``B = D^-1 A D``.

    The adjugate is ``sum_k lambda^(n-1-k) M_k`` with ``M_0 = I``, ``M_k = B M_(k-1) + c_k
    I``; ``p'(lambda_i) = prod_(j != i) (lambda_i - lambda_j)``. The part linear in ``dA`` is
    ``sum_k lambda_i^(n-1-k) trace(M_k dB)``: ``n`` real traces, so the reverse pass keeps
    only the ``M_k`` and the powers of ``lambda_i``, never the complex adjugates. Straight-line
    code on the entries (as :func:`_charpoly_minors`): under ``vmap`` each operation is one
    elementwise pass over the batch, which XLA fuses without recomputation, where array code
    (small matrix products, reductions over axes of length 4) is 5-10x slower on the CPU. The
    per-eigenvalue part works on vectors over the ``n`` eigenvalues (elementwise, no
    reductions), so that each entry of the ``M_k`` is read once for all of them: at large
    batches (1e5 matrices) the gradient is bound by memory traffic, and this took a fifth off
    it (the same operations, in the same order, as one eigenvalue at a time)."""
    n = A.shape[-1]
    E = _entries(A)
    logd = _balance_small(E)
    S = {(i, j): _pow2(logd[j] - logd[i]) for i in range(n) for j in range(n) if i != j}
    B = [[E[i][j] * S[i, j] if i != j else E[i][j] for j in range(n)] for i in range(n)]
    dB = [[dA[i, j] * S[i, j] if i != j else dA[i, j] for j in range(n)] for i in range(n)]
    a = _charpoly_minors(B)  # bit for bit that of A (see there)
    c = a[::-1]  # highest power first
    # M_0 = I is left implicit (no products with constant 0 and 1, which XLA keeps)
    Ms = [
        None,
        [[B[i][j] + c[1] if i == j else B[i][j] for j in range(n)] for i in range(n)],
    ]
    for k in range(2, n):
        P = lax.optimization_barrier(Ms[-1])  # (no duplication of M_(k-1) into M_k's entries)
        M = [
            [sum(B[i][m] * P[m][j] for m in range(n)) + (c[k] if i == j else 0.0) for j in range(n)]
            for i in range(n)
        ]
        Ms.append(M)
    Ms = [None] + list(lax.optimization_barrier(Ms[1:]))
    # trace(M_k dB), linear in dA (M_0 = I: the trace)
    t = [sum(dB[i][i] for i in range(n))]
    t += [sum(Ms[k][i][j] * dB[j][i] for i in range(n) for j in range(n)) for k in range(1, n)]
    # Per eigenvalue: vectors over the n eigenvalues (each M_k entry read once for all of them)
    lr, li = lam.real, lam.imag
    tiny = jnp.finfo(A.dtype).tiny
    pr, pi = [jnp.ones_like(lr)], [jnp.zeros_like(li)]  # lambda_i^m
    for _ in range(n - 1):
        pr, pi = pr + [pr[-1] * lr - pi[-1] * li], pi + [pr[-1] * li + pi[-1] * lr]
    eye = jnp.eye(n, dtype=bool)
    dr = jnp.where(eye, 1.0, lr[:, None] - lr[None, :])
    di = jnp.where(eye, 0.0, li[:, None] - li[None, :])
    dpr, dpi = dr[:, 0], di[:, 0]  # p'(lambda_i) = prod_(j != i) (lambda_i - lambda_j)
    for j in range(1, n):
        dpr, dpi = dpr * dr[:, j] - dpi * di[:, j], dpr * di[:, j] + dpi * dr[:, j]
    nadj2 = 0.0  # ||adj(lambda_i)||_F^2, the entries summed on the fly
    for r in range(n):
        for q in range(n):
            # sum_k lambda^(n-1-k) M_k[r, q], k = 0 (I) and k = n-1 (power 1) explicit
            ar = Ms[n - 1][r][q] + sum(pr[n - 1 - k] * Ms[k][r][q] for k in range(1, n - 1))
            ai = sum(pi[n - 1 - k] * Ms[k][r][q] for k in range(1, n - 1))
            if r == q:
                ar, ai = ar + pr[n - 1], ai + pi[n - 1]
            nadj2 = nadj2 + ar * ar + ai * ai
    nadj = jnp.sqrt(nadj2)
    adp = jnp.sqrt(dpr * dpr + dpi * dpi)
    cos = jnp.minimum(jnp.where(nadj > 0, adp / jnp.where(nadj > 0, nadj, 1.0), 0.0), 1.0)
    numr = t[n - 1] + sum(pr[n - 1 - k] * t[k] for k in range(n - 1))
    numi = sum(pi[n - 1 - k] * t[k] for k in range(n - 1))
    raw = _safe_div(lax.complex(numr, numi), lax.complex(dpr, dpi))
    hr, hi = jnp.ones_like(lr), jnp.zeros_like(li)  # p(lambda_i), Horner
    for k in range(n - 1, -1, -1):
        hr, hi = hr * lr - hi * li + a[k], hr * li + hi * lr
    # |lambda| <= n ||B||: no overflow for n <= 4
    radius = n * jnp.sqrt(hr * hr + hi * hi) / jnp.maximum(adp, tiny)
    scale = jnp.sqrt(sum(B[i][j] ** 2 for i in range(n) for j in range(n)))
    return raw, cos, radius, scale


def default_regularization(dtype: DTypeLike = jnp.float64) -> float:
    """The default ``eps`` of :func:`roots`: ``finfo(dtype).eps ** 0.625``.

    Args:
        dtype: a floating dtype.

    Returns:
        The threshold on the relative validity radius: 1.6e-10 in float64, 4.8e-5 in float32.

    Raises:
        ValueError: ``dtype`` is not a floating dtype (from ``jnp.finfo``).
    """
    return float(jnp.finfo(dtype).eps ** 0.625)


def _regularise(lam, raw, cos, radius, trace_dA, scale, eps: float | None):
    """Blend each raw derivative towards the mean of its coincident group
    (``docs/EIGENVALUES.md``)."""
    n = lam.shape[-1]
    if eps is None:
        eps = default_regularization(scale.dtype)
    if eps <= 0:
        return raw
    eye = jnp.eye(n, dtype=bool)
    gap = jnp.sqrt(jnp.min(jnp.where(eye, jnp.inf, _abs2(lam[:, None] - lam[None, :])), axis=1))
    rho = jnp.where(scale > 0, gap * cos / jnp.where(scale > 0, scale, 1.0), 0.0)
    s = 1.0 / (1.0 + (rho / eps) ** 2)
    if radius is not None:
        radius = lax.stop_gradient(radius)
        t = jnp.where(
            radius > 0,
            gap / (_RADIUS_MARGIN * jnp.where(radius > 0, radius, 1.0)),
            jnp.inf,
        )
        s = jnp.maximum(s, 1.0 / (1.0 + t**2))
    s = lax.stop_gradient(s)  # the weights are a switch, not part of the derivative
    kept = (1.0 - s) * raw
    defect = jnp.real(trace_dA - jnp.sum(kept))
    total = jnp.sum(s)
    share = jnp.where(total > 0, s / jnp.where(total > 0, total, 1.0), 0.0)
    return kept + share * defect
