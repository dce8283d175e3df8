"""Mode tracking along sweeps (scrambled root order, crossings, a pair splitting) and mode
names from the physics (presets, a constructed lateral model, a coupled model)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from test_roots_robust import PRESETS, SWEEP, preset_sweep

from jaxheli import eig as R
from jaxheli import modes


@pytest.mark.parametrize("shape", [(1, 1), (5, 5), (8, 8), (12, 12), (4, 9), (9, 4)])
def test_assignment_matches_scipy(shape):
    rng = np.random.default_rng(shape[0] * 31 + shape[1])
    for _ in range(20):
        C = rng.standard_normal(shape) ** 2
        C[rng.uniform(size=shape) < 0.2] = 0.5  # ties
        r, c = modes.assignment(C)
        r2, c2 = linear_sum_assignment(C)
        assert C[r, c].sum() == pytest.approx(C[r2, c2].sum(), abs=1e-12)
        assert len(set(c.tolist())) == len(c) == min(shape)
        np.testing.assert_array_equal(r, np.sort(r))


def _family(t):
    """Block-diagonal 6x6 family with known roots: a pair a +- sqrt(b(t)) that is complex
    for t < 0.5 and splits into two reals after; two real roots that cross; and a complex
    pair whose real part crosses the others'."""
    a, b = -0.4, 0.8 * (t - 0.5)
    A = np.zeros((6, 6))
    A[:2, :2] = [[a, 1.0], [b, a]]
    A[2, 2], A[3, 3] = -1.8 + 1.0 * t, -0.6 - 0.9 * t
    s, w = -1.2 + 1.5 * t, 0.7 + 0.3 * t
    A[4:, 4:] = [[s, w], [-w, s]]
    lam = np.array(
        [a + np.sqrt(complex(b)), a - np.sqrt(complex(b)), A[2, 2], A[3, 3], s + 1j * w, s - 1j * w]
    )
    return A, lam


def _jumps(tracked):
    return np.abs(np.diff(tracked, axis=0))


def test_tracking_follows_modes_through_crossings_and_a_splitting():
    ts = np.linspace(0.0, 1.0, 81)
    mats, truth = zip(*(_family(t) for t in ts), strict=True)
    lam = np.asarray(R.roots(np.stack(mats)))  # sorted: the order changes along the sweep
    rng = np.random.default_rng(0)
    scrambled = np.stack([row[rng.permutation(6)] for row in lam])
    tracked, index = modes.track_modes(scrambled)
    np.testing.assert_array_equal(np.take_along_axis(scrambled, index, axis=1), tracked)
    truth = np.stack(truth)
    step = np.max(_jumps(truth)[:, 2:])  # the smooth tracks' largest step
    # Columns of the truth matched to the tracked columns at the first point.
    _, col = linear_sum_assignment(np.abs(tracked[0][:, None] - truth[0][None, :]))
    for j in range(6):
        k = col[j]
        if k >= 2:  # the smooth tracks are followed exactly, crossings included
            np.testing.assert_allclose(tracked[:, j], truth[:, k], atol=1e-9)
    # The splitting pair: continuous (its roots move like sqrt near the split), and the
    # two labels stay on the two branches.
    split = [j for j in range(6) if col[j] < 2]
    assert np.max(_jumps(tracked[:, split])) < 0.2
    assert np.max(_jumps(tracked[:, [j for j in range(6) if j not in split]])) <= 1.01 * step
    np.testing.assert_allclose(np.sort(tracked[-1, split].real), np.sort(truth[-1, :2].real))
    # Without tracking the sorted order jumps.
    assert np.max(_jumps(lam)) > 0.5


@pytest.mark.parametrize("name", PRESETS)
def test_tracking_a_preset_speed_sweep(name):
    As = preset_sweep()[name]
    lam = np.asarray(R.roots(As))
    rng = np.random.default_rng(1)
    scrambled = np.stack([row[rng.permutation(4)] for row in lam])
    tracked, _ = modes.track_modes(scrambled)
    # Continuous: no step larger than the largest change of any root between two speeds,
    # and each track keeps its mode name wherever the name is an oscillation's.
    assert np.max(_jumps(tracked)) <= np.max(np.abs(np.diff(np.sort_complex(lam), axis=0))) + 1e-9
    for k in range(len(SWEEP)):
        names = dict(zip(lam[k], modes.mode_names(As[k], speed=SWEEP[k]), strict=True))
        ph = [j for j in range(4) if names[tracked[k, j]] in ("phugoid", "hover oscillation")]
        if k == 0:
            phugoid_tracks = set(ph)
        elif ph:
            assert set(ph) == phugoid_tracks


EXPECTED = {
    ("bo105", 0.0): ["hover oscillation"] * 2 + ["heave subsidence", "pitch subsidence"],
    ("bo105", 40.0): ["phugoid"] * 2 + ["heave subsidence", "pitch subsidence"],
    ("generic_articulated", 0.0): ["hover oscillation"] * 2
    + ["heave subsidence", "pitch subsidence"],
    ("generic_articulated", 40.0): ["phugoid"] * 2 + ["short period"] * 2,
}


@pytest.mark.parametrize("key", list(EXPECTED))
def test_longitudinal_mode_names_of_the_presets(key):
    name, V = key
    A = preset_sweep()[name][SWEEP.index(V)]
    assert modes.mode_names(A, speed=V) == EXPECTED[key]


def _lateral(speed, with_psi):
    """A lateral model (v, p, r, phi[, psi]) built from chosen modes: roll subsidence (p, phi),
    Dutch roll (v, r), spiral (phi with some r) [and the heading root (psi)]."""
    vref = max(speed, 10.0)
    lr, ld, ls = -3.0, -0.3 + 1.5j, -0.03
    cols = [
        np.array([0.1 * vref, lr, 0.05 * abs(lr), 1.0]),
        np.array([vref * (1 + 0.2j), 0.2 * ld, 0.8j * ld, 0.2]),
        np.array([0.05 * vref, ls, 0.5 * ls, 1.0]),
    ]
    lam = [lr, ld, np.conj(ld), ls]
    V = np.stack([cols[0], cols[1], np.conj(cols[1]), cols[2]], axis=1)
    if with_psi:
        V = np.vstack([V, [0.1, 0.3, 0.3, 2.0]])
        V = np.hstack([V, np.eye(5)[:, 4:]])
        lam.append(0.0)
    A = V @ np.diag(lam) @ np.linalg.inv(V)
    assert np.max(np.abs(A.imag)) < 1e-10
    return A.real


@pytest.mark.parametrize("with_psi", [False, True])
def test_lateral_mode_names(with_psi):
    states = ("v", "p", "r", "phi", "psi")[: 4 + with_psi]
    names = modes.mode_names(_lateral(40.0, with_psi), states, speed=40.0)
    expected = ["heading"] * with_psi + ["spiral", "Dutch roll", "Dutch roll", "roll subsidence"]
    assert names == expected


def test_coupled_model_names_both_sets():
    lon = preset_sweep()["bo105"][SWEEP.index(40.0)]
    lat = _lateral(40.0, True)
    A = np.zeros((9, 9))
    A[:4, :4], A[4:, 4:] = lon, lat
    A[:4, 4:8] = 1e-3  # weak coupling (nothing depends on the heading psi)
    names = modes.mode_names(A, modes.LONGITUDINAL + modes.LATERAL, speed=40.0)
    assert sorted(names) == sorted(
        modes.mode_names(lon, speed=40.0) + modes.mode_names(lat, modes.LATERAL, speed=40.0)
    )


def test_mode_names_checks_the_state_names():
    with pytest.raises(ValueError):
        modes.mode_names(np.eye(3), speed=0.0)
