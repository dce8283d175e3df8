"""The public eigenvalue functions: :func:`roots` and what designers read from them (damping
ratio, natural frequency, period, times to half and double amplitude, spectral abscissa), the
characteristic polynomial and a ``damp``-style table. The methods, their accuracy and the
derivative rules are described in ``docs/EIGENVALUES.md``."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.typing import ArrayLike

from jaxheli._compile import recording_a_program
from jaxheli._numerics import format_number as _num
from jaxheli.eig._complex import LN2, _complex_dtype, _safe_abs
from jaxheli.eig._hessenberg import _charpoly, _faddeev_leverrier, _pow2
from jaxheli.eig._jvp import _roots_matrix

Method = Literal["lapack", "aberth", "closed"]
#: The backends of :func:`roots`.
METHODS: tuple[str, ...] = ("lapack", "aberth", "closed")


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------


def roots(A: ArrayLike, method: Method = "lapack", *, eps: float | None = None) -> jax.Array:
    """Eigenvalues of the real square matrix ``A``, complex, in a fixed order.

    Order: real part descending (least stable first), then imaginary part descending, so a
    conjugate pair comes out as ``(s + i w, s - i w)``; pairs are exactly conjugate and real
    roots have an imaginary part of exactly 0. Differentiable (``custom_jvp``; the pure-XLA
    backends twice), with a regularised derivative where eigenvalues coincide or the matrix is
    defective (``docs/EIGENVALUES.md``). Batched over leading axes and by ``vmap``; compiled
    (``jit``) per shape, also when called eagerly.

    Args:
        A: real matrix, shape ``(..., n, n)``; an integer matrix is converted to the default
            float dtype. A state matrix in 1/s has its roots in 1/s.
        method: ``"lapack"`` (default), ``"aberth"`` (pure XLA, any n) or ``"closed"`` (pure
            XLA, n <= 4); see ``docs/EIGENVALUES.md`` for their accuracy.
        eps: threshold of the regularised derivative on the relative validity radius ``rho_i``;
            ``None`` for :func:`default_regularization`, 0 to switch the regularisation off.

    Returns:
        The eigenvalues, complex, shape ``(..., n)``, in the order above.

    Raises:
        ValueError: ``A`` is not square ``(..., n, n)``, ``method`` is not one of
            :data:`METHODS`, or ``method="closed"`` with n > 4.
        TypeError: ``A`` is complex.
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
    # Jitted: one compiled program per shape, also for eager calls (op-by-op dispatch of the
    # pure-XLA pipeline would cost ~0.1 s a call); traced in place inside a program being
    # traced, where a nested jit would be rebuilt by every transformation around it.
    run = _roots_of if recording_a_program() else _roots_batched
    return run(A, method, None if eps is None else float(eps))


def _roots_of(A, method: str, eps: float | None):
    fun = partial(_roots_matrix, method=method, eps=eps)
    if method != "lapack":
        fun = partial(_power_of_two_scaled, fun)
    for _ in range(A.ndim - 2):
        fun = jax.vmap(fun)
    return fun(A)


_roots_batched = jax.jit(_roots_of, static_argnames=("method", "eps"))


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
    """``max Re(lambda)`` along ``axis``: the growth rate of the least stable mode.

    Differentiable almost everywhere; where several roots share the maximum (a conjugate
    pair, always) the gradient is shared equally between them. Near a defective (Jordan)
    root its derivative grows like ``1/sqrt(gap)``: for optimisation use the smooth
    :func:`jaxheli.objectives.smooth_spectral_abscissa`.

    Args:
        lam: roots, complex (1/s for dimensional roots).
        axis: the axis of the roots of one matrix.

    Returns:
        The largest real part (1/s for dimensional roots), ``lam``'s shape without ``axis``;
        positive means unstable.
    """
    return jnp.max(jnp.real(lam), axis=axis)


def natural_frequency(lam: jax.Array) -> jax.Array:
    """Natural frequency ``|lambda|``, 0 at ``lambda = 0`` with a finite gradient.

    Args:
        lam: roots, complex, any shape.

    Returns:
        ``|lambda|`` (rad/s for dimensional roots), ``lam``'s shape.
    """
    return _safe_abs(lam)


def damping_ratio(lam: jax.Array) -> jax.Array:
    """Damping ratio ``zeta = -Re(lambda) / |lambda|``, 0 at ``lambda = 0`` (finite gradient).

    Args:
        lam: roots, complex, any shape.

    Returns:
        ``zeta``, real, ``lam``'s shape: positive for decaying roots, negative for growing ones,
        1 for a stable real root.
    """
    mag = _safe_abs(lam)
    pos = mag > 0
    return jnp.where(pos, -lam.real / jnp.where(pos, mag, 1.0), 0.0)


def period(lam: jax.Array) -> jax.Array:
    """Period of oscillation ``2 pi / |Im(lambda)|``.

    Args:
        lam: roots, complex (1/s), any shape.

    Returns:
        The period (s), ``lam``'s shape; ``inf`` for real roots.
    """
    w = jnp.abs(lam.imag)
    pos = w > 0
    return jnp.where(pos, 2.0 * jnp.pi / jnp.where(pos, w, 1.0), jnp.inf)


def time_to_half(lam: jax.Array) -> jax.Array:
    """Time to half amplitude ``ln 2 / (-Re lambda)``.

    Args:
        lam: roots, complex (1/s), any shape.

    Returns:
        The time (s), ``lam``'s shape, for decaying roots; ``inf`` for the others.
    """
    s = -lam.real
    pos = s > 0
    return jnp.where(pos, LN2 / jnp.where(pos, s, 1.0), jnp.inf)


def time_to_double(lam: jax.Array) -> jax.Array:
    """Time to double amplitude ``ln 2 / Re(lambda)``.

    Args:
        lam: roots, complex (1/s), any shape.

    Returns:
        The time (s), ``lam``'s shape, for growing roots; ``inf`` for the others.
    """
    s = lam.real
    pos = s > 0
    return jnp.where(pos, LN2 / jnp.where(pos, s, 1.0), jnp.inf)


def characteristic_polynomial(
    A: ArrayLike, method: Literal["hessenberg", "faddeev-leverrier"] = "hessenberg"
) -> jax.Array:
    """Coefficients of ``det(s I - A)``; batched over leading axes.

    Args:
        A: real matrix, shape ``(..., n, n)``; an integer matrix is converted to the default
            float dtype.
        method: ``"hessenberg"`` (default): balancing, Householder reduction to Hessenberg form
            and La Budde's recursion, which stays accurate for stiff 8- and 12-state spectra;
            its derivative (``custom_jvp``) is the exact ``dc_k = -trace(M_{k-1} dA)`` with the
            adjugate polynomial ``adj(s I - A) = sum_k s^(n-1-k) M_k``, a polynomial in ``A``:
            smooth everywhere, defective and derogatory matrices included (it never
            differentiates through the reduction). ``"faddeev-leverrier"``: the trace
            recursion, exact in exact arithmetic and fine for the 4- and 5-state models,
            numerically unusable from n = 8 on stiff spectra.

    Returns:
        The coefficients, shape ``(..., n + 1)``, highest power first (leading 1).

    Raises:
        ValueError: ``method`` is neither ``"hessenberg"`` nor ``"faddeev-leverrier"``.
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


def polynomial_roots(coeffs: ArrayLike, method: Method = "lapack") -> jax.Array:
    """Roots of a real polynomial, in the order of :func:`roots`, batched over leading axes.

    The eigenvalues of the companion matrix with :func:`roots` and its ``method``;
    differentiable through the companion matrix.

    Args:
        coeffs: real coefficients, shape ``(..., n + 1)``, highest power first, leading
            coefficient non-zero.
        method: the backend of :func:`roots` (``"closed"`` for degree <= 4).

    Returns:
        The ``n`` roots, complex, shape ``(..., n)``.

    Raises:
        ValueError: from :func:`roots`: an unknown ``method``, or ``"closed"`` with degree > 4.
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


def damp(lam: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(wn, zeta, poles)`` like ``control.damp`` (without printing).

    Args:
        lam: roots, complex, any shape.

    Returns:
        ``(natural_frequency(lam), damping_ratio(lam), lam)``, each ``lam``'s shape.
    """
    return natural_frequency(lam), damping_ratio(lam), lam


def damp_table(
    lam: ArrayLike,
    *,
    names: Sequence[str] | None = None,
    time_unit: str = "s",
    validity: int | None = None,
) -> str:
    """A ``damp``-style table: eigenvalue (1/s), damping ratio, natural frequency (rad/s),
    period, time to half and time to double amplitude (s), every column with its unit.

    Args:
        lam: roots, complex, 1/``time_unit``.
        names: a mode name per root (a last column).
        time_unit: the unit of time of ``lam`` (``"s"``; ``"tau"`` for Bramwell's
            non-dimensional roots).
        validity: the point's reason code (:mod:`jaxheli.validity`) where it is known; a
            non-zero code adds a last line naming the reasons, so the table is never read as
            valid.

    Returns:
        The table, one line a root below a header; a zero prints as ``0``, never ``-0``.
    """
    lam = np.asarray(lam)
    wn, z = np.asarray(natural_frequency(lam)), np.asarray(damping_ratio(lam))
    per = np.asarray(period(lam))
    th, td = np.asarray(time_to_half(lam)), np.asarray(time_to_double(lam))
    u = time_unit
    head = (
        f"{'eigenvalue (1/' + u + ')':>26} {'damping':>9} {'wn (rad/' + u + ')':>13} "
        f"{'period (' + u + ')':>12} {'t_half (' + u + ')':>12} {'t_double (' + u + ')':>14}"
    )
    if names is not None:
        head += "  mode"
    lines = [head]
    for i, ev in enumerate(lam):
        im = _num(abs(ev.imag), ".5g")
        sign = "-" if ev.imag < 0 and im != "0" else "+"
        txt = f"{_num(ev.real, '.5g', 12)} {sign} {im:<10}j {_num(z[i], '.4f', 9)} "
        txt += f"{_num(wn[i], '.5g', 13)} {_num(per[i], '.3g', 12)} {_num(th[i], '.3g', 12)} "
        txt += _num(td[i], ".3g", 14)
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


# ---------------------------------------------------------------------------------------------
# Pure-XLA building blocks (one matrix; batched by vmap)
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# The "closed" backend (n <= 4): straight-line scalar code
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# Eigenvalues with the regularised first-order derivative
# ---------------------------------------------------------------------------------------------
