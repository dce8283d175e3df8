"""Roots (eigenvalues) with robust derivatives, and what designers read from them (MODEL.md 7).

**Eigenvalues.** :func:`roots` returns the eigenvalues of a real square matrix ``A``
(``(..., n, n)``, any leading batch shape, or under ``vmap``), complex, in a fixed order: real
part descending (least stable first), then imaginary part descending, so that a conjugate pair
comes out as ``(s + i w, s - i w)``, next to each other and exactly conjugate (bit for bit; real
roots have an imaginary part of exactly 0). Pairs that share their real part exactly (pure
imaginary pairs, the two copies of a double pair) come out by imaginary part, upper halves
first: adjacent only where the real parts differ. Three backends, ``method=``:

* ``"lapack"`` (default): LAPACK ``geev`` through :func:`jax.lax.linalg.eig` (on a GPU:
  cuSOLVER, one matrix at a time; its left eigenvectors, used by the derivative, may not be
  available there).
* ``"aberth"``: pure XLA (no LAPACK, no custom calls), any ``n``: diagonal balancing (powers of
  two), Householder reduction to Hessenberg form, the characteristic polynomial of the
  Hessenberg matrix by La Budde's recursion, and the Aberth-Ehrlich simultaneous iteration from
  Newton-polygon starting points, stopped on a rounding-error criterion (6-20 iterations);
  then the repair of clusters (below): Newton steps on ``p^(k-1)`` from the mean of each
  cluster of ``k`` roots, and a count of the roots near each cluster (Pellet's test) that
  puts back a root the iteration left stuck in another cluster's rounding-error disc.
* ``"closed"``: pure XLA for ``n <= 4``: the characteristic polynomial from the sums of the
  principal minors (exactly invariant under balancing, so none is done), solved in closed
  form (quadratic, Cardano, Ferrari; real arithmetic), polished by two Aberth steps (exactly
  coincident roots stay, and no step exceeds twice Newton's) and its clusters repaired from
  the trace (below); straight-line code on the entries, its derivative too (batched, several
  times faster than batched ``numpy.linalg.eigvals``; ``benchmarks/roots.py``). Ferrari's
  factorisation ``(y^2 - s y + h + t)(y^2 + s y + h - t)`` of the depressed quartic takes the
  larger of ``s^2`` and ``|t|`` from its own equation (``s^2 = 2 m``, ``t^2 = h^2 - r``) and
  the other from ``2 s t = q``: at a biquadratic (``q = 0``: roots symmetric about their
  mean, such as two pairs with one real part or pure imaginary pairs) the resolvent's root
  ``m`` vanishes and its rounding error leaves ``s = sqrt(2 m)`` and ``q / (2 s)`` no correct
  digit.

In float32 both pure-XLA backends work on ``A / s``, ``s`` the power of two nearest below
``max |a_ij|`` (exact), and scale the roots back: the polynomial's coefficients of ``A`` itself
grow as ``||A||^n`` and would overflow float32 from entries of about 1e9 (float64: 1e77).

Accuracy of the pure-XLA backends in float64 against ``numpy.linalg.eigvals``
(``tests/test_roots_robust.py``, bounds about ten times the worst case seen): ``max |error| <=
1e-12 ||A||_F`` on random Gaussian matrices up to 12x12, ``<= 1e-11 ||A||_F`` (n = 8) and
``<= 1e-10 ||A||_F`` (n = 12) on stiff ones (eigenvalues over four decades, a diagonal
scaling of 1e+-3); LAPACK itself is at about ``3e-15 ||A||_F``.

Multiple eigenvalues: the rounding errors of the characteristic polynomial split a k-fold
root into ``k`` roots anywhere in a disc of about ``eps^(1/k)``, where LAPACK resolves a
semisimple one to about eps (at a Jordan block it is itself at ``eps^(1/k)``: the rounding of
``A`` splits the block). Both polynomial backends therefore group the roots that the
polynomial cannot resolve, by plain overlap of their inclusion discs (radius ``n eta_i /
prod_(j != i) |z_i - z_j|``, ``eta_i`` the size of the rounding errors of ``p(z_i)``; the
distances to the cluster's other members floored at the pair's own distance, so that two
almost equal roots do not make a disc that covers everything), and replace each group by
one estimate of its mean, which is well conditioned where the members are not: ``"closed"``
exactly from the trace (``(-a_(n-1) - the other roots) / k``; two double clusters from
``a_3`` and ``a_2``), ``"aberth"`` by Newton on ``p^(k-1)``, whose simple root is the k-fold
root. A semisimple multiple eigenvalue (a double pair, a repeated real root, a double zero)
then comes out to about eps, as from LAPACK, and a Jordan block as the mean of its split
eigenvalues, to about eps, where the discs overlap (LAPACK's ``eps^(1/k)`` otherwise); on
the structured families of ``tests/test_roots_structured.py`` (transformed by
well-conditioned similarities, scaled by 1e+-6) both backends are within ten times LAPACK's
error. The grouping is no wider than the overlap: it costs two distinct roots half their
gap, so it joins only what the polynomial cannot separate anyway. What the polynomial route
still loses: close but distinct roots (two complex pairs 2 % apart: ``1e-10 ||A||_F``) and
the simple roots of a tight cluster of distinct ones (many real roots on a short interval,
Wilkinson's example). The repair runs inside a while loop of at most one trip, which a
batch enters only where some member has a cluster: most batches pay only the test. A repaired
group's members are exactly equal, so the regularisation below gives each of them the
derivative of the group's mean.

**Derivatives** (``custom_jvp``; reverse mode by transposition; ``"aberth"`` and ``"closed"``
also to second order). For a simple eigenvalue ``lambda_i`` with right and left eigenvectors
``v_i``, ``w_i`` of the *balanced* matrix ``B = D^-1 A D``, each normalised to unit length,

    d(lambda_i) = (w_i^H dB v_i) / (w_i^H v_i),      dB = D^-1 dA D,

the first-order perturbation (equivalently the implicit-function theorem on ``det(lambda I - A)
= 0``). ``"lapack"`` takes ``v``, ``w`` from ``geev``; ``"aberth"`` computes them in pure XLA by
one pivoted LU of the Hessenberg matrix ``H - lambda_i I`` (``H = Q^T B Q``, the reduction
shared with the roots): ``x_i`` by back-substitution, the row ``u_i`` from the LU's
eliminations (``v_i = Q x_i``, ``w_i^H`` proportional to ``u_i Q^T``), and ``w_i^H dB v_i =
u_i (Q^T dB Q) x_i`` in real products; ``"closed"`` uses the rank-one adjugate
``adj(lambda_i I - B) = p'(lambda_i) v_i w_i^H / (w_i^H v_i)``, built as a polynomial in ``B``.

**Regularisation** where eigenvalues coincide or the matrix is defective (a Jordan block, a
complex pair at the moment it splits into two real roots), where the formula is ``0/0`` or
``inf`` and, close to it, numerically meaningless. Each eigenvalue gets a weight

    s_i = 1 / (1 + (rho_i / eps)^2),   rho_i = gap_i |w_i^H v_i| / ||B||_F,

with ``gap_i = min_j |lambda_i - lambda_j|``: ``rho_i`` is the relative size of the
perturbation up to which the first-order expansion of ``lambda_i`` holds, so it is 0 for
coincident eigenvalues and about ``gap^2`` near a Jordan block. ``eps`` defaults to
``finfo.eps ** 0.625`` (1.6e-10 in float64), which flags pairs closer than about ``1e-5 ||B||``
at a Jordan block and coincident ones only for normal matrices. The polynomial backends also
flag roots whose inclusion discs (``n |p(lambda_i)| / |p'(lambda_i)|``) overlap a neighbour
within a factor of 100. The regularised derivative is

    d(lambda_i) = (1 - s_i) raw_i + (s_i / sum_j s_j) [trace(dA) - sum_j (1 - s_j) raw_j]:

what the weights remove is handed back to the flagged eigenvalues in proportion to their
weights, so ``sum_i d(lambda_i) = trace(dA)`` holds exactly, and the members of one group of
coincident eigenvalues each get the mean derivative of the group: the derivative of the
group's mean, smooth even at a Jordan block where the individual ones are infinite, and the
exact derivative of any symmetric function that weighs the group's members equally (a smooth
spectral abscissa, a penalty summed over roots). It is always finite, never NaN, with no
clipping of condition numbers: a simple but ill-conditioned eigenvalue (large ``1 / |w^H v|``,
no close neighbour) keeps its exact, large derivative, and a flagged eigenvalue with no
flagged neighbour gets its own derivative back through the trace. Caveats: two separate groups
of coincident eigenvalues at the same time share one mean; the removed part is the derivative
of the group's spread (``d(lambda_1 - lambda_2)``), so functions that weigh a group's members
unequally lose that term (at a splitting pair the smooth spectral abscissa's kink: its
gradient is then a subgradient, a step along which still decreases it). ``eps=0`` switches
the regularisation off (the raw derivatives, 0 where ``w^H v = 0`` exactly).

**What designers read** (all elementwise in ``lambda``, differentiable, finite gradients):
conventions as MATLAB's and python-control's ``damp``: damping ratio ``zeta = -Re(lambda) /
|lambda|`` (an unstable real root has zeta = -1, a stable one +1), natural frequency ``|lambda|``
(rad/s, or per unit of Bramwell's time for non-dimensional roots). At ``lambda = 0`` (the
heading or a neutral attitude root) zeta is 0 and the natural frequency 0, with zero gradient:
never NaN. Periods and times to half/double amplitude are ``inf`` where they do not apply (real
roots; growing / decaying roots), with zero gradient there. :func:`spectral_abscissa` is
``max Re(lambda)``; for optimisation see :mod:`jaxheli.objectives`.
"""

from __future__ import annotations

import functools
import itertools
import math
from functools import partial
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

LN2 = float(np.log(2.0))

Method = Literal["lapack", "aberth", "closed"]
#: The backends of :func:`roots`.
METHODS: tuple[str, ...] = ("lapack", "aberth", "closed")
#: Safety factor on the inclusion radius of polynomial roots (see :func:`_regularise`).
_RADIUS_MARGIN = 100.0
#: Limit on Aberth-Ehrlich iterations (the rounding-error stop usually ends it in 6-20).
ABERTH_MAX_ITER = 80
_BALANCE_ITERATIONS = 4
#: Newton steps on ``p^(k-1)`` from the mean of a cluster of ``k`` roots (:func:`_refine_clusters`).
_CLUSTER_NEWTON_STEPS = 3
#: Largest ``n`` sorted by a network of compare-exchanges (:func:`_sort`), beyond it XLA's sort.
_SORT_NETWORK_MAX = 16
#: Largest ``n`` whose Hessenberg null vectors are unrolled (beyond: XLA loops, see there).
_NULL_VECTORS_UNROLL_MAX = 12


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------


def roots(A: jax.Array, method: Method = "lapack", *, eps: float | None = None) -> jax.Array:
    """Eigenvalues of the real square matrix ``A`` (..., n, n), complex, in a fixed order.

    Order: real part descending (least stable first), then imaginary part descending, so a
    conjugate pair comes out as ``(s + i w, s - i w)``; pairs are exactly conjugate and real
    roots have an imaginary part of exactly 0. ``method`` is ``"lapack"`` (default),
    ``"aberth"`` (pure XLA, any n) or ``"closed"`` (pure XLA, n <= 4); see the module
    docstring for their accuracy. Differentiable (``custom_jvp``; the pure-XLA backends twice),
    with a regularised derivative where eigenvalues coincide or the matrix is defective (module
    docstring; ``eps`` is its threshold on the relative validity radius ``rho_i``, default
    :func:`default_regularization`, 0 to switch it off). Batched over leading axes and by
    ``vmap``; compiled (``jit``) per shape, also when called eagerly.
    """
    A = jnp.asarray(A)
    if A.ndim < 2 or A.shape[-1] != A.shape[-2]:
        raise ValueError(f"roots: expected a square matrix (..., n, n), got shape {A.shape}")
    if method not in METHODS:
        raise ValueError(f"roots: unknown method {method!r}, expected one of {METHODS}")
    if jnp.iscomplexobj(A):
        raise TypeError("roots: A must be real")
    if not jnp.issubdtype(A.dtype, jnp.floating):
        A = A.astype(jnp.result_type(float))
    n = A.shape[-1]
    if method == "closed" and n > 4:
        raise ValueError(f"roots: method='closed' needs n <= 4, got n = {n}")
    if n == 1:
        return A[..., 0].astype(_complex_dtype(A.dtype))
    return _roots_batched(A, method, None if eps is None else float(eps))


@partial(jax.jit, static_argnames=("method", "eps"))
def _roots_batched(A, method: str, eps: float | None):
    # jit: one compiled program per shape, also for eager calls (op-by-op dispatch of the
    # pure-XLA pipeline would cost ~0.1 s a call).
    fun = partial(_roots_matrix, method=method, eps=eps)
    if method != "lapack":
        fun = partial(_power_of_two_scaled, fun)
    for _ in range(A.ndim - 2):
        fun = jax.vmap(fun)
    return fun(A)


def _power_of_two_scaled(fun, A):
    """``fun(A)`` (the eigenvalues, homogeneous of degree 1) as ``s fun(A / s)`` with ``s`` the
    power of two nearest below ``max |a_ij|``: exact (no rounding), and the characteristic
    polynomial of ``A / s`` has coefficients of order 1, where those of ``A`` grow as
    ``||A||^n`` and overflow float32 from entries of about 1e9 (the matrices of failed trims
    reach that). Float64 would need entries of about 1e77, so there ``fun(A)`` is returned as
    it is (the scaling would double the cost of the closed form). ``s`` is a constant for the
    derivative."""
    if jnp.finfo(A.dtype).bits >= 64:
        return fun(A)
    big = lax.stop_gradient(jnp.max(jnp.abs(A)))
    ok = jnp.isfinite(big) & (big > 0)
    _, e = jnp.frexp(jnp.where(ok, big, 1.0))  # big = m 2^e, 1/2 <= m < 1: bit operations
    k = (e - 1).astype(A.dtype)
    return fun(A * _pow2(-k)) * _pow2(k)


def spectral_abscissa(lam: jax.Array, axis: int = -1) -> jax.Array:
    """``max Re(lambda)`` along ``axis`` (1/s): the growth rate of the least stable mode.

    Differentiable almost everywhere; where several roots share the maximum (a conjugate
    pair, always) the gradient is shared equally between them. Near a defective (Jordan)
    root its derivative grows like ``1/sqrt(gap)``: for optimisation use the smooth
    :func:`jaxheli.objectives.smooth_spectral_abscissa`.
    """
    return jnp.max(jnp.real(lam), axis=axis)


def natural_frequency(lam: jax.Array) -> jax.Array:
    """|lambda| (rad/s for dimensional roots); 0 at lambda = 0 with a finite gradient."""
    return _safe_abs(lam)


def damping_ratio(lam: jax.Array) -> jax.Array:
    """zeta = -Re(lambda)/|lambda|; 0 at lambda = 0 (finite gradient)."""
    mag = _safe_abs(lam)
    pos = mag > 0
    return jnp.where(pos, -lam.real / jnp.where(pos, mag, 1.0), 0.0)


def period(lam: jax.Array) -> jax.Array:
    """Period of oscillation 2 pi / |Im(lambda)| (s); inf for real roots."""
    w = jnp.abs(lam.imag)
    pos = w > 0
    return jnp.where(pos, 2.0 * jnp.pi / jnp.where(pos, w, 1.0), jnp.inf)


def time_to_half(lam: jax.Array) -> jax.Array:
    """Time to half amplitude ln 2 / (-Re lambda) (s) for decaying roots, else inf."""
    s = -lam.real
    pos = s > 0
    return jnp.where(pos, LN2 / jnp.where(pos, s, 1.0), jnp.inf)


def time_to_double(lam: jax.Array) -> jax.Array:
    """Time to double amplitude ln 2 / Re(lambda) (s) for growing roots, else inf."""
    s = lam.real
    pos = s > 0
    return jnp.where(pos, LN2 / jnp.where(pos, s, 1.0), jnp.inf)


def characteristic_polynomial(
    A: jax.Array, method: Literal["hessenberg", "faddeev-leverrier"] = "hessenberg"
) -> jax.Array:
    """Coefficients of det(s I - A), highest power first (leading 1); batched over leading axes.

    ``"hessenberg"`` (default): balancing, Householder reduction to Hessenberg form and La
    Budde's recursion, which stays accurate for stiff 8- and 12-state spectra; its derivative
    (``custom_jvp``) is the exact ``dc_k = -trace(M_{k-1} dA)`` with the adjugate polynomial
    ``adj(s I - A) = sum_k s^(n-1-k) M_k``, a polynomial in ``A``: smooth everywhere, defective
    and derogatory matrices included (it never differentiates through the reduction).
    ``"faddeev-leverrier"``: the trace recursion, exact in exact arithmetic and fine for the 4- and
    5-state models, numerically unusable from n = 8 on stiff spectra.
    """
    A = jnp.asarray(A)
    if not jnp.issubdtype(A.dtype, jnp.floating):
        A = A.astype(jnp.result_type(float))
    if method == "faddeev-leverrier":
        return _faddeev_leverrier(A)
    if method != "hessenberg":
        raise ValueError(f"characteristic_polynomial: unknown method {method!r}")
    return _charpoly_batched(A)


@jax.jit
def _charpoly_batched(A):
    fun = _charpoly
    for _ in range(A.ndim - 2):
        fun = jax.vmap(fun)
    return fun(A)


def polynomial_roots(coeffs: jax.Array, method: Method = "lapack") -> jax.Array:
    """Roots of a real polynomial (highest power first, leading coefficient non-zero), in the
    order of :func:`roots`, batched over leading axes.

    The eigenvalues of the companion matrix with :func:`roots` and its ``method``
    (``"closed"`` for degree <= 4); differentiable through the companion matrix.
    """
    coeffs = jnp.asarray(coeffs)
    if not jnp.issubdtype(coeffs.dtype, jnp.floating):
        coeffs = coeffs.astype(jnp.result_type(float))
    c = coeffs / coeffs[..., :1]
    n = c.shape[-1] - 1
    top = -c[..., 1:]
    sub = jnp.broadcast_to(jnp.eye(n - 1, n, dtype=c.dtype), c.shape[:-1] + (n - 1, n))
    comp = jnp.concatenate([top[..., None, :], sub], axis=-2)
    return roots(comp, method=method)


def damp(lam: jax.Array):
    """``(wn, zeta, poles)`` like ``control.damp`` (without printing)."""
    return natural_frequency(lam), damping_ratio(lam), lam


def damp_table(lam, *, names=None, time_unit: str = "s", validity: int | None = None) -> str:
    """A ``damp``-style table: eigenvalue, damping, frequency, period, time to half/double.

    ``names``: a mode name per root (a last column). ``validity``: the point's reason code
    (:mod:`jaxheli.validity`) where it is known; a non-zero code adds a last line naming the
    reasons, so the table is never read as valid."""
    lam = np.asarray(lam)
    wn, z = np.asarray(natural_frequency(lam)), np.asarray(damping_ratio(lam))
    per = np.asarray(period(lam))
    th, td = np.asarray(time_to_half(lam)), np.asarray(time_to_double(lam))
    head = (
        f"{'eigenvalue':>26} {'damping':>9} {'wn (rad/' + time_unit + ')':>13} "
        f"{'period':>9} {'t_half':>8} {'t_double':>8}"
    )
    if names is not None:
        head += "  mode"
    lines = [head]
    for i, ev in enumerate(lam):
        sign = "+" if ev.imag >= 0 else "-"
        txt = f"{ev.real:>12.5g} {sign} {abs(ev.imag):<10.5g}j {z[i]:>9.4f} {wn[i]:>13.5g} "
        txt += " ".join(f"{v:>9.3g}" if np.isfinite(v) else f"{'-':>9}" for v in (per[i],))
        txt += " " + " ".join(
            f"{v:>8.3g}" if np.isfinite(v) else f"{'-':>8}" for v in (th[i], td[i])
        )
        if names is not None:
            txt += f"  {names[i]}"
        lines.append(txt)
    if validity:
        from jaxheli.validity import reason_names

        lines.append(
            f"WARNING: invalid point ({', '.join(reason_names(validity))}): these roots are "
            "outside the model's validity"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Small helpers
# ---------------------------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------------------------
# Pure-XLA building blocks (one matrix; batched by vmap)
# ---------------------------------------------------------------------------------------------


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
        jnp.where(a[n - k] != 0, jnp.exp(jnp.log(jnp.maximum(jnp.abs(a[n - k]), tiny)) / k), 0.0)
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
        jnp.where((K[None, :] >= r[:, None] + 1) & vert[None, :], K[None, :], n + 1), axis=1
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
        up & matched, avg_up, jnp.where(lo & matched, jnp.conj(_cscale(zp + jnp.conj(z), 0.5)), 0)
    )
    return jnp.where(matched, out, z.real.astype(z.dtype))


def _charpoly_low(B):
    """Monic characteristic polynomial of (already balanced) ``B``, lowest power first."""
    H, _ = _hessenberg(B, with_q=False)
    return _labudde(H)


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


# ---------------------------------------------------------------------------------------------
# The "closed" backend (n <= 4): straight-line scalar code
# ---------------------------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------------------------
# Eigenvalues with the regularised first-order derivative
# ---------------------------------------------------------------------------------------------


def _forward(A, method: str):
    """Sorted eigenvalues of ``A`` (through its balanced form)."""
    if method == "closed":
        return _sort(_closed_zeros(A))
    B, _ = _balance(A)
    if method == "lapack":
        lam = lax.linalg.eig(B, compute_left_eigenvectors=False, compute_right_eigenvectors=False)
        return _sort(lam[0])
    return _sort(_polynomial_zeros(_charpoly_low(B), method, _fro(B)))


def _fro(B):
    return jnp.sqrt(jnp.sum(B**2))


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
        jnp.sum(u.real * yr - u.imag * yi, axis=1), jnp.sum(u.real * yi + u.imag * yr, axis=1)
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
    Ms = [None, [[B[i][j] + c[1] if i == j else B[i][j] for j in range(n)] for i in range(n)]]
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


def default_regularization(dtype=jnp.float64) -> float:
    """The default ``eps`` of :func:`roots`: ``finfo(dtype).eps ** 0.625`` (1.6e-10 in float64,
    4.8e-5 in float32)."""
    return float(jnp.finfo(dtype).eps ** 0.625)


def _regularise(lam, raw, cos, radius, trace_dA, scale, eps: float | None):
    """Blend each raw derivative towards the mean of its coincident group (module doc)."""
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
            radius > 0, gap / (_RADIUS_MARGIN * jnp.where(radius > 0, radius, 1.0)), jnp.inf
        )
        s = jnp.maximum(s, 1.0 / (1.0 + t**2))
    s = lax.stop_gradient(s)  # the weights are a switch, not part of the derivative
    kept = (1.0 - s) * raw
    defect = jnp.real(trace_dA - jnp.sum(kept))
    total = jnp.sum(s)
    share = jnp.where(total > 0, s / jnp.where(total > 0, total, 1.0), 0.0)
    return kept + share * defect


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
