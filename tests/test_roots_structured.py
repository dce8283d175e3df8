"""The three backends of ``jaxheli.roots`` against the exact eigenvalues of structured
families, where a route through the characteristic polynomial is most at risk: block
diagonal rotation blocks with equal and nearly equal real parts, companion matrices of
biquadratics, pure imaginary pairs, double pairs, repeated real roots (semisimple and Jordan
blocks), zero roots (a heading state, a double zero), each similarity-transformed by
well-conditioned matrices and scaled by 1e-6 .. 1e6. The gradient of the smooth spectral
abscissa through each backend: finite on every member, and against central differences
where the roots are simple.

Tolerance: each backend's error (roots matched by an optimal assignment) within ten times
LAPACK's on the same matrix, with a floor of ``8 eps ||A||_F``; for a defective matrix
LAPACK's error is about ``eps^(1/k)`` (a Jordan block of size k) with a random factor, so
the reference there is LAPACK's largest error over the variants (transforms and scales) of
the same Jordan structure.

One compiled program per (method, n): the gradient with the roots as its auxiliary output,
so that the file's time is a handful of compilations."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _helpers import assignment_error

# The module, not the function of the same name that ``jaxheli`` exports.
from jaxheli import eig as R
from jaxheli import objectives

EPS = float(np.finfo(np.float64).eps)
SCALES = (1e-6, 1e-3, 1.0, 1e3, 1e6)
#: The floor of the tolerance, in units of ``eps ||A||_F`` (LAPACK's error can be 0).
FLOOR = 8.0
#: Each backend's error may be this many times LAPACK's (or the floor).
FACTOR = 10.0
#: The temperature of the smooth spectral abscissa, relative to the matrix's scale.
TEMPERATURE = 0.1


# --------------------------------------------------------------------------------------------
# The families: (name, J, exact eigenvalues of J, size of the largest Jordan block)
# --------------------------------------------------------------------------------------------


def _rot(s, w):
    return np.array([[s, w], [-w, s]])


def _pair(s, w):
    return [complex(s, w), complex(s, -w)]


def _jordan(lam, k):
    return lam * np.eye(k) + np.eye(k, k, 1)


def _jordan_pair(s, w):
    return np.block([[_rot(s, w), np.eye(2)], [np.zeros((2, 2)), _rot(s, w)]])


def _blocks(*bs):
    """The block-diagonal matrix of the blocks (numbers for 1 x 1 blocks)."""
    bs = [np.atleast_2d(np.asarray(b, float)) for b in bs]
    n = sum(len(b) for b in bs)
    out, k = np.zeros((n, n)), 0
    for b in bs:
        out[k : k + len(b), k : k + len(b)] = b
        k += len(b)
    return out


def _companion(c):
    """The companion matrix of ``polynomial_roots`` (top row ``-c[1:] / c[0]``)."""
    c = np.asarray(c, float)
    n = len(c) - 1
    C = np.zeros((n, n))
    C[0] = -c[1:] / c[0]
    C[1:, :-1] = np.eye(n - 1)
    return C


def _heading(rest, coupling):
    """A zero eigenvalue as a heading state: a zero column, coupled to the others by a row."""
    A = _blocks(np.zeros((1, 1)), rest)
    A[0, 1:] = coupling
    return A


def _cases_4():
    s = -0.05
    out = []
    for d in (0.0, 1e-14, 1e-8, 1e-3):
        out.append(
            (
                f"pairs, real parts {d:g} apart",
                _blocks(_rot(s, 1), _rot(s + d, 3)),
                _pair(s, 1) + _pair(s + d, 3),
                1,
            )
        )
    # the issue's matrix: two pairs with the same real part -0.05
    A = _blocks([[0, 1], [-1, -0.1]], [[0, 1], [-9, -0.1]])
    lam = _pair(-0.05, np.sqrt(1 - 0.0025)) + _pair(-0.05, np.sqrt(9 - 0.0025))
    out.append(("two pairs with one real part", A, lam, 1))
    out.append(
        ("pure imaginary pairs", _blocks(_rot(0, 1), _rot(0, 3)), _pair(0, 1) + _pair(0, 3), 1)
    )
    quartet = list(np.exp(1j * np.pi * np.array([1, 3, 5, 7]) / 4))
    out += [
        ("s^4 + 5 s^2 + 4", _companion([1, 0, 5, 0, 4]), [1j, -1j, 2j, -2j], 1),
        ("s^4 - 5 s^2 + 4", _companion([1, 0, -5, 0, 4]), [1, -1, 2, -2], 1),
        ("s^4 + 1", _companion([1, 0, 0, 0, 1]), quartet, 1),
        ("s^4 - 1", _companion([1, 0, 0, 0, -1]), [1, -1, 1j, -1j], 1),
        ("s^4 + 2 s^2 + 1 (defective)", _companion([1, 0, 2, 0, 1]), [1j, 1j, -1j, -1j], 2),
        (
            "s^4 + 3 s^2 (defective)",
            _companion([1, 0, 3, 0, 0]),
            [0, 0, 3**0.5 * 1j, -(3**0.5) * 1j],
            2,
        ),
        ("double pair", _blocks(_rot(-0.3, 2), _rot(-0.3, 2)), _pair(-0.3, 2) * 2, 1),
        ("double imaginary pair", _blocks(_rot(0, 1), _rot(0, 1)), _pair(0, 1) * 2, 1),
        ("double real", np.diag([-1.0, -1, -2, -3]), [-1, -1, -2, -3], 1),
        ("triple real", np.diag([-1.0, -1, -1, -2]), [-1, -1, -1, -2], 1),
        ("quadruple real", -np.eye(4), [-1] * 4, 1),
        ("Jordan block of 2", _blocks(_jordan(-1, 2), -2, -3), [-1, -1, -2, -3], 2),
        ("Jordan block of 3", _blocks(_jordan(-1, 3), -2), [-1, -1, -1, -2], 3),
        ("Jordan pair", _jordan_pair(-0.3, 2), _pair(-0.3, 2) * 2, 2),
        ("zero root", _blocks(0, -1, _rot(-0.5, 1)), [0, -1] + _pair(-0.5, 1), 1),
        (
            "heading",
            _heading(_blocks(-1, _rot(-0.5, 1)), [1.0, 0.5, -0.3]),
            [0, -1] + _pair(-0.5, 1),
            1,
        ),
        ("double zero", _blocks(0, 0, _rot(-0.5, 1)), [0, 0] + _pair(-0.5, 1), 1),
        ("Jordan zero", _blocks(_jordan(0, 2), _rot(-0.5, 1)), [0, 0] + _pair(-0.5, 1), 2),
    ]
    return out


def _cases_8():
    s, ws = -0.05, (0.5, 1, 2, 3)
    out = []
    for d in (0.0, 1e-14, 1e-8, 1e-3):
        out.append(
            (
                f"pairs, real parts {d:g} apart",
                _blocks(*[_rot(s + k * d, w) for k, w in enumerate(ws)]),
                sum((_pair(s + k * d, w) for k, w in enumerate(ws)), []),
                1,
            )
        )
    imag = [1j * w * sign for w in ws for sign in (1, -1)]
    pr, pl = _pair(-0.5, 2), _pair(-1.5, 3)
    out += [
        ("pure imaginary pairs", _blocks(*[_rot(0, w) for w in ws]), imag, 1),
        ("companion of a biquartic", _companion(np.poly(imag).real), imag, 1),
        (
            "double pairs",
            _blocks(_rot(-0.3, 2), _rot(-0.3, 2), _rot(-1, 1), _rot(-1, 1)),
            _pair(-0.3, 2) * 2 + _pair(-1, 1) * 2,
            1,
        ),
        (
            "double imaginary pair",
            _blocks(_rot(0, 1), _rot(0, 1), _rot(-0.5, 2), -1, -2),
            _pair(0, 1) * 2 + pr + [-1, -2],
            1,
        ),
        (
            "triple real",
            _blocks(-1, -1, -1, _rot(-0.5, 2), _rot(-1.5, 1), -3),
            [-1] * 3 + pr + _pair(-1.5, 1) + [-3],
            1,
        ),
        (
            "two double reals",
            _blocks(-1, -1, -2, -2, _rot(-0.5, 2), _rot(-1.5, 3)),
            [-1, -1, -2, -2] + pr + pl,
            1,
        ),
        (
            "quadruple real",
            _blocks(-1, -1, -1, -1, _rot(-0.5, 2), _rot(-1.5, 3)),
            [-1] * 4 + pr + pl,
            1,
        ),
        (
            "Jordan block of 3",
            _blocks(_jordan(-1, 3), _rot(-0.5, 2), _rot(-1.5, 1), -3),
            [-1] * 3 + pr + _pair(-1.5, 1) + [-3],
            3,
        ),
        (
            "two Jordan blocks of 2",
            _blocks(_jordan(-1, 2), _jordan(-2, 2), _rot(-0.5, 2), _rot(-1.5, 3)),
            [-1, -1, -2, -2] + pr + pl,
            2,
        ),
        (
            "Jordan blocks of 2, one eigenvalue",
            _blocks(_jordan(-1, 2), _jordan(-1, 2), _rot(-0.5, 2), _rot(-1.5, 3)),
            [-1] * 4 + pr + pl,
            2,
        ),
        (
            "Jordan block of 4",
            _blocks(_jordan(-1, 4), _rot(-0.5, 2), _rot(-1.5, 3)),
            [-1] * 4 + pr + pl,
            4,
        ),
        (
            "two Jordan blocks of 3",
            _blocks(_jordan(-0.5, 3), _jordan(-2, 3), _rot(-0.36, 1.24)),
            [-0.5] * 3 + [-2] * 3 + _pair(-0.36, 1.24),
            3,
        ),
        (
            "Jordan blocks of 2 and 3",
            _blocks(_jordan(-1, 2), _jordan(-2, 3), -3, -4, -5),
            [-1] * 2 + [-2] * 3 + [-3, -4, -5],
            3,
        ),
        (
            "Jordan pair",
            _blocks(_jordan_pair(-0.3, 2), _rot(-1, 1), -2, -3),
            _pair(-0.3, 2) * 2 + _pair(-1, 1) + [-2, -3],
            2,
        ),
        (
            "heading",
            _heading(_blocks(-1, -2, -3, _rot(-0.5, 1), _rot(-0.2, 2)), np.linspace(0.3, 1, 7)),
            [0, -1, -2, -3] + _pair(-0.5, 1) + _pair(-0.2, 2),
            1,
        ),
        (
            "double zero",
            _blocks(0, 0, -1, -2, _rot(-0.5, 1), _rot(-0.2, 2)),
            [0, 0, -1, -2] + _pair(-0.5, 1) + _pair(-0.2, 2),
            1,
        ),
        (
            "Jordan zero",
            _blocks(_jordan(0, 2), -1, -2, _rot(-0.5, 1), _rot(-0.2, 2)),
            [0, 0, -1, -2] + _pair(-0.5, 1) + _pair(-0.2, 2),
            2,
        ),
    ]
    return out


CASES = {4: _cases_4, 8: _cases_8}
METHODS = {4: ("lapack", "aberth", "closed"), 8: ("lapack", "aberth")}


def _transforms(n, rng):
    """The identity, an orthogonal matrix times a diagonal in [0.5, 2] (condition <= 4) and
    ``I + 0.1 G`` (``G`` Gaussian): well-conditioned similarities."""
    Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return [
        np.eye(n),
        Q * np.exp(rng.uniform(np.log(0.5), np.log(2.0), n)),
        np.eye(n) + 0.1 * rng.standard_normal((n, n)),
    ]


@functools.cache
def family(n):
    """``(A, exact eigenvalues, case index, Jordan block size)`` for every member: each case
    under each transform and scale."""
    rng = np.random.default_rng(100 + n)
    Vs = _transforms(n, rng)
    As, lams, case, jordan = [], [], [], []
    for c, (_, J, lam, k) in enumerate(CASES[n]()):
        assert J.shape == (n, n) and len(lam) == n
        for V in Vs:
            M = V @ J @ np.linalg.inv(V)
            for scale in SCALES:
                As.append(scale * M)
                lams.append(scale * np.asarray(lam, complex))
                case.append(c)
                jordan.append(k)
    return np.array(As), np.array(lams), np.array(case), np.array(jordan)


# --------------------------------------------------------------------------------------------
# One compiled program per (method, n): the gradient and the roots
# --------------------------------------------------------------------------------------------


@functools.cache
def _program(method):
    def f(A, t):
        lam = R.roots(A, method)
        return objectives.smooth_spectral_abscissa(lam, t), lam

    return jax.jit(jax.grad(f, has_aux=True))


def _run(method, As):
    """``(gradients, roots)`` of each matrix of a stack, one matrix a call (one compiled
    program per (method, n); batched, its compilation takes about half as long again)."""
    program = _program(method)
    t = TEMPERATURE * np.max(np.abs(As), axis=(1, 2))
    out = [program(jnp.asarray(A), jnp.asarray(tk)) for A, tk in zip(As, t, strict=True)]
    return np.stack([np.asarray(g) for g, _ in out]), np.stack([np.asarray(lam) for _, lam in out])


@functools.cache
def results(n):
    As = family(n)[0]
    return {method: _run(method, As) for method in METHODS[n]}


def _errors(n):
    As, lams, case, jordan = family(n)
    norms = np.linalg.norm(As, axis=(1, 2))
    return {
        m: np.array([assignment_error(a, b) for a, b in zip(lam, lams, strict=True)]) / norms
        for m, (_, lam) in results(n).items()
    }, norms


def _tolerance(n):
    """Relative to ``||A||_F``: ``FACTOR`` times LAPACK's error (for a Jordan structure its
    largest over the structure's variants), at least ``FACTOR FLOOR eps``."""
    _, _, case, jordan = family(n)
    err, _ = _errors(n)
    ref = err["lapack"].copy()
    for c in np.unique(case[jordan > 1]):
        ref[case == c] = err["lapack"][case == c].max()
    return FACTOR * np.maximum(ref, FLOOR * EPS)


# --------------------------------------------------------------------------------------------
# Tests
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("n", "method"), [(n, m) for n in (4, 8) for m in METHODS[n] if m != "lapack"]
)
def test_roots_of_structured_families_as_accurate_as_lapack(n, method):
    """Each family member's roots within ten times LAPACK's error (floor ``8 eps ||A||_F``);
    the cases that fail are named with their worst error and tolerance."""
    err, _ = _errors(n)
    tol = _tolerance(n)
    names = [c[0] for c in CASES[n]()]
    _, _, case, _ = family(n)
    bad = {}
    for i in np.flatnonzero(err[method] > tol):
        name = names[case[i]]
        bad[name] = max(bad.get(name, (0.0, 0.0)), (err[method][i], tol[i]))
    assert not bad, {k: f"error {e:.1e} ||A||_F > {t:.1e} ||A||_F" for k, (e, t) in bad.items()}


@pytest.mark.parametrize("n", [4, 8])
def test_lapack_on_structured_families(n):
    """The reference itself: LAPACK within ``1e-14 ||A||_F`` of the exact eigenvalues where
    they are semisimple, and within ``eps^(1/k)`` (times a margin) at a Jordan block of k."""
    err, _ = _errors(n)
    _, _, _, jordan = family(n)
    bound = np.where(jordan > 1, 100 * EPS ** (1.0 / jordan), 1e-14)
    assert np.all(err["lapack"] <= bound)


@pytest.mark.parametrize("n", [4, 8])
def test_order_and_exact_conjugates(n):
    """Real part descending, then imaginary part descending; the set exactly
    conjugate-symmetric (bit for bit), real roots with an imaginary part of exactly 0."""
    for method, (_, lams) in results(n).items():
        for lam in lams:
            keys = list(zip(-lam.real, -lam.imag, strict=True))
            assert keys == sorted(keys), method
            np.testing.assert_array_equal(np.sort_complex(lam), np.sort_complex(np.conj(lam)))


@pytest.mark.parametrize("n", [4, 8])
def test_gradients_finite_on_every_member(n):
    """The gradient of the smooth spectral abscissa is finite everywhere: simple, repeated,
    defective and zero roots."""
    for method, (grads, _) in results(n).items():
        assert np.all(np.isfinite(grads)), method


def _simple(n):
    """Members whose exact roots are simple and well separated (gaps at least a tenth of the
    spectral radius, no Jordan block): where the derivative is the plain first-order one."""
    As, lams, case, jordan = family(n)
    gaps = np.where(np.eye(n, dtype=bool), np.inf, np.abs(lams[:, :, None] - lams[:, None, :]))
    radius = np.max(np.abs(lams), axis=1)
    return (jordan == 1) & (gaps.min(axis=(1, 2)) >= 0.1 * radius)


@pytest.mark.parametrize("n", [4, 8])
def test_gradients_match_central_differences_where_simple(n):
    """``<grad, E>`` against central differences ``(f(A + h E) - f(A - h E)) / (2 h)`` of the
    smooth spectral abscissa (from the roots of the same program; Richardson-extrapolated
    from ``h = 1e-5`` and ``h / 2`` of the matrix's scale: the companion matrices' roots are
    sensitive enough for the plain difference's error to show), along one random direction
    per member."""
    keep = _simple(n)
    As = family(n)[0][keep]
    assert len(As) >= len(keep) // 4  # (the check covers much of the family)
    rng = np.random.default_rng(7)
    scale = np.max(np.abs(As), axis=(1, 2))
    E = rng.standard_normal(As.shape) * scale[:, None, None]
    h = 1e-5
    t = TEMPERATURE * scale

    def f(lam):
        x = lam.real / t[:, None]
        top = x.max(axis=1, keepdims=True)
        return t * (top[:, 0] + np.log(np.sum(np.exp(x - top), axis=1)))

    def central(method, h):
        return (f(_run(method, As + h * E)[1]) - f(_run(method, As - h * E)[1])) / (2 * h)

    for method, (grads, _) in results(n).items():
        grads = grads[keep]
        fd = (4 * central(method, h / 2) - central(method, h)) / 3  # (Richardson)
        err = np.abs(np.sum(grads * E, axis=(1, 2)) - fd)
        size = np.abs(fd) + np.linalg.norm(grads, axis=(1, 2)) * scale
        assert np.all(err <= 1e-6 * size), (method, np.max(err / size))


@pytest.mark.parametrize("name", ["two pairs with one real part", "s^4 + 5 s^2 + 4"])
def test_the_closed_form_on_the_cases_of_the_issue(name):
    """The issue's matrix (two pairs with the real part -0.05: ``-0.05 +- 2.34j``, ``-0.05 +-
    2.13j`` before) and the companion matrix that ``polynomial_roots([1, 0, 5, 0, 4])`` builds
    (``+-1.58j`` twice before), untransformed and unscaled: a depressed quartic with ``q =
    0``."""
    _, lams, case, _ = family(4)
    member = np.flatnonzero(case == [c[0] for c in CASES[4]()].index(name))[2]  # V = I, 1.0
    assert assignment_error(results(4)["closed"][1][member], lams[member]) <= 1e-14
