"""Rotor flap (tip-path-plane) dynamics as explicit states of the coupled model (beyond Bramwell).

:mod:`jaxheli.rotor` takes the first-harmonic flapping as quasi-static, which holds while the
motion is slow against the flap modes (MODEL.md 8). Here the multiblade coordinates
``x = (a0, a1, b1)`` (rad, relative to the shaft, the rotor's own azimuth convention, as in
:class:`jaxheli.trim.Trim`) and their rates are states. Same blade-element model as
:mod:`jaxheli.rotor` (uniform inflow, from the same momentum equation, still quasi-static:
:func:`jaxheli.rotor.solve_inflow`), with time-varying coefficients, so that the blade's flap
velocity gains ``r (a0' - a1' cos - b1' sin)`` (primes: d/dpsi, ``psi = Omega t``). The flap
equation of a rigid blade about a central hinge with a hub spring on a moving shaft,

    beta'' + nu2 beta = gamma/2 int r f_L dr + 2 p cos - 2 q sin + p' sin + q' cos,

(``p, q`` the hub's rates over Omega in shaft axes; ``p', q'`` its angular acceleration over
Omega^2, which :mod:`jaxheli.rotor` does not have), projected on ``(1, -2 cos, -2 sin)``, is

    x'' + C x' + K x = f0 + f_lam lambda + E (p', q')

(closed forms from ``tools/derive_flap_dynamics.py`` in ``jaxheli/_flap_dynamics_closed_form.py``;
the derivation asserts that ``x' = x'' = 0`` gives the harmonic balance of
:func:`jaxheli.rotor.flapping`). The projection drops the b/rev periodic coefficients of
forward flight (constant-coefficient multiblade approximation, exact in hover; b >= 3 blades).

Loads on the fuselage: the aerodynamic hub forces and torque with the flap states and rates,
the hub moment ``(b/2) I_beta Omega^2 (lambda_beta^2 - 1)`` times the disc tilt relative to the
shaft, as in :mod:`jaxheli.rotor`. Not modelled (they need the blade's first mass moment,
which the helicopter description does not hold): the blades' inertial shears on the hub and
the flapping driven by the hub's linear acceleration. Clockwise rotors are mirrored as in
:func:`jaxheli.rotor.rotor_loads`.

:func:`coupled_with_flapping` linearises (``jax.jacfwd``) about the full trim, where
``a0, a1, b1`` are the quasi-static equilibrium and the flap rates are zero: 14 states
``(u, w, q, theta, v, p, r, phi, a0, a1, b1, a0_dot, a1_dot, b1_dot)`` (15 with heading ``psi``
after ``phi``), flap rates in rad/s. The rigid-body rows are those of
:func:`jaxheli.statespace.coupled_matrices`. Two options: ``hub_acceleration=False`` drops the
``p', q'`` forcing, which makes the quasi-steady residualisation of the flap states
(:func:`residualise`) exactly :func:`jaxheli.statespace.coupled`; ``time_scale = epsilon``
runs the flap equations ``1/epsilon`` times faster (every d/dpsi becomes
``(epsilon/Omega) d/dt``): ``epsilon -> 0`` is the fast-flapping limit, whose body roots are
the quasi-static model's.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxheli import _flap_dynamics_closed_form as fcf
from jaxheli.derivatives import BodyDerivatives, downwash_lag, inertia_tensor
from jaxheli.flight import Flight
from jaxheli.forces import assemble_loads, pitch_rotation, shaft_rotation
from jaxheli.helicopter import Helicopter, Rotor
from jaxheli.rotor import RotorLoads, solve_inflow
from jaxheli.solvers import inverse_small, matvec
from jaxheli.statespace import COUPLED_INPUTS, COUPLED_STATES, coupled_matrices
from jaxheli.trim import Trim, trim

FLAP_STATES = ("a0", "a1", "b1", "a0_dot", "a1_dot", "b1_dot")


class FlapODE(NamedTuple):
    """The flap equation ``x'' + C x' + K x = f + E (p', q')`` at the solved inflow, in the
    azimuth domain (primes d/dpsi, ``x = (a0, a1, b1)`` rad): ``C``, ``K`` (3x3), ``E`` (3x2),
    ``f`` (3,) (includes the inflow and the gyroscopic rate terms)."""

    C: jax.Array
    K: jax.Array
    E: jax.Array
    f: jax.Array


class FlappingRotorLoads(NamedTuple):
    """Rotor loads with the flap states given: ``loads`` (:class:`jaxheli.rotor.RotorLoads`,
    whose ``a0, a1, b1`` are the given states), ``flap_acceleration`` ``d^2 x/dt^2`` (rad/s^2),
    and the flap equation ``ode`` (:class:`FlapODE`)."""

    loads: RotorLoads
    flap_acceleration: jax.Array
    ode: FlapODE


def _arr(values, like):
    return jnp.stack([jnp.asarray(v) + 0.0 * like for v in values])


def flap_ode(mu, rates, controls, twist, gamma, nu2):
    """Flap equation in multiblade coordinates: ``(C, K, E, f0, f_lam)``, with
    ``x'' + C x' + K x = f0 + f_lam lambda + E (p', q')``.

    Arguments as :func:`jaxheli.rotor.flapping`: ``mu = (mu_x, mu_y)``, ``rates = (p, q)`` over
    Omega, ``controls = (theta0, A1, B1)``, ``nu2 = lambda_beta^2``. Its quasi-static solution
    ``K^-1 (f0 + f_lam lambda)`` is :func:`jaxheli.rotor.flapping`'s.
    """
    mux, muy = mu
    p, q = rates
    th0, A1, B1 = controls
    out = fcf.flap_ode(mux, muy, p, q, th0, twist, A1, B1, gamma, nu2)
    C = _arr(out[0:9], mux).reshape(3, 3)
    K = _arr(out[9:18], mux).reshape(3, 3)
    E = _arr(out[18:24], mux).reshape(3, 2)
    return C, K, E, _arr(out[24:27], mux), _arr(out[27:30], mux)


def rotor_loads_with_flapping(
    rotor: Rotor,
    density,
    v_hub,
    omega_shaft,
    controls,
    flap,
    flap_rate,
    omega_dot_shaft=None,
    time_scale=1.0,
) -> FlappingRotorLoads:
    """Main-rotor loads and flap accelerations with the flapping as a state.

    As :func:`jaxheli.rotor.rotor_loads` (shaft axes, same units), plus ``flap = (a0, a1, b1)``
    (rad) and ``flap_rate`` (rad/s) in the rotor's own azimuth convention, and the hub's
    angular acceleration ``omega_dot_shaft`` (rad/s^2, shaft axes; ``None``: zero).
    ``time_scale`` (epsilon, 1 physically) scales every azimuth derivative of the flap
    equation, ``d/dpsi = (epsilon/Omega) d/dt``. With the quasi-static flapping and zero rates
    this is :func:`jaxheli.rotor.rotor_loads` and the flap acceleration is zero.
    """
    d = rotor.direction
    om = rotor.omega
    tip = om * rotor.radius
    mux, muy, muz = v_hub[0] / tip, d * v_hub[1] / tip, v_hub[2] / tip
    p_hat, q_hat = d * omega_shaft[0] / om, omega_shaft[1] / om
    if omega_dot_shaft is None:
        omega_dot_shaft = jnp.zeros(3) + 0.0 * mux
    hub_acc = time_scale * jnp.stack([d * omega_dot_shaft[0], omega_dot_shaft[1]]) / om**2
    x = jnp.asarray(flap) + 0.0 * mux
    xp = time_scale * jnp.asarray(flap_rate) / om  # d/dpsi
    th0, A1, B1 = controls[0], controls[1], controls[2]
    a = rotor.lift_slope
    gamma = rotor.lock_number(density)
    nu2 = 1.0 + rotor.flap_stiffness_ratio
    a_s = a * rotor.solidity
    tw = rotor.twist

    T0, T_lam, *T_x = fcf.thrust_terms(mux, muy, p_hat, q_hat, th0, tw, A1, B1)
    T_x = _arr(T_x, mux)
    fT0 = T0 + jnp.sum(T_x[:3] * x) + jnp.sum(T_x[3:] * xp)
    lam_i = solve_inflow(0.5 * a_s * fT0, 0.5 * a_s * T_lam, mux**2 + muy**2, muz)
    lam = lam_i - muz
    fT = fT0 + T_lam * lam
    fx, fy, fQ = fcf.inplane_loads(
        mux, muy, lam, p_hat, q_hat, th0, tw, A1, B1, x[0], x[1], x[2],
        xp[0], xp[1], xp[2], rotor.profile_drag / a,
    )  # fmt: skip
    scale = 0.5 * density * a * rotor.chord * tip**2 * rotor.radius * rotor.blades
    thrust = scale * fT
    torque = scale * rotor.radius * fQ
    force = jnp.stack([scale * fx, d * scale * fy, -thrust])
    k_hub = rotor.hub_moment_stiffness
    hub_moment = jnp.stack([d * k_hub * x[2], k_hub * x[1], d * torque])
    C_T = thrust / (density * rotor.disc_area * tip**2)
    loads = RotorLoads(force, hub_moment, x[0], x[1], x[2], lam_i, thrust, torque, C_T)

    C, K, E, f0, f_lam = flap_ode((mux, muy), (p_hat, q_hat), (th0, A1, B1), tw, gamma, nu2)
    f = f0 + f_lam * lam
    xpp = f + matvec(E, hub_acc) - matvec(C, xp) - matvec(K, x)
    return FlappingRotorLoads(loads, xpp * (om / time_scale) ** 2, FlapODE(C, K, E, f))


def body_loads_with_flapping(
    heli: Helicopter,
    density,
    vel,
    omega,
    controls,
    flap,
    flap_rate,
    omega_dot=None,
    time_scale=1.0,
    dvi_tail=0.0,
):
    """:func:`jaxheli.forces.body_loads` with the flap states given (body axes, same units):
    returns ``(Loads, flap_acceleration)``, the second in rad/s^2. ``omega_dot`` is the body's
    angular acceleration (rad/s^2, body axes; ``None``: zero)."""
    S = shaft_rotation(heli.rotor.shaft_tilt)
    od = None if omega_dot is None else matvec(S, omega_dot)

    def with_flap_states(v_hub, omega_shaft):
        fr = rotor_loads_with_flapping(
            heli.rotor, density, v_hub, omega_shaft, controls[:3], flap, flap_rate, od,
            time_scale,
        )  # fmt: skip
        return fr.loads, fr.flap_acceleration

    return assemble_loads(heli, density, vel, omega, controls, with_flap_states, dvi_tail)


class FlappingModel(NamedTuple):
    """Coupled body-axis model with the flap states (14 states, 15 with heading).

    ``A``, ``B``: ``dx/dt = A x + B u``, state :attr:`state_names`, inputs
    ``(B1, theta0, A1, theta_t)`` (rad). ``rotor_A`` (6x6): the flap equations with the
    fuselage held fixed (the isolated rotor), state ``(a0, a1, b1, a0_dot, a1_dot, b1_dot)``.
    ``derivatives``: body derivatives at frozen flap states (:class:`BodyDerivatives`);
    ``jacobian`` (10x20): rows force (3, N), moment (3, N m), flap acceleration (3, rad/s^2),
    rotor induced velocity (m/s); columns body velocity (3), rates (3), controls ``(theta0,
    A1, B1, theta_t)``, flap states (3), flap rates (3), angular acceleration (3), induced
    velocity increment at the tailplane (1), all about the trim; ``flap_residual``: the flap
    acceleration at the trim (rad/s^2; zero up to the trim tolerance); ``time_scale`` and
    ``hub_acceleration`` as given.
    """

    A: jax.Array
    B: jax.Array
    rotor_A: jax.Array
    trim: Trim
    derivatives: BodyDerivatives
    jacobian: jax.Array
    flap_residual: jax.Array
    heading: bool
    time_scale: jax.Array
    hub_acceleration: bool

    @property
    def n_rigid(self) -> int:
        """Number of rigid-body states (8, or 9 with heading)."""
        return self.A.shape[-1] - 6

    @property
    def state_names(self):
        return COUPLED_STATES[: self.n_rigid] + FLAP_STATES

    input_names = COUPLED_INPUTS


def _through_rigid_body(d: BodyDerivatives, F, Mo, pitch, roll, heading):
    """``M^-1 G`` of :func:`coupled_matrices` for arbitrary load columns ``F`` (3, k) (N per
    unit) and ``Mo`` (3, k) (N m per unit): the rigid body's response to them, fed through its
    control-derivative slots four at a time (which it orders ``B1, theta0, A1, theta_t``)."""
    k = F.shape[1]
    pad = (-k) % 4
    F = jnp.concatenate([F, jnp.zeros((3, pad), F.dtype)], axis=1)
    Mo = jnp.concatenate([Mo, jnp.zeros((3, pad), Mo.dtype)], axis=1)
    cols = []
    for j in range(0, k + pad, 4):
        _, Bj = coupled_matrices(
            d._replace(F_c=F[:, j : j + 4], Mo_c=Mo[:, j : j + 4]), pitch, roll, heading
        )
        cols.append(Bj[:, jnp.array([1, 2, 0, 3])])  # back to the slots' order
    return jnp.concatenate(cols, axis=1)[:, :k]


def coupled_with_flapping(
    heli: Helicopter,
    flight: Flight,
    trim_state: Trim | None = None,
    *,
    heading: bool = False,
    hub_acceleration: bool = True,
    time_scale=1.0,
) -> FlappingModel:
    """Coupled body-axis model with explicit flap dynamics, about the full trim.

    State ``(u, w, q, theta, v, p, r, phi[, psi], a0, a1, b1, a0_dot, a1_dot, b1_dot)``
    (body axes; flapping in rad relative to the shaft, in the rotor's own azimuth convention;
    flap rates in rad/s), inputs ``(B1, theta0, A1, theta_t)``. See the module docstring for
    ``hub_acceleration`` and ``time_scale``.
    """
    t = trim(heli, flight) if trim_state is None else trim_state
    R = pitch_rotation(t.alpha)
    vel0 = matvec(R, jnp.stack([flight.speed, 0.0 * flight.speed, 0.0 * flight.speed]))
    controls = t.controls
    x0 = jnp.stack([t.a0, t.a1, t.b1])
    hub_weight = jnp.where(hub_acceleration, 1.0, 0.0)  # a bool, or traced under jit

    def loads(z):
        # z = (velocity 3, rates 3, controls 4, flap 3, flap rates 3, angular acceleration 3,
        # increment of the induced velocity at the tailplane 1)
        out, xdd = body_loads_with_flapping(
            heli, flight.density, vel0 + z[0:3], z[3:6], controls + z[6:10], x0 + z[10:13],
            z[13:16], hub_weight * z[16:19], time_scale, z[19],
        )  # fmt: skip
        v_i = out.rotor.lambda_i * heli.rotor.omega * heli.rotor.radius
        return jnp.concatenate([out.force, out.moment, xdd, v_i[None]])

    z0 = jnp.zeros(20, dtype=jnp.result_type(float, t.alpha))
    J = jax.jacfwd(loads)(z0)
    residual = loads(z0)[6:9]
    # Downwash lag as in jaxheli.derivatives.body_derivatives, with the quasi-static flapping's
    # share of dv_i/dw (the flap equilibrium's response), so that the residualised model is
    # exactly jaxheli.statespace.coupled's: M_wdot = -tau (dM/dv_i,tail) (dv_i/dw_wind).
    dx_dvel = -inverse_small(J[6:9, 10:13]) @ J[6:9, 0:3]
    dvi_dvel = J[9, 0:3] + J[9, 10:13] @ dx_dvel
    mwdot = -downwash_lag(heli, flight, t) * J[4, 19] * jnp.sum(dvi_dvel * R[:, 2])
    d = BodyDerivatives(
        F=J[:3, :6], Mo=J[3:6, :6], F_c=J[:3, 6:10], Mo_c=J[3:6, 6:10], J=inertia_tensor(heli),
        mass=heli.mass.mass + 0.0 * J[0, 0], velocity=vel0, Mwdot=mwdot, alpha=t.alpha,
    )  # fmt: skip
    A, B, rotor_A = flapping_matrices(J, d, t.pitch_attitude, t.roll_attitude, heading)
    return FlappingModel(A, B, rotor_A, t, d, J, residual, heading, time_scale, hub_acceleration)


def flapping_matrices(J, d: BodyDerivatives, pitch, roll, heading=False):
    """``(A, B, rotor_A)`` of :class:`FlappingModel` from the load Jacobian ``J`` (see
    :attr:`FlappingModel.jacobian`), the frozen-flap body derivatives ``d`` (their downwash lag
    included) and the trim's Euler angles; the rigid-body rows by
    :func:`jaxheli.statespace.coupled_matrices`."""
    A_r, B_r = coupled_matrices(d, pitch, roll, heading)
    n_r = A_r.shape[0]
    A_yf = _through_rigid_body(d, J[:3, 10:16], J[3:6, 10:16], pitch, roll, heading)
    A_y = jnp.concatenate([A_r, A_yf], axis=1)  # rigid-body rows, all columns
    # Flap rows. Body columns (u, v, w, p, q, r) sit at state positions (0, 4, 1, 5, 2, 6);
    # control columns (theta0, A1, B1, theta_t) at inputs (1, 2, 0, 3).
    n = n_r + 6
    Jx = J[6:9]
    body_pos = jnp.array([0, 4, 1, 5, 2, 6])
    X = jnp.zeros((3, n), dtype=J.dtype).at[:, body_pos].set(Jx[:, 0:6])
    X = X.at[:, n_r:].set(Jx[:, 10:16])
    Xu = Jx[:, jnp.array([8, 6, 7, 9])]
    # The body's angular acceleration in the flap forcing, from the body's own rows.
    rates = jnp.array([5, 2, 6])  # p, q, r
    X = X + Jx[:, 16:19] @ A_y[rates]
    Xu = Xu + Jx[:, 16:19] @ B_r[rates]
    kin = jnp.zeros((3, n), dtype=J.dtype).at[:, n_r + 3 :].set(jnp.eye(3, dtype=J.dtype))
    A = jnp.concatenate([A_y, kin, X], axis=0)
    B = jnp.concatenate([B_r, jnp.zeros((3, 4), dtype=J.dtype), Xu], axis=0)
    rotor_A = jnp.concatenate([kin[:, n_r:], Jx[:, 10:16]], axis=0)
    return A, B, rotor_A


def residualise(A, B, n_rigid: int):
    """Quasi-steady elimination of the states after ``n_rigid``: their derivatives set to zero,
    ``A_r = A_yy - A_yf A_ff^-1 A_fy``, ``B_r = B_y - A_yf A_ff^-1 B_f``."""
    A_yy, A_yf = A[:n_rigid, :n_rigid], A[:n_rigid, n_rigid:]
    A_fy, A_ff = A[n_rigid:, :n_rigid], A[n_rigid:, n_rigid:]
    sol = jnp.linalg.solve(A_ff, jnp.concatenate([A_fy, B[n_rigid:]], axis=1))
    return A_yy - A_yf @ sol[:, :n_rigid], B[:n_rigid] - A_yf @ sol[:, n_rigid:]


def hover_flap_modes(rotor: Rotor, density=1.225):
    """Textbook flap modes of the isolated rotor in hover (rad/s), fuselage fixed, uniform
    inflow: in the rotating frame ``s = Omega (-gamma/16 +- i nu_d)``,
    ``nu_d = sqrt(lambda_beta^2 - (gamma/16)^2)``; the cyclic pair seen in the non-rotating
    frame shifts by ``+- i Omega``. Returns ``(regressing, advancing, coning)``, each the root
    with the positive (or zero) imaginary part. The regressing mode's frequency is
    ``|nu_d - 1| Omega`` and its damping ``gamma Omega / 16`` (time constant ``16/(gamma
    Omega)``, MODEL.md 8). The coning root leaves out the inflow's response to the coning rate,
    which lowers its damping (see the tests for the closed form with it)."""
    om = rotor.omega
    g16 = rotor.lock_number(density) / 16.0
    nu_d = jnp.sqrt(1.0 + rotor.flap_stiffness_ratio - g16**2)
    re = -g16 * om
    return (
        jax.lax.complex(re, jnp.abs(nu_d - 1.0) * om),
        jax.lax.complex(re, (nu_d + 1.0) * om),
        jax.lax.complex(re, nu_d * om),
    )
