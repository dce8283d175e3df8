"""Pitt-Peters quasi-static first-harmonic inflow (MODEL.md 4b): the gain matrix against its
published closed form, the solved inflow against its equations, gradients against central
differences (float64, finite at hover), and the hover Lu, Mv of a hingeless rotor against the
first-harmonic estimate."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli.model import rotor_loads
from jaxheli.model._inflow import (
    PITT_PETERS_SKEW,
    _pitt_peters_residual,
    pitt_peters_gains,
    solve_pitt_peters,
)
from jaxheli.model._rotor import _pitt_peters_loads
from jaxheli.pytree import replace

CHI_DEG = (0.0, 15.0, 30.0, 60.0, 85.0)


def _published(chi, VT, V):
    """Peters and HaQuang (1988) L with V^-1, forcing (C_T, C_L, C_M), roll right and nose up
    positive, written with the disc angle sin(alpha) = cos(chi): the blade lift's own moments
    are C_s = -C_L, C_c = -C_M (lift on the advancing, starboard side rolls to port; lift at
    the rear, psi = 0, pitches nose down)."""
    sin_a = np.cos(chi)
    X = np.sqrt((1.0 - sin_a) / (1.0 + sin_a))
    k = 15.0 * np.pi / 64.0
    L = np.array(
        [
            [0.5, 0.0, k * X],
            [0.0, -4.0 / (1.0 + sin_a), 0.0],
            [k * X, 0.0, -4.0 * sin_a / (1.0 + sin_a)],
        ]
    )
    return L @ np.diag([1.0 / VT, 1.0 / V, 1.0 / V]) @ np.diag([1.0, -1.0, -1.0])


@pytest.mark.parametrize("chi_deg", CHI_DEG)
def test_gain_matrix_is_the_published_closed_form(chi_deg):
    chi = np.radians(chi_deg)
    VT, lam_i = 0.06, 0.045
    lam, mu = VT * np.cos(chi), VT * np.sin(chi)
    V = (mu**2 + lam * (lam + lam_i)) / VT
    G = np.asarray(pitt_peters_gains(mu, 0.0, lam, lam_i))
    np.testing.assert_allclose(G, _published(chi, VT, V), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("beta_deg", (30.0, 90.0, 200.0))
def test_gain_matrix_turns_with_the_wind(beta_deg):
    """The wind at azimuth beta in the disc (mux, muy) = mu (cos, sin) beta: the harmonic
    (cos, sin) block is the wind-along-x gain turned by -beta."""
    b = np.radians(beta_deg)
    mu, lam, lam_i = 0.05, 0.03, 0.035
    G0 = np.asarray(pitt_peters_gains(mu, 0.0, lam, lam_i))
    G = np.asarray(pitt_peters_gains(mu * np.cos(b), mu * np.sin(b), lam, lam_i))
    P = np.array([[np.cos(-b), -np.sin(-b)], [np.sin(-b), np.cos(-b)]])  # on (c, s)
    cs = [2, 1]  # (c, s) positions in (0, s, c)
    np.testing.assert_allclose(G[np.ix_(cs, cs)], P @ G0[np.ix_(cs, cs)] @ P.T, atol=1e-12)
    np.testing.assert_allclose(G[0, cs], G0[0, cs] @ P.T, atol=1e-12)
    np.testing.assert_allclose(G[cs, 0], P @ G0[cs, 0], atol=1e-12)
    assert G[0, 0] == pytest.approx(G0[0, 0], rel=1e-14)


def test_hover_gain_is_momentum_theory():
    """Hover, lambda = lambda_i: lambda_0 = C_T/(2 lambda), lambda_s,c = C_s,c / lambda (the
    mass flow 2 lambda of the moment rows), and the skew coefficient is 15 pi/64."""
    lam = 0.05
    G = np.asarray(pitt_peters_gains(0.0, 0.0, lam, lam))
    np.testing.assert_allclose(G, np.diag([0.5 / lam, 1.0 / lam, 1.0 / lam]), atol=1e-14)
    assert PITT_PETERS_SKEW == pytest.approx(15.0 * np.pi / 64.0)


HELI = jaxheli.presets.load("generic_hingeless")
PP = replace(HELI.rotor, inflow="pitt_peters")
CONTROLS = jnp.array([0.16, 0.01, -0.02])


def _loads(rotor, z):
    """Rotor outputs at hub velocity z[0:3] (m/s), rates z[3:6] (rad/s), controls z[6:9]."""
    out = rotor_loads(rotor, 1.225, z[0:3], z[3:6], z[6:9])
    return jnp.concatenate([out.force, out.hub_moment, jnp.stack([out.a1, out.b1, out.lambda_i])])


_pp = jax.jit(lambda z: _loads(PP, z))
_pp_jac = jax.jit(jax.jacfwd(lambda z: _loads(PP, z)))


def _point(speed):
    return jnp.concatenate([jnp.array([speed, 0.5, 1.0, 0.02, -0.03, 0.05]), CONTROLS])


@pytest.mark.parametrize("speed", [0.0, 20.0], ids=["hover", "20mps"])
def test_solved_inflow_satisfies_its_equations(speed):
    """At the solve's inflow, (lambda_0, lambda_s, lambda_c) = G (C_T, C_s, C_c) with the
    loads of the flapping solved with it."""
    r = PP
    tip = float(r.omega * r.radius)
    z = np.asarray(_point(speed))
    # hover and flight without rates or yaw: the inputs of rotor_loads in its own terms
    mux, muy, muz = z[0] / tip, z[1] / tip, z[2] / tip
    p, q = z[3] / float(r.omega), z[4] / float(r.omega)
    th0, A1, B1 = CONTROLS
    gamma, nu2 = r.lock_number(1.225), 1.0 + r.flap_stiffness_ratio
    params = (mux, muy, p, q, th0, r.twist, A1, B1, gamma, nu2, r.lift_slope * r.solidity, muz)

    x0 = jnp.array([0.05, 0.0, 0.0])
    x = np.asarray(solve_pitt_peters(_pitt_peters_loads, params, mux, muy, muz, x0))
    C = np.asarray(jnp.stack(_pitt_peters_loads(jnp.asarray(x), params)))
    G = np.asarray(pitt_peters_gains(mux, muy, x[0] - muz, x[0]))
    np.testing.assert_allclose(x, G @ C, rtol=1e-9, atol=1e-12)
    res = _pitt_peters_residual(_pitt_peters_loads)(jnp.asarray(x), (params, mux, muy, muz))
    assert float(jnp.max(jnp.abs(res))) < 1e-12


def test_axisymmetric_hover_is_the_uniform_inflow():
    """No moments, no skew: Pitt-Peters' mean row is Glauert's momentum equation."""
    z = jnp.zeros(9).at[6].set(0.16)
    a = np.asarray(_loads(HELI.rotor, z))
    b = np.asarray(_pp(z))
    np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("speed", [0.0, 20.0], ids=["hover", "20mps"])
def test_gradients_against_central_differences(speed):
    z = _point(speed)
    J = np.asarray(_pp_jac(z))
    assert np.all(np.isfinite(J))
    f0 = np.asarray(_pp(z))
    for j in range(9):
        h = 1e-6 * max(abs(float(z[j])), 1.0)
        e = jnp.zeros(9).at[j].set(h)
        fd = (np.asarray(_pp(z + e)) - np.asarray(_pp(z - e))) / (2 * h)
        # relative to the output's size or its change over a unit of the input, whichever
        # is larger (a small hub moment can have a large slope)
        scale = np.maximum(np.maximum(np.abs(f0), np.abs(fd) * max(abs(float(z[j])), 1.0)), 1e-3)
        err = np.abs(J[:, j] - fd) * max(abs(float(z[j])), 1.0) / scale
        assert err.max() < 1e-6, j


def test_gradients_finite_at_an_exact_hover():
    z = jnp.zeros(9).at[6].set(0.16)
    assert np.all(np.isfinite(np.asarray(_pp_jac(z))))
    g = jax.grad(lambda k: _loads(replace(PP, hub_stiffness=k), z)[4])(PP.hub_stiffness)
    assert np.isfinite(float(g))


@pytest.mark.parametrize("preset", ["generic_hingeless", "bo105", "lynx"])
def test_hover_lu_and_mv_against_the_first_harmonic_estimate(preset):
    """MODEL.md 4b: in hover a speed u skews the wake, lambda_c = (15 pi/64) u/(Omega R), and
    the flapping answers as to a pitch rate with the Lock number lowered by the inflow's
    moment feedback, gamma* = gamma/(1 + a s/(16 lambda_0)):
    ``db1/du = da1/dv = (15 pi/64)/((1 + S*^2) Omega R)``, ``S* = 8 (lambda_beta^2 - 1)/gamma*``;
    the hub moment (b/2) I_beta Omega^2 (lambda_beta^2 - 1) per rad of tilt makes L_u and M_v
    (the rotor alone, its hub at the CG). The remainder is the uniform inflow's own
    coning-driven flapping (Bramwell's, tens of times smaller for these rotors): 15%."""
    rotor = replace(jaxheli.presets.load(preset).rotor, inflow="pitt_peters")
    z = jnp.zeros(9).at[6].set(0.15)

    def moments(v):
        out = rotor_loads(rotor, 1.225, v, jnp.zeros(3), z[6:9])
        return out.hub_moment[:2], out

    J, out = jax.jacfwd(moments, has_aux=True)(jnp.zeros(3))
    gamma = float(rotor.lock_number(1.225))
    lam0 = float(out.lambda_i)
    S_star = (
        8.0
        * float(rotor.flap_stiffness_ratio)
        / gamma
        * (1.0 + float(rotor.lift_slope * rotor.solidity) / (16.0 * lam0))
    )
    d = rotor.direction
    want = (
        d
        * float(rotor.hub_moment_stiffness)
        * PITT_PETERS_SKEW
        / ((1.0 + S_star**2) * float(rotor.omega * rotor.radius))
    )
    L_u, M_v = float(J[0, 0]), float(J[1, 1])
    assert L_u == pytest.approx(want, rel=0.15)
    assert M_v == pytest.approx(want, rel=0.15)
    # Uniform inflow: the same rotor's are an order of magnitude smaller.
    uniform = replace(rotor, inflow="uniform")
    u = jax.jacfwd(lambda v: rotor_loads(uniform, 1.225, v, jnp.zeros(3), z[6:9]).hub_moment[:2])(
        jnp.zeros(3)
    )
    assert abs(float(u[0, 0])) < 0.2 * abs(L_u) and abs(float(u[1, 1])) < 0.2 * abs(M_v)


def test_inflow_is_a_static_field_read_from_toml(tmp_path):
    heli = jaxheli.presets.load("bo105")
    path = tmp_path / "pp.toml"
    replace(heli, rotor=replace(heli.rotor, inflow="pitt_peters")).to_toml(path)
    assert jaxheli.Helicopter.from_toml(path).rotor.inflow == "pitt_peters"
    assert heli.rotor.inflow == "uniform"
    text = path.read_text().replace('inflow = "pitt_peters"', 'inflow = "vortex"')
    path.write_text(text)
    with pytest.raises(ValueError, match="rotor.inflow"):
        jaxheli.Helicopter.from_toml(path)


def test_flap_state_model_refuses_pitt_peters():
    heli = replace(HELI, rotor=PP)
    with pytest.raises(ValueError, match="uniform inflow only"):
        jaxheli.linear.coupled_with_flapping(heli, jaxheli.Flight(speed=10.0))


# ------------------------------------------------------------------------ dynamic inflow
@pytest.fixture(scope="module")
def inflow_models():
    heli = replace(HELI, rotor=PP)
    flight = jaxheli.Flight(speed=20.0)
    t = jax.jit(jaxheli.trim)(heli, flight)
    quasi = jax.jit(jaxheli.linear.coupled)(heli, flight, t)
    dyn = jax.jit(jaxheli.linear.coupled_with_inflow)
    return quasi, [dyn(heli, flight, t, time_scale=eps) for eps in (1.0, 1e-2, 1e-4)]


def test_residualised_inflow_states_give_the_quasi_static_model(inflow_models):
    quasi, (dyn, *_) = inflow_models
    A_r, B_r = jaxheli.linear.residualise(dyn.A, dyn.B, dyn.n_rigid)
    np.testing.assert_allclose(A_r, quasi.A, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(B_r, quasi.B, rtol=1e-7, atol=1e-8)
    assert dyn.state_names[-3:] == ("lambda_0", "lambda_s", "lambda_c")


def test_fast_inflow_limit_recovers_the_quasi_static_roots(inflow_models):
    """As the inflow time constant goes to zero, the 8 body roots converge to the quasi-static
    model's (the error shrinks with epsilon) and the inflow roots run off to -infinity."""
    quasi, dyns = inflow_models
    ref = np.sort_complex(np.linalg.eigvals(np.asarray(quasi.A)))
    errs = []
    for m in dyns:
        lam = np.linalg.eigvals(np.asarray(m.A))
        body = lam[np.argsort(np.abs(lam))][:8]
        errs.append(np.max(np.abs(np.sort_complex(body) - ref)))
        assert np.all(np.sort(np.abs(lam))[8:] > np.sort(np.abs(lam))[7])
    assert errs[2] < errs[1] < errs[0]
    assert errs[2] < 1e-4
