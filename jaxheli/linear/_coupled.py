"""The coupled body-axis models about the full trim: rigid body only (8 states, 9 with
heading; Padfield's linearisation, keeping the rotor's pitch-roll cross-coupling), and with the
rotor's flap states (the flap dynamics of :mod:`jaxheli.model` linearised; beyond Bramwell).

:func:`coupled_with_flapping` linearises (``jax.jacfwd``) about the full trim, where
``a0, a1, b1`` are the quasi-static equilibrium and the flap rates are zero: 14 states
``(u, w, q, theta, v, p, r, phi, a0, a1, b1, a0_dot, a1_dot, b1_dot)`` (15 with heading ``psi``
after ``phi``), flap rates in rad/s. The rigid-body rows are those of
:func:`jaxheli.linear.coupled_matrices`. Two options: ``hub_acceleration=False`` drops the
``p', q'`` forcing, which makes the quasi-steady residualisation of the flap states
(:func:`residualise`) exactly :func:`jaxheli.linear.coupled`; ``time_scale = epsilon``
runs the flap equations ``1/epsilon`` times faster (every d/dpsi becomes
``(epsilon/Omega) d/dt``): ``epsilon -> 0`` is the fast-flapping limit, whose body roots are
the quasi-static model's.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxheli._solvers import inverse_small, matvec
from jaxheli.linear._derivatives import BodyDerivatives, body_derivatives, downwash_lag
from jaxheli.linear._statespace import StateOutput
from jaxheli.linear._trim import Trim, trim
from jaxheli.linear._trimmed import trimmed_body_derivatives
from jaxheli.model._flap_dynamics import FLAP_STATES, body_loads_with_flapping
from jaxheli.model._flight import Flight
from jaxheli.model._forces import assemble_loads
from jaxheli.model._frames import inertia_tensor, pitch_rotation
from jaxheli.model._helicopter import G, Helicopter
from jaxheli.model._rotor import pitt_peters_dynamic, pitt_peters_rotor

# ------------------------------------------------------------------------------- coupled
COUPLED_STATES = ("u", "w", "q", "theta", "v", "p", "r", "phi", "psi")


COUPLED_INPUTS = ("B1", "theta0", "A1", "theta_t")


class CoupledModel(NamedTuple):
    """Coupled 8-state (9 with heading) body-axis model about the full trim.

    State ``(u, w, q, theta, v, p, r, phi[, psi])`` (m/s, rad/s, rad; body axes), inputs
    ``(B1, theta0, A1, theta_t)`` (rad). Keeps the rotor's pitch-roll cross-coupling.
    """

    A: jax.Array
    B: jax.Array
    trim: Trim
    derivatives: BodyDerivatives
    heading: bool

    @property
    def state_names(self) -> tuple[str, ...]:
        """The state names: :data:`COUPLED_STATES`, without ``psi`` when ``heading`` is off."""
        return COUPLED_STATES if self.heading else COUPLED_STATES[:8]

    input_names = COUPLED_INPUTS
    C = StateOutput("C")
    D = StateOutput("D")
    output_names = StateOutput("output_names")


def coupled_matrices(
    d: BodyDerivatives,
    pitch: jax.Array | float,
    roll: jax.Array | float,
    heading: bool = True,
) -> tuple[jax.Array, jax.Array]:
    """Padfield's linearisation (4.41-4.45) of the rigid-body equations about a trim with body
    velocity ``d.velocity`` (no sideslip), Euler angles ``pitch``, ``roll``, zero rates.

    Args:
        d: the body-axis derivatives (raw forces and moments, the inertia tensor, the mass).
        pitch: the trim pitch attitude (rad).
        roll: the trim roll attitude (rad).
        heading: keep the heading state ``psi``.

    Returns:
        ``A`` (9x9, or 8x8 without heading; state :data:`COUPLED_STATES`) and ``B`` (per rad
        of :data:`COUPLED_INPUTS`).
    """
    U, W = d.velocity[0], d.velocity[2]
    m = d.mass
    # Column order of the body derivatives: (u, v, w, p, q, r); state order here:
    # (u, w, q, theta, v, p, r, phi, psi).
    cols = jnp.array([0, 2, 4, 1, 3, 5])  # u w q v p r -> body columns
    Fx = d.F[:, cols] / m  # forces per unit mass, columns (u w q v p r)
    Mo = d.Mo[:, cols]
    cth, sth, cph, sph = jnp.cos(pitch), jnp.sin(pitch), jnp.cos(roll), jnp.sin(roll)
    z = 0.0 * U
    n = 9
    Fm = jnp.zeros((n, n), dtype=Fx.dtype)
    Mm = jnp.eye(n, dtype=Fx.dtype)
    idx_lin = jnp.array([0, 1, 2, 4, 5, 6])  # state positions of u w q v p r
    # Translational equations: rows u (0), w (1), v (4).
    for row, frow in ((0, 0), (4, 1), (1, 2)):
        Fm = Fm.at[row, idx_lin].set(Fx[frow])
    # Kinematic velocity terms: udot = -W q + V r..., vdot = -U r + W p, wdot = U q - V p.
    Fm = Fm.at[0, 2].add(-W).at[4, 6].add(-U).at[4, 5].add(W).at[1, 2].add(U)
    # Gravity.
    Fm = Fm.at[0, 3].add(-G * cth)
    Fm = Fm.at[4, 3].add(-G * sth * sph).at[4, 7].add(G * cth * cph)
    Fm = Fm.at[1, 3].add(-G * sth * cph).at[1, 7].add(-G * cth * sph)
    # Rotational equations: J omega_dot = moments (rows q (2), p (5), r (6)).
    for row, mrow in ((5, 0), (2, 1), (6, 2)):
        Fm = Fm.at[row, idx_lin].set(Mo[mrow])
    J = d.J
    rot = jnp.array([5, 2, 6])  # p q r state positions
    Mm = Mm.at[rot[:, None], rot[None, :]].set(J)
    # Downwash lag: Iyy qdot - Mwdot dw_wind/dt, with w_wind = -sin(alpha) u + cos(alpha) w.
    Mm = Mm.at[2, 0].add(d.Mwdot * jnp.sin(d.alpha)).at[2, 1].add(-d.Mwdot * jnp.cos(d.alpha))
    # Euler-angle kinematics.
    tth = sth / cth
    Fm = Fm.at[3, 2].set(cph + z).at[3, 6].set(-sph)
    Fm = Fm.at[7, 5].set(1.0 + z).at[7, 2].set(sph * tth).at[7, 6].set(cph * tth)
    Fm = Fm.at[8, 2].set(sph / cth).at[8, 6].set(cph / cth)
    # Controls: body derivative columns (theta0, A1, B1, theta_t) -> inputs (B1, theta0, A1, tt).
    ccols = jnp.array([2, 0, 1, 3])
    Fc = d.F_c[:, ccols] / m
    Mc = d.Mo_c[:, ccols]
    Gm = jnp.zeros((n, 4), dtype=Fx.dtype)
    for row, frow in ((0, 0), (4, 1), (1, 2)):
        Gm = Gm.at[row].set(Fc[frow])
    for row, mrow in ((5, 0), (2, 1), (6, 2)):
        Gm = Gm.at[row].set(Mc[mrow])
    Minv = jnp.linalg.inv(Mm)
    A, B = Minv @ Fm, Minv @ Gm
    if not heading:
        A, B = A[:8, :8], B[:8]
    return A, B


def coupled(
    heli: Helicopter,
    flight: Flight,
    trim_state: Trim | None = None,
    *,
    heading: bool = False,
    flapping: bool = False,
    dynamic_inflow: bool = False,
) -> CoupledModel | FlappingModel | InflowModel:
    """Coupled body-axis model about the full trim (pitch and bank attitude).

    ``flapping=True`` adds the rotor's flap states (coning, longitudinal and lateral tilt and
    their rates; :func:`jaxheli.linear.coupled_with_flapping`), for feedback designs
    whose bandwidth approaches the flap regressing mode. ``dynamic_inflow=True`` adds the
    three Pitt-Peters inflow states of a ``rotor.inflow = "pitt_peters"`` rotor
    (:func:`jaxheli.linear.coupled_with_inflow`); not both.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        trim_state: the full trim to linearise about; None: solved here.
        heading: keep the heading state ``psi``.
        flapping: add the flap states (a :class:`FlappingModel`).
        dynamic_inflow: add the Pitt-Peters inflow states (an :class:`InflowModel`).

    Returns:
        A :class:`CoupledModel` (8 states, 9 with heading), or the flap or inflow model.

    Raises:
        ValueError: both ``flapping`` and ``dynamic_inflow``, an inflow model the rotor does
            not allow (see :func:`coupled_with_flapping`, :func:`coupled_with_inflow`), or
            from :func:`trim`.
    """
    if flapping and dynamic_inflow:
        raise ValueError("coupled: flapping=True and dynamic_inflow=True together are not modelled")
    if dynamic_inflow:
        return coupled_with_inflow(heli, flight, trim_state, heading=heading)
    if flapping:
        return coupled_with_flapping(heli, flight, trim_state, heading=heading)
    if trim_state is None:
        t, d = trimmed_body_derivatives(heli, flight)
    else:
        t, d = trim_state, body_derivatives(heli, flight, trim_state)
    A, B = coupled_matrices(d, t.pitch_attitude, t.roll_attitude, heading)
    return CoupledModel(A, B, t, d, heading)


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
    def state_names(self) -> tuple[str, ...]:
        """The rigid-body state names, then :data:`FLAP_STATES`."""
        return COUPLED_STATES[: self.n_rigid] + FLAP_STATES

    input_names = COUPLED_INPUTS
    C = StateOutput("C")
    D = StateOutput("D")
    output_names = StateOutput("output_names")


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
    time_scale: jax.Array | float = 1.0,
) -> FlappingModel:
    """Coupled body-axis model with explicit flap dynamics, about the full trim.

    State ``(u, w, q, theta, v, p, r, phi[, psi], a0, a1, b1, a0_dot, a1_dot, b1_dot)``
    (body axes; flapping in rad relative to the shaft, in the rotor's own azimuth convention;
    flap rates in rad/s), inputs ``(B1, theta0, A1, theta_t)``. See the module docstring for
    ``hub_acceleration`` and ``time_scale``.

    Args:
        heli: the helicopter (uniform inflow).
        flight: the flight condition.
        trim_state: the full trim to linearise about; None: solved here.
        heading: keep the heading state ``psi``.
        hub_acceleration: keep the body's angular acceleration in the flap forcing.
        time_scale: ``epsilon``: the flap equations run ``1/epsilon`` times faster.

    Returns:
        The 14-state (15 with heading) model, with the isolated rotor's matrix and the load
        Jacobian.

    Raises:
        ValueError: a rotor with ``inflow = 'pitt_peters'`` (the flap-state rotor solves the
            uniform inflow), or from :func:`trim`.
    """
    if heli.rotor.inflow != "uniform":
        raise ValueError(
            f"coupled_with_flapping: the flap-state rotor has uniform inflow only, and "
            f"rotor.inflow = {heli.rotor.inflow!r}; use inflow = 'uniform' or coupled(...) "
            "without flap states"
        )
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
    # Downwash lag as in jaxheli.linear.body_derivatives, with the quasi-static flapping's
    # share of dv_i/dw (the flap equilibrium's response), so that the residualised model is
    # exactly jaxheli.linear.coupled's: M_wdot = -tau (dM/dv_i,tail) (dv_i/dw_wind).
    dx_dvel = -inverse_small(J[6:9, 10:13]) @ J[6:9, 0:3]
    dvi_dvel = J[9, 0:3] + J[9, 10:13] @ dx_dvel
    mwdot = -downwash_lag(heli, flight, t) * J[4, 19] * jnp.sum(dvi_dvel * R[:, 2])
    d = BodyDerivatives(
        F=J[:3, :6], Mo=J[3:6, :6], F_c=J[:3, 6:10], Mo_c=J[3:6, 6:10], J=inertia_tensor(heli),
        mass=heli.mass.mass + 0.0 * J[0, 0], velocity=vel0, Mwdot=mwdot, alpha=t.alpha,
    )  # fmt: skip
    A, B, rotor_A = flapping_matrices(J, d, t.pitch_attitude, t.roll_attitude, heading)
    return FlappingModel(A, B, rotor_A, t, d, J, residual, heading, time_scale, hub_acceleration)


def flapping_matrices(
    J: jax.Array,
    d: BodyDerivatives,
    pitch: jax.Array | float,
    roll: jax.Array | float,
    heading: bool = False,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(A, B, rotor_A)`` of :class:`FlappingModel` from the load Jacobian ``J`` (see
    :attr:`FlappingModel.jacobian`), the frozen-flap body derivatives ``d`` (their downwash lag
    included) and the trim's Euler angles; the rigid-body rows by
    :func:`jaxheli.linear.coupled_matrices`.

    Args:
        J: the load Jacobian, ``(10, 20)``.
        d: the body derivatives at frozen flap states.
        pitch: the trim pitch attitude (rad).
        roll: the trim roll attitude (rad).
        heading: keep the heading state ``psi``.

    Returns:
        ``A`` (14x14, 15x15 with heading), ``B`` (inputs :data:`COUPLED_INPUTS`) and the
        isolated rotor's ``rotor_A`` (6x6).
    """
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


def residualise(A: jax.Array, B: jax.Array, n_rigid: int) -> tuple[jax.Array, jax.Array]:
    """Quasi-steady elimination of the states after ``n_rigid``: their derivatives set to zero,
    ``A_r = A_yy - A_yf A_ff^-1 A_fy``, ``B_r = B_y - A_yf A_ff^-1 B_f``.

    Args:
        A: the state matrix, ``(n, n)``.
        B: the input matrix, ``(n, m)``.
        n_rigid: how many leading states to keep.

    Returns:
        ``(A_r, B_r)``, ``(n_rigid, n_rigid)`` and ``(n_rigid, m)``.
    """
    A_yy, A_yf = A[:n_rigid, :n_rigid], A[:n_rigid, n_rigid:]
    A_fy, A_ff = A[n_rigid:, :n_rigid], A[n_rigid:, n_rigid:]
    sol = jnp.linalg.solve(A_ff, jnp.concatenate([A_fy, B[n_rigid:]], axis=1))
    return A_yy - A_yf @ sol[:, :n_rigid], B[:n_rigid] - A_yf @ sol[:, n_rigid:]


# ------------------------------------------------------------------------- inflow states
INFLOW_STATES = ("lambda_0", "lambda_s", "lambda_c")


class InflowModel(NamedTuple):
    """Coupled body-axis model with the Pitt-Peters inflow states (11 states, 12 with
    heading): ``(u, w, q, theta, v, p, r, phi[, psi], lambda_0, lambda_s, lambda_c)``, the
    inflow over the tip speed (down +; MODEL.md 4b), inputs ``(B1, theta0, A1, theta_t)``.
    ``derivatives``: body derivatives at frozen inflow (downwash lag with the quasi-static
    inflow's response, as :func:`jaxheli.linear.coupled`); ``inflow``: the trim's inflow;
    ``time_scale`` as given."""

    A: jax.Array
    B: jax.Array
    trim: Trim
    derivatives: BodyDerivatives
    inflow: jax.Array
    heading: bool
    time_scale: jax.Array

    @property
    def n_rigid(self) -> int:
        """Number of rigid-body states (8, or 9 with heading)."""
        return self.A.shape[-1] - 3

    @property
    def state_names(self) -> tuple[str, ...]:
        """The rigid-body state names, then :data:`INFLOW_STATES`."""
        return COUPLED_STATES[: self.n_rigid] + INFLOW_STATES

    input_names = COUPLED_INPUTS
    C = StateOutput("C")
    D = StateOutput("D")
    output_names = StateOutput("output_names")


def coupled_with_inflow(
    heli: Helicopter,
    flight: Flight,
    trim_state: Trim | None = None,
    *,
    heading: bool = False,
    time_scale: jax.Array | float = 1.0,
) -> InflowModel:
    """Coupled body-axis model with dynamic Pitt-Peters inflow, about the full trim.

    The rotor's ``inflow`` must be ``"pitt_peters"``: the trim and the quasi-static model are
    its (:func:`jaxheli.linear.coupled`); here the three inflow states follow
    ``M d(lambda)/d(Omega t) = C - G^-1 lambda`` (:func:`jaxheli.model.pitt_peters_dynamic`),
    the flapping quasi-static. ``time_scale`` epsilon runs the inflow ``1/epsilon`` times
    faster: ``epsilon -> 0`` gives the quasi-static model's body roots, and the quasi-static
    residualisation of the inflow states (:func:`residualise`) is that model for any epsilon.

    Args:
        heli: the helicopter (``rotor.inflow = "pitt_peters"``).
        flight: the flight condition.
        trim_state: the full trim to linearise about; None: solved here.
        heading: keep the heading state ``psi``.
        time_scale: ``epsilon``: the inflow equations run ``1/epsilon`` times faster.

    Returns:
        The 11-state (12 with heading) model and the trim's inflow.

    Raises:
        ValueError: a rotor with uniform inflow, or from :func:`trim`.
    """
    if heli.rotor.inflow != "pitt_peters":
        raise ValueError(
            f"coupled_with_inflow: rotor.inflow = {heli.rotor.inflow!r}; the inflow states "
            "are Pitt-Peters': set rotor.inflow = 'pitt_peters'"
        )
    t = trim(heli, flight) if trim_state is None else trim_state
    R = pitch_rotation(t.alpha)
    vel0 = matvec(R, jnp.stack([flight.speed, 0.0 * flight.speed, 0.0 * flight.speed]))
    controls = t.controls
    rho = flight.density

    def solved(v_hub, omega_shaft):
        return pitt_peters_rotor(heli.rotor, rho, v_hub, omega_shaft, controls[:3])

    zero3 = jnp.zeros(3, dtype=vel0.dtype)
    _, x0 = assemble_loads(heli, rho, vel0, zero3, controls, solved)

    def loads(z):
        # z = (velocity 3, rates 3, controls 4, inflow 3, induced velocity at the tailplane 1)
        c = controls + z[6:10]

        def dynamic(v_hub, omega_shaft):
            return pitt_peters_dynamic(
                heli.rotor, rho, v_hub, omega_shaft, c[:3], x0 + z[10:13], time_scale
            )

        out, rate = assemble_loads(heli, rho, vel0 + z[0:3], z[3:6], c, dynamic, z[13])
        v_i = out.rotor.lambda_i * heli.rotor.omega * heli.rotor.radius
        return jnp.concatenate([out.force, out.moment, rate, v_i[None]])

    J = jax.jacfwd(loads)(jnp.zeros(14, dtype=vel0.dtype))
    # Downwash lag with the quasi-static inflow's share of dv_i/dw (as coupled_with_flapping).
    dx_dvel = -inverse_small(J[6:9, 10:13]) @ J[6:9, 0:3]
    dvi_dvel = J[9, 0:3] + J[9, 10:13] @ dx_dvel
    mwdot = -downwash_lag(heli, flight, t) * J[4, 13] * jnp.sum(dvi_dvel * R[:, 2])
    d = BodyDerivatives(
        F=J[:3, :6], Mo=J[3:6, :6], F_c=J[:3, 6:10], Mo_c=J[3:6, 6:10], J=inertia_tensor(heli),
        mass=heli.mass.mass + 0.0 * J[0, 0], velocity=vel0, Mwdot=mwdot, alpha=t.alpha,
    )  # fmt: skip
    A_r, B_r = coupled_matrices(d, t.pitch_attitude, t.roll_attitude, heading)
    n_r = A_r.shape[0]
    A_ri = _through_rigid_body(d, J[:3, 10:13], J[3:6, 10:13], t.pitch_attitude,
                               t.roll_attitude, heading)  # fmt: skip
    body_pos = jnp.array([0, 4, 1, 5, 2, 6])  # (u v w p q r) at their state positions
    X = jnp.zeros((3, n_r + 3), dtype=J.dtype).at[:, body_pos].set(J[6:9, 0:6])
    X = X.at[:, n_r:].set(J[6:9, 10:13])
    Xu = J[6:9, jnp.array([8, 6, 7, 9])]  # controls (theta0 A1 B1 theta_t) -> (B1 theta0 A1 tt)
    A = jnp.concatenate([jnp.concatenate([A_r, A_ri], axis=1), X], axis=0)
    B = jnp.concatenate([B_r, Xu], axis=0)
    return InflowModel(A, B, t, d, x0, heading, time_scale)
