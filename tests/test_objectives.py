"""Smooth root-region objectives: bounds, symmetry, gradients against finite differences,
descent at repeated and defective roots, and the root-free Routh-Hurwitz conditions."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxheli import eig as R
from jaxheli import objectives as O

LAM = jnp.array([0.1 + 0.4j, 0.1 - 0.4j, -0.3 + 0j, -2.0 + 1.5j, -2.0 - 1.5j, -0.05 + 0j])


def _fd_grad(f, x, h=1e-6):
    x = np.asarray(x, dtype=float)
    g = np.zeros_like(x)
    for i in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (float(f(jnp.asarray(x + e))) - float(f(jnp.asarray(x - e)))) / (2 * h)
    return g


def _region(lam):
    return O.region_penalty(
        lam, sigma_min=0.1, zeta_min=0.3, omega_min=0.2, omega_max=2.0, temperature=0.05
    )


@functools.cache
def _objective_fns():
    """Each objective of the roots of a 4x4 matrix (through the default backend), jitted with
    its gradient."""
    fs = {
        "smooth abscissa": lambda lam: O.smooth_spectral_abscissa(lam, 0.05),
        "region": _region,
        "sector": lambda lam: O.sector_penalty(lam, 0.4, 0.05),
        "root set distance": lambda lam: O.root_set_distance(
            lam, jnp.array([-1 + 1j, -1 - 1j, -2.0, -0.5])
        ),
    }
    out = {k: jax.jit(jax.value_and_grad(lambda A, f=f: f(R.roots(A)))) for k, f in fs.items()}
    out["coefficient distance"] = jax.jit(
        jax.value_and_grad(
            lambda A: O.coefficient_distance(A, jnp.array([-1 + 1j, -1 - 1j, -2.0, -0.5]))
        )
    )
    return out


def test_smooth_spectral_abscissa_bounds_and_symmetry():
    t = 0.05
    s = float(O.smooth_spectral_abscissa(LAM, t))
    amax = float(R.spectral_abscissa(LAM))
    assert amax <= s <= amax + t * np.log(len(LAM)) + 1e-15
    perm = np.random.default_rng(0).permutation(len(LAM))
    assert float(O.smooth_spectral_abscissa(LAM[perm], t)) == pytest.approx(s, rel=1e-14)
    # Converges to the abscissa as the temperature goes to 0.
    assert float(O.smooth_spectral_abscissa(LAM, 1e-4)) == pytest.approx(amax, abs=1e-3)


def test_region_penalty_is_small_inside_and_grows_outside():
    inside = jnp.array([-1.0 + 1.0j, -1.0 - 1.0j, -0.5 + 0j])
    outside = jnp.array([0.2 + 0.5j, 0.2 - 0.5j, -0.5 + 0j])
    t = 0.01
    kw = dict(sigma_min=0.1, zeta_min=0.3, omega_min=0.2, omega_max=2.0, temperature=t)
    p_in = float(O.region_penalty(inside, **kw))
    assert p_in < 3 * 4 * t * np.log(2)  # at most t log 2 per root and term
    assert p_in < 1e-6  # well inside: exponentially small
    p_out = float(O.region_penalty(outside, **kw))
    # Two roots violate Re <= -0.1 by 0.3 and zeta >= 0.3 by 0.3 + 0.2/|lambda| ...
    zeta = 0.2 / np.hypot(0.2, 0.5)
    assert p_out == pytest.approx(2 * (0.3 + 0.3 + zeta), rel=1e-3)
    # Each penalty is a sum over roots: symmetric.
    perm = jnp.array([2, 0, 1])
    assert float(O.region_penalty(outside[perm], **kw)) == pytest.approx(p_out, rel=1e-14)


def test_penalties_are_differentiable_in_the_roots():
    x0 = np.array([[0.1, 0.4], [-0.3, 0.0], [-2.0, 1.5], [0.0, 0.0]])

    def f(x):
        lam = x[:, 0] + 1j * x[:, 1]
        return (
            _region(lam)
            + O.sector_penalty(lam, 0.4, 0.05)
            + O.damping_penalty(lam, 0.2, 0.05)
            + O.frequency_penalty(lam, omega_min=0.5, temperature=0.05)
            + O.smooth_spectral_abscissa(lam, 0.05)
        )

    g = np.asarray(jax.grad(f)(jnp.asarray(x0)))
    assert np.all(np.isfinite(g))  # the root at 0 included (zeta = 0 with zero gradient)
    np.testing.assert_allclose(g[:3], _fd_grad(f, x0)[:3], rtol=1e-6, atol=1e-9)


@st.composite
def _stable_matrices(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    lam = [complex(rng.uniform(-2, 0.5), rng.uniform(0.3, 2))]
    lam += [lam[0].conjugate(), rng.uniform(-3, -1.5), rng.uniform(-1.2, 0.3)]
    B = np.zeros((4, 4))
    B[:2, :2] = [[lam[0].real, lam[0].imag], [-lam[0].imag, lam[0].real]]
    B[2, 2], B[3, 3] = lam[2], lam[3]
    V = np.linalg.qr(rng.standard_normal((4, 4)))[0] @ np.diag(np.exp(rng.uniform(-0.5, 0.5, 4)))
    return V @ B @ np.linalg.inv(V)


@settings(max_examples=6, deadline=None)
@given(A=_stable_matrices())
def test_objective_gradients_match_finite_differences(A):
    """Gradient with respect to the matrix, through the robust roots, against central FD
    along random directions."""
    rng = np.random.default_rng(0)
    A = jnp.asarray(A)
    for name, vg in _objective_fns().items():
        _, g = vg(A)
        for _ in range(2):
            E = jnp.asarray(rng.standard_normal((4, 4)))
            h = 1e-6
            fd = (float(vg(A + h * E)[0]) - float(vg(A - h * E)[0])) / (2 * h)
            an = float(jnp.sum(g * E))
            assert an == pytest.approx(fd, rel=1e-5, abs=1e-8), name


_T = np.random.default_rng(5).standard_normal((4, 4))
DEGENERATE = {
    "repeated": _T @ np.diag([-1.0, -1.0, -2.0, -0.5]) @ np.linalg.inv(_T),
    "Jordan block": _T
    @ np.array([[-1.0, 1, 0, 0], [0, -1, 0, 0], [0, 0, -2, 0], [0, 0, 0, -0.5]])
    @ np.linalg.inv(_T),
    "pair splitting": _T
    @ np.array([[-0.3, 1, 0, 0], [0, -0.3, 0, 0], [0, 0, -2, 0.5], [0, 0, -0.5, -2]])
    @ np.linalg.inv(_T),
}


@pytest.mark.parametrize("case", list(DEGENERATE))
def test_objectives_decrease_under_a_gradient_step_at_degenerate_roots(case):
    A = jnp.asarray(DEGENERATE[case])
    for name, vg in _objective_fns().items():
        v, g = vg(A)
        g = np.asarray(g)
        assert np.isfinite(float(v)) and np.all(np.isfinite(g)), name
        if np.linalg.norm(g) == 0:
            continue
        step = 1e-3 / np.linalg.norm(g)
        assert float(vg(A - step * g)[0]) < float(v), name


def test_coefficient_distance_needs_no_ordering_and_descends_to_a_double_root():
    """Matching a critically damped double root (a defective target) from the characteristic
    polynomial, whose gradients are exact there: gradient descent decreases the distance, and
    Gauss-Newton on the coefficient residual lands on the double root."""
    target = jnp.array([-1.0, -1.0, -2.0])
    assert float(O.coefficient_distance(jnp.diag(jnp.array([-2.0, -1.0, -1.0])), target)) == 0
    assert float(O.root_set_distance(jnp.array([-1.0, -2.0, -1.0]), target)) == 0
    A = jnp.asarray(np.random.default_rng(1).standard_normal((3, 3)))
    vg = jax.jit(jax.value_and_grad(lambda A: O.coefficient_distance(A, target)))
    v0, g = vg(A)
    assert float(vg(A - 1e-3 * g)[0]) < float(v0)
    c_target = jnp.asarray(np.poly([-1.0, -1.0, -2.0]))
    res = jax.jit(lambda a: R.characteristic_polynomial(a.reshape(3, 3))[1:] - c_target[1:])
    jac = jax.jit(jax.jacfwd(res))
    x = A.reshape(-1)
    for _ in range(20):
        x = x - jnp.linalg.lstsq(jac(x), res(x))[0]
    assert float(O.coefficient_distance(x.reshape(3, 3), target)) < 1e-20
    lam = np.sort(np.linalg.eigvals(np.asarray(x.reshape(3, 3))).real)
    np.testing.assert_allclose(lam, [-2.0, -1.0, -1.0], atol=1e-6)  # a double root: ~sqrt(eps)


def test_shift_polynomial_moves_the_roots():
    p = np.poly([-1.0, -2 + 1j, -2 - 1j, -0.5])
    for sigma in (0.0, 0.3, 1.7):
        q = np.asarray(O.shift_polynomial(jnp.asarray(p), sigma))
        np.testing.assert_allclose(
            np.sort_complex(np.roots(q)), np.sort_complex(np.roots(p) + sigma), atol=1e-10
        )


def test_hurwitz_determinants_match_numpy():
    c = np.poly(np.random.default_rng(2).standard_normal((6, 6)))
    n = 6
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            k = 2 * (j + 1) - (i + 1)
            if 0 <= k <= n:
                H[i, j] = c[k]
    ref = [np.linalg.det(H[:k, :k]) for k in range(1, n + 1)]
    np.testing.assert_allclose(np.asarray(O.hurwitz_determinants(jnp.asarray(c))), ref, rtol=1e-10)


@settings(max_examples=40, deadline=None)
@given(
    re=st.lists(st.floats(-3, 1), min_size=2, max_size=2),
    im=st.floats(0.05, 2),
    real=st.lists(st.floats(-3, 1), min_size=2, max_size=2),
    sigma=st.floats(-0.5, 1.0),
)
def test_routh_hurwitz_margins_decide_the_shifted_half_plane(re, im, real, sigma):
    roots = np.array([re[0] + 1j * im, re[0] - 1j * im, re[1] + 0.5j, re[1] - 0.5j, *real])
    abscissa = np.max(roots.real)
    if abs(abscissa + sigma) < 1e-3:
        return  # on the boundary
    p = jnp.asarray(np.poly(roots).real)
    margins = np.asarray(O.routh_hurwitz_margins(p, sigma))
    assert bool(np.all(margins > 0)) == bool(abscissa < -sigma)


def test_hurwitz_penalty_is_smooth_and_points_left():
    """Root-free, finite gradient where a pair sits on the boundary, a gradient step moves
    towards Re < -sigma, and it orders stable < boundary < unstable."""
    sigma, t = 0.2, 1e-2
    vg = jax.jit(jax.value_and_grad(lambda c: O.hurwitz_penalty(c, sigma, t)))

    def poly(pair_re):
        return jnp.asarray(np.poly([pair_re + 1j, pair_re - 1j, -1.0, -3.0]).real)

    v, g = vg(poly(-0.2))  # the pair exactly on Re = -sigma
    assert np.all(np.isfinite(np.asarray(g))) and float(v) > 0
    assert float(vg(poly(-0.2) - 1e-2 * g / jnp.linalg.norm(g))[0]) < float(v)
    stable, unstable = float(vg(poly(-1.0))[0]), float(vg(poly(0.3))[0])
    assert stable < 1e-6 * float(v) and float(v) < unstable
