"""Robust eigenvalues: the three backends against LAPACK/NumPy/python-control, derivatives
against central finite differences (random well-separated matrices and the presets), and
finite values and gradients at repeated, defective and splitting roots."""

from __future__ import annotations

import functools

import control
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _helpers import assignment_error
from hypothesis import given, settings
from hypothesis import strategies as st

import jaxheli

# The module, not the function of the same name that ``jaxheli`` exports.
from jaxheli import eig as R
from jaxheli import objectives
from jaxheli.eig import _complex as eig_complex
from jaxheli.eig import _hessenberg as eig_hessenberg
from jaxheli.eig import _jvp as eig_jvp
from jaxheli.eig import _polynomial as eig_polynomial

METHODS = ("lapack", "aberth", "closed")
PRESETS = ("bo105", "generic_articulated")
#: The sweep of the preset matrices (m/s); the root tests use :data:`SPEEDS` of it.
SWEEP = tuple(float(v) for v in np.linspace(0.0, 75.0, 16))
SPEEDS = (0.0, 40.0)


def _methods_for(n):
    return [m for m in METHODS if m != "closed" or n <= 4]


BATCH = 64  # every forward call is padded to this batch, so each (method, n) compiles once


@functools.cache
def _roots_jit(method):
    return jax.jit(jax.vmap(lambda A: R.roots(A, method)))


def _eig(method, As):
    """``roots`` of a stack of matrices (or one matrix), through one compiled batch size."""
    As = np.asarray(As)
    single = As.ndim == 2
    As = As[None] if single else As
    out = []
    for k in range(0, len(As), BATCH):
        chunk = As[k : k + BATCH]
        pad = np.concatenate([chunk, np.repeat(chunk[:1], BATCH - len(chunk), axis=0)])
        out.append(np.asarray(_roots_jit(method)(jnp.asarray(pad)))[: len(chunk)])
    out = np.concatenate(out)
    return out[0] if single else out


def _quantities(lam):
    """Every differentiable quantity a designer reads, as one vector (inf entries zeroed)."""

    def finite(x):
        return jnp.where(jnp.isfinite(x), x, 0.0)

    return jnp.concatenate(
        [
            lam.real,
            lam.imag,
            R.damping_ratio(lam),
            R.natural_frequency(lam),
            finite(R.period(lam)),
            finite(R.time_to_half(lam)),
            finite(R.time_to_double(lam)),
            R.spectral_abscissa(lam)[None],
            objectives.smooth_spectral_abscissa(lam, 0.1)[None],
        ]
    )


@functools.cache
def _quantity_fns(method):
    f = jax.jit(lambda A: _quantities(R.roots(A, method)))
    return f, jax.jit(jax.jacrev(f))


def _check_order_and_conjugates(lam):
    keys = list(zip(-lam.real, -lam.imag, strict=True))
    assert keys == sorted(keys)
    for i, z in enumerate(lam):
        if z.imag > 0:
            assert lam[i + 1] == np.conj(z)
        if z.imag < 0:
            assert lam[i - 1] == np.conj(z)


def _gaussian(rng, count, n):
    return rng.standard_normal((count, n, n))


def _stiff(rng, count, n, decades=4.0):
    """Eigenvalues log-uniform over ``decades`` (some in pairs), random well-conditioned
    eigenvectors, then a bad diagonal scaling (1e-3..1e3) that balancing has to undo."""
    out = []
    for _ in range(count):
        mags = np.exp(rng.uniform(np.log(30.0) - decades * np.log(10), np.log(30.0), n))
        blocks, k = np.zeros((n, n)), 0
        while k < n:
            if k + 1 < n and rng.uniform() < 0.5:
                s, w = -mags[k] * rng.uniform(0.05, 1.0), mags[k + 1]
                blocks[k : k + 2, k : k + 2] = [[s, w], [-w, s]]
                k += 2
            else:
                blocks[k, k] = -mags[k] * rng.choice([-0.1, 1.0, 1.0])
                k += 1
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        V = Q * np.exp(rng.uniform(-0.5, 0.5, n))
        S = np.exp(rng.uniform(-3, 3, n) * np.log(10))
        out.append((V @ blocks @ np.linalg.inv(V)) * S[:, None] / S[None, :])
    return np.array(out)


# --------------------------------------------------------------------------------------------
# Preset state matrices (computed once; tests/test_modes.py reuses them)
# --------------------------------------------------------------------------------------------


@functools.cache
def preset_sweep() -> dict[str, np.ndarray]:
    """``{preset: A}``, ``A`` of shape ``(len(SWEEP), 4, 4)`` (one compilation per preset;
    tests/test_modes.py reuses it)."""
    f = jax.jit(
        jax.vmap(lambda h, V: jaxheli.longitudinal(h, jaxheli.Flight(speed=V)).A, in_axes=(None, 0))
    )
    return {name: np.asarray(f(jaxheli.presets.load(name), jnp.asarray(SWEEP))) for name in PRESETS}


def preset_matrices() -> dict[tuple[str, float], np.ndarray]:
    """``{(preset, speed): A}`` for :data:`PRESETS` x :data:`SPEEDS`."""
    sweep = preset_sweep()
    return {(name, V): sweep[name][SWEEP.index(V)] for name in PRESETS for V in SPEEDS}


# --------------------------------------------------------------------------------------------
# Values: backends against LAPACK / NumPy / python-control
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("n", "tol_gauss", "tol_stiff"),
    [(3, 1e-12, 1e-12), (4, 1e-12, 1e-12), (8, 1e-12, 1e-11), (12, 1e-12, 1e-10)],
)
def test_backends_agree_with_numpy_and_control(n, tol_gauss, tol_stiff):
    """max |lambda - lambda_numpy| <= tol * ||A||_F (random Gaussian and stiff, badly scaled
    matrices): the issue asks for 1e-9 up to n = 8; the bounds here are what the backends
    reach (12x12 included), with a margin of about 10. Damping and frequency as
    ``control.damp``; order and exact conjugates."""
    rng = np.random.default_rng(100 + n)
    As = np.concatenate([_gaussian(rng, 40, n), _stiff(rng, 24, n)])
    tol = np.r_[np.full(40, tol_gauss), np.full(24, tol_stiff)]
    ref = np.linalg.eigvals(As)
    for method in ["closed"] if n == 3 else _methods_for(n):  # n = 3: the cubic formula
        lam = _eig(method, As)
        for a, b, A, t in zip(lam, ref, As, tol, strict=True):
            assert assignment_error(a, b) <= t * np.linalg.norm(A), method
            _check_order_and_conjugates(a)
        for A, p in zip(As[:3], lam[:3], strict=True):
            wn_c, z_c, p_c = control.damp(control.ss(A, np.zeros((n, 1)), np.eye(n), 0), False)
            oc, o = np.lexsort((p_c.imag, p_c.real)), np.lexsort((p.imag, p.real))
            np.testing.assert_allclose(np.asarray(R.natural_frequency(p))[o], wn_c[oc], rtol=1e-10)
            np.testing.assert_allclose(
                np.asarray(R.damping_ratio(p))[o], z_c[oc], rtol=1e-10, atol=1e-12
            )


def test_backends_on_the_presets_agree_with_numpy_and_control():
    mats = preset_matrices()
    As = np.stack(list(mats.values()))
    for method in METHODS:
        lams = _eig(method, As)
        for (name, V), A, lam in zip(mats, As, lams, strict=True):
            _check_order_and_conjugates(lam)
            assert assignment_error(lam, np.linalg.eigvals(A)) <= 1e-12 * np.linalg.norm(A), (
                name,
                V,
                method,
            )
            wn_c, z_c, p_c = control.damp(control.ss(A, np.zeros((4, 1)), np.eye(4), 0), False)
            o, oc = np.lexsort((lam.imag, lam.real)), np.lexsort((p_c.imag, p_c.real))
            np.testing.assert_allclose(np.asarray(R.damping_ratio(lam))[o], z_c[oc], rtol=1e-9)
            np.testing.assert_allclose(np.asarray(R.natural_frequency(lam))[o], wn_c[oc], rtol=1e-9)


def test_batching_over_leading_axes():
    As = np.random.default_rng(3).standard_normal((2, 3, 4, 4))
    batched = np.asarray(R.roots(jnp.asarray(As)))
    assert batched.shape == (2, 3, 4)
    np.testing.assert_array_equal(batched.reshape(6, 4), _eig("lapack", As.reshape(6, 4, 4)))


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        R.roots(jnp.zeros((3, 4)))
    with pytest.raises(ValueError):
        R.roots(jnp.zeros((5, 5)), method="closed")
    with pytest.raises(ValueError):
        R.roots(jnp.zeros((3, 3)), method="qr")


# --------------------------------------------------------------------------------------------
# Derivatives against central finite differences
# --------------------------------------------------------------------------------------------


def _fd_check(method, A, rtol=1e-6, directions=3, seed=0, h=1e-6):
    """Jacobian of every quantity (reverse mode) along random directions against central FD
    (Richardson-extrapolated from steps h and h/2: times to double near Re = 0 are very
    curved)."""
    f, jac = _quantity_fns(method)
    A = jnp.asarray(A)
    J = np.asarray(jac(A))
    rng = np.random.default_rng(seed)
    scale = float(jnp.linalg.norm(A))

    def central(E, h):
        return (np.asarray(f(A + h * E)) - np.asarray(f(A - h * E))) / (2 * h)

    for _ in range(directions):
        E = rng.standard_normal(A.shape) * scale / A.shape[0]
        fd = (4 * central(E, h / 2) - central(E, h)) / 3
        an = np.tensordot(J, E, axes=2)
        err = np.abs(an - fd)
        assert np.all(err <= rtol * (np.abs(fd) + np.max(np.abs(fd)))), (method, err.max())


@st.composite
def well_separated(draw, n):
    """A = V Lambda V^-1 with roots at least 0.3 apart (real ones and pairs, away from 0 and
    from the real axis) and eigenvector matrix V of condition number below about 10."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    for _ in range(200):
        blocks, lam, k = np.zeros((n, n)), [], 0
        while k < n:
            if k + 1 < n and rng.uniform() < 0.5:
                s, w = rng.uniform(-2, 1), rng.uniform(0.3, 2)
                blocks[k : k + 2, k : k + 2] = [[s, w], [-w, s]]
                lam += [s + 1j * w, s - 1j * w]
                k += 2
            else:
                s = rng.uniform(-2, 1)
                blocks[k, k] = s
                lam.append(s + 0j)
                k += 1
        lam = np.array(lam)
        gaps = np.abs(lam[:, None] - lam[None, :]) + 10 * np.eye(n)
        if gaps.min() > 0.3 and np.min(np.abs(lam)) > 0.2:
            break
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V = Q @ np.diag(np.exp(rng.uniform(-1, 1, n))) @ np.linalg.qr(rng.standard_normal((n, n)))[0]
    return V @ blocks @ np.linalg.inv(V)


@pytest.mark.parametrize("method", METHODS)
@settings(max_examples=8, deadline=None)
@given(A=well_separated(4))
def test_gradients_match_finite_differences_4x4(method, A):
    _fd_check(method, A)


@settings(max_examples=5, deadline=None)
@given(A=well_separated(7))
def test_gradients_match_finite_differences_7x7(A):
    _fd_check("aberth", A)  # (the LAPACK rule is the same formula, checked at 4x4)


@pytest.mark.parametrize("method", METHODS)
def test_gradients_match_finite_differences_on_the_presets(method):
    for A in preset_matrices().values():
        _fd_check(method, A, rtol=1e-5)


@functools.cache
def _hvp(method):
    def f(A):
        lam = R.roots(A, method)
        return jnp.sum(lam.real**3) + jnp.sum(lam.imag**2)

    g = jax.grad(f)
    # one program gives the gradient and the Hessian-vector product (the finite differences
    # of the gradient call it too, and ignore the product): a second program for the gradient
    # alone would compile for almost as long again
    both = jax.jit(lambda A, E: jax.jvp(g, (A,), (E,)))
    return (lambda A: both(A, jnp.zeros_like(A))[0]), (lambda A, E: both(A, E)[1])


@pytest.mark.parametrize("method", ["aberth", "closed"])
def test_second_derivatives_of_the_pure_xla_backends(method):
    """The custom rule is itself differentiable: Hessian-vector product against FD of the
    gradient (LAPACK's eigenvector derivatives are not, so "lapack" is first order only)."""
    rng = np.random.default_rng(11)
    A, E = (jnp.asarray(rng.standard_normal((4, 4))) for _ in range(2))
    g, hvp = _hvp(method)
    h = 1e-5
    fd = (np.asarray(g(A + h * E)) - np.asarray(g(A - h * E))) / (2 * h)
    np.testing.assert_allclose(np.asarray(hvp(A, E)), fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


# --------------------------------------------------------------------------------------------
# Repeated, defective and splitting roots
# --------------------------------------------------------------------------------------------

_T = np.random.default_rng(5).standard_normal((4, 4))
_Q = np.linalg.qr(np.random.default_rng(6).standard_normal((4, 4)))[0]


def _similar(J):
    return _T @ J @ np.linalg.inv(_T)


DEGENERATE = {
    "repeated (diagonal)": np.diag([-1.0, -1.0, -2.0, -0.5]),
    "repeated (rotated)": _Q @ np.diag([-1.0, -1.0, -2.0, -0.5]) @ _Q.T,
    "Jordan block (triangular)": np.array(
        [[-1.0, 1, 0, 0], [0, -1, 0, 0], [0, 0, -2, 1], [0, 0, 0, -0.5]]
    ),
    "Jordan block (similar)": _similar(
        np.array([[-1.0, 1, 0, 0], [0, -1, 0, 0], [0, 0, -2, 0], [0, 0, 0, -0.5]])
    ),
    "Jordan block of 3": np.array(
        [[0.2, 1, 0, 0], [0, 0.2, 1, 0], [0, 0, 0.2, 0], [0, 0, 0, -1.0]]
    ),
    "pair at the moment of splitting": _similar(
        np.array([[-0.3, 1, 0, 0], [0, -0.3, 0, 0], [0, 0, -2, 0.5], [0, 0, -0.5, -2]])
    ),
    "zero matrix": np.zeros((4, 4)),
}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", list(DEGENERATE))
def test_degenerate_roots_finite_and_the_objective_decreases(method, case):
    A = jnp.asarray(DEGENERATE[case])
    lam = _eig(method, A)
    assert np.all(np.isfinite(lam))
    np.testing.assert_allclose(
        np.sort_complex(lam), np.sort_complex(np.linalg.eigvals(np.asarray(A))), atol=2e-4
    )
    # Every designer quantity has a finite Jacobian.
    J = np.asarray(_quantity_fns(method)[1](A))
    assert np.all(np.isfinite(J))
    # The smooth spectral abscissa decreases under a small gradient step (at a splitting pair
    # by less than the linear prediction: the step also splits it, the objective's kink) ...
    f = _quantity_fns(method)[0]
    v, g = float(f(A)[-1]), J[-1]  # the last quantity is the smooth spectral abscissa
    assert np.linalg.norm(g) > 0
    step = 1e-3 / np.linalg.norm(g)
    assert float(f(A - step * g)[-1]) < v - 1e-3 * step * np.sum(g**2)
    # ... and the sum of the derivatives is exactly trace(dA): d(sum Re lambda)/dA = I.
    np.testing.assert_allclose(np.sum(J[:4], axis=0), np.eye(4), atol=1e-9)


def _dlam_real(method, A, E):
    """``Re d(lambda)`` along ``E`` from the (compiled) quantity Jacobian."""
    J = np.asarray(_quantity_fns(method)[1](jnp.asarray(A)))
    return np.tensordot(J, E, axes=2)[: A.shape[0]]


def test_regularisation_is_the_mean_of_a_coincident_group():
    """At a Jordan block each member's derivative is (nearly) the group mean, which is the
    derivative of the smooth mean of the group: d(lambda_1 + lambda_2)/2 = trace(P dA)/2."""
    J = np.array([[-1.0, 1, 0, 0], [0, -1, 0, 0], [0, 0, -3.0, 0], [0, 0, 0, -5.0]])
    E = np.random.default_rng(2).standard_normal((4, 4))
    h = 1e-6

    def mean(A):
        return np.mean(np.sort(np.linalg.eigvals(A).real)[2:])

    fd = (mean(J + h * E) - mean(J - h * E)) / (2 * h)
    for method in METHODS:
        d = _dlam_real(method, J, E)  # order: -1, -1, -3, -5
        np.testing.assert_allclose(np.mean(d[:2]), fd, rtol=1e-7)
        np.testing.assert_allclose(d[:2], fd, rtol=1e-3)
        np.testing.assert_allclose(d[2:], [E[2, 2], E[3, 3]], rtol=1e-9)


def test_no_regularisation_for_a_simple_ill_conditioned_root():
    """A non-normal matrix with well separated roots keeps its exact (large) derivative."""
    A = np.diag([-1.0, -2.0, -3.0, -4.0])
    A[0, 1] = 1e3
    E = np.random.default_rng(4).standard_normal((4, 4))
    h = 1e-7
    fd = np.sort(np.linalg.eigvals(A + h * E).real) - np.sort(np.linalg.eigvals(A - h * E).real)
    fd = fd[::-1] / (2 * h)
    for method in METHODS:
        np.testing.assert_allclose(_dlam_real(method, A, E), fd, rtol=1e-5)


def test_eps_zero_switches_the_regularisation_off():
    A = jnp.asarray(_similar(np.diag([-1.0, -1.5, -2.0, -0.5])))
    g0 = jax.grad(lambda A: objectives.smooth_spectral_abscissa(R.roots(A, eps=0.0), 0.1))(A)
    g1 = _quantity_fns("lapack")[1](A)[-1]
    np.testing.assert_allclose(np.asarray(g0), np.asarray(g1), rtol=1e-10, atol=1e-12)
    # ... and at a Jordan block the raw derivatives lose the group's share: sum != trace.
    J = jnp.asarray(DEGENERATE["Jordan block (triangular)"])
    g = jax.grad(lambda A: jnp.sum(R.roots(A, eps=0.0).real))(J)
    assert np.all(np.isfinite(np.asarray(g)))
    assert not np.allclose(np.asarray(g), np.eye(4))


# --------------------------------------------------------------------------------------------
# Characteristic polynomial and polynomial roots
# --------------------------------------------------------------------------------------------


@functools.cache
def _charpoly_jit():
    return jax.jit(jax.vmap(R.characteristic_polynomial))


@pytest.mark.parametrize("n", [8, 12])
def test_characteristic_polynomial_is_accurate_on_stiff_spectra(n):
    """Coefficients in units of the spectral radius (c_k / rho^k) to 1e-12, where
    Faddeev-LeVerrier loses many digits."""
    As = _stiff(np.random.default_rng(n), 8, n, decades=3.0)
    c = np.asarray(_charpoly_jit()(jnp.asarray(As)))
    for ck, A in zip(c, As, strict=True):
        ev = np.linalg.eigvals(A)
        w = np.max(np.abs(ev)) ** -np.arange(n + 1)
        assert np.max(np.abs((ck - np.poly(ev).real) * w)) < 1e-12


_W = jnp.asarray(np.random.default_rng(1).standard_normal(5))


@functools.cache
def _charpoly_derivatives(method):
    def f(A):
        return jnp.sum(R.characteristic_polynomial(A, method) * _W)

    def f2(A):
        return jnp.sum(R.characteristic_polynomial(A, method) ** 2)

    return jax.jit(jax.grad(f)), jax.jit(jax.hessian(f2))


@pytest.mark.parametrize(
    "A",
    [
        np.eye(4),
        np.diag([1.0, 1.0, 2.0, 3.0]),
        np.kron(np.eye(2), np.array([[0.0, 1.0], [-2.0, -0.3]])),
        np.random.default_rng(0).standard_normal((4, 4)),
    ],
    ids=["identity", "derogatory", "block diagonal", "random"],
)
def test_characteristic_polynomial_gradient_is_exact_everywhere(A):
    """Its derivative never differentiates the Hessenberg reduction (which is not smooth at
    reducible matrices): compare with autodiff of the Faddeev-LeVerrier recursion."""
    g, h = _charpoly_derivatives("hessenberg")
    g_fl, h_fl = _charpoly_derivatives("faddeev-leverrier")
    A = jnp.asarray(A)
    np.testing.assert_allclose(np.asarray(g(A)), np.asarray(g_fl(A)), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.asarray(h(A)), np.asarray(h_fl(A)), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", ["lapack", "closed"])
def test_polynomial_roots(method):
    c = jnp.asarray([2.0, 3.0, -1.0, 0.5, 0.25])
    lam = np.asarray(R.polynomial_roots(c, method=method))
    np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(np.roots(c)), rtol=1e-12)
    _check_order_and_conjugates(lam)


# --------------------------------------------------------------------------------------------
# The straight-line building blocks of the "closed" backend (principal-minor polynomial, its
# derivative parts) and the vectorised replacements of library calls
# --------------------------------------------------------------------------------------------


@functools.cache
def _minors_jit():
    return jax.jit(jax.vmap(lambda A: jnp.stack(eig_polynomial._charpoly_minors(A))))


def _minor_cases(rng):
    out = [np.asarray(A, float) for A in DEGENERATE.values()]
    out += [np.eye(4), np.zeros((4, 4)), np.outer(rng.standard_normal(4), rng.standard_normal(4))]
    out += list(_gaussian(rng, 8, 4)) + list(_stiff(rng, 8, 4))
    return np.array(out)


def test_principal_minor_polynomial_against_numpy_and_invariant_under_balancing():
    """det(sI - A) by sums of principal minors (n = 2, 3, 4) against ``numpy.poly`` (random,
    stiff, degenerate, rank-one, zero matrices), and bit for bit unchanged by a diagonal
    similarity by powers of two (why the "closed" backend needs no balancing)."""
    rng = np.random.default_rng(7)
    As = _minor_cases(rng)
    for n in (2, 3, 4):
        sub = As[:, :n, :n]
        got = np.asarray(_minors_jit()(jnp.asarray(sub)))[:, ::-1]  # highest power first
        for A, c in zip(sub, got, strict=True):
            ref = np.poly(A)
            scale = np.linalg.norm(A) + 1e-300
            tol = [1e-13 * scale**k for k in range(n + 1)]
            assert np.all(np.abs(c - ref) <= tol), (n, c, ref)
    S = 2.0 ** rng.integers(-20, 21, size=(len(As), 4))
    scaled = As * S[:, None, :] / S[:, :, None]
    a0 = np.asarray(_minors_jit()(jnp.asarray(As)))
    a1 = np.asarray(_minors_jit()(jnp.asarray(scaled)))
    np.testing.assert_array_equal(a0, a1)


@functools.cache
def _parts_jit():
    return jax.jit(eig_jvp._closed_derivative_parts)


def test_closed_derivative_parts_match_the_eigenvectors():
    """The straight-line adjugate route (raw derivatives, |w^H v|, ||B||_F) against the same
    quantities from LAPACK's eigenvectors of the balanced matrix (random 4x4 and 3x3)."""
    rng = np.random.default_rng(11)
    for n in (3, 4):
        for _ in range(3):
            A = rng.standard_normal((n, n))
            dA = rng.standard_normal((n, n))
            lam = jnp.asarray(_eig("closed", A))
            raw, cos, radius, scale = _parts_jit()(jnp.asarray(A), jnp.asarray(dA), lam)
            B, D = eig_hessenberg._balance(jnp.asarray(A))
            w, vl, vr = jax.lax.linalg.eig(B)
            order = np.asarray(eig_complex._sort_order(w))
            raw_ref, cos_ref = eig_jvp._raw_from_vectors(
                vl[:, order], vr[:, order], jnp.asarray(dA) / D[:, None] * D[None, :]
            )
            np.testing.assert_allclose(np.asarray(raw), np.asarray(raw_ref), rtol=1e-9)
            np.testing.assert_allclose(np.asarray(cos), np.asarray(cos_ref), rtol=1e-9)
            np.testing.assert_allclose(float(scale), float(eig_hessenberg._fro(B)), rtol=1e-14)
            assert np.all(np.asarray(radius) <= 1e-12 * float(scale))


def test_vectorised_replacements_of_library_calls():
    """``_pow2`` exact, ``_cbrt`` and ``_arccos`` to an ulp or two, the sorting network in the
    order of ``lexsort`` (ties, conjugate pairs and signed zeros included)."""
    k = np.arange(-1100.0, 1100.0)
    np.testing.assert_array_equal(
        np.asarray(eig_hessenberg._pow2(jnp.asarray(k))), np.exp2(np.clip(k, -1022, 1023))
    )
    x = np.concatenate([rng_x := np.random.default_rng(3).standard_normal(2000), [0.0, -8.0, 27.0]])
    x = x * 10.0 ** np.random.default_rng(4).uniform(-200, 200, x.size)
    np.testing.assert_allclose(
        np.asarray(eig_polynomial._cbrt(jnp.asarray(x))), np.cbrt(x), rtol=4e-16, atol=0
    )
    c = np.concatenate([np.linspace(-1.0, 1.0, 20001), np.clip(rng_x, -1, 1)])
    np.testing.assert_allclose(
        np.asarray(eig_polynomial._arccos(jnp.asarray(c))), np.arccos(c), atol=2e-15
    )
    rng = np.random.default_rng(5)
    vals = rng.integers(-2, 3, size=(500, 6)) + 1j * rng.integers(-2, 3, size=(500, 6))
    vals = vals.astype(complex)
    got = np.asarray(eig_complex._sort(jnp.asarray(vals)))
    order = np.lexsort((-vals.imag, -vals.real), axis=-1)
    np.testing.assert_array_equal(got, np.take_along_axis(vals, order, axis=-1))


@functools.cache
def _null_vectors_jit(impl):
    null_vectors = {
        "unrolled": eig_hessenberg._hessenberg_null_vectors,
        "scan": eig_hessenberg._hessenberg_null_vectors_scan,
    }[impl]

    def fun(A):
        B, _ = eig_hessenberg._balance(A)
        H, _ = eig_hessenberg._hessenberg(B, with_q=True)
        lam = eig_jvp._roots_matrix(A, "aberth", None)
        x, u = null_vectors(H, lam)
        return H, lam, x, u

    return jax.jit(jax.vmap(fun))


def _null_vector_cases(rng, n):
    """A random matrix and a block upper-triangular one (its Hessenberg form is reduced: for
    the roots of the leading block a pivot before the last one vanishes, the fallback)."""
    A = rng.standard_normal((2, n, n))
    A[1, n // 2 :, : n // 2] = 0.0
    return A


@pytest.mark.parametrize(
    ("n", "impl"),
    # the unrolled form (what "aberth" uses up to n = 12) and the loops (beyond), both at 12
    [(6, "unrolled"), (12, "unrolled"), (12, "scan")],
)
def test_left_and_right_hessenberg_null_vectors_from_one_lu(n, impl):
    """The right and left null vectors of ``H - lambda_i I`` from one pivoted LU
    (:func:`jaxheli.roots._hessenberg_null_vectors` and its ``scan`` form) against LAPACK's
    eigenvectors of ``H`` (the angle) and as residuals, on a random matrix and on a reduced
    Hessenberg form."""
    rng = np.random.default_rng(20 + n)
    As = _null_vector_cases(rng, n)
    Hs, lams, xs, us = (np.asarray(t) for t in _null_vectors_jit(impl)(jnp.asarray(As)))
    sub = np.abs(np.diagonal(Hs[1], offset=-1))
    assert sub.min() <= 1e-14 * np.linalg.norm(Hs[1])  # the second case is reduced
    for H, lam, x, u in zip(Hs, lams, xs, us, strict=True):
        scale = np.linalg.norm(H)
        w, vl, vr = (np.asarray(t) for t in jax.lax.linalg.eig(jnp.asarray(H)))
        for i in range(n):
            M = H - lam[i] * np.eye(n)
            assert np.linalg.norm(M @ x[i]) <= 1e-12 * scale * np.linalg.norm(x[i])
            assert np.linalg.norm(u[i] @ M) <= 1e-12 * scale * np.linalg.norm(u[i])
            j = int(np.argmin(np.abs(w - lam[i])))
            for got, ref in ((x[i], vr[:, j]), (np.conj(u[i]), vl[:, j])):
                cos = abs(np.vdot(ref, got)) / (np.linalg.norm(ref) * np.linalg.norm(got))
                assert cos >= 1.0 - 1e-8, (i, cos)


def test_scan_and_unrolled_null_vectors_agree():
    """The two forms of the pivoted-LU null vectors are the same computation (n = 12): equal
    on an unreduced Hessenberg form; on a reduced one, where the fallback's vanishing pivots
    (replaced by ``eps ||H||``) amplify rounding differences, the same direction."""
    As = jnp.asarray(_null_vector_cases(np.random.default_rng(3), 12))
    _, _, x1, u1 = (np.asarray(t) for t in _null_vectors_jit("unrolled")(As))
    _, _, x2, u2 = (np.asarray(t) for t in _null_vectors_jit("scan")(As))
    np.testing.assert_allclose(x1[0], x2[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(u1[0], u2[0], rtol=0, atol=1e-12)
    for a, b in ((x1[1], x2[1]), (u1[1], u2[1])):
        cos = np.abs(np.sum(np.conj(a) * b, axis=1))
        cos /= np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        assert np.all(cos >= 1.0 - 1e-10), cos


def _objective(lam):
    """A smooth scalar of the roots that weighs them unequally (its gradient sees each root's
    own derivative, not only the sum) plus the smooth spectral abscissa."""
    k = jnp.arange(1, lam.shape[-1] + 1)
    return (
        jnp.sum(k * lam.real**3)
        + jnp.sum(k * lam.imag**2)
        + objectives.smooth_spectral_abscissa(lam, 0.1)
    )


@functools.cache
def _objective_fns(method):
    f = jax.jit(lambda A: _objective(R.roots(A, method)))
    return f, jax.jit(jax.grad(lambda A: _objective(R.roots(A, method))))


def _scalar_fd_check(method, A, rtol=1e-6, directions=3, seed=0):
    """The gradient of :func:`_objective` against central differences (Richardson)."""
    f, g = _objective_fns(method)
    A = jnp.asarray(A)
    G = np.asarray(g(A))
    assert np.all(np.isfinite(G))
    rng = np.random.default_rng(seed)
    scale = float(jnp.linalg.norm(A))
    h = 1e-4 * scale

    def central(E, h):
        return (float(f(A + h * E)) - float(f(A - h * E))) / (2 * h)

    for _ in range(directions):
        E = rng.standard_normal(A.shape) / A.shape[0]
        fd = (4 * central(E, h / 2) - central(E, h)) / 3
        an = float(np.sum(G * E))
        assert abs(an - fd) <= rtol * (abs(fd) + np.linalg.norm(G) * np.linalg.norm(E)), (an, fd)


def _separated(n, seed, reduced=False):
    """A = V Lambda V^-1 with roots at least 0.2 apart (real ones and pairs, as
    :func:`well_separated`, but seeded); ``reduced``: ``V`` and the block diagonal ``Lambda``
    block upper triangular (split at ``n // 2``), so ``A`` is too and its Hessenberg form is
    reduced: the null vectors take the inverse-iteration fallback for some roots."""
    rng = np.random.default_rng(seed)
    half = n // 2
    for _ in range(200):
        blocks, lam, k = np.zeros((n, n)), [], 0
        while k < n:
            if k + 1 < n and k + 1 != half and rng.uniform() < 0.5:  # (no pair across half)
                z = complex(rng.uniform(-2, 1), rng.uniform(0.3, 2))
                blocks[k : k + 2, k : k + 2] = [[z.real, z.imag], [-z.imag, z.real]]
                lam += [z, z.conjugate()]
                k += 2
            else:
                blocks[k, k] = rng.uniform(-2, 1)
                lam.append(complex(blocks[k, k]))
                k += 1
        lam = np.array(lam)
        gaps = np.abs(lam[:, None] - lam[None, :]) + 10 * np.eye(n)
        if gaps.min() > 0.2 and np.min(np.abs(lam)) > 0.2:
            break
    V = np.linalg.qr(rng.standard_normal((n, n)))[0] * np.exp(rng.uniform(-0.5, 0.5, n))
    if reduced:
        V[half:, :half] = 0.0
        V += 2 * np.eye(n)  # well conditioned
    return V @ blocks @ np.linalg.inv(V)


@pytest.mark.parametrize("n", [6, 12])
def test_aberth_gradient_matches_finite_differences_up_to_12x12(n):
    """The "aberth" gradient (one Hessenberg reduction, left and right null vectors from one
    LU) against central differences in float64, on well-separated matrices and on block
    upper-triangular ones (a reduced Hessenberg form: the inverse-iteration fallback)."""
    for seed in range(2):
        _scalar_fd_check("aberth", _separated(n, seed))
        A = _separated(n, 10 + seed, reduced=True)
        lam = np.linalg.eigvals(A)
        gaps = np.abs(lam[:, None] - lam[None, :]) + 10 * np.eye(n)
        assert gaps.min() > 1e-2  # well separated (the FD check needs it)
        _scalar_fd_check("aberth", A, rtol=1e-5)


@functools.cache
def _sum_and_abscissa_grads(method):
    def sum_real(A):
        return jnp.sum(R.roots(A, method).real)

    def ssa(A):
        return objectives.smooth_spectral_abscissa(R.roots(A, method), 0.1)

    # one program (the roots once, two pullbacks); the step's value comes from it too
    every = jax.jit(lambda A: (jax.grad(sum_real)(A), *jax.value_and_grad(ssa)(A)))
    return (lambda A: every(A)[0]), (lambda A: every(A)[1]), (lambda A: every(A)[2])


@pytest.mark.parametrize("case", ["Jordan blocks (similar)", "repeated (diagonal)"])
def test_aberth_gradients_finite_at_jordan_blocks_12x12(case):
    """12x12, "aberth": a Jordan block of 2 and one of 3 (similar, so a full matrix), or a
    diagonal matrix with a double and a triple root (a reduced Hessenberg form): finite
    gradients, d(sum Re lambda)/dA = I exactly (the regularisation hands the removed part
    back), and a small step along minus the gradient of the smooth abscissa decreases it."""
    n = 12
    rng = np.random.default_rng(8)
    # (the rightmost root simple, as in the 4x4 cases: a step along the gradient splits a
    # Jordan block by the square root of its size, which at the abscissa would dominate)
    diag = np.array([-0.8, -0.8, -1.2, -1.2, -1.2, -1.5, -2.0, -2.5, -3.0, -3.5, -0.2, -4.0])
    J = np.diag(diag)
    if case.startswith("Jordan"):
        J[0, 1] = J[2, 3] = J[3, 4] = 1.0
        T = rng.standard_normal((n, n)) + 3 * np.eye(n)
        A = T @ J @ np.linalg.inv(T)
    else:
        A = J
    grad_sum, ssa, grad_ssa = _sum_and_abscissa_grads("aberth")
    A = jnp.asarray(A)
    g = np.asarray(grad_sum(A))
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g, np.eye(n), atol=1e-8)
    G = np.asarray(grad_ssa(A))
    assert np.all(np.isfinite(G)) and np.linalg.norm(G) > 0
    step = 1e-3 / np.linalg.norm(G)
    assert float(ssa(A - step * G)) < float(ssa(A)) - 1e-3 * step * np.sum(G**2)


def test_second_derivatives_of_aberth_at_7x7():
    """The "aberth" rule is differentiable again at a size where the roots and the null
    vectors have more structure than at 4x4 (Hessian-vector product against FD of the
    gradient)."""
    A = jnp.asarray(_separated(7, 3))
    E = jnp.asarray(np.random.default_rng(12).standard_normal((7, 7)))
    g, hvp = _hvp("aberth")
    h = 1e-5
    fd = (np.asarray(g(A + h * E)) - np.asarray(g(A - h * E))) / (2 * h)
    np.testing.assert_allclose(np.asarray(hvp(A, E)), fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("method", ["closed", "aberth"])
def test_polynomial_backends_do_not_overflow_in_float32(method):
    """The characteristic polynomial's coefficients grow as ||A||^n: without the power-of-two
    scaling inside roots, float32 overflows from entries of about 1e9 (the matrices of failed
    trims reach that)."""
    A = np.random.default_rng(7).standard_normal((4, 4))
    with jax.enable_x64(False):
        for c in (1e10, 1e-12):
            A32 = jnp.asarray(c * A, dtype=jnp.float32)
            lam32 = np.asarray(jaxheli.roots(A32, method=method))
            ref = np.sort_complex(np.linalg.eigvals(np.asarray(A32, dtype=np.float64)))
            assert np.all(np.isfinite(lam32)), (c, lam32)
            err = np.abs(np.sort_complex(lam32.astype(complex)) - ref).max()
            assert err <= 1e-4 * np.abs(ref).max(), (c, err)
            g = jax.grad(lambda M: jnp.sum(jaxheli.roots(M, method=method).real))(A32)
            assert np.all(np.isfinite(np.asarray(g))), c
