"""Balancing by powers of two, Householder reduction to Hessenberg form, La Budde's
characteristic polynomial and the Hessenberg null vectors of the derivative (pure XLA, one
matrix; batched by ``vmap``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from jaxheli.eig._complex import LN2, _abs2, _complex_dtype, _crecip, _cscale

_BALANCE_ITERATIONS = 4


#: Largest ``n`` whose Hessenberg null vectors are unrolled (beyond: XLA loops, see there).
_NULL_VECTORS_UNROLL_MAX = 12


def _faddeev_leverrier(A):
    n = A.shape[-1]
    eye = jnp.eye(n, dtype=A.dtype)
    coeffs = [jnp.ones(A.shape[:-2], A.dtype)]
    Mk = jnp.zeros_like(A)
    c = coeffs[0]
    for k in range(1, n + 1):
        Mk = A @ Mk + c[..., None, None] * eye
        c = -jnp.trace(A @ Mk, axis1=-2, axis2=-1) / k
        coeffs.append(c)
    return jnp.stack(coeffs, axis=-1)


def _balance(A, iterations: int = _BALANCE_ITERATIONS):
    """Diagonal balancing by powers of two: ``B = D^-1 A D`` (exact), returns ``(B, D)``.

    The Osborne/Parlett-Reinsch update (scale state ``i`` by the power of two nearest to
    ``sqrt(r_i / c_i)``, row and column 2-norms without the diagonal) applied to all states
    at once, a fixed number of times: vectorised, unlike LAPACK's sequential ``gebal`` sweeps,
    and as good for the eigenvalues (measured on stiff, badly scaled 4-12 state matrices),
    though not always as balanced. ``D`` is piecewise constant in ``A``: not differentiated.
    """
    n = A.shape[-1]
    A2 = jnp.where(jnp.eye(n, dtype=bool), 0.0, lax.stop_gradient(A) ** 2)
    logd = jnp.zeros(n, A.dtype)
    # (log and ldexp: XLA's log2 and exp2 on the CPU are scalar library calls, 5-20x slower.)
    for _ in range(iterations):
        w = _pow2(2.0 * logd)
        # (broadcast products and sums: under vmap, XLA's batched tiny matrix-vector products
        # are slow on the CPU)
        c2 = w * jnp.sum(A2 / w[:, None], axis=0)  # squared column norms of the current B
        r2 = jnp.sum(A2 * w[None, :], axis=1) / w  # squared row norms
        ok = (c2 > 0) & (r2 > 0)
        k = jnp.round((0.25 / LN2) * jnp.log(jnp.where(ok, r2, 1.0) / jnp.where(ok, c2, 1.0)))
        # (the barrier: XLA would otherwise fuse the iterations and recompute each one's
        # result in every consumer, exponentially in the iteration count)
        logd = lax.optimization_barrier(logd + jnp.where(ok, k, 0.0))
    D = _pow2(logd)
    return A * (D[None, :] / D[:, None]), D


def _pow2(k):
    """``2 ** k`` for integer-valued float ``k``, exact, by building the float's bits (``k``
    clipped to the normal range): a handful of integer operations, where ``exp2`` is a
    library call and ``ldexp`` some 30 operations."""
    fi = jnp.finfo(k.dtype)
    ity = jnp.int64 if fi.bits == 64 else jnp.int32
    e = jnp.clip(k, fi.minexp, fi.maxexp - 1).astype(ity) - (fi.minexp - 1)
    return lax.bitcast_convert_type(lax.shift_left(e, jnp.asarray(fi.nmant, ity)), k.dtype)


def _hessenberg(B, with_q: bool = True):
    """Householder reduction ``H = Q^T B Q`` to upper Hessenberg form (zeros set exactly).

    Full-length reflectors and rank-one updates in an XLA loop (no indexed updates, which XLA
    turns into slow scatters under ``vmap``). ``Q`` is the identity when ``with_q`` is false."""
    n = B.shape[-1]
    idx = jnp.arange(n)
    Q = jnp.eye(n, dtype=B.dtype)

    def step(k, carry):
        H, Q = carry
        x = jnp.where(idx > k, H[:, k], 0.0)
        nx = jnp.sqrt(jnp.sum(x**2))
        alpha = -jnp.where(x[k + 1] >= 0, 1.0, -1.0) * nx
        v = x - jnp.where(idx == k + 1, alpha, 0.0)
        vv = jnp.sum(v**2)
        beta = jnp.where(vv > 0, 2.0 / jnp.where(vv > 0, vv, 1.0), 0.0)
        H = H - beta * jnp.outer(v, v @ H)
        H = H - beta * jnp.outer(H @ v, v)
        H = jnp.where((idx[:, None] > k + 1) & (idx[None, :] == k), 0.0, H)
        if with_q:
            Q = Q - beta * jnp.outer(Q @ v, v)
        return H, Q

    if n < 3:
        return B, Q
    return lax.fori_loop(0, n - 2, step, (B, Q))


def _labudde(H):
    """Monic characteristic polynomial of upper Hessenberg ``H``, coefficients lowest power
    first (``a_0 .. a_n``), by La Budde's recursion on the leading principal submatrices:
    ``p_k = (z - h_kk) p_(k-1) - sum_(i<k) h_ik (h_(i+1,i) ... h_(k,k-1)) p_(i-1)``."""
    n = H.shape[-1]
    sub = jnp.diagonal(H, offset=-1)
    ps = [jnp.zeros(n + 1, H.dtype).at[0].set(1.0)]
    for k in range(1, n + 1):
        pk = jnp.roll(ps[k - 1], 1) - H[k - 1, k - 1] * ps[k - 1]
        if k > 1:
            prods = jnp.cumprod(sub[: k - 1][::-1])[::-1]  # prod of h_(m,m-1), m = i+1..k
            pk = pk - (H[: k - 1, k - 1] * prods) @ jnp.stack(ps[: k - 1])
        ps.append(pk)
    return ps[n]


def _charpoly_low(B):
    """Monic characteristic polynomial of (already balanced) ``B``, lowest power first."""
    H, _ = _hessenberg(B, with_q=False)
    return _labudde(H)


def _balance_small(E, iterations: int = _BALANCE_ITERATIONS):
    """:func:`_balance` on the entries ``E`` (nested lists, n <= 4), straight-line code: the
    exponents ``log2 D`` (a list, not differentiated)."""
    n = len(E)
    A2 = [[lax.stop_gradient(E[i][j]) ** 2 for j in range(n)] for i in range(n)]
    logd = [jnp.zeros_like(A2[0][0]) for _ in range(n)]
    for _ in range(iterations):
        w = [_pow2(2.0 * x) for x in logd]
        winv = [_pow2(-2.0 * x) for x in logd]
        new = []
        for i in range(n):
            c2 = w[i] * sum(A2[j][i] * winv[j] for j in range(n) if j != i)
            r2 = sum(A2[i][j] * w[j] for j in range(n) if j != i) * winv[i]
            ok = (c2 > 0) & (r2 > 0)
            ratio = jnp.where(ok, r2, 1.0) / jnp.where(ok, c2, 1.0)
            k = jnp.round((0.25 / LN2) * jnp.log(ratio))
            new.append(logd[i] + jnp.where(ok, k, 0.0))
        # (the barrier: XLA would duplicate each iteration into every consumer, 4^iterations)
        logd = list(lax.optimization_barrier(tuple(new)))
    return logd


def _hessenberg_null_vectors(H, lam):
    """Right and left null vectors of ``H - lam_i I`` (``H`` upper Hessenberg), one row per
    shift: ``(x, u)`` with ``(H - lam_i I) x_i ~ 0`` and ``u_i (H - lam_i I) ~ 0`` (``u_i`` a
    row: the left eigenvector is ``conj(u_i)``), each scaled to a largest entry of 1.

    One pivoted Hessenberg LU (adjacent-row pivoting) ``G (H - lam I) = U``, ``G = G_(n-2) ..
    G_0``, ``G_k`` a swap of rows ``k``, ``k+1`` (or none) and an elimination in row ``k+1``.
    When ``H`` is unreduced the last pivot ``u_nn`` is the one that vanishes; then ``x`` is the
    back-substitution from ``x_n = 1`` (``U x = u_nn x_n e_n``) and ``u = e_n^T G`` (``u (H - lam
    I) = e_n^T U = u_nn e_n^T``): the rows ``k``, ``k+1`` of ``G_k`` applied to ``e_n^T``, ``O(n)``
    work. If the last pivot is not small (a reduced ``H``), one step of inverse iteration from the
    same factors instead: ``U x = b`` and ``r U = b^T``, ``u = r G`` (``b``:
    :func:`_inverse_iteration_start`), with vanishing pivots replaced by ``eps ||H||``. Smooth in
    ``H`` and ``lam`` (differentiable again). For ``n <=`` :data:`_NULL_VECTORS_UNROLL_MAX` (12)
    unrolled on columns (lists of per-shift vectors, static indices): every operation is
    elementwise over the shifts (and, under ``vmap``, the batch). An optimization barrier after
    each elimination and substitution step keeps XLA from fusing the whole chain and recomputing
    each step in every consumer (5x faster at n = 12 with them). The loops with dynamic slices
    (:func:`_hessenberg_null_vectors_scan`, for larger ``n``) were 4x slower on the CPU at n = 8
    and 7x at n = 12 (76 against 10 us a 12x12 matrix, batched; the unrolled gradient
    compiles in about 15 s there against 11 s)."""
    n = H.shape[-1]
    if n > _NULL_VECTORS_UNROLL_MAX:
        return _hessenberg_null_vectors_scan(H, lam)
    cdt = _complex_dtype(H.dtype)
    tiny = jnp.finfo(H.dtype).eps * (_fro(H) + jnp.finfo(H.dtype).tiny)
    Hc = H.astype(cdt)
    zero = jnp.zeros_like(lam)

    def row(k):  # the columns of row k of H - lam I, one vector over the shifts each
        return {j: (Hc[k, j] + zero - lam) if j == k else Hc[k, j] + zero for j in range(n)}

    U = []  # U[k][j], j >= k: row k of U
    ells, swaps = [], []
    cur = row(0)
    for k in range(n - 1):
        nxt = row(k + 1)
        swap = _abs2(nxt[k]) > _abs2(cur[k])
        top = {j: jnp.where(swap, nxt[j], cur[j]) for j in range(k, n)}
        bot = {j: jnp.where(swap, cur[j], nxt[j]) for j in range(k, n)}
        ell = bot[k] * _crecip(top[k])
        cur = {j: bot[j] - ell * top[j] for j in range(k + 1, n)}
        cur, top, ell = lax.optimization_barrier((cur, top, ell))
        U.append(top)
        ells.append(ell)
        swaps.append(swap)
    U.append(cur)

    # Usually the last pivot is the (near-)zero one: then x_n = 1 and U[:n-1] x = 0. If it is
    # not (a reduced H), one step of inverse iteration U x = b instead.
    d_last = cur[n - 1]
    small_last = _abs2(d_last) <= (jnp.sqrt(jnp.finfo(H.dtype).eps) * _fro(H)) ** 2
    b = _inverse_iteration_start(n)
    rhs = [jnp.where(small_last, 0.0, b[k]) for k in range(n)]
    d_last = jnp.where(_abs2(d_last) < tiny**2, tiny, d_last)
    inv_d = [None] * n
    for k in range(n - 1):
        d = U[k][k]
        inv_d[k] = _crecip(jnp.where(_abs2(d) < tiny**2, tiny, d))
    inv_d[n - 1] = _crecip(d_last)
    x = [None] * n  # x[j] (shifts,): component j of each null vector
    x[n - 1] = jnp.where(small_last, 1.0, b[n - 1] * inv_d[n - 1]).astype(cdt)
    for k in range(n - 2, -1, -1):
        acc = sum(U[k][j] * x[j] for j in range(k + 1, n))
        x[k] = lax.optimization_barrier((rhs[k] - acc) * inv_d[k])
    # left: r U = rhs^T (0 but r_n = 1, or b^T), then u = r G_(n-2) ... G_0
    r = [None] * n
    for j in range(n - 1):
        acc = sum((r[i] * U[i][j] for i in range(j)), start=zero)
        r[j] = lax.optimization_barrier((rhs[j] - acc) * inv_d[j])
    acc = sum(r[i] * U[i][n - 1] for i in range(n - 1))
    r[n - 1] = jnp.where(small_last, 1.0, (b[n - 1] - acc) * inv_d[n - 1]).astype(cdt)
    u = _apply_eliminations(r, ells, swaps)
    x, u = jnp.stack(x, axis=1), jnp.stack(u, axis=1)
    return _scale_max(x), _scale_max(u)


def _inverse_iteration_start(n):
    """The right-hand side ``b`` of the fallback's step of inverse iteration, ``U x = b`` and
    ``r U = b^T``: irregular entries in [0.5, 1.5) (the fractional parts of multiples of the
    golden ratio), where a vector of ones can be cancelled exactly by the simple entries of
    a structured matrix at the vanishing pivot (a heading state coupled with a weight of 1:
    the left null vector came out as 0 there, and the derivative wrong)."""
    return [0.5 + ((k + 1) * 0.6180339887498949) % 1.0 for k in range(n)]


def _apply_eliminations(r, ells, swaps):
    """``r G_(n-2) ... G_0`` for a row ``r`` (list of per-shift components) and the steps
    ``G_k`` of the pivoted Hessenberg LU: ``(ell_k, swap_k)``, rows ``k``, ``k+1`` swapped if
    ``swap_k``, then ``ell_k`` times row ``k`` taken from row ``k+1``."""
    r = list(r)
    for k in range(len(ells) - 1, -1, -1):
        rk = r[k] - ells[k] * r[k + 1]  # (r E_k)_k, E_k = I - ell_k e_(k+1) e_k^T
        r[k], r[k + 1] = lax.optimization_barrier(
            (jnp.where(swaps[k], r[k + 1], rk), jnp.where(swaps[k], rk, r[k + 1]))
        )
    return r


def _scale_max(x):
    """Rows of ``x`` scaled to a largest entry of modulus 1."""
    return _cscale(x, 1.0 / jnp.sqrt(jnp.max(_abs2(x), axis=1, keepdims=True)))


def _hessenberg_null_vectors_scan(H, lam):
    """:func:`_hessenberg_null_vectors` with an XLA loop (``scan``) for the elimination and
    one for the back-substitution, for ``n >`` :data:`_NULL_VECTORS_UNROLL_MAX`, where the
    unrolled form's compile time grows like ``n^2``. Real arithmetic on the real and
    imaginary parts (XLA's complex arrays vectorise poorly on the CPU); the forward
    substitution ``r U = b^T`` of the fallback runs inside the elimination, row by row as
    the rows of ``U`` are final; the ``O(n)`` application of ``G`` is unrolled."""
    n = H.shape[-1]
    dt = H.dtype
    tiny = jnp.finfo(dt).eps * (_fro(H) + jnp.finfo(dt).tiny)
    idx = jnp.arange(n)
    lr, li = lam.real, lam.imag
    zero = jnp.zeros((lam.shape[0], n), dt)

    def row(k):
        ek = (idx == k).astype(dt)[None, :]
        return H[k][None, :] - lr[:, None] * ek, -li[:, None] * ek

    def recip(zr, zi):  # 1 / z, the pivot z replaced by tiny where it (nearly) vanishes
        d = zr * zr + zi * zi
        small = d < tiny**2
        zr = jnp.where(small, tiny, zr)
        zi = jnp.where(small, 0.0, zi)
        inv = 1.0 / jnp.where(small, tiny**2, d)
        return zr * inv, -zi * inv

    b = jnp.asarray(_inverse_iteration_start(n), dt)

    def elim(carry, k):
        cr, ci, ar, ai = carry  # current row k; acc = sum_(i<k) r_i U[i] of r U = b^T
        nr, ni = row(k + 1)
        ck_r, ck_i = cr[:, k], ci[:, k]
        nk_r, nk_i = nr[:, k], ni[:, k]
        swap = nk_r * nk_r + nk_i * nk_i > ck_r * ck_r + ck_i * ck_i
        sw = swap[:, None]
        tr, ti = jnp.where(sw, nr, cr), jnp.where(sw, ni, ci)
        br, bi = jnp.where(sw, cr, nr), jnp.where(sw, ci, ni)
        pr, pi = jnp.where(swap, nk_r, ck_r), jnp.where(swap, nk_i, ck_i)
        qr, qi = jnp.where(swap, ck_r, nk_r), jnp.where(swap, ck_i, nk_i)
        d = pr * pr + pi * pi
        ok = d > 0
        inv = jnp.where(ok, 1.0 / jnp.where(ok, d, 1.0), 0.0)
        er, ei = (qr * pr + qi * pi) * inv, (qi * pr - qr * pi) * inv  # ell = q / p
        er_, ei_ = er[:, None], ei[:, None]
        new = (br - (er_ * tr - ei_ * ti), bi - (er_ * ti + ei_ * tr))
        ipr, ipi = recip(pr, pi)
        sr, si = b[k] - ar[:, k], -ai[:, k]
        rr, ri = sr * ipr - si * ipi, sr * ipi + si * ipr  # r_k
        rr_, ri_ = rr[:, None], ri[:, None]
        acc = (ar + rr_ * tr - ri_ * ti, ai + rr_ * ti + ri_ * tr)
        return new + acc, (tr, ti, er, ei, swap, ipr, ipi, rr, ri)

    r0r, r0i = row(0)
    (lr_, li_, ar, ai), (Ur, Ui, ellr, elli, swaps, ipr, ipi, rr, ri) = lax.scan(
        elim, (r0r, r0i, zero, zero), jnp.arange(n - 1)
    )
    # Usually the last pivot is the (near-)zero one: then x_n = 1 and U[:n-1] x = 0. If it is
    # not (a reduced H), one step of inverse iteration U x = b instead.
    dr, di = lr_[:, n - 1], li_[:, n - 1]
    small_last = dr * dr + di * di <= (jnp.sqrt(jnp.finfo(dt).eps) * _fro(H)) ** 2
    keep = ~small_last
    lpr, lpi = recip(dr, di)
    x_r = jnp.where(small_last, 1.0, b[n - 1] * lpr)
    x_i = jnp.where(small_last, 0.0, b[n - 1] * lpi)
    last = idx == n - 1
    x0 = (jnp.where(last, x_r[:, None], 0.0), jnp.where(last, x_i[:, None], 0.0))

    def back(x, inputs):
        k, ur, ui, pr, pi = inputs
        xr, xi = x  # still 0 at k
        sr = jnp.where(keep, b[k], 0.0) - jnp.sum(ur * xr - ui * xi, axis=1)
        si = -jnp.sum(ur * xi + ui * xr, axis=1)
        kr, ki = sr * pr - si * pi, sr * pi + si * pr
        at = idx == k
        return (jnp.where(at, kr[:, None], xr), jnp.where(at, ki[:, None], xi)), None

    (xr, xi), _ = lax.scan(back, x0, (jnp.arange(n - 1), Ur, Ui, ipr, ipi), reverse=True)
    # left: r U = b^T (the fallback; computed in the elimination) or r = e_n^T; u = r G
    sr, si = b[n - 1] - ar[:, n - 1], -ai[:, n - 1]
    rl_r, rl_i = sr * lpr - si * lpi, sr * lpi + si * lpr
    comps = [(jnp.where(keep, rr[j], 0.0), jnp.where(keep, ri[j], 0.0)) for j in range(n - 1)]
    comps.append((jnp.where(keep, rl_r, 1.0), jnp.where(keep, rl_i, 0.0)))
    for k in range(n - 2, -1, -1):
        (ar_, ai_), (br_, bi_) = comps[k], comps[k + 1]
        er, ei, sw = ellr[k], elli[k], swaps[k]
        kr, ki = ar_ - (er * br_ - ei * bi_), ai_ - (er * bi_ + ei * br_)
        comps[k] = (jnp.where(sw, br_, kr), jnp.where(sw, bi_, ki))
        comps[k + 1] = (jnp.where(sw, kr, br_), jnp.where(sw, ki, bi_))
    u = lax.complex(jnp.stack([c[0] for c in comps], 1), jnp.stack([c[1] for c in comps], 1))
    return _scale_max(lax.complex(xr, xi)), _scale_max(u)


@jax.custom_jvp
def _charpoly(A):
    B, _ = _balance(A)
    return _charpoly_low(B)[::-1]


@_charpoly.defjvp
def _charpoly_jvp(primals, tangents):
    (A,), (dA,) = primals, tangents
    c = _charpoly(A)
    n = A.shape[-1]
    B, D = _balance(A)
    dB = dA / D[:, None] * D[None, :]
    eye = jnp.eye(n, dtype=A.dtype)
    M = eye
    dc = [jnp.zeros((), A.dtype), -jnp.trace(dB)]
    for k in range(1, n):
        M = B @ M + c[k] * eye
        dc.append(-jnp.sum(M.T * dB))
    return c, jnp.stack(dc)


def _fro(B):
    return jnp.sqrt(jnp.sum(B**2))
