"""Lateral trim, lateral and coupled models (Bramwell 5.6; MODEL.md 1-3, 5, 9)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _helpers import sorted_roots

import jaxheli
from jaxheli.linear import body_derivatives, coupled, coupled_matrices, lateral
from jaxheli.model import rotate_derivatives
from jaxheli.pytree import replace

HOVER = jaxheli.Flight(speed=0.0)
_trim = jax.jit(jaxheli.trim)
_lateral = jax.jit(lateral, static_argnames="heading")
_coupled = jax.jit(coupled, static_argnames="heading")
_longitudinal = jax.jit(jaxheli.longitudinal)
_body = jax.jit(body_derivatives)


@pytest.mark.parametrize("preset", jaxheli.presets.names())
@pytest.mark.parametrize("speed", [0.0, 40.0])
def test_full_trim_balances_all_six_equations(preset, speed):
    heli = jaxheli.presets.load(preset)
    t = _trim(heli, jaxheli.Flight(speed=speed))
    assert bool(t.converged) and float(t.residual) < 1e-9
    # Tail rotor balances the torque: pedal is positive; bank opposes the tail-rotor side
    # force (to port for an anticlockwise main rotor, as the UH-60A's -2.3 deg at 1 kt).
    assert float(t.theta_t) > 0.0
    assert float(t.bank_angle) < 0.0


def test_rotation_direction_mirrors_the_lateral_trim():
    heli = jaxheli.presets.load("generic_hingeless")
    mirror = replace(heli, rotor=replace(heli.rotor, direction=-1))
    for speed in (0.0, 40.0):
        a, b = _trim(heli, jaxheli.Flight(speed=speed)), _trim(mirror, jaxheli.Flight(speed=speed))
        for name in ("theta0", "B1", "A1", "theta_t", "alpha", "a1", "b1"):
            assert float(getattr(b, name)) == pytest.approx(float(getattr(a, name)), abs=1e-12)
        assert float(b.bank_angle) == pytest.approx(-float(a.bank_angle), abs=1e-12)


def test_bo105_hover_trim_against_cr3144_case29():
    """CR-3144 case 29 (../shared/reference/bo105_config.md, second-hand): pitch 2.64 deg,
    bank -2.97 deg. The preset's hub height, fin and tail-rotor solidity are assumed, so this is
    a 1-degree check of attitude, not a validation."""
    t = _trim(jaxheli.presets.load("bo105"), HOVER)
    assert np.degrees(float(t.pitch_attitude)) == pytest.approx(2.64, abs=1.0)
    assert np.degrees(float(t.roll_attitude)) == pytest.approx(-2.97, abs=1.0)


def test_uh60a_hover_lateral_derivatives_against_genhel():
    """GENHEL hover Lp, Nr, Yv, Nv (../shared/reference/uh60a.md): body axes, force
    derivatives per unit mass, moments per unit inertia. We compare the plain (not Ixz-primed)
    body-axis values: the table is described as moment derivatives per unit inertia, and
    with Ixz/Ixx = 0.3 priming would change Nr by 30%, which the numbers do not show. Second-hand
    data and a quasi-static uniform-inflow model: a 25% check."""
    heli = jaxheli.presets.load("uh60a")
    d = _body(heli, HOVER, _trim(heli, HOVER))
    m, J = heli.mass.mass, d.J
    got = {
        "Lp": float(d.Mo[0, 3] / J[0, 0]),
        "Nr": float(d.Mo[2, 5] / J[2, 2]),
        "Yv": float(d.F[1, 1] / m),
        "Nv": float(d.Mo[2, 1] / J[2, 2]),
    }
    published = {"Lp": -3.3484, "Nr": -0.2879, "Yv": -0.0465, "Nv": 0.0266}
    for name, want in published.items():
        assert got[name] == pytest.approx(want, rel=0.25), name


@pytest.mark.parametrize("preset", jaxheli.presets.names())
def test_hover_roll_damping_hub_moment_part_matches_formula(preset):
    """MODEL.md 9 Lp with the hub at the CG (the formula's thrust-tilt term assumes the rotor
    force normal to the tip-path plane; see tests/test_hover.py for why that part differs)."""
    heli = jaxheli.with_params(jaxheli.presets.load(preset), {"rotor.hub_height": 0.0})
    d = _lateral(heli, HOVER).derivatives
    r = heli.rotor
    gamma = float(r.lock_number(HOVER.density))
    ratio = float(r.flap_stiffness_ratio)
    S = 8.0 * ratio / gamma
    want = (
        -(16.0 / (gamma * r.omega))
        * (1 + ratio / 2)
        / (1 + S**2)
        * float(r.hub_moment_stiffness)
        / float(d.Ixx)
    )
    # The main rotor is not alone in Lp: the fin and tail rotor add a little through their
    # heights (measured < 0.5% on the presets).
    assert float(d.Lp) == pytest.approx(want, rel=0.02)


@pytest.fixture(scope="module", params=[0.0, 40.0], ids=["hover", "40mps"])
def coupled_case(request):
    heli = jaxheli.presets.load("generic_hingeless")
    flight = jaxheli.Flight(speed=request.param)
    return heli, flight, _coupled(heli, flight)


def test_coupled_without_cross_coupling_is_the_union(coupled_case):
    """Cross-coupling derivatives and the trim bank forced to zero: the coupled body-axis
    model's roots are the longitudinal and lateral (wind-axis) models' roots."""
    heli, flight, cm = coupled_case
    d = cm.derivatives
    lon, lat = np.array([0, 2, 4]), np.array([1, 3, 5])  # (u w q), (v p r) in (u v w p q r)
    F = d.F.at[np.array([0, 2])[:, None], lat].set(0.0).at[1, lon].set(0.0)
    Mo = d.Mo.at[1, lat].set(0.0).at[np.array([0, 2])[:, None], lon].set(0.0)
    A, _ = coupled_matrices(
        d._replace(F=F, Mo=Mo), cm.trim.alpha + flight.climb_angle, 0.0, heading=False
    )
    level = cm.trim._replace(bank_angle=0.0 * cm.trim.bank_angle)
    union = np.concatenate(
        [
            np.asarray(jaxheli.roots(_longitudinal(heli, flight, level).A)),
            np.asarray(jaxheli.roots(_lateral(heli, flight, level, heading=False).A)),
        ]
    )
    np.testing.assert_allclose(sorted_roots(jaxheli.roots(A)), sorted_roots(union), atol=1e-9)
    # And the cross-coupling matters for a hingeless rotor: the full model's roots differ.
    assert np.max(np.abs(sorted_roots(jaxheli.roots(cm.A)) - sorted_roots(union))) > 1e-3


def test_body_derivatives_are_rotated_wind_derivatives(coupled_case):
    heli, flight, cm = coupled_case
    t = cm.trim

    def loads(z):
        f, m, _, _ = jaxheli.wind_loads(heli, flight, t.alpha, t.controls, z)
        return jnp.concatenate([f, m])

    D_wind = jax.jacfwd(loads)(jnp.zeros(6))
    D_body = jnp.concatenate([cm.derivatives.F, cm.derivatives.Mo])
    np.testing.assert_allclose(rotate_derivatives(D_wind, t.alpha), D_body, atol=1e-8)
    np.testing.assert_allclose(rotate_derivatives(D_body, -t.alpha), D_wind, atol=1e-8)


@pytest.mark.parametrize("speed", [0.0, 40.0])
def test_lateral_nondimensional_roots_are_t_hat_times_dimensional(speed):
    lm = _lateral(jaxheli.presets.load("bo105"), jaxheli.Flight(speed=speed))
    np.testing.assert_allclose(
        sorted_roots(jaxheli.roots(lm.A_hat)),
        sorted_roots(np.asarray(jaxheli.roots(lm.A)) * float(lm.t_hat)),
        atol=1e-10,
    )


def _lateral_determinant_by_hand(d, flight, bank):
    """Bramwell's stick-fixed determinant (5.6.2) in dimensional form, per unit mass/inertia:
    rows (Y, L, N), columns (v, phi, psi) with p = s phi, r = s psi; expanded with polynomial
    arithmetic."""
    P = np.polynomial.polynomial.Polynomial
    s = P([0, 1])
    f = {k: float(v) for k, v in d._asdict().items()}
    g, V, tau = jaxheli.G, float(flight.speed), float(flight.climb_angle)
    eL, eN = f["Ixz"] / f["Ixx"], f["Ixz"] / f["Izz"]
    a = [
        [s - f["Yv"], -f["Yp"] * s - g * np.cos(tau) * np.cos(bank),
         (V - f["Yr"]) * s - g * np.sin(tau)],
        [P([-f["Lv"]]), s * s - f["Lp"] * s, -eL * s * s - f["Lr"] * s],
        [P([-f["Nv"]]), -eN * s * s - f["Np"] * s, s * s - f["Nr"] * s],
    ]  # fmt: skip
    det = (
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    )
    return det.coef[::-1] / det.coef[-1]


@pytest.mark.parametrize("climb", [0.0, 0.08])
def test_bramwell_lateral_determinant_has_the_matrix_roots(climb):
    flight = jaxheli.Flight(speed=30.0, climb_angle=climb)
    lm = _lateral(jaxheli.presets.load("uh60a"), flight)
    coeffs = _lateral_determinant_by_hand(lm.derivatives, flight, float(lm.trim.bank_angle))
    assert coeffs.size == 6  # quintic: (v, phi, psi) with two second-order rows
    np.testing.assert_allclose(
        sorted_roots(np.roots(coeffs)), sorted_roots(jaxheli.roots(lm.A)), atol=1e-7
    )


# ------------------------------------------------------------------------------ gradients
PARAMS = ("rotor.hub_stiffness", "fin.area", "tail_rotor.arm")
BASE = jaxheli.presets.load("generic_hingeless")


def _roots_of(p):
    heli = jaxheli.with_params(BASE, dict(zip(PARAMS, p[:3], strict=True)))
    flight = jaxheli.Flight(speed=p[3])
    t = jaxheli.trim(heli, flight)
    lat = jaxheli.roots(lateral(heli, flight, t, heading=False).A)
    cpl = jaxheli.roots(coupled(heli, flight, t).A)
    both = jnp.concatenate([lat, cpl])
    return jnp.concatenate([both.real, both.imag, jaxheli.damping_ratio(both)])


_roots_jit = jax.jit(_roots_of)
_roots_jac = jax.jit(jax.jacfwd(_roots_of))


@pytest.mark.parametrize("speed", [0.0, 40.0], ids=["hover", "40mps"])
def test_lateral_and_coupled_root_gradients_match_finite_differences(speed):
    p = jnp.array(
        [float(BASE.rotor.hub_stiffness), float(BASE.fin.area), float(BASE.tail_rotor.arm), speed]
    )
    J = np.asarray(_roots_jac(p))
    assert np.all(np.isfinite(J))
    f = np.asarray(_roots_jit(p))
    scale_out = np.maximum(np.abs(f), 1e-3)[:, None]
    for j in range(4):
        h = 1e-6 * max(abs(float(p[j])), 1.0)
        e = jnp.zeros(4).at[j].set(h)
        fd = (np.asarray(_roots_jit(p + e)) - np.asarray(_roots_jit(p - e))) / (2 * h)
        err = np.abs(J[:, j] - fd) * max(abs(float(p[j])), 1.0) / scale_out[:, 0]
        assert err.max() < 1e-5, (PARAMS + ("speed",))[j]
