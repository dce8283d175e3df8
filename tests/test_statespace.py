"""State-space assembly, the non-dimensional model, the quartic and Bramwell's Fig. 5.12."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _helpers import sorted_roots

import jaxheli

_model = jax.jit(jaxheli.longitudinal)
HINGELESS = jaxheli.presets.load("generic_hingeless")


@pytest.fixture(scope="module", params=[0.0, 0.1, 0.25, 0.35], ids=lambda m: f"mu{m}")
def model(request):
    flight = jaxheli.Flight.from_advance_ratio(HINGELESS, request.param, climb_angle=0.05)
    return flight, _model(HINGELESS, flight)


def test_nondimensional_roots_are_t_hat_times_dimensional(model):
    """A_hat is built from Bramwell's coefficients, not by rescaling A: lambda_hat = t_hat lam."""
    _, m = model
    lam = np.asarray(jaxheli.roots(m.A))
    lam_hat = np.asarray(jaxheli.roots(m.A_hat))
    np.testing.assert_allclose(
        sorted_roots(lam_hat),
        sorted_roots(lam * float(m.t_hat)),
        rtol=1e-10,
        atol=1e-12,
    )


def _quartic_by_hand(d, flight):
    """det of Bramwell's (5.5)-(5.7) in (u, w, theta) with q = s theta, expanded with
    polynomial arithmetic from the derivatives (per unit mass / Iyy)."""
    g, V, tau = jaxheli.G, float(flight.speed), float(flight.climb_angle)
    f = {k: float(v) for k, v in d._asdict().items()}
    P = np.polynomial.polynomial.Polynomial
    s = P([0, 1])
    rows = [
        [s - f["Xu"], P([-f["Xw"]]), -f["Xq"] * s + g * np.cos(tau)],
        [P([-f["Zu"]]), s - f["Zw"], -(f["Zq"] + V) * s + g * np.sin(tau)],
        [P([-f["Mu"]]), -f["Mw"] - f["Mwdot"] * s, s * s - f["Mq"] * s],
    ]
    (a, b, c), (dd, e, ff), (gg, h, i) = rows
    det = a * (e * i - ff * h) - b * (dd * i - ff * gg) + c * (dd * h - e * gg)
    return det.coef[::-1]  # highest power first


_general_model = jax.jit(jaxheli.longitudinal)  # given a trim: the rotor's general closed forms
_general_loads = jax.jit(jaxheli.model.wind_loads)


def test_symmetric_flight_path_equals_the_general_one(model):
    """``longitudinal(heli, flight)`` trims and differentiates with the rotor's symmetric-flight
    closed forms; handed the same trim, ``longitudinal`` takes the general ones. Both give the
    same model, and the trim balances the general force model too."""
    flight, m = model
    general = _general_model(HINGELESS, flight, m.trim)
    np.testing.assert_allclose(np.asarray(m.A), np.asarray(general.A), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.asarray(m.B), np.asarray(general.B), rtol=1e-12, atol=1e-12)
    force, moment, _, _ = _general_loads(HINGELESS, flight, m.trim.alpha, m.trim.controls)
    W = HINGELESS.mass.mass * jaxheli.model.G
    tau = flight.climb_angle
    residual = [
        float(force[0]) / W - np.sin(tau),
        float(force[2]) / W + np.cos(tau),
        float(moment[1]) / (W * HINGELESS.rotor.radius),
    ]
    np.testing.assert_allclose(residual, 0.0, atol=1e-9)


def test_quartic_expanded_by_hand_has_the_matrix_roots(model):
    flight, m = model
    coeffs = _quartic_by_hand(m.derivatives, flight)
    assert coeffs.size == 5 and coeffs[0] == pytest.approx(1.0)
    np.testing.assert_allclose(
        sorted_roots(np.roots(coeffs)),
        sorted_roots(jaxheli.roots(m.A)),
        rtol=1e-7,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        np.asarray(jaxheli.characteristic_polynomial(m.A)), coeffs, rtol=1e-9, atol=1e-12
    )


@pytest.mark.parametrize("shaft_tilt", [0.0, None], ids=["untilted", "preset"])
def test_hover_cubic_times_heave_subsidence_is_the_hover_quartic(shaft_tilt):
    """With an untilted shaft the hover trim is level and Xw, Zu, Zq, Mw vanish by symmetry,
    so the quartic is exactly (s - Zw) times the cubic. With the preset's 4 deg shaft tilt the
    body hangs nose-up and the heave couples weakly: the uncoupled cubic is then within 1%."""
    heli = HINGELESS
    if shaft_tilt is not None:
        heli = jaxheli.with_params(heli, {"rotor.shaft_tilt": shaft_tilt})
    m = _model(heli, jaxheli.Flight(speed=0.0))
    d = m.derivatives
    cubic = np.asarray(jaxheli.hover_cubic(d))
    quartic = np.polymul(cubic, [1.0, -float(d.Zw)])
    tol = 1e-7 if shaft_tilt is not None else 1e-2
    np.testing.assert_allclose(
        sorted_roots(np.roots(quartic)),
        sorted_roots(jaxheli.roots(m.A)),
        rtol=tol,
        atol=tol * 1e-2,
    )
    cubic_roots = np.asarray(jaxheli.polynomial_roots(jnp.asarray(cubic)))
    np.testing.assert_allclose(
        sorted_roots(cubic_roots),
        sorted_roots(np.roots(cubic)),
        rtol=1e-9,
    )
    # The hover oscillation is unstable (Bramwell 5.4): a complex pair with positive real part.
    assert np.any((cubic_roots.imag > 0) & (cubic_roots.real > 0))


def test_matrices_shapes_and_gravity_terms(model):
    flight, m = model
    assert m.A.shape == (4, 4) and m.B.shape == (4, 2)
    assert m.state_names == ("u", "w", "q", "theta") and m.input_names == ("B1", "theta0")
    np.testing.assert_allclose(float(m.A[0, 3]), -jaxheli.G * np.cos(float(flight.climb_angle)))
    np.testing.assert_allclose(np.asarray(m.A[3]), [0, 0, 1, 0])
    d = m.derivatives
    # Mwdot enters the pitch row through dw/dt (M^-1 of the descriptor form).
    np.testing.assert_allclose(float(m.A[2, 1]), float(d.Mw + d.Mwdot * d.Zw), rtol=1e-12)


# ---------------------------------------------------------------- Bramwell Fig. 5.12 trends
MUS = (0.2, 0.25, 0.3, 0.35)


@pytest.fixture(scope="module")
def fig512():
    no_tail = jaxheli.with_params(HINGELESS, {"tailplane.volume_ratio": 0.0})
    out = []
    for mu in MUS:
        flight = jaxheli.Flight.from_advance_ratio(HINGELESS, mu)
        out.append((_model(HINGELESS, flight), _model(no_tail, flight)))
    return out


def test_removing_tailplane_moves_least_stable_root_right(fig512):
    """Bramwell Fig. 5.12 (seed 000): the hingeless helicopter without tailplane has its least
    stable longitudinal root further right, over mu 0.2-0.35 (non-dimensional roots)."""
    for (with_tail, without), mu in zip(fig512, MUS, strict=True):
        lw = np.max(np.asarray(jaxheli.roots(with_tail.A_hat)).real)
        lo = np.max(np.asarray(jaxheli.roots(without.A_hat)).real)
        assert lo > lw + 0.1, mu
    # ... and more so as speed grows (the figure's root moves right with mu).
    lo = [np.max(np.asarray(jaxheli.roots(w.A_hat)).real) for _, w in fig512]
    assert np.all(np.diff(lo) > 0)


def test_tailplane_contributions_to_Mw_Mq_are_negative_and_grow_with_speed(fig512):
    dMw = np.array([float(a.derivatives.Mw - b.derivatives.Mw) for a, b in fig512])
    dMq = np.array([float(a.derivatives.Mq - b.derivatives.Mq) for a, b in fig512])
    assert np.all(dMw < 0) and np.all(dMq < 0)
    assert np.all(np.diff(dMw) < 0) and np.all(np.diff(dMq) < 0)
    # Without the tailplane a hingeless rotor makes Mw positive (Bramwell 5.3).
    assert all(float(b.derivatives.Mw) > 0 for _, b in fig512)
