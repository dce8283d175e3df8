"""Roots of the characteristic polynomial: the Aberth-Ehrlich iteration from Newton-polygon
starts, the closed forms for degree <= 4 (quadratic, Cardano, Ferrari) from the principal
minors, the repair of clusters, and exact conjugate pairing."""

from __future__ import annotations

import functools
import itertools
import math

import jax.numpy as jnp
import numpy as np
from jax import lax

from jaxheli.eig._complex import _abs2, _cabs, _crecip, _cscale

#: Limit on Aberth-Ehrlich iterations (the rounding-error stop usually ends it in 6-20).
ABERTH_MAX_ITER = 80


#: Newton steps on ``p^(k-1)`` from the mean of a cluster of ``k`` roots (:func:`_refine_clusters`).
_CLUSTER_NEWTON_STEPS = 3


def _horner(a, z):
    """``p(z)``, ``p'(z)`` for coefficients ``a`` lowest power first."""
    n = a.shape[-1] - 1
    p = jnp.zeros_like(z) + a[n]
    dp = jnp.zeros_like(z)
    for j in range(n - 1, -1, -1):
        dp = dp * z + p
        p = p * z + a[j]
    return p, dp


def _scale_poly(a):
    """Scale ``z = rho x`` so the monic polynomial's coefficients are at most 1 in size."""
    n = a.shape[-1] - 1
    k = jnp.arange(1, n + 1)
    # exp/log and products: XLA's pow is a scalar library call on the CPU.
    tiny = jnp.finfo(a.dtype).tiny
    rho = jnp.max(
        jnp.where(
            a[n - k] != 0,
            jnp.exp(jnp.log(jnp.maximum(jnp.abs(a[n - k]), tiny)) / k),
            0.0,
        )
    )
    rho = jnp.where(rho > 0, rho, 1.0)
    inv = 1.0 / rho
    pw = [jnp.ones_like(rho)]
    for _ in range(n):
        pw.append(pw[-1] * inv)
    return a * jnp.stack(pw[::-1]), rho


def _newton_polygon_start(a):
    """Aberth starting points: circles whose radii come from the upper convex hull of
    ``(k, log|a_k|)`` (Bini 1996), so roots of very different sizes start near their size."""
    n = a.shape[-1] - 1
    tiny = jnp.finfo(a.dtype).tiny
    y = jnp.log(jnp.maximum(jnp.abs(a), tiny))
    K = jnp.arange(n + 1)
    dk = (K[None, :] - K[:, None]).astype(a.dtype)
    S = (y[None, :] - y[:, None]) / jnp.where(dk != 0, dk, 1.0)
    left = K[:, None] < K[None, :]
    min_in = jnp.min(jnp.where(left, S, jnp.inf), axis=0)
    max_out = jnp.max(jnp.where(left, S, -jnp.inf), axis=1)
    vert = (max_out <= min_in) | (K == 0) | (K == n)
    r = jnp.arange(n)
    L = jnp.max(jnp.where((K[None, :] <= r[:, None]) & vert[None, :], K[None, :], -1), axis=1)
    R = jnp.min(
        jnp.where((K[None, :] >= r[:, None] + 1) & vert[None, :], K[None, :], n + 1),
        axis=1,
    )
    u = jnp.exp((y[L] - y[R]) / (R - L))
    theta = 2 * jnp.pi * (r - L) / (R - L) + 2 * jnp.pi * L / n + 0.4
    return u * jnp.exp(1j * theta)


def _aberth_step(a, z, eye, polish: bool = False):
    """One Aberth-Ehrlich correction ``w`` (``z - w`` is the next iterate) and ``p(z)``.

    ``polish`` (the polishing of the closed form's roots): exactly coincident roots, which the
    closed form gives for a multiple root, stay where they are (the limit of the step as two
    roots meet, where their mutual term ``1 / (z_i - z_j)`` dominates; dropping that term
    would leave a Newton step on rounding noise), and a correction more than twice the Newton
    one ``N = p / p'`` is replaced by ``N``: in a cluster that the rounding errors of ``p``
    split, the Aberth denominator ``1 - N sum_j 1 / (z_i - z_j)`` can vanish and throw a root
    out of its cluster."""
    p, dp = _horner(a, z)
    N = p * _crecip(dp)
    diff = z[:, None] - z[None, :]
    if polish:
        d2 = _abs2(diff)  # 1 / 0 is not finite: w is then 0, by the guard below
        inv = jnp.where(eye, 0.0, lax.complex(diff.real / d2, -diff.imag / d2))
    else:
        inv = _crecip(jnp.where(eye, 0.0, diff))
    w = N * _crecip(1.0 - N * jnp.sum(inv, axis=1))
    w = jnp.where(jnp.isfinite(w.real) & jnp.isfinite(w.imag), w, 0.0)
    if polish:
        w = jnp.where(_abs2(w) <= 4.0 * _abs2(N), w, N)
    return w, p


def _aberth(a, z0, max_iter: int = ABERTH_MAX_ITER):
    """Aberth-Ehrlich iteration on ``p`` (coefficients lowest power first, scaled), from ``z0``.

    A root stops moving once ``|p(z)|`` is below the rounding-error bound of Horner's rule
    twice in a row, or its correction is below ``4 eps |z|``."""
    n = a.shape[-1] - 1
    eye = jnp.eye(n, dtype=bool)
    eps = jnp.finfo(a.dtype).eps
    abs_a = jnp.abs(a)

    def body(state):
        z, it, done, prev = state
        w, p = _aberth_step(a, z, eye)
        znew = jnp.where(done, z, z - w)
        bound, _ = _horner(abs_a, _cabs(z))
        small = _abs2(p) <= (8 * n * eps * bound) ** 2
        done = done | (small & prev) | (_abs2(w) <= (4 * eps) ** 2 * _abs2(znew))
        return znew, it + 1, done, small

    def cond(state):
        _, it, done, _ = state
        return (it < max_iter) & ~jnp.all(done)

    init = (z0, jnp.zeros((), jnp.int32), jnp.zeros(n, bool), jnp.zeros(n, bool))
    z, _, _, _ = lax.while_loop(cond, body, init)
    return z


def _closed_form(a):
    """Roots of a real monic polynomial of degree <= 4 (coefficients lowest power first) in
    closed form, real arithmetic: the quadratic formula without cancellation; for the cubic its
    largest real root (Cardano or the trigonometric form) and the deflated quadratic; for the
    quartic Ferrari's factorisation into two real quadratics through the largest root of the
    resolvent cubic. Accurate to a few digits at worst: the caller polishes."""
    n = a.shape[-1] - 1
    if n == 1:
        return lax.complex(-a[:1], jnp.zeros_like(a[:1]))
    if n == 2:
        return _quadratic(a[1], a[0])
    if n == 3:
        x1 = _cubic_largest_real(a[2], a[1], a[0])
        b1 = a[2] + x1
        rest = _quadratic(b1, a[1] + x1 * b1)
        return jnp.concatenate([lax.complex(x1, jnp.zeros_like(x1))[None], rest])
    # Ferrari: x = y - a3/4, y^4 + p y^2 + q y + r = 0.
    a3, a2, a1, a0 = a[3], a[2], a[1], a[0]
    p = a2 - 0.375 * a3**2
    q = a1 - 0.5 * a3 * a2 + 0.125 * a3**3
    r = a0 - 0.25 * a3 * a1 + 0.0625 * a3**2 * a2 - (3.0 / 256.0) * a3**4
    # (y^2 + p/2 + m)^2 = 2m (y - q/(4m))^2 where 8 m^3 + 8 p m^2 + (2 p^2 - 8 r) m - q^2 = 0.
    # The factors y^2 -+ s y + (p/2 + m +- t): s^2 = 2m, t^2 = (p/2 + m)^2 - r, 2 s t = q. The
    # larger of s^2 and |t| (both of the size of the roots squared) is taken from its own
    # equation and the other from 2 s t = q: where m vanishes (q = 0, a biquadratic: roots
    # symmetric about -a3/4) its rounding error (about eps, not 0) would give s = sqrt(2m)
    # with no correct digit and t = q / (2 s) with none either.
    m = jnp.maximum(_cubic_largest_real(p, 0.25 * p**2 - r, -0.125 * q**2), 0.0)
    h = 0.5 * p + m
    s_a = jnp.sqrt(2.0 * m)
    t_b = jnp.sqrt(jnp.maximum(h * h - r, 0.0))
    t_b = jnp.where(q < 0, -t_b, t_b)
    use_t = t_b * t_b > 4.0 * m * m  # |t| > s^2
    den = 2.0 * jnp.where(use_t, t_b, s_a)
    other = jnp.where(den != 0, q / jnp.where(den != 0, den, 1.0), 0.0)
    s = jnp.where(use_t, other, s_a)
    t = jnp.where(use_t, t_b, other)
    y12 = _quadratic(-s, h + t)
    y34 = _quadratic(s, h - t)
    return jnp.concatenate([y12, y34]) - 0.25 * a3


def _quadratic(b, c):
    """Both roots of ``x^2 + b x + c`` (real ``b``, ``c``), complex, without cancellation."""
    disc = b**2 - 4.0 * c
    sq = jnp.sqrt(jnp.abs(disc))
    real = disc >= 0
    qq = -0.5 * (b + jnp.where(b >= 0, sq, -sq))
    q_ok = qq != 0
    x2 = jnp.where(q_ok, c / jnp.where(q_ok, qq, 1.0), 0.0)
    re1 = jnp.where(real, qq, -0.5 * b)
    re2 = jnp.where(real, x2, -0.5 * b)
    im = jnp.where(real, 0.0, 0.5 * sq)
    return jnp.stack([lax.complex(re1, im), lax.complex(re2, -im)])


def _cubic_largest_real(a2, a1, a0):
    """The largest real root of ``x^3 + a2 x^2 + a1 x + a0`` (real coefficients), polished by
    one Newton step."""
    p = a1 - a2**2 / 3.0
    q = 2.0 * a2**3 / 27.0 - a2 * a1 / 3.0 + a0
    delta = 0.25 * q**2 + p**3 / 27.0
    one = delta > 0
    # One real root: Cardano, with the larger of the two cube roots.
    sq = jnp.sqrt(jnp.where(one, delta, 0.0))
    u = _cbrt(-0.5 * q - jnp.where(q >= 0, sq, -sq))
    u_ok = u != 0
    t1 = u - jnp.where(u_ok, p / (3.0 * jnp.where(u_ok, u, 1.0)), 0.0)
    # Three real roots: trigonometric form, the largest one.
    rr = jnp.sqrt(jnp.maximum(-p / 3.0, 0.0))
    r_ok = rr > 0
    cosphi = jnp.clip(jnp.where(r_ok, -q / (2.0 * jnp.where(r_ok, rr, 1.0) ** 3), 0.0), -1, 1)
    t3 = 2.0 * rr * jnp.cos(_arccos(cosphi) / 3.0)
    x = jnp.where(one, t1, t3) - a2 / 3.0
    f = ((x + a2) * x + a1) * x + a0
    df = (3.0 * x + 2.0 * a2) * x + a1
    return x - jnp.where(df != 0, f / jnp.where(df != 0, df, 1.0), 0.0)


def _cbrt(x):
    """Real cube root, by ``exp(log|x| / 3)`` and one Newton step (to about an ulp); XLA's
    ``cbrt`` (and ``pow``) on the CPU is a scalar library call, some 30x slower."""
    ax = jnp.abs(x)
    pos = ax > 0
    t = jnp.exp(jnp.log(jnp.where(pos, ax, 1.0)) / 3.0)
    t = (2.0 * t + jnp.where(pos, ax, 1.0) / (t * t)) / 3.0
    return jnp.where(pos, jnp.where(x < 0, -t, t), 0.0)


def _arccos(c):
    """``arccos(c)`` for ``c`` in [-1, 1], as ``2 atan(sqrt((1 - c) / (1 + c)))`` (``atan`` is
    vectorised by XLA on the CPU, ``acos``/``atan2`` are not)."""
    ok = c > -1.0
    return jnp.where(
        ok, 2.0 * jnp.arctan(jnp.sqrt((1.0 - c) / jnp.where(ok, 1.0 + c, 1.0))), jnp.pi
    )


def _conjugate_pairs(z, scale):
    """Make a root set of a real polynomial exactly conjugate-symmetric.

    Roots with ``|Im z| <= tol`` become real; the others are matched upper-to-lower by a
    greedy global nearest-conjugate matching (a bijection) and each pair is replaced by its
    average and the conjugate of it."""
    n = z.shape[-1]
    rdt = z.real.dtype
    tol = jnp.finfo(rdt).eps ** 0.75 * (_cabs(z) + jnp.finfo(rdt).eps ** 0.25 * scale)
    up = z.imag > tol
    lo = z.imag < -tol
    D = _abs2(z[:, None] - jnp.conj(z[None, :]))
    D = jnp.where(up[:, None] & lo[None, :], D, jnp.inf)
    idx = jnp.arange(n)

    def match(_, carry):
        D, partner = carry
        k = jnp.argmin(D)
        i, j = k // n, k % n
        ok = jnp.isfinite(jnp.min(D))
        partner = jnp.where(ok & (idx == i), j, jnp.where(ok & (idx == j), i, partner))
        D = jnp.where(ok & ((idx[:, None] == i) | (idx[None, :] == j)), jnp.inf, D)
        return D, partner

    init = (D, jnp.full(n, -1, idx.dtype))
    _, partner = lax.fori_loop(0, n // 2, match, init, unroll=n <= 6)
    matched = partner >= 0
    zp = z[jnp.maximum(partner, 0)]
    avg_up = _cscale(z + jnp.conj(zp), 0.5)  # for upper roots
    out = jnp.where(
        up & matched,
        avg_up,
        jnp.where(lo & matched, jnp.conj(_cscale(zp + jnp.conj(z), 0.5)), 0),
    )
    return jnp.where(matched, out, z.real.astype(z.dtype))


def _polynomial_zeros(a, method: str, scale):
    """Roots of the monic real polynomial ``a`` (lowest power first), conjugate-symmetric."""
    n = a.shape[-1] - 1
    if method == "closed":  # scale-equivariant straight-line code: no scaling needed
        # The barriers make XLA keep each stage's (small) result instead of fusing the stages
        # and recomputing the producers in every consumer (3x slower on the CPU).
        eye = jnp.eye(n, dtype=bool)
        z = lax.optimization_barrier(_closed_form(lax.optimization_barrier(a)))
        z1 = z
        for _ in range(2):
            z1, (w, _) = z, _aberth_step(a, z, eye, polish=True)
            z = lax.optimization_barrier(z - w)
        z = lax.optimization_barrier(_closed_clusters(a, z1, z, scale))
        return _conjugate_pairs(z, scale)
    a_s, rho = _scale_poly(a)
    z = _aberth(a_s, _newton_polygon_start(a_s))
    z = _refine_clusters(a_s, z, _CLUSTER_NEWTON_STEPS)
    return _conjugate_pairs(_cscale(z, rho), scale)


def _polyval(a, z):
    """``p(z)`` for coefficients ``a`` lowest power first (Horner)."""
    n = a.shape[-1] - 1
    p = jnp.zeros_like(z) + a[n]
    for j in range(n - 1, -1, -1):
        p = p * z + a[j]
    return p


def _computed_if(pred, fun, operands, default):
    """``fun(*operands)`` where ``pred``, else ``default``, with ``fun`` evaluated only when
    ``pred`` holds (under ``vmap``: for some member of the batch): a while loop of at most one
    trip, which a batched predicate runs while it holds anywhere (where it does not, the loop
    keeps ``default``). For the repair of clusters of roots, which most batches do not have.
    The operands pass an optimization barrier with the loop's state, so that XLA cannot hoist
    ``fun``, which does not depend on that state, out of the loop (and compute it always)."""

    def body(state):
        _, ops = lax.optimization_barrier((state[0], operands))
        return jnp.zeros_like(state[0]), fun(*ops)

    return lax.while_loop(lambda state: state[0], body, (pred, default))[1]


def _closed_clusters(a, z1, z2, scale):
    """The closed form's polished roots ``z2`` (n <= 4) with each cluster of roots that ``p``
    cannot resolve replaced by one estimate of the cluster.

    The clusters are :func:`_refine_clusters`' (the same overlap test), found on the roots
    ``z1`` before the last polishing step, with ``eta_i`` at least ``eps (scale + |z_i|)^n``:
    the principal-minor coefficients have errors of about ``eps scale^(n-k)``, not of each
    coefficient. The value of a cluster of ``k`` roots is exact from the trace where it is the
    only cluster (the other roots simple): ``(-a_(n-1) - sum of the other roots) / k``, the
    cluster's mean corrected by the trace's defect; two double clusters (n = 4) are the roots
    ``c_1, c_2`` of ``x^2 - sigma x + pi``, ``sigma = c_1 + c_2 = -a_3 / 2`` and ``pi = c_1
    c_2 = (a_2 - sigma^2) / 2``, each given to the cluster whose mean is nearer. No
    iteration: the other roots are accurate, and the closed form cannot leave a root in the
    wrong cluster (its roots are continuous in the coefficients; the capped polishing steps
    keep them there). Straight-line code on the entries (connected components as the boolean
    closure of the adjacency): under ``vmap`` every operation is one elementwise pass over the
    batch; the repair itself only where some member of the batch has a cluster
    (:func:`_computed_if`)."""
    n = z1.shape[-1]
    eps = jnp.finfo(a.dtype).eps
    sq = {}
    for i in range(n):
        for j in range(i + 1, n):
            sq[i, j] = sq[j, i] = _abs2(z1[i] - z1[j])
    az, ap = _cabs(z1), _cabs(_polyval(a, z1))
    eta = [n * jnp.maximum(ap[i], eps * (scale + az[i]) ** n) for i in range(n)]
    dist = {key: jnp.sqrt(v) for key, v in sq.items()}

    def prod_max(i, j):  # prod_(l != i, j) max(|z_i - z_l|, |z_i - z_j|)
        out = jnp.ones_like(eta[0])
        for m in range(n):
            if m not in (i, j):
                out = out * jnp.maximum(dist[i, m], dist[i, j])
        return out

    con = {}
    for i in range(n):
        con[i, i] = jnp.ones(eta[0].shape, bool)
        for j in range(i + 1, n):
            pij, pji = prod_max(i, j), prod_max(j, i)
            con[i, j] = con[j, i] = sq[i, j] * pij * pji <= eta[i] * pji + eta[j] * pij
    # (the barriers: XLA would fuse the stages and recompute each one in every consumer)
    con = lax.optimization_barrier(con)
    for _ in range(n - 2):  # paths of length 2^r: the closure after ceil(log2(n - 1)) rounds
        con = {
            (i, j): functools.reduce(jnp.logical_or, [con[i, m] & con[m, j] for m in range(n)])
            for i in range(n)
            for j in range(n)
        }
    con = lax.optimization_barrier(con)
    clustered = functools.reduce(
        jnp.logical_or, [con[i, j] for i in range(n) for j in range(i + 1, n)]
    )

    def repaired(a, con, z2):
        A = [a[j] for j in range(n + 1)]
        zr = [z2[i].real for i in range(n)]
        zi = [z2[i].imag for i in range(n)]
        # the number of roots in each one's cluster and their sum
        ks, srs, sis = [], [], []
        for i in range(n):
            others = [j for j in range(n) if j != i]
            ks.append(1 + sum(con[i, j].astype(jnp.int32) for j in others))
            srs.append(zr[i] + sum(jnp.where(con[i, j], zr[j], 0.0) for j in others))
            sis.append(zi[i] + sum(jnp.where(con[i, j], zi[j], 0.0) for j in others))
        # a cluster's value: (its sum + the trace's defect) / k, the trace less the other roots
        delta_r, delta_i = -A[n - 1] - sum(zr), -sum(zi)
        if n == 4:  # two double clusters
            sigma = -0.5 * A[3]
            disc = 0.25 * sigma * sigma - 0.5 * (A[2] - sigma * sigma)  # ((c_1 - c_2) / 2)^2
            root = jnp.sqrt(jnp.abs(disc))
            qr, qi = jnp.where(disc >= 0, root, 0.0), jnp.where(disc >= 0, 0.0, root)
            two = functools.reduce(jnp.logical_and, [k == 2 for k in ks])
        out_r, out_i = [], []
        for i in range(n):
            inv_k = 1.0 / ks[i].astype(a.dtype)
            cr, ci = (srs[i] + delta_r) * inv_k, (sis[i] + delta_i) * inv_k
            if n == 4:  # the root of the quadratic nearer the cluster's mean
                plus = (srs[i] - sigma) * qr + sis[i] * qi >= 0
                cr = jnp.where(two, 0.5 * sigma + jnp.where(plus, qr, -qr), cr)
                ci = jnp.where(two, jnp.where(plus, qi, -qi), ci)
            single = ks[i] == 1
            out_r.append(jnp.where(single, zr[i], cr))
            out_i.append(jnp.where(single, zi[i], ci))
        return lax.complex(jnp.stack(out_r), jnp.stack(out_i))

    return _computed_if(clustered, repaired, (a, con, z2), z2)


def _taylor(a, c):
    """The Taylor coefficients ``p^(j)(c_i) / j!`` (``j = 0 .. n``) of the polynomial ``a``
    (lowest power first) at the points ``c`` (a vector): ``(len(c), n + 1)``, row ``i`` at
    ``c_i``. ``t_j = sum_k binom(j + k, j) a_(j+k) c^k``: one product of the powers of ``c``
    with a matrix of the coefficients (where the repeated synthetic division would unroll
    ``n^2 / 2`` dependent steps)."""
    n = a.shape[-1] - 1
    j = np.arange(n + 1)
    binom = np.array(
        [[math.comb(r + q, r) if r + q <= n else 0 for q in range(n + 1)] for r in range(n + 1)],
        dtype=a.dtype,
    )
    M = binom * a[np.minimum(j[:, None] + j[None, :], n)]  # M[j, k] = binom(j+k, j) a_(j+k)
    pw = [jnp.ones_like(c)]
    for _ in range(n):
        pw.append(pw[-1] * c)
    pw = jnp.stack(pw, axis=1)
    return lax.complex(pw.real @ M.T, pw.imag @ M.T)


def _select(t, j):
    """``t[i, j_i]`` (0 where ``j_i`` is out of range)."""
    cols = jnp.arange(t.shape[-1])
    return jnp.sum(jnp.where(cols[None, :] == j[:, None], t, 0.0), axis=1)


def _refine_clusters(a, z, steps: int):
    """Replace each cluster of roots that ``p`` cannot resolve by one estimate of the cluster.

    Clusters: the connected components of the graph in which ``z_i`` and ``z_j`` are joined
    where their inclusion discs overlap, ``n eta_i / P_ij + n eta_j / P_ji >= |z_i - z_j|^2``:
    ``eta_i`` the uncertainty of ``p(z_i)`` (``|p(z_i)|``, at least the size of its rounding
    errors), ``P_ij = prod_(l != i, j) max(|z_i - z_l|, |z_i - z_j|)``. For two roots with
    no third one near (``P_ij = prod_(l != i, j) |z_i - z_l|``) this is the overlap of the
    discs of radius ``n eta_i / prod_(l != i) |z_i - z_l|``; the maxima keep it from joining
    everything to a root whose neighbour in the cluster is much nearer than the cluster's size
    (two roots that the iteration left almost or exactly equal), where that radius is
    meaningless. ``eta_i`` at least ``eps sum_k |a_k| |z_i|^k``: La Budde's coefficients have
    errors of a few eps of each coefficient (the closed form's, :func:`_closed_clusters`, have
    not).

    The ``k`` members of a cluster, which the iteration leaves anywhere in the disc of about
    ``eps^(1/k)`` where ``p`` is rounding noise, are each replaced by the same value: ``steps``
    Newton steps on ``p^(k-1)`` from their mean. ``p^(k-1)`` has a simple root at a k-fold
    root of ``p`` (at a tight cluster of distinct roots: the cluster's mean, to second order
    in its size), a well-conditioned one, found to about eps. A result that is not finite or
    moves off the mean by more than ``R = d / (2 n)``, ``d`` the distance to the nearest root
    outside the cluster, falls back to the mean. All this only where some member of the batch
    has a cluster (:func:`_computed_if`).

    The Aberth iteration can leave a root stuck in the rounding-error disc of another cluster,
    where ``p`` carries no information: one root too many there and one missing elsewhere.
    So the number of roots within ``R`` of each cluster's mean is counted by Pellet's
    test on the Taylor coefficients there (``m`` roots where ``|t_m| R^m > sum_(j != m)
    |t_j| R^j``). Where the tests are all conclusive, some count differs from its cluster's
    size and at most one root is unaccounted for, the roots are rebuilt from the counts: each
    cluster's estimate (Newton on ``p^(m-1)``) ``m`` times, and the missing root, if any, from
    the trace (``-a_(n-1)`` less the others), polished by Newton steps on ``p``."""
    n = z.shape[-1]
    rdt = z.real.dtype
    eps = jnp.finfo(rdt).eps
    d2 = _abs2(z[:, None] - z[None, :])
    d = jnp.sqrt(d2)
    bound = _polyval(jnp.abs(a), _cabs(z))
    eta = n * jnp.maximum(_cabs(_polyval(a, z)), eps * bound)
    # P[i, j] = prod_(l != i, j) max(d[i, l], d[i, j])
    idx = jnp.arange(n)
    skip = (idx[None, None, :] == idx[:, None, None]) | (idx[None, None, :] == idx[None, :, None])
    P = jnp.prod(jnp.where(skip, 1.0, jnp.maximum(d[:, None, :], d[:, :, None])), axis=2)
    Pt = P.T
    adj = d2 * P * Pt <= eta[:, None] * Pt + eta[None, :] * P
    clustered = jnp.any(adj & (idx[:, None] != idx[None, :]))

    def repaired(a, z, adj):
        label = idx
        for _ in range(n - 1):  # connected components: the smallest index reachable
            label = jnp.min(jnp.where(adj, label[None, :], n), axis=1)
        member = label[:, None] == label[None, :]
        k = jnp.sum(member, axis=1)
        mean = _cscale(jnp.sum(jnp.where(member, z[None, :], 0.0), axis=1), 1.0 / k.astype(rdt))
        # R: 1/(2n) of the distance from each mean to the nearest root outside its cluster
        away = jnp.min(jnp.where(member, jnp.inf, _abs2(mean[:, None] - z[None, :])), axis=1)
        R2 = away / (4.0 * n * n)
        # Pellet's count m of the roots within R of each mean
        R = jnp.sqrt(jnp.where(k < n, R2, 1.0))
        terms = _cabs(_taylor(a, mean)) * R[:, None] ** jnp.arange(n + 1)
        hits = 2.0 * terms > jnp.sum(terms, axis=1, keepdims=True)
        m = jnp.where(k < n, jnp.argmax(hits, axis=1), n)
        conclusive = (k == n) | (jnp.sum(hits, axis=1) == 1)
        rep = label == idx  # a cluster's representative: its smallest index
        m_site = jnp.where(rep, m, 0)
        missing = n - jnp.sum(m_site)
        use = jnp.all(conclusive & (m >= 1)) & jnp.any(m != k) & (missing >= 0) & (missing <= 1)
        order = jnp.where(use, m, k)

        def newton(_, c):  # on p^(order - 1): t_(order-1) / (order t_order)
            t = _taylor(a, c)
            den = _cscale(_select(t, order), order.astype(rdt))
            return c - _select(t, order - 1) * _crecip(den)

        c = lax.fori_loop(0, steps, newton, mean)
        ok = jnp.isfinite(c.real) & jnp.isfinite(c.imag) & (_abs2(c - mean) <= R2)
        c = jnp.where(ok, c, mean)
        out = jnp.where(k > 1, c, z)
        # The roots rebuilt from the counts: slot s belongs to the cluster whose representative
        # (smallest index) i has cum_i - m_i <= s < cum_i.
        cum = jnp.cumsum(m_site)
        owner = (
            rep[None, :]
            & (cum[None, :] > idx[:, None])
            & (cum[None, :] - m_site[None, :] <= idx[:, None])
        )
        rebuilt = jnp.sum(jnp.where(owner, c[None, :], 0.0), axis=1)
        x = -a[n - 1] - jnp.sum(jnp.where(rep, _cscale(c, m_site.astype(rdt)), 0.0))
        for _ in range(2):
            px, dpx = _horner(a, x)
            x = x - px * _crecip(dpx)
        rebuilt = jnp.where(jnp.any(owner, axis=1), rebuilt, x)
        return jnp.where(use, rebuilt, out)

    return _computed_if(clustered, repaired, (a, z, adj), z)


def _charpoly_minors(A):
    """Monic characteristic polynomial of a small ``A`` (n <= 4; an array or nested lists of
    its entries), lowest power first, from the sums of its principal minors (``c_k = (-1)^k
    e_k``, ``e_k`` the sum of the k x k principal minors), each minor by Laplace expansion
    with shared sub-minors (about 60 flops at n = 4). Returns a list of scalars.

    Every term of the expansion is a product along a cycle of ``A`` and every intermediate is
    a sum of such products over one set of cycle ends, so a diagonal similarity by powers of
    two scales each rounded intermediate exactly: the result is bit for bit that of the
    balanced matrix (barring overflow), and no balancing is needed. Straight-line code on the
    entries: under ``vmap`` every operation is one elementwise pass over the batch."""
    E = _entries(A)
    n = len(E)
    memo: dict = {}

    def det(rows, cols):
        key = (rows, cols)
        if key not in memo:
            if len(rows) == 1:
                memo[key] = E[rows[0]][cols[0]]
            elif len(rows) == 2:
                memo[key] = (
                    E[rows[0]][cols[0]] * E[rows[1]][cols[1]]
                    - E[rows[0]][cols[1]] * E[rows[1]][cols[0]]
                )
            else:  # along the first row
                acc = None
                for k, c in enumerate(cols):
                    term = E[rows[0]][c] * det(rows[1:], cols[:k] + cols[k + 1 :])
                    acc = term if acc is None else (acc - term if k % 2 else acc + term)
                memo[key] = acc
        return memo[key]

    coeffs = [jnp.ones_like(E[0][0])]  # highest power first
    for k in range(1, n + 1):
        e = None
        for S in itertools.combinations(range(n), k):
            m = det(S, S)
            e = m if e is None else e + m
        coeffs.append(e if k % 2 == 0 else -e)
    return coeffs[::-1]


def _entries(A):
    """The entries of a square matrix as nested lists of scalars (kept if already lists)."""
    if isinstance(A, (list, tuple)):
        return A
    n = A.shape[-1]
    return [[A[i, j] for j in range(n)] for i in range(n)]


def _closed_zeros(A):
    """Eigenvalues of a small real ``A`` (2 <= n <= 4), conjugate-symmetric, unsorted: the
    principal-minor polynomial, its closed-form roots, two Aberth steps, conjugate pairing."""
    a = jnp.stack(_charpoly_minors(A))
    return _polynomial_zeros(a, "closed", _sym_scale(A))


def _sym_scale(A):
    """``sqrt(sum_ij |a_ij a_ji|)``: unchanged by a diagonal similarity, at most the Frobenius
    norm of any diagonally balanced form of ``A`` (the scale of its rounding errors)."""
    return jnp.sqrt(jnp.sum(jnp.abs(A * A.T)))
