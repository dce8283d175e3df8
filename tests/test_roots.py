"""Roots and the quantities designers read from them, against numpy and python-control."""

import control
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli


def _random_matrix(seed, n=4):
    return np.random.default_rng(seed).standard_normal((n, n))


@pytest.mark.parametrize("seed", range(5))
def test_roots_order_and_exact_conjugates(seed):
    A = _random_matrix(seed, 6)
    lam = np.asarray(jaxheli.roots(jnp.asarray(A)))
    np.testing.assert_allclose(
        np.sort_complex(lam), np.sort_complex(np.linalg.eigvals(A)), rtol=1e-10, atol=1e-12
    )
    # Real part descending, then imaginary part descending.
    keys = list(zip(-lam.real, -lam.imag, strict=True))
    assert keys == sorted(keys)
    for i, z in enumerate(lam):
        if z.imag > 0:
            assert lam[i + 1] == np.conj(z)  # bit-for-bit conjugate, next in the list


def test_roots_batched_by_vmap():
    A = jnp.asarray(np.stack([_random_matrix(s) for s in range(8)]))
    batched = np.asarray(jax.vmap(jaxheli.roots)(A))
    one_by_one = np.stack([np.asarray(jaxheli.roots(a)) for a in A])
    np.testing.assert_array_equal(batched, one_by_one)


@pytest.mark.parametrize("seed", range(3))
def test_damp_matches_python_control(seed):
    A = _random_matrix(seed)
    sys = control.ss(A, np.zeros((4, 1)), np.zeros((1, 4)), 0)
    wn_c, z_c, p_c = control.damp(sys, doprint=False)
    wn, z, p = (np.asarray(v) for v in jaxheli.damp(jaxheli.roots(jnp.asarray(A))))
    order_c, order = np.lexsort((p_c.imag, p_c.real)), np.lexsort((p.imag, p.real))
    np.testing.assert_allclose(p[order], p_c[order_c], rtol=1e-10)
    np.testing.assert_allclose(wn[order], wn_c[order_c], rtol=1e-10)
    np.testing.assert_allclose(z[order], z_c[order_c], rtol=1e-10)


def test_conventions_of_damping_frequency_period_and_times():
    lam = jnp.array([0.3 + 0j, -0.5 + 0j, 0j, -0.2 + 2.0j, 0.1 - 1.0j])
    np.testing.assert_allclose(
        jaxheli.damping_ratio(lam), [-1, 1, 0, 0.2 / np.hypot(0.2, 2), -0.1 / np.hypot(0.1, 1)]
    )
    np.testing.assert_allclose(
        jaxheli.natural_frequency(lam), [0.3, 0.5, 0, np.hypot(0.2, 2), np.hypot(0.1, 1)]
    )
    per = np.asarray(jaxheli.period(lam))
    assert np.all(np.isinf(per[:3])) and per[3] == pytest.approx(np.pi)
    th, td = np.asarray(jaxheli.time_to_half(lam)), np.asarray(jaxheli.time_to_double(lam))
    assert th[1] == pytest.approx(np.log(2) / 0.5) and np.isinf(th[0]) and np.isinf(th[2])
    assert td[0] == pytest.approx(np.log(2) / 0.3) and np.isinf(td[1]) and np.isinf(td[2])


def test_zero_root_has_finite_gradients():
    """The heading root: zeta = 0 and wn = 0 with finite (zero) gradients, never NaN."""

    def f(x):
        lam = x[0] + 1j * x[1]
        return jaxheli.damping_ratio(lam) + jaxheli.natural_frequency(lam)

    g = jax.grad(f)(jnp.zeros(2))
    assert np.all(np.isfinite(np.asarray(g)))


def test_root_gradients_match_finite_differences():
    A0 = jnp.asarray(_random_matrix(7))

    def f(A):
        lam = jaxheli.roots(A)
        return jnp.sum(lam.real * jnp.arange(1, 5)) + jnp.sum(jaxheli.damping_ratio(lam) ** 2)

    g = np.asarray(jax.grad(f)(A0))
    h = 1e-6
    fd = np.zeros((4, 4))
    for i in range(4):
        for j in range(4):
            E = jnp.zeros((4, 4)).at[i, j].set(h)
            fd[i, j] = (f(A0 + E) - f(A0 - E)) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("n", [2, 4, 5])
def test_characteristic_polynomial_matches_numpy(n):
    A = _random_matrix(n, n)
    np.testing.assert_allclose(
        np.asarray(jaxheli.characteristic_polynomial(jnp.asarray(A))),
        np.poly(A),
        rtol=1e-10,
        atol=1e-12,
    )


def test_damp_table_is_readable():
    text = jaxheli.damp_table(jnp.array([-0.5 + 1j, -0.5 - 1j, 0.2 + 0j]), names=["a", "a", "b"])
    lines = text.splitlines()
    assert len(lines) == 4 and "damping" in lines[0] and lines[3].rstrip().endswith("b")
