"""Flap (tip-path-plane) dynamics as states of the coupled model.

Closed forms against an exact quadrature of the time-varying blade-element integrals, the
quasi-static limit against :func:`jaxheli.model.flapping` and :func:`jaxheli.model.rotor_loads`,
the 14-state model against :func:`jaxheli.linear.coupled` (residualisation, fast-flapping
limit), the flap modes against the textbook isolated-rotor roots, and root gradients with
respect to the hub stiffness against central differences. Float64.
"""

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _helpers import relative_match_error, sorted_roots

import jaxheli
from jaxheli.linear import coupled, coupled_with_flapping, flapping_matrices, residualise
from jaxheli.model import _flap_dynamics_closed_form as fcf
from jaxheli.model import (
    body_loads,
    body_loads_with_flapping,
    flap_ode,
    flapping,
    hover_flap_modes,
    rotor_loads,
    rotor_loads_with_flapping,
)
from jaxheli.pytree import replace

BASE = jaxheli.presets.load("generic_hingeless")
K0 = float(BASE.rotor.hub_stiffness)

# ------------------------------------------------------------------ closed forms, quadrature
# 4-point Gauss-Legendre in r (exact to degree 7) and 16 points in psi (exact to harmonic 15);
# the integrands are of degree <= 5 in r and in psi.
_X, _W = np.polynomial.legendre.leggauss(4)
R = jnp.asarray(0.5 * (_X + 1.0))[:, None]
W = jnp.asarray(0.5 * _W)[:, None]
PSI = jnp.asarray(2 * np.pi * np.arange(16) / 16)


def _mean(f):
    return jnp.sum(f * W) / PSI.size


def _reference(args, x, xp, xpp, hub_acc):
    """Flap-equation projections, thrust and in-plane integrals by quadrature, with beta' and
    beta'' from automatic differentiation of ``beta(psi)`` with locally quadratic multiblade
    coordinates (independent of the product-rule algebra of the derivation)."""
    mux, muy, lam, p, q, th0, tw, A1, B1, gamma, nu2, dla = args
    pd, qd = hub_acc

    def beta_of(psi, psi0):
        a = x + xp * (psi - psi0) + 0.5 * xpp * (psi - psi0) ** 2
        return a[0] - a[1] * jnp.cos(psi) - a[2] * jnp.sin(psi)

    d1 = jax.vmap(jax.grad(beta_of), (0, 0))(PSI, PSI)
    d2 = jax.vmap(jax.grad(jax.grad(beta_of)), (0, 0))(PSI, PSI)
    beta = jax.vmap(beta_of)(PSI, PSI)
    C, S = jnp.cos(PSI), jnp.sin(PSI)
    uT = R + mux * S + muy * C
    uR = -mux * C + muy * S
    theta = th0 + tw * R - A1 * C - B1 * S
    uP = lam + R * d1 - beta * uR - R * (p * S + q * C)
    fL = uT**2 * theta - uT * uP
    f_in = uT * theta * uP - uP**2 + dla * uT**2
    MF = jnp.sum(0.5 * R * fL * W, axis=0)  # (1/2) int r f_L dr at each psi
    res = d2 + nu2 * beta - gamma * MF - 2 * (p * C - q * S) - (pd * S + qd * C)
    rows = jnp.stack([jnp.mean(res * w) for w in (1.0, -2 * C, -2 * S)])
    loads = jnp.stack(
        [_mean(fL * beta * C - f_in * S), _mean(-fL * beta * S - f_in * C), _mean(R * f_in)]
    )
    return rows, _mean(fL), loads


def _random_case(seed):
    rng = np.random.default_rng(seed)
    args = (
        rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.2), rng.uniform(-0.05, 0.1),
        rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0, 0.3),
        rng.uniform(-0.3, 0), *rng.uniform(-0.1, 0.1, 2), rng.uniform(4, 10),
        rng.uniform(1, 1.4), rng.uniform(0, 0.003),
    )  # fmt: skip
    x, xp, xpp = (jnp.asarray(rng.uniform(-0.1, 0.1, 3)) for _ in range(3))
    return args, x, xp, xpp, tuple(rng.uniform(-0.02, 0.02, 2))


@jax.jit
def _closed(args, x, xp, xpp, hub_acc):
    mux, muy, lam, p, q, th0, tw, A1, B1, gamma, nu2, dla = args
    C, K, E, f0, f_lam = flap_ode((mux, muy), (p, q), (th0, A1, B1), tw, gamma, nu2)
    rows = xpp + C @ xp + K @ x - f0 - f_lam * lam - E @ jnp.stack(hub_acc)
    T0, T_lam, *T_x = fcf.thrust_terms(mux, muy, p, q, th0, tw, A1, B1)
    T = T0 + T_lam * lam + jnp.dot(jnp.stack(T_x[:3]), x) + jnp.dot(jnp.stack(T_x[3:]), xp)
    loads = fcf.inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, *x, *xp, dla)
    return rows, T, jnp.stack(loads)


@pytest.mark.parametrize("seed", range(4))
def test_closed_forms_match_exact_quadrature(seed):
    case = _random_case(seed)
    rows_ref, T_ref, loads_ref = jax.jit(_reference)(*case)
    rows, T, loads = _closed(*case)
    np.testing.assert_allclose(rows, rows_ref, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(T, T_ref, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(loads, loads_ref, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("seed", range(4))
def test_quasi_static_limit_is_the_harmonic_balance(seed):
    """x' = x'' = 0: the flap ODE's equilibrium K^-1 (f0 + f_lam lambda) is rotor.flapping's."""
    args, *_ = _random_case(seed)
    mux, muy, lam, p, q, th0, tw, A1, B1, gamma, nu2, _ = args
    C, K, E, f0, f_lam = flap_ode((mux, muy), (p, q), (th0, A1, B1), tw, gamma, nu2)
    g0, g_lam = flapping((mux, muy), (p, q), (th0, A1, B1), tw, gamma, nu2)
    np.testing.assert_allclose(
        jnp.linalg.solve(K, f0 + f_lam * lam), g0 + lam * g_lam, rtol=1e-12, atol=1e-14
    )


def _rotor_case(seed, direction):
    rng = np.random.default_rng(100 + seed)
    rotor = replace(BASE.rotor, direction=direction)
    v_hub = jnp.asarray([rng.uniform(-5, 60), rng.uniform(-8, 8), rng.uniform(-4, 4)])
    omega = jnp.asarray(rng.uniform(-0.5, 0.5, 3))
    controls = jnp.asarray([rng.uniform(0.1, 0.3), *rng.uniform(-0.1, 0.1, 2)])
    return rotor, v_hub, omega, controls, rng


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("seed", range(2))
def test_rotor_loads_at_quasi_static_flapping_are_rotor_loads(seed, direction):
    rotor, v_hub, omega, controls, _ = _rotor_case(seed, direction)
    ref = rotor_loads(rotor, 1.1, v_hub, omega, controls)
    x = jnp.stack([ref.a0, ref.a1, ref.b1])
    out = rotor_loads_with_flapping(
        rotor, 1.1, v_hub, omega, controls, x, jnp.zeros(3), jnp.zeros(3)
    )
    for name in ("force", "hub_moment", "lambda_i", "thrust", "torque", "C_T"):
        np.testing.assert_allclose(getattr(out.loads, name), getattr(ref, name), rtol=1e-11)
    scale = float(rotor.omega) ** 2 * float(jnp.max(jnp.abs(x)))
    assert float(jnp.max(jnp.abs(out.flap_acceleration))) < 1e-11 * scale


@pytest.mark.parametrize("seed", range(2))
def test_clockwise_rotor_is_the_mirror_image(seed):
    """Rotation direction: a clockwise rotor with (v_y, p, r, pdot) gives the anticlockwise
    one's flap acceleration and mirrored loads, flapping in each rotor's own convention."""
    acw, v_hub, omega, controls, rng = _rotor_case(seed, 1)
    cw = replace(acw, direction=-1)
    x, xdot = jnp.asarray(rng.uniform(-0.05, 0.05, 3)), jnp.asarray(rng.uniform(-2, 2, 3))
    omega_dot = jnp.asarray(rng.uniform(-3, 3, 3))
    flip = jnp.asarray([1.0, -1.0, 1.0])  # mirror in the x-z plane: polar vectors
    a = rotor_loads_with_flapping(acw, 1.1, v_hub, omega, controls, x, xdot, omega_dot)
    b = rotor_loads_with_flapping(
        cw, 1.1, flip * v_hub, -flip * omega, controls, x, xdot, -flip * omega_dot
    )
    np.testing.assert_allclose(b.flap_acceleration, a.flap_acceleration, rtol=1e-12)
    np.testing.assert_allclose(b.loads.force, flip * a.loads.force, rtol=1e-12)
    np.testing.assert_allclose(b.loads.hub_moment, -flip * a.loads.hub_moment, rtol=1e-12)


def test_body_loads_at_the_trim_are_the_quasi_static_body_loads():
    flight = jaxheli.Flight(speed=40.0)
    t = _case(40.0)[0].trim
    vel = jaxheli.model.pitch_rotation(t.alpha) @ jnp.asarray([40.0, 0.0, 0.0])
    omega = jnp.asarray([0.02, -0.03, 0.01])
    ref = jax.jit(body_loads)(BASE, flight.density, vel, omega, t.controls)
    x = jnp.stack([ref.rotor.a0, ref.rotor.a1, ref.rotor.b1])
    out, xdd = jax.jit(body_loads_with_flapping)(
        BASE, flight.density, vel, omega, t.controls, x, jnp.zeros(3)
    )
    np.testing.assert_allclose(out.force, ref.force, rtol=1e-11, atol=1e-8)
    np.testing.assert_allclose(out.moment, ref.moment, rtol=1e-11, atol=1e-7)
    assert float(jnp.max(jnp.abs(xdd))) < 1e-9


# ------------------------------------------------------------------------ the 14-state model
def _linearise(k, speed, hub_acceleration, time_scale):
    """Trim, the flapping model and its roots (with their derivative with respect to the hub
    stiffness, forward mode through the trim), and the quasi-static coupled model."""
    flight = jaxheli.Flight(speed=speed)

    def lin(kk):
        heli = jaxheli.with_params(BASE, {"rotor.hub_stiffness": kk})
        t = jaxheli.trim(heli, flight)
        m = coupled_with_flapping(
            heli, flight, t, hub_acceleration=hub_acceleration, time_scale=time_scale
        )
        ev = jaxheli.roots(m.A)
        return (m, t), jnp.concatenate([ev.real, ev.imag])

    ((m, t), ev), (_, dev) = jax.jvp(lin, (k,), (jnp.ones_like(k),))
    heli = jaxheli.with_params(BASE, {"rotor.hub_stiffness": k})
    return m, coupled(heli, flight, t), ev, dev


# One compiled program serves every model-level test (hover and forward flight, both options,
# all time scales, the finite differences); it is large and runs in milliseconds, so XLA's
# backend optimisation is not worth its compile time.
_linearise_jit = jax.jit(_linearise, compiler_options={"xla_backend_optimization_level": 0})


@cache
def _case(speed, hub_acceleration=True, time_scale=1.0, k=K0):
    out = _linearise_jit(jnp.asarray(k), jnp.asarray(speed), hub_acceleration, time_scale)
    return jax.tree_util.tree_map(np.asarray, out)


def _roots(A):
    return np.asarray(jaxheli.roots(jnp.asarray(A)))


@pytest.mark.parametrize("speed", [0.0, 40.0], ids=["hover", "40mps"])
def test_residualised_flap_states_give_the_quasi_static_coupled_model(speed):
    """Quasi-steady elimination of the flap states (no hub-acceleration forcing) is exactly
    jaxheli.coupled: same A, B and roots."""
    m, c, _, _ = _case(speed, hub_acceleration=False)
    assert bool(m.trim.converged)
    assert m.A.shape == (14, 14) and m.B.shape == (14, 4)
    assert float(np.max(np.abs(m.flap_residual))) < 1e-6  # rad/s^2, at the trim
    A_r, B_r = residualise(jnp.asarray(m.A), jnp.asarray(m.B), 8)
    np.testing.assert_allclose(A_r, c.A, rtol=0, atol=1e-10 * np.abs(c.A).max())
    np.testing.assert_allclose(B_r, c.B, rtol=0, atol=1e-10 * np.abs(c.B).max())
    np.testing.assert_allclose(
        sorted_roots(_roots(A_r)), sorted_roots(_roots(c.A)), rtol=0, atol=1e-8
    )
    np.testing.assert_allclose(m.derivatives.Mwdot, c.derivatives.Mwdot, rtol=1e-10, atol=1e-14)
    if speed > 0:
        assert abs(float(c.derivatives.Mwdot)) > 1e-3  # the downwash lag is exercised
    # The flap states really couple: frozen flapping is far from the quasi-static model.
    assert relative_match_error(_roots(m.A[:8, :8]), _roots(c.A)) > 0.1


@pytest.mark.parametrize("hub_acceleration", [False, True])
@pytest.mark.parametrize("speed", [0.0, 40.0], ids=["hover", "40mps"])
def test_fast_flapping_limit_recovers_the_quasi_static_roots(speed, hub_acceleration):
    """time_scale epsilon -> 0: the 8 body roots tend to jaxheli.coupled's, linearly in eps."""
    want = _roots(_case(speed)[1].A)
    errors = []
    for eps in (1.0, 1e-2, 1e-3):
        ev = _roots(_case(speed, hub_acceleration, eps)[0].A)
        body = ev[np.argsort(np.abs(ev))[:8]]
        errors.append(relative_match_error(body, want))
        if eps < 1:
            assert np.abs(ev).max() > 0.5 * float(BASE.rotor.omega) / eps  # flap roots move out
    assert errors[0] > 0.1  # at the physical time scale flapping matters
    assert errors[2] < 2e-3
    assert 5.0 < errors[1] / errors[2] < 20.0  # first order in epsilon


def test_isolated_rotor_hover_flap_modes_are_the_textbook_roots():
    """Fuselage held, hover: regressing and advancing modes -gamma Omega/16 + i |nu_d -+ 1| Omega
    exactly; the coning mode with the quasi-static inflow's lift deficiency in its damping."""
    m, _, _, _ = _case(0.0)
    ev = _roots(m.rotor_A)
    regressing, advancing, coning = (complex(z) for z in hover_flap_modes(BASE.rotor))
    rotor = BASE.rotor
    om, gamma = float(rotor.omega), float(rotor.lock_number(1.225))
    assert regressing.real == pytest.approx(-gamma * om / 16)
    # Coning: C_T = (a s/2)(... - lambda/2 - a0'/3) with dC_T = 4 lambda dlambda (Glauert, hover)
    # and the forcing -gamma/6 lambda: damping gamma/8 - (gamma/6)(a s/6)/(4 lambda + a s/4).
    a_s = float(rotor.lift_slope * rotor.solidity)
    lam = float(m.trim.lambda_i)
    damp = gamma / 8 - (gamma / 6) * (a_s / 6) / (4 * lam + a_s / 4)
    nu2 = 1 + float(rotor.flap_stiffness_ratio)
    coning_inflow = om * complex(-damp / 2, np.sqrt(nu2 - damp**2 / 4))
    for want in (regressing, advancing, coning_inflow):
        assert np.min(np.abs(ev - want)) < 1e-9 * abs(want)
    assert np.min(np.abs(ev - coning)) > 0.1 * abs(coning)  # the inflow matters for coning
    # The regressing mode is the slow one: time constant 16/(gamma Omega) (MODEL.md 8).
    assert abs(regressing.imag) < 0.05 * om


def test_isolated_rotor_forward_flight_flap_modes_near_the_hover_textbook():
    """At mu = 0.175 the periodic-coefficient averages shift the cyclic modes little: within
    2% of the hover textbook roots."""
    m, _, _, _ = _case(40.0)
    ev = _roots(m.rotor_A)
    for want in hover_flap_modes(BASE.rotor)[:2]:
        want = complex(want)
        assert np.min(np.abs(ev - want)) < 0.02 * abs(want)


@pytest.mark.parametrize("hub_acceleration", [False, True])
def test_body_flap_regressing_mode_appears(hub_acceleration):
    """Hover: the roll subsidence and the regressing flap mode merge into an oscillatory
    roll/flap mode, near the first-order tip-path-plane approximation
    ``s^2 + s/tau_f - Lp/tau_f = 0``, ``tau_f = 16/(gamma Omega)``: natural frequency within
    15%, damping ratio within 0.05."""
    m, c, _, _ = _case(0.0, hub_acceleration)
    om, gamma = float(BASE.rotor.omega), float(BASE.rotor.lock_number(1.225))
    tau = 16.0 / (gamma * om)
    Lp = float(c.derivatives.Mo[0, 3] / BASE.mass.Ixx)
    approx = np.roots([1.0, 1.0 / tau, -Lp / tau])
    approx = approx[np.argmax(approx.imag)]
    assert approx.imag > 0  # the approximation itself predicts an oscillation
    ev = _roots(m.A)
    got = ev[np.argmin(np.abs(ev - approx))]
    assert abs(got) == pytest.approx(abs(approx), rel=0.15)
    assert -got.real / abs(got) == pytest.approx(-approx.real / abs(approx), abs=0.05)
    # ... where the quasi-static model has a real roll subsidence only.
    qs = _roots(c.A)
    assert np.min(np.abs(qs - got)) > 0.3 * abs(got)


@jax.jit
def _newton_euler_matrices(m):
    """A, B of the flapping model rebuilt from its load Jacobian by linearising the nonlinear
    Newton-Euler equations, Euler-angle kinematics and the flap equations, written as an
    implicit residual in the state derivative (the downwash lag and the hub's angular
    acceleration make them implicit), independently of coupled_matrices."""
    t, d, J = m.trim, m.derivatives, m.jacobian
    mass, inertia = d.mass, d.J
    g = jaxheli.G

    def residual(zdot, z, u):
        vel = d.velocity + jnp.stack([z[0], z[4], z[1]])
        omega, omega_dot = z[jnp.array([5, 2, 6])], zdot[jnp.array([5, 2, 6])]
        theta, phi = t.pitch_attitude + z[3], t.roll_attitude + z[7]
        controls = u[jnp.array([1, 2, 0, 3])]  # (theta0, A1, B1, theta_t)
        dz = jnp.concatenate([vel - d.velocity, omega, controls, z[8:14], omega_dot, z[:1] * 0])
        lin = J @ dz
        g_body = g * jnp.stack(
            [-jnp.sin(theta), jnp.cos(theta) * jnp.sin(phi), jnp.cos(theta) * jnp.cos(phi)]
        )
        g0 = g * jnp.stack(
            [
                -jnp.sin(t.pitch_attitude),
                jnp.cos(t.pitch_attitude) * jnp.sin(t.roll_attitude),
                jnp.cos(t.pitch_attitude) * jnp.cos(t.roll_attitude),
            ]
        )
        force = -mass * g0 + lin[0:3]  # the trim balances gravity
        vdot = zdot[jnp.array([0, 4, 1])]
        w_wind_dot = -jnp.sin(d.alpha) * vdot[0] + jnp.cos(d.alpha) * vdot[2]
        moment = lin[3:6] + jnp.stack([0.0, d.Mwdot * w_wind_dot, 0.0])
        r_trans = mass * (vdot + jnp.cross(omega, vel)) - force - mass * g_body
        r_rot = inertia @ omega_dot + jnp.cross(omega, inertia @ omega) - moment
        p, q, r = omega
        r_theta = zdot[3] - (q * jnp.cos(phi) - r * jnp.sin(phi))
        r_phi = zdot[7] - (p + (q * jnp.sin(phi) + r * jnp.cos(phi)) * jnp.tan(theta))
        r_flap = jnp.concatenate([zdot[8:11] - z[11:14], zdot[11:14] - lin[6:9]])
        return jnp.concatenate([r_trans, r_rot, r_theta[None], r_phi[None], r_flap])

    z0, u0 = jnp.zeros(14), jnp.zeros(4)
    Ez = jax.jacfwd(residual, 0)(z0, z0, u0)
    Fz = jax.jacfwd(residual, 1)(z0, z0, u0)
    Gu = jax.jacfwd(residual, 2)(z0, z0, u0)
    return -jnp.linalg.solve(Ez, Fz), -jnp.linalg.solve(Ez, Gu)


@pytest.mark.parametrize("speed", [0.0, 40.0], ids=["hover", "40mps"])
def test_model_is_the_linearised_newton_euler_equations(speed):
    """The assembly (rigid-body rows fed with the flap columns, flap rows fed with the body's
    angular acceleration) against an independent linearisation, at a trim with bank."""
    m = _case(speed)[0]
    assert abs(float(m.trim.roll_attitude)) > 1e-3
    A, B = _newton_euler_matrices(m)
    np.testing.assert_allclose(A, m.A, rtol=0, atol=1e-9 * np.abs(m.A).max())
    np.testing.assert_allclose(B, m.B, rtol=0, atol=1e-9 * np.abs(m.B).max())


def test_heading_state_adds_a_zero_root():
    m, _, _, _ = _case(40.0)
    A, B, rotor_A = jax.jit(flapping_matrices, static_argnames="heading")(
        m.jacobian, m.derivatives, m.trim.pitch_attitude, m.trim.roll_attitude, heading=True
    )
    assert A.shape == (15, 15) and B.shape == (15, 4)
    keep = np.r_[0:8, 9:15]
    np.testing.assert_allclose(A[np.ix_(keep, keep)], m.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(A[:, 8], 0.0, atol=1e-15)  # heading does not feed back (level)
    np.testing.assert_allclose(rotor_A, m.rotor_A, rtol=0, atol=1e-12)
    model = m._replace(A=A)
    assert model.n_rigid == 9 and model.state_names[8] == "psi" and len(model.state_names) == 15


@pytest.mark.parametrize("speed", [0.0, 40.0], ids=["hover", "40mps"])
def test_root_gradients_wrt_hub_stiffness_match_finite_differences(speed):
    _, _, f, df = _case(speed)
    assert np.all(np.isfinite(df))
    h = 1e-5 * K0
    fd = (_case(speed, k=K0 + h)[2] - _case(speed, k=K0 - h)[2]) / (2 * h)
    scale = np.maximum(np.abs(f), 1e-3)
    err = np.abs(df - fd) * K0 / scale
    assert err.max() < 1e-6  # measured 1e-8 to 3e-8
    assert np.max(np.abs(df) * K0 / scale) > 1e-2  # the roots do depend on the hub stiffness
