"""Longitudinal equations of motion as a linear state-space model (MODEL.md 2-3).

Bramwell (5.5)-(5.7), per unit mass and inertia, with state ``x = (u, w, q, theta)`` in wind
axes and inputs ``(B1, theta0)``. The ``Mwdot`` term puts ``dw/dt`` in the pitch equation, so
the equations are ``M dx/dt = F x + G u`` and ``A = M^-1 F``, ``B = M^-1 G``.

The non-dimensional model is built independently from Bramwell's coefficients (5.8)-(5.10)
with state ``(u_hat, w_hat, dtheta/dtau, theta)`` and time ``tau = t / t_hat``; its roots
are ``lambda_hat = t_hat lambda``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxheli.linear._derivatives import (
    LateralDerivatives,
    LateralNondimensional,
    LongitudinalDerivatives,
    NondimensionalDerivatives,
    derivatives,
    lateral_derivatives,
    lateral_nondimensional,
    nondimensional,
)
from jaxheli.linear._trim import Trim
from jaxheli.linear._trimmed import trimmed_derivatives, trimmed_lateral_derivatives
from jaxheli.model._flight import Flight
from jaxheli.model._helicopter import G, Helicopter

#: SI unit of every state and input name the models use (velocities in m/s, rates in rad/s,
#: attitudes and controls in rad; Bramwell's non-dimensional states are ratios).
STATE_UNITS = {
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "theta": "rad", "phi": "rad", "psi": "rad",
    "B1": "rad", "A1": "rad", "theta0": "rad", "theta_t": "rad",
    "a0": "rad", "a1": "rad", "b1": "rad", "a0_dot": "rad/s", "a1_dot": "rad/s",
    "b1_dot": "rad/s", "lambda_0": "-", "lambda_s": "-", "lambda_c": "-",
    "u_hat": "-", "w_hat": "-", "v_hat": "-", "dtheta/dtau": "-", "dphi/dtau": "-",
    "dpsi/dtau": "-",
}  # fmt: skip


def units_of(names: Iterable[str]) -> tuple[str, ...]:
    """The SI units of state or input ``names`` (see :data:`STATE_UNITS`).

    Args:
        names: state or input names (``"u"``, ``"theta"``, ``"B1"``...).

    Returns:
        One unit string a name, in order.

    Raises:
        KeyError: a name that is no state or input of the models.
    """
    return tuple(STATE_UNITS[n] for n in names)


class StateOutput:
    """``C``, ``D`` or ``output_names`` of a state-space model whose outputs are its states,
    the default of every jaxheli model: ``y = C x + D u`` with ``C`` the identity and ``D``
    zero, batched like ``A`` and ``B``, named as the states. A class attribute of the model
    (not a field: nothing is stored, nothing added to the pytree). Other outputs (body rates,
    attitudes, the normal acceleration): :func:`jaxheli.control.outputs`."""

    def __init__(self, part: str):
        self.part = part
        self.__doc__ = {
            "C": "Output matrix (..., n, n): the identity, the outputs being the states.",
            "D": "Feedthrough matrix (..., n, m): zero.",
            "output_names": "The outputs' names: the state names.",
        }[part]

    def __get__(self, model, owner=None):
        if model is None:
            return self
        if self.part == "output_names":
            return tuple(model.state_names)
        A, B = model.A, model.B
        n = A.shape[-1]
        if self.part == "C":
            return jnp.broadcast_to(jnp.eye(n, dtype=A.dtype), A.shape[:-2] + (n, n))
        batch = jnp.broadcast_shapes(A.shape[:-2], B.shape[:-2])
        return jnp.zeros(batch + (n, B.shape[-1]), dtype=B.dtype)


LONGITUDINAL_STATES = ("u", "w", "q", "theta")
LONGITUDINAL_INPUTS = ("B1", "theta0")
NONDIMENSIONAL_STATES = ("u_hat", "w_hat", "dtheta/dtau", "theta")


class LinearModel(NamedTuple):
    """A linear model ``dx/dt = A x + B u``.

    ``A`` (4x4, SI: m/s, rad, rad/s), ``B`` (4x2, per rad of ``B1``, ``theta0``), and
    Bramwell's non-dimensional ``A_hat``, ``B_hat`` (per unit of ``tau = t/t_hat``); state and
    input names are module constants (:data:`LONGITUDINAL_STATES`...), reported by
    :attr:`state_names`. ``trim`` and ``derivatives`` are what the model was built from.
    """

    A: jax.Array
    B: jax.Array
    A_hat: jax.Array
    B_hat: jax.Array
    t_hat: jax.Array
    trim: Trim
    derivatives: LongitudinalDerivatives
    nondimensional: NondimensionalDerivatives

    state_names = LONGITUDINAL_STATES
    input_names = LONGITUDINAL_INPUTS
    C = StateOutput("C")
    D = StateOutput("D")
    output_names = StateOutput("output_names")
    nondimensional_state_names = NONDIMENSIONAL_STATES


def longitudinal_matrices(
    d: LongitudinalDerivatives, flight: Flight
) -> tuple[jax.Array, jax.Array]:
    """``(A, B)`` from dimensional derivatives (per unit mass / Iyy) by Bramwell (5.5)-(5.7).

    Args:
        d: the longitudinal derivatives (wind axes).
        flight: the flight condition (speed, m/s, and climb angle, rad).

    Returns:
        ``A`` (4x4, state ``(u, w, q, theta)`` in m/s, m/s, rad/s, rad) and ``B`` (4x2, per
        rad of ``(B1, theta0)``).
    """
    V, tau = flight.speed, flight.climb_angle
    z = 0.0 * d.Xu
    F = jnp.array(
        [
            [d.Xu, d.Xw, d.Xq, -G * jnp.cos(tau) + z],
            [d.Zu, d.Zw, d.Zq + V, -G * jnp.sin(tau) + z],
            [d.Mu, d.Mw, d.Mq, z],
            [z, z, z + 1.0, z],
        ]
    )
    Gm = jnp.array([[d.X_B1, d.X_theta0], [d.Z_B1, d.Z_theta0], [d.M_B1, d.M_theta0], [z, z]])
    return _solve_mwdot(F, Gm, d.Mwdot)


def _solve_mwdot(F, Gm, mwdot):
    # M = I - mwdot e_q e_w^T is unit lower triangular: its inverse adds mwdot * (w row).
    return F.at[2].add(mwdot * F[1]), Gm.at[2].add(mwdot * Gm[1])


def nondimensional_matrices(
    nd: NondimensionalDerivatives, flight: Flight
) -> tuple[jax.Array, jax.Array]:
    """``(A_hat, B_hat)`` from Bramwell's non-dimensional derivatives (5.8)-(5.10).

    Args:
        nd: the non-dimensional longitudinal derivatives with their scales.
        flight: the flight condition (climb angle, rad).

    Returns:
        ``A_hat`` (4x4, state :data:`NONDIMENSIONAL_STATES`, per unit of ``tau = t/t_hat``)
        and ``B_hat`` (4x2).
    """
    s = nd.scales
    tau = flight.climb_angle
    z = 0.0 * nd.x_u
    F = jnp.array(
        [
            [nd.x_u, nd.x_w, nd.x_q / s.mu_star, -s.w_c * jnp.cos(tau)],
            [nd.z_u, nd.z_w, nd.z_q / s.mu_star + s.mu, -s.w_c * jnp.sin(tau)],
            [nd.m_u, nd.m_w, nd.m_q, z],
            [z, z, z + 1.0, z],
        ]
    )
    Gm = jnp.array([[nd.x_B1, nd.x_theta0], [nd.z_B1, nd.z_theta0], [nd.m_B1, nd.m_theta0], [z, z]])
    return _solve_mwdot(F, Gm, nd.m_wdot)


def longitudinal(heli: Helicopter, flight: Flight, trim_state: Trim | None = None) -> LinearModel:
    """Trim, differentiate and assemble the longitudinal model of ``heli`` in ``flight``.

    By default about the symmetric longitudinal trim (Bramwell's split,
    ``trim(heli, flight, lateral=False)``); pass ``trim_state`` (e.g. the full trim) to
    linearise about another.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        trim_state: the trim to linearise about; None: the symmetric trim, solved here.

    Returns:
        The model: ``A``, ``B``, their non-dimensional forms, ``t_hat`` (s), and the trim and
        derivatives it was built from.

    Raises:
        ValueError: from :func:`trim` when it is solved here (see there).
    """
    if trim_state is None:
        t, d = trimmed_derivatives(heli, flight)
    else:
        t = trim_state
        d = derivatives(heli, flight, t)
    nd = nondimensional(d, heli, flight)
    A, B = longitudinal_matrices(d, flight)
    A_hat, B_hat = nondimensional_matrices(nd, flight)
    return LinearModel(A, B, A_hat, B_hat, nd.scales.t_hat, t, d, nd)


def hover_cubic(d: LongitudinalDerivatives) -> jax.Array:
    """Bramwell's uncoupled hover cubic, per unit mass and inertia (MODEL.md 7):
    ``s (s - Xu)(s - Mq) - Mu Xq s + g Mu = 0``; coefficients, highest power first.

    Args:
        d: the longitudinal derivatives in hover.

    Returns:
        The four coefficients, shape ``(4, *batch)``, the first 1 (units of 1/s powers).
    """
    one = 1.0 + 0.0 * d.Xu
    return jnp.stack([one, -(d.Xu + d.Mq), d.Xu * d.Mq - d.Mu * d.Xq, G * d.Mu])


# ------------------------------------------------------------------------------- lateral
LATERAL_STATES = ("v", "p", "r", "phi", "psi")
LATERAL_INPUTS = ("A1", "theta_t")
LATERAL_NONDIMENSIONAL_STATES = ("v_hat", "dphi/dtau", "dpsi/dtau", "phi", "psi")


class LateralModel(NamedTuple):
    """Lateral-directional linear model (Bramwell 5.95-5.100), flight-path axes.

    ``A`` (5x5 with heading, 4x4 without), ``B`` (inputs ``A1, theta_t``), Bramwell's
    non-dimensional ``A_hat``, ``B_hat`` (state ``v_hat, dphi/dtau, dpsi/dtau, phi, psi``),
    ``t_hat``; ``state_names`` tells which.
    """

    A: jax.Array
    B: jax.Array
    A_hat: jax.Array
    B_hat: jax.Array
    t_hat: jax.Array
    trim: Trim
    derivatives: LateralDerivatives
    nondimensional: LateralNondimensional
    heading: bool

    @property
    def state_names(self) -> tuple[str, ...]:
        """The state names: :data:`LATERAL_STATES`, without ``psi`` when ``heading`` is off."""
        return LATERAL_STATES if self.heading else LATERAL_STATES[:4]

    input_names = LATERAL_INPUTS
    C = StateOutput("C")
    D = StateOutput("D")
    output_names = StateOutput("output_names")


def _lateral_assemble(F, Gm, e_roll, e_yaw, heading):
    # Roll and yaw rows couple through the product of inertia: [1, -e_roll; -e_yaw, 1].
    det = 1.0 - e_roll * e_yaw
    r1, r2 = F[1], F[2]
    g1, g2 = Gm[1], Gm[2]
    F = F.at[1].set((r1 + e_roll * r2) / det).at[2].set((r2 + e_yaw * r1) / det)
    Gm = Gm.at[1].set((g1 + e_roll * g2) / det).at[2].set((g2 + e_yaw * g1) / det)
    if not heading:
        F, Gm = F[:4, :4], Gm[:4]
    return F, Gm


def lateral_matrices(
    d: LateralDerivatives,
    flight: Flight,
    bank_angle: jax.Array | float = 0.0,
    heading: bool = True,
) -> tuple[jax.Array, jax.Array]:
    """``(A, B)`` of Bramwell (5.95)-(5.97) per unit mass / inertia, state (v, p, r, phi, psi).

    Args:
        d: the lateral derivatives (flight-path axes).
        flight: the flight condition (speed, m/s, and climb angle, rad).
        bank_angle: the trim bank angle (rad), in the gravity term.
        heading: keep the heading state ``psi`` (else the first four states only).

    Returns:
        ``A`` (5x5, or 4x4 without heading; m/s, rad/s, rad) and ``B`` (per rad of
        ``(A1, theta_t)``).
    """
    V, tau = flight.speed, flight.climb_angle
    z = 0.0 * d.Yv
    g_phi = G * jnp.cos(tau) * jnp.cos(bank_angle)
    F = jnp.array(
        [
            [d.Yv, d.Yp, d.Yr - V, g_phi + z, G * jnp.sin(tau) + z],
            [d.Lv, d.Lp, d.Lr, z, z],
            [d.Nv, d.Np, d.Nr, z, z],
            [z, z + 1.0, z, z, z],
            [z, z, z + 1.0, z, z],
        ]
    )
    Gm = jnp.array(
        [
            [d.Y_A1, d.Y_theta_t],
            [d.L_A1, d.L_theta_t],
            [d.N_A1, d.N_theta_t],
            [z, z],
            [z, z],
        ]
    )
    return _lateral_assemble(F, Gm, d.Ixz / d.Ixx, d.Ixz / d.Izz, heading)


def lateral_nondimensional_matrices(
    nd: LateralNondimensional,
    flight: Flight,
    bank_angle: jax.Array | float = 0.0,
    heading: bool = True,
) -> tuple[jax.Array, jax.Array]:
    """``(A_hat, B_hat)`` from Bramwell's non-dimensional coefficients (5.98)-(5.100).

    Args:
        nd: the non-dimensional lateral derivatives with their scales.
        flight: the flight condition (climb angle, rad).
        bank_angle: the trim bank angle (rad).
        heading: keep the heading state (else the first four states only).

    Returns:
        ``A_hat`` (state :data:`LATERAL_NONDIMENSIONAL_STATES`, per unit of ``tau``) and
        ``B_hat``.
    """
    s = nd.scales
    tau = flight.climb_angle
    z = 0.0 * nd.y_v
    wc = s.w_c
    F = jnp.array(
        [
            [nd.y_v, nd.y_p / s.mu_star, nd.y_r / s.mu_star - s.mu,
             wc * jnp.cos(tau) * jnp.cos(bank_angle) + z, wc * jnp.sin(tau) + z],
            [nd.l_v, nd.l_p, nd.l_r, z, z],
            [nd.n_v, nd.n_p, nd.n_r, z, z],
            [z, z + 1.0, z, z, z],
            [z, z, z + 1.0, z, z],
        ]
    )  # fmt: skip
    Gm = jnp.array(
        [
            [nd.y_A1, nd.y_theta_t],
            [nd.l_A1, nd.l_theta_t],
            [nd.n_A1, nd.n_theta_t],
            [z, z],
            [z, z],
        ]
    )
    return _lateral_assemble(F, Gm, nd.iE / nd.iA, nd.iE / nd.iC, heading)


def lateral(
    heli: Helicopter, flight: Flight, trim_state: Trim | None = None, *, heading: bool = True
) -> LateralModel:
    """Trim (full), differentiate and assemble the lateral model of ``heli`` in ``flight``.

    ``heading=False`` drops the heading state ``psi``: exact in level flight, where psi does
    not feed back (its root is zero); in a climb or descent it couples through gravity.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        trim_state: the trim to linearise about; None: the full trim, solved here.
        heading: keep the heading state ``psi``.

    Returns:
        The model: ``A``, ``B``, their non-dimensional forms, ``t_hat`` (s), and the trim and
        derivatives it was built from.

    Raises:
        ValueError: from :func:`trim` when it is solved here (see there).
    """
    if trim_state is None:
        t, d = trimmed_lateral_derivatives(heli, flight)
    else:
        t, d = trim_state, lateral_derivatives(heli, flight, trim_state)
    nd = lateral_nondimensional(d, heli, flight)
    A, B = lateral_matrices(d, flight, t.bank_angle, heading)
    A_hat, B_hat = lateral_nondimensional_matrices(nd, flight, t.bank_angle, heading)
    return LateralModel(A, B, A_hat, B_hat, nd.scales.t_hat, t, d, nd, heading)
