"""Trim: steady straight flight, solved inside JAX (MODEL.md 6).

Full trim (default): six unknowns, collective ``theta0``, longitudinal cyclic ``B1``, the
body's pitch above the flight path ``alpha``, lateral cyclic ``A1``, tail-rotor collective
``theta_t`` and bank angle ``phi``; six equations, the force and moment balance in the
flight-path axes (x along the flight path, the y-z plane rolled by the bank angle), gravity
included. The tail rotor balances the main-rotor torque, bank and lateral cyclic balance the
side force and rolling moment; the rotation direction sets their signs.

Longitudinal trim (``lateral=False``, Bramwell's symmetric-flight split): ``theta0, B1,
alpha`` only, with ``A1 = theta_t = phi = 0`` and the yaw, roll and side-force balance left
open. Solved by Newton steps (at most ``TRIM_ITERATIONS``, each point stopping once
converged) and differentiated by the implicit-function theorem (:mod:`jaxheli._solvers`).

Where the trim does not converge (``Trim.converged`` False), every derivative through it is
NaN, in forward and reverse mode: the implicit-function derivative describes the equilibrium,
which was not reached, and a finite number there would pass for a gradient of what was
computed. Its value is what the iterations reached, as before.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxheli._numerics import format_number
from jaxheli._solvers import newton_solve
from jaxheli.model._flight import Flight
from jaxheli.model._forces import wind_loads
from jaxheli.model._frames import euler_angles
from jaxheli.model._helicopter import G, Helicopter
from jaxheli.model._rotor import RotorLoads

TRIM_ITERATIONS = 8
#: Typical magnitude of the scaled residual, which sets where Newton's steps stop
#: (:func:`jaxheli._solvers.polish_threshold`).
TRIM_RESIDUAL_SCALE = 1.0
#: Trim counts as converged when every scaled residual (forces / W, moment / (W R)) is below.
TRIM_TOLERANCE = 1e-9
#: The same in float32, where 1e-9 is below the rounding (eps ~ 1.2e-7); converged float32
#: trims of the presets reach 1e-9 to 5e-7 (docs/PRECISION.md).
TRIM_TOLERANCE_F32 = 1e-5


def trim_tolerance(dtype: jnp.dtype | type) -> float:
    """The convergence tolerance for a residual of ``dtype`` (float64 or float32).

    Args:
        dtype: a floating dtype (``jnp.float64``, ``np.dtype("float32")``...).

    Returns:
        :data:`TRIM_TOLERANCE` for 64 bits or more, else :data:`TRIM_TOLERANCE_F32`.
    """
    return TRIM_TOLERANCE if jnp.finfo(dtype).bits >= 64 else TRIM_TOLERANCE_F32


class Trim(NamedTuple):
    """Trimmed state. Angles in rad, forces in N.

    ``theta0`` is the root collective (Bramwell's convention), ``theta0_75`` the collective at
    0.75 R; ``B1``, ``A1`` cyclic, ``theta_t`` pedal; ``alpha`` the body's nose-up pitch above
    the flight path; ``bank_angle`` the roll of the flight-path axes about the flight path
    (right wing down +); ``pitch_attitude`` and ``roll_attitude`` the body's Euler angles;
    ``a0, a1, b1`` flapping relative to the shaft; ``lambda_i`` induced inflow / (Omega R);
    ``thrust`` main-rotor thrust; ``converged`` and ``residual`` (max scaled residual).
    Where ``converged`` is False, the derivative of every angle, flapping, inflow and load
    field is NaN (module notes); ``residual``'s derivative is zero everywhere.
    """

    theta0: jax.Array
    B1: jax.Array
    A1: jax.Array
    theta_t: jax.Array
    alpha: jax.Array
    pitch_attitude: jax.Array
    bank_angle: jax.Array
    roll_attitude: jax.Array
    a0: jax.Array
    a1: jax.Array
    b1: jax.Array
    lambda_i: jax.Array
    thrust: jax.Array
    torque: jax.Array
    theta0_75: jax.Array
    converged: jax.Array
    residual: jax.Array

    @property
    def controls(self) -> jax.Array:
        """``(theta0, A1, B1, theta_t)`` as one array (rad), shape ``(4, *batch)``."""
        return jnp.stack([self.theta0, self.A1, self.B1, self.theta_t])

    def table(self, *, lateral: bool = True) -> str:
        """The trim for reading: controls, attitude and flapping in degrees, inflow, thrust
        (N) and torque (N m), one quantity a line. ``lateral=False`` leaves out the lateral
        cyclic, pedal and bank, which the longitudinal trim holds at zero. A batched trim
        (a sweep's) shows each quantity's values in a list.

        Args:
            lateral: include the lateral cyclic, pedal and bank lines.

        Returns:
            The lines, joined by newlines.
        """

        def deg(x, spec="10.4f"):
            return _cells(np.degrees(np.asarray(x, float)), spec)

        lines = [
            f"  collective theta0   {deg(self.theta0)} deg  "
            f"(theta0_75 {deg(self.theta0_75, '.4f')} deg)",
            f"  cyclic B1           {deg(self.B1)} deg",
            f"  pitch attitude      {deg(self.pitch_attitude)} deg  "
            f"(alpha above the flight path {deg(self.alpha, '.4f')} deg)",
            f"  flapping a0, a1, b1 {deg(self.a0)} {deg(self.a1)} {deg(self.b1)} deg",
            f"  inflow lambda_i     {_cells(self.lambda_i, '10.6f')}",
            f"  thrust              {_cells(self.thrust, '10.1f')} N",
            f"  torque              {_cells(self.torque, '10.1f')} N m",
        ]
        if lateral:
            lines += [
                f"  lateral cyclic A1   {deg(self.A1)} deg",
                f"  pedal theta_t       {deg(self.theta_t)} deg",
                f"  bank angle          {deg(self.bank_angle)} deg  "
                f"(roll attitude {deg(self.roll_attitude, '.4f')} deg)",
            ]
        return "\n".join(lines)

    def status(self) -> str:
        """Whether the trim converged, in words.

        Returns:
            ``"converged (residual 3.4e-16)"`` or ``"NOT CONVERGED (residual ...)"``; for a
            batched trim the count not converged and the largest residual.
        """
        conv = np.asarray(self.converged)
        res = np.asarray(self.residual, float)
        if conv.ndim == 0:
            word = "converged" if bool(conv) else "NOT CONVERGED"
            return f"{word} (residual {format_number(res, '.3g')})"
        n_bad = int(np.count_nonzero(~conv))
        word = "all converged" if not n_bad else f"{n_bad} of {conv.size} NOT CONVERGED"
        return f"{word} (largest residual {format_number(np.nanmax(res), '.3g')})"

    def __str__(self) -> str:
        # the longitudinal trim holds A1, theta_t and bank at exactly zero: nothing to show
        held = all(np.all(np.asarray(x) == 0) for x in (self.A1, self.theta_t, self.bank_angle))
        return f"trim: {self.status()}\n{self.table(lateral=not held)}"


def _cells(x, spec: str) -> str:
    """One number, or a short list of them (a batched trim), formatted with ``spec``."""
    x = np.asarray(x, float)
    if x.ndim == 0:
        return format_number(x, spec)
    flat = [format_number(v, spec.lstrip("0123456789")) for v in x.ravel()]
    if len(flat) > 8:
        flat = [*flat[:3], "...", *flat[-3:]]
    return "[" + ", ".join(flat) + "]"


def _controls(x):
    zero = jnp.zeros_like(x[0])  # a constant: no tangent in the trim's Jacobian
    if x.shape[0] == 3:
        return jnp.stack([x[0], zero, x[1], zero])
    return jnp.stack([x[0], x[3], x[1], x[4]])


def _residual(x, params):
    """Scaled equilibrium residual: forces / W, moments / (W R), flight-path axes."""
    heli, flight = params
    # The longitudinal trim (3 unknowns) holds A1 = theta_t = bank = 0: symmetric flight.
    symmetric = x.shape[0] == 3
    force, moment, _, _ = wind_loads(heli, flight, x[2], _controls(x), symmetric=symmetric)
    return _balance(x, heli, flight, force, moment)


def _balance(x, heli, flight, force, moment):
    """:func:`_residual` from the loads ``wind_loads`` gives at ``x``."""
    W = heli.mass.mass * G
    tau = flight.climb_angle
    scale_m = W * heli.rotor.radius
    if x.shape[0] == 3:
        return jnp.stack(
            [
                (force[0] - W * jnp.sin(tau)) / W,
                (force[2] + W * jnp.cos(tau)) / W,
                moment[1] / scale_m,
            ]
        )
    phi = x[5]
    return jnp.stack(
        [
            (force[0] - W * jnp.sin(tau)) / W,
            (force[2] + W * jnp.cos(tau) * jnp.cos(phi)) / W,
            moment[1] / scale_m,
            (force[1] + W * jnp.cos(tau) * jnp.sin(phi)) / W,
            moment[0] / scale_m,
            moment[2] / scale_m,
        ]
    )


def initial_guess(heli: Helicopter, flight: Flight) -> jax.Array:
    """Starting point for Newton from the textbook approximations of a centrally hinged rotor.

    The disc tilts forward by the drag-to-weight ratio, the shaft-relative flapping is
    small (moment balance with a centred CG), so ``alpha = shaft_tilt - D/W`` and ``B1`` cancels
    the flap-back ``a1_nfp = 2 mu (4/3 theta0 + twist - lambda)/(1 - mu^2/2)``; the collective
    follows from Bramwell's thrust formula with Glauert inflow (a few fixed-point passes).

    Args:
        heli: the helicopter.
        flight: the flight condition.

    Returns:
        ``(theta0, B1, alpha, A1, theta_t, bank)`` (rad), shape ``(6, *batch)``.
    """
    r = heli.rotor
    tip = r.omega * r.radius
    W = heli.mass.mass * G
    rho = flight.density
    V = flight.speed
    mu = V / tip
    drag = 0.5 * rho * heli.fuselage.drag_area * V * jnp.abs(V) + W * jnp.sin(flight.climb_angle)
    tilt = drag / W  # forward disc tilt from the flight path (rad)
    C_T = W / (rho * r.disc_area * tip**2) * jnp.sqrt(1.0 + tilt**2)
    a_s = r.lift_slope * r.solidity
    lam_i = jnp.sqrt(C_T / 2.0)
    for _ in range(4):
        lam_i = C_T / (2.0 * jnp.sqrt(mu**2 + (lam_i + mu * tilt) ** 2))
    lam = lam_i + mu * tilt
    B1 = 0.0 * mu
    theta0 = 0.0 * mu
    for _ in range(2):
        theta0 = 3.0 * (2.0 * C_T / a_s - r.twist * (1 + mu**2) / 4.0 + (lam + mu * B1) / 2.0)
        theta0 = theta0 / (1.0 + 1.5 * mu**2)
        B1 = 2.0 * mu * (4.0 / 3.0 * theta0 + r.twist - lam - mu * B1) / (1.0 - 0.5 * mu**2)
    alpha = r.shaft_tilt - tilt
    # Tail rotor: its side force balances the torque Q = (C_T lambda + s delta/8 (1 + 3 mu^2))
    # rho A (Omega R)^2 R; bank balances the side force.
    C_Q = C_T * lam + r.solidity * r.profile_drag / 8.0 * (1.0 + 3.0 * mu**2)
    Q = C_Q * rho * r.disc_area * tip**2 * r.radius
    tr = heli.tail_rotor
    arm = tr.arm + heli.mass.cg_x
    T_tr = Q / (arm * jnp.cos(tr.cant))
    tip_tr = tr.omega * tr.radius
    C_T_tr = T_tr / (rho * jnp.pi * tr.radius**2 * tip_tr**2)
    theta_t = 3.0 * (2.0 * C_T_tr / (tr.lift_slope * tr.solidity) + jnp.sqrt(C_T_tr / 2.0) / 2.0)
    phi = -T_tr * jnp.cos(tr.cant) / W
    return jnp.stack([theta0, B1, alpha, 0.0 * mu, theta_t, phi])


def require_tail_rotor(heli: Helicopter) -> None:
    """Raise where the full trim is asked of a helicopter without a tail rotor.

    Args:
        heli: the helicopter.

    Raises:
        ValueError: ``heli.tail_rotor`` is absent (nothing would balance the main rotor's
            torque).
    """
    if heli.tail_rotor.absent:
        raise ValueError(
            f"{heli.name}: the full trim balances the main rotor's torque with the tail rotor, "
            "and [tail_rotor] is absent; use the longitudinal trim (lateral=False) or describe "
            "the tail rotor"
        )


def trim(heli: Helicopter, flight: Flight, *, lateral: bool = True) -> Trim:
    """Trim ``heli`` in ``flight``; differentiable in every leaf of both (implicit function).

    ``lateral=True`` (default) solves the full six-equation trim; ``lateral=False`` the
    symmetric longitudinal trim of Bramwell's split (A1, theta_t and bank held at zero).

    ``converged`` is ``residual < trim_tolerance(dtype)`` (finite): the same test, passed to
    :func:`jaxheli._solvers.newton_solve` as its ``tolerance``, makes the derivatives NaN
    (``jax.grad``, ``jvp``, ``jacfwd``) where the trim did not converge, and leaves them, and
    every value, unchanged where it did.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        lateral: solve the full six-equation trim (else the symmetric three-equation one).

    Returns:
        The trimmed state (angles in rad, loads in N and N m), with ``converged`` and
        ``residual``.

    Raises:
        ValueError: the full trim of a helicopter whose tail rotor is absent (nothing would
            balance the main rotor's torque).
    """
    if lateral:
        require_tail_rotor(heli)
    x0 = initial_guess(heli, flight)
    if not lateral:
        x0 = x0[:3]
    tol = trim_tolerance(x0.dtype)
    x = newton_solve(_residual, x0, (heli, flight), TRIM_ITERATIONS, TRIM_RESIDUAL_SCALE, tol)
    force, moment, rl, _ = wind_loads(heli, flight, x[2], _controls(x), symmetric=not lateral)
    # The residual norm from the same loads (one evaluation, not two); like newton's, its
    # derivative is zero.
    err = jax.lax.stop_gradient(jnp.max(jnp.abs(_balance(x, heli, flight, force, moment))))
    return trim_state_at(x, heli, flight, rl, err, lateral)


def trim_state_at(
    x: jax.Array,
    heli: Helicopter,
    flight: Flight,
    rl: RotorLoads,
    err: jax.Array,
    lateral: bool,
) -> Trim:
    """The :class:`Trim` at the solution ``x`` of :func:`trim`'s Newton steps (rad), from the
    rotor loads ``rl`` there and the residual norm ``err`` (scaled, as :func:`trim`'s;
    converged where finite and below the tolerance of ``x``'s dtype); ``lateral``: ``x`` holds
    the full trim's six unknowns (else the symmetric trim's three)."""
    tol = trim_tolerance(x.dtype)
    zero = jnp.zeros_like(x[0])
    A1, theta_t, bank = (x[3], x[4], x[5]) if lateral else (zero, zero, zero)
    pitch, roll = euler_angles(x[2], bank, flight.climb_angle)
    return Trim(
        theta0=x[0],
        B1=x[1],
        A1=A1,
        theta_t=theta_t,
        alpha=x[2],
        pitch_attitude=pitch,
        bank_angle=bank,
        roll_attitude=roll,
        a0=rl.a0,
        a1=rl.a1,
        b1=rl.b1,
        lambda_i=rl.lambda_i,
        thrust=rl.thrust,
        torque=rl.torque,
        theta0_75=x[0] + 0.75 * heli.rotor.twist,
        converged=jnp.isfinite(err) & (err < tol),
        residual=err,
    )
