"""Stability and control derivatives by automatic differentiation of the force model.

The derivatives are the Jacobian of :func:`jaxheli.model.wind_loads` at trim, in Bramwell's
wind axes (x along the flight path, z down, fixed in the body; MODEL.md 1). The inflow is
re-solved at every perturbed state because the rotor solves it inside the force model.

Dimensional derivatives are per unit mass (forces) or per unit pitch inertia (moments), as in
Padfield: ``Xu = X_u / m`` (1/s), ``Xq = X_q / m`` (m/(s rad)), ``Mu = M_u / Iyy``
(rad/(m s)), ``Mq = M_q / Iyy`` (1/s), ``Mwdot = M_wdot / Iyy`` (rad/m), control derivatives
per rad of ``B1`` / ``theta0``. Bramwell's non-dimensional set is :func:`nondimensional`.

The downwash lag (Bramwell 5.7): the tailplane sees the rotor induced velocity of a time
``tau = l_T U / (U^2 + v_i^2)`` earlier (the wake convects with ``U``; the smooth fade makes
the lag vanish in hover, where the wake goes down, not aft), so
``M_wdot = -tau (dM/dv_i,tail) (dv_i/dw)``. Like Bramwell, the model keeps ``Mwdot`` only
(``Z_wdot`` of a tailplane is negligible against the mass).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxheli._solvers import matvec
from jaxheli.linear._trim import Trim, trim
from jaxheli.model._flight import Flight
from jaxheli.model._forces import body_loads, wind_loads
from jaxheli.model._frames import inertia_tensor, pitch_rotation, wind_axes_inertia
from jaxheli.model._helicopter import G, Helicopter

#: Names of the longitudinal derivatives, in table order.
LONGITUDINAL_NAMES = (
    "Xu", "Xw", "Xq", "Zu", "Zw", "Zq", "Mu", "Mw", "Mq", "Mwdot",
    "X_B1", "X_theta0", "Z_B1", "Z_theta0", "M_B1", "M_theta0",
)  # fmt: skip

LONGITUDINAL_UNITS = {
    "Xu": "1/s", "Xw": "1/s", "Xq": "m/(s rad)", "Zu": "1/s", "Zw": "1/s", "Zq": "m/(s rad)",
    "Mu": "rad/(m s)", "Mw": "rad/(m s)", "Mq": "1/s", "Mwdot": "rad/m",
    "X_B1": "m/(s^2 rad)", "X_theta0": "m/(s^2 rad)", "Z_B1": "m/(s^2 rad)",
    "Z_theta0": "m/(s^2 rad)", "M_B1": "1/s^2", "M_theta0": "1/s^2",
}  # fmt: skip


class LongitudinalDerivatives(NamedTuple):
    """Longitudinal stability and control derivatives, wind axes, per unit mass / Iyy.

    Attribute access by the usual names (``d.Xu``, ``d.Mq``, ``d.M_B1``...); units in
    :data:`LONGITUDINAL_UNITS`. ``Iyy`` (kg m^2) and ``mass`` (kg) are carried to form force
    derivatives.
    """

    Xu: jax.Array
    Xw: jax.Array
    Xq: jax.Array
    Zu: jax.Array
    Zw: jax.Array
    Zq: jax.Array
    Mu: jax.Array
    Mw: jax.Array
    Mq: jax.Array
    Mwdot: jax.Array
    X_B1: jax.Array
    X_theta0: jax.Array
    Z_B1: jax.Array
    Z_theta0: jax.Array
    M_B1: jax.Array
    M_theta0: jax.Array
    mass: jax.Array
    Iyy: jax.Array

    def table(self) -> str:
        """A readable table of the derivatives with units.

        Returns:
            One line a derivative of :data:`LONGITUDINAL_NAMES`: name, value, SI unit.
        """
        return format_table({n: getattr(self, n) for n in LONGITUDINAL_NAMES}, LONGITUDINAL_UNITS)


def format_table(values: dict, units: dict) -> str:
    """A table of named scalar values with their units.

    Args:
        values: name -> scalar (a number or a 0-d array).
        units: name -> unit string; a name missing here gets no unit.

    Returns:
        A header line, then one line a value: name, value (6 significant digits), unit.
    """
    lines = [f"{'derivative':<12}{'value':>14}  unit"]
    for name, v in values.items():
        lines.append(f"{name:<12}{float(v) + 0.0:>14.6g}  {units.get(name, '')}")
    return "\n".join(lines)


def downwash_lag(heli: Helicopter, flight: Flight, trim_state: Trim) -> jax.Array:
    """Time (s) for the rotor wake to reach the tailplane, ``l_T U / (U^2 + v_i^2)``.

    Args:
        heli: the helicopter (its tail arm ``l_T`` (m) and rotor).
        flight: the flight condition (speed ``U``, m/s).
        trim_state: the trim (its induced inflow ratio gives ``v_i``, m/s).

    Returns:
        The lag (s), zero in hover.
    """
    U = flight.speed
    v_i = trim_state.lambda_i * heli.rotor.omega * heli.rotor.radius
    return heli.tail_arm * U / (U**2 + v_i**2)


def state_and_control_jacobians(
    loads: Callable[[jax.Array, jax.Array], jax.Array],
    n_states: int,
    n_controls: int,
    dtype: jnp.dtype,
) -> tuple[jax.Array, jax.Array]:
    """``(d loads/d states, d loads/d controls)`` at zero increments, for
    ``loads(states, controls)`` (1-D increments; ``loads`` returns an array).

    One forward-mode pass carries a tangent for every state and control, so the force model
    is traced and compiled once, not once per group of tangents. Two passes (the states, then
    the controls) build a larger program (the coupled model's is half as large again), and
    the reverse-mode gradient of the longitudinal roots compiles and runs slower with them;
    they run a sweep, and the optimiser's forward-mode design Jacobian, up to about a tenth
    faster per point, and compile no faster (``benchmarks/latency.py``, its stage table).

    Args:
        loads: ``loads(states, controls)`` -> 1-D array of ``k`` loads.
        n_states: length of the state increment.
        n_controls: length of the control increment.
        dtype: floating dtype of the zero increments.

    Returns:
        ``(k, n_states)`` and ``(k, n_controls)`` Jacobians.
    """
    states0, controls0 = jnp.zeros(n_states, dtype=dtype), jnp.zeros(n_controls, dtype=dtype)
    return jax.jacfwd(loads, argnums=(0, 1))(states0, controls0)


def derivatives(
    heli: Helicopter, flight: Flight, trim_state: Trim | None = None
) -> LongitudinalDerivatives:
    """Longitudinal stability and control derivatives at the trim of ``heli`` in ``flight``.

    Without ``trim_state`` the symmetric longitudinal trim is used (Bramwell's split,
    ``jaxheli.trim(heli, flight, lateral=False)``); pass the full trim to linearise about it.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        trim_state: the trim to linearise about; None: the symmetric trim, solved here.

    Returns:
        The derivatives in wind axes, per unit mass (forces) and per unit ``Iyy`` (moments);
        units in :data:`LONGITUDINAL_UNITS`.

    Raises:
        ValueError: from :func:`trim` when it is solved here (see there).
    """
    if trim_state is None:
        return _symmetric_derivatives(heli, flight, trim(heli, flight, lateral=False))
    return _derivatives(heli, flight, trim_state, symmetric=False)


def _symmetric_derivatives(heli: Helicopter, flight: Flight, trim_state: Trim):
    """:func:`derivatives` about the symmetric trim ``trim(heli, flight, lateral=False)``
    (``A1 = theta_t = bank = 0`` by construction), with the rotor's symmetric-flight closed
    forms: the same numbers, fewer operations. Private: about any other trim it would drop
    the lateral cyclic's terms, so only callers that made the trim themselves use it."""
    return _derivatives(heli, flight, trim_state, symmetric=True)


def _derivatives(heli, flight, trim_state, symmetric: bool) -> LongitudinalDerivatives:
    controls = trim_state.controls

    def loads(states, inputs):
        # states = (u, w, q, dv_i at the tailplane), inputs = (B1, theta0); exact zeros
        # elsewhere (constants, so the Jacobians carry no tangents for v, p, r, A1, theta_t)
        zero = jnp.zeros_like(states[0])
        dx = jnp.stack([states[0], zero, states[1], zero, states[2], zero])
        dc = jnp.stack([inputs[1], zero, inputs[0], zero])
        f, m, _, v_i = wind_loads(
            heli, flight, trim_state.alpha, controls, dx, dc, states[3], symmetric
        )
        return jnp.stack([f[0], f[2], m[1], v_i])

    dtype = jnp.result_type(float, trim_state.alpha)
    J_states, J_inputs = state_and_control_jacobians(loads, 4, 2, dtype)
    # columns (u, w, q, B1, theta0, dv_i at the tailplane)
    J = jnp.concatenate([J_states[:, :3], J_inputs, J_states[:, 3:]], axis=1)
    return _longitudinal_from_jacobian(J, heli, flight, trim_state)


def _longitudinal_from_jacobian(J, heli, flight, trim_state) -> LongitudinalDerivatives:
    """The derivatives from ``J``, the Jacobian of the wind-axes ``(X, Z, M, v_i)`` with
    respect to ``(u, w, q, B1, theta0, dv_i at the tailplane)`` at the trim."""
    m = heli.mass.mass
    Iyy = heli.mass.Iyy  # unchanged by the rotation to wind axes, which is about y
    X, Z, M, VI = J[0] / m, J[1] / m, J[2] / Iyy, J[3]
    lag = downwash_lag(heli, flight, trim_state)
    dvi_dw = VI[1]
    return LongitudinalDerivatives(
        Xu=X[0], Xw=X[1], Xq=X[2],
        Zu=Z[0], Zw=Z[1], Zq=Z[2],
        Mu=M[0], Mw=M[1], Mq=M[2],
        Mwdot=-lag * M[5] * dvi_dw,
        X_B1=X[3], X_theta0=X[4], Z_B1=Z[3], Z_theta0=Z[4], M_B1=M[3], M_theta0=M[4],
        mass=m + 0.0 * X[0], Iyy=Iyy + 0.0 * X[0],
    )  # fmt: skip


class BramwellScales(NamedTuple):
    """Bramwell's reference quantities (MODEL.md 3)."""

    t_hat: jax.Array  #: aerodynamic unit of time W/(g rho s A Omega R) (s)
    mu_star: jax.Array  #: relative density W/(g rho s A R)
    w_c: jax.Array  #: weight coefficient W/(rho s A (Omega R)^2)
    iB: jax.Array  #: Iyy/(m R^2)
    mu: jax.Array  #: advance ratio V/(Omega R)
    force_rate: jax.Array  #: rho s A Omega R (N s/m): unit of Xu, Zw...


def bramwell_scales(heli: Helicopter, flight: Flight) -> BramwellScales:
    """Bramwell's reference quantities of ``heli`` in ``flight`` (MODEL.md 3).

    Args:
        heli: the helicopter (rotor, mass, pitch inertia).
        flight: the flight condition (speed, density).

    Returns:
        The scales: aerodynamic unit of time (s), relative density, weight coefficient,
        inertia ratio, advance ratio and ``rho s A Omega R`` (N s/m).
    """
    r = heli.rotor
    m = heli.mass.mass
    sA = r.solidity * r.disc_area
    rho = flight.density
    force_rate = rho * sA * r.omega * r.radius
    return BramwellScales(
        t_hat=m / force_rate,
        mu_star=m / (rho * sA * r.radius),
        w_c=m * G / (rho * sA * (r.omega * r.radius) ** 2),
        iB=heli.mass.Iyy / (m * r.radius**2),
        mu=flight.speed / (r.omega * r.radius),
        force_rate=force_rate,
    )


class NondimensionalDerivatives(NamedTuple):
    """Bramwell's non-dimensional longitudinal set (MODEL.md 3; Bramwell 5.2.1).

    ``x_u = X_u/(rho s A Omega R)``, ``x_q = X_q/(rho s A Omega R^2)``, ``m_u = mu* m_u'/iB``
    with ``m_u' = M_u/(rho s A Omega R^2)``, ``m_q = m_q'/iB``, ``m_wdot = m_wdot'/iB``,
    ``x_B1 = X_B1/(rho s A (Omega R)^2)``, ``m_B1 = mu* m_B1'/iB``, where X_u... are force
    derivatives (not per unit mass).
    """

    x_u: jax.Array
    x_w: jax.Array
    x_q: jax.Array
    z_u: jax.Array
    z_w: jax.Array
    z_q: jax.Array
    m_u: jax.Array
    m_w: jax.Array
    m_q: jax.Array
    m_wdot: jax.Array
    x_B1: jax.Array
    x_theta0: jax.Array
    z_B1: jax.Array
    z_theta0: jax.Array
    m_B1: jax.Array
    m_theta0: jax.Array
    scales: BramwellScales


def nondimensional(
    d: LongitudinalDerivatives, heli: Helicopter, flight: Flight
) -> NondimensionalDerivatives:
    """Bramwell's non-dimensional derivatives from the dimensional ones.

    Args:
        d: the dimensional longitudinal derivatives (:func:`derivatives`).
        heli: the helicopter they belong to.
        flight: the flight condition they were taken in.

    Returns:
        Bramwell's non-dimensional set with its scales.
    """
    s = bramwell_scales(heli, flight)
    r = heli.rotor
    m, Iyy, R, Om = d.mass, d.Iyy, r.radius, r.omega
    fr = s.force_rate  # rho s A Omega R
    ctrl_force = fr * Om * R  # rho s A (Omega R)^2
    mom = fr * R  # rho s A Omega R^2, unit of M_u
    return NondimensionalDerivatives(
        x_u=m * d.Xu / fr, x_w=m * d.Xw / fr, x_q=m * d.Xq / (fr * R),
        z_u=m * d.Zu / fr, z_w=m * d.Zw / fr, z_q=m * d.Zq / (fr * R),
        m_u=s.mu_star * (Iyy * d.Mu / mom) / s.iB,
        m_w=s.mu_star * (Iyy * d.Mw / mom) / s.iB,
        m_q=(Iyy * d.Mq / (mom * R)) / s.iB,
        m_wdot=(Iyy * d.Mwdot / (fr / Om * R)) / s.iB,
        x_B1=m * d.X_B1 / ctrl_force, x_theta0=m * d.X_theta0 / ctrl_force,
        z_B1=m * d.Z_B1 / ctrl_force, z_theta0=m * d.Z_theta0 / ctrl_force,
        m_B1=s.mu_star * (Iyy * d.M_B1 / (ctrl_force * R)) / s.iB,
        m_theta0=s.mu_star * (Iyy * d.M_theta0 / (ctrl_force * R)) / s.iB,
        scales=s,
    )  # fmt: skip


# ------------------------------------------------------------------------------- lateral
LATERAL_NAMES = (
    "Yv", "Yp", "Yr", "Lv", "Lp", "Lr", "Nv", "Np", "Nr",
    "Y_A1", "Y_theta_t", "L_A1", "L_theta_t", "N_A1", "N_theta_t",
)  # fmt: skip

LATERAL_UNITS = {
    "Yv": "1/s", "Yp": "m/(s rad)", "Yr": "m/(s rad)", "Lv": "rad/(m s)", "Lp": "1/s",
    "Lr": "1/s", "Nv": "rad/(m s)", "Np": "1/s", "Nr": "1/s", "Y_A1": "m/(s^2 rad)",
    "Y_theta_t": "m/(s^2 rad)", "L_A1": "1/s^2", "L_theta_t": "1/s^2", "N_A1": "1/s^2",
    "N_theta_t": "1/s^2",
}  # fmt: skip


class LateralDerivatives(NamedTuple):
    """Lateral-directional stability and control derivatives, flight-path (wind) axes.

    Per unit mass (``Yv = Y_v/m``...) and per unit moment of inertia in the same axes
    (``Lv = L_v/Ixx``, ``Nr = N_r/Izz``): these are the plain, not the Ixz-"primed", values;
    the state matrix applies the product of inertia (Bramwell 5.96-5.97). ``Ixx, Izz, Ixz``
    are the inertias in these axes (kg m^2, rotated from body axes by the trim pitch).
    """

    Yv: jax.Array
    Yp: jax.Array
    Yr: jax.Array
    Lv: jax.Array
    Lp: jax.Array
    Lr: jax.Array
    Nv: jax.Array
    Np: jax.Array
    Nr: jax.Array
    Y_A1: jax.Array
    Y_theta_t: jax.Array
    L_A1: jax.Array
    L_theta_t: jax.Array
    N_A1: jax.Array
    N_theta_t: jax.Array
    mass: jax.Array
    Ixx: jax.Array
    Izz: jax.Array
    Ixz: jax.Array

    def table(self) -> str:
        """A readable table of the derivatives with units.

        Returns:
            One line a derivative of :data:`LATERAL_NAMES`: name, value, SI unit.
        """
        return format_table({n: getattr(self, n) for n in LATERAL_NAMES}, LATERAL_UNITS)


def lateral_derivatives(
    heli: Helicopter, flight: Flight, trim_state: Trim | None = None
) -> LateralDerivatives:
    """Lateral stability and control derivatives about the (full, default) trim.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        trim_state: the trim to linearise about; None: the full trim, solved here.

    Returns:
        The derivatives in flight-path (wind) axes, per unit mass and per unit inertia in
        those axes; units in :data:`LATERAL_UNITS`.

    Raises:
        ValueError: from :func:`trim` when it is solved here (see there).
    """
    if trim_state is None:
        trim_state = trim(heli, flight)
    controls = trim_state.controls

    def loads(states, inputs):
        # states = (v, p, r), inputs = (A1, theta_t)
        zero = jnp.zeros_like(states[0])
        dx = jnp.stack([zero, states[0], zero, states[1], zero, states[2]])
        dc = jnp.stack([zero, inputs[0], zero, inputs[1]])
        f, m, _, _ = wind_loads(heli, flight, trim_state.alpha, controls, dx, dc)
        return jnp.stack([f[1], m[0], m[2]])

    dtype = jnp.result_type(float, trim_state.alpha)
    J = jnp.concatenate(state_and_control_jacobians(loads, 3, 2, dtype), axis=1)
    return _lateral_from_jacobian(J, heli, trim_state)


def _lateral_from_jacobian(J, heli, trim_state) -> LateralDerivatives:
    """:class:`LateralDerivatives` from the Jacobian of the wind-axis loads ``(Y, L, N)``
    with respect to ``(v, p, r, A1, theta_t)`` (3x5)."""
    Ixx, _, Izz, Ixz = wind_axes_inertia(heli, trim_state.alpha)
    m = heli.mass.mass
    Y, L, N = J[0] / m, J[1] / Ixx, J[2] / Izz
    return LateralDerivatives(
        Yv=Y[0], Yp=Y[1], Yr=Y[2], Lv=L[0], Lp=L[1], Lr=L[2], Nv=N[0], Np=N[1], Nr=N[2],
        Y_A1=Y[3], Y_theta_t=Y[4], L_A1=L[3], L_theta_t=L[4], N_A1=N[3], N_theta_t=N[4],
        mass=m + 0.0 * Y[0], Ixx=Ixx, Izz=Izz, Ixz=Ixz,
    )  # fmt: skip


class LateralNondimensional(NamedTuple):
    """Bramwell's non-dimensional lateral set (MODEL.md 3; Bramwell 5.6.1).

    ``y_v = Y_v/(rho s A Omega R)``, ``y_p = Y_p/(rho s A Omega R^2)`` (``y_r`` likewise),
    ``l_v = mu* l_v'/iA`` with ``l_v' = L_v/(rho s A Omega R^2)``, ``l_p = l_p'/iA`` with
    ``l_p' = L_p/(rho s A Omega R^3)``, ``n_* `` likewise with ``iC``; controls
    ``y_A1 = Y_A1/(rho s A Omega^2 R^2)``, ``l_A1 = mu* l_A1'/iA`` with
    ``l_A1' = L_A1/(rho s A Omega^2 R^3)``. ``iA, iC, iE`` are Ixx, Izz, Ixz over m R^2.
    """

    y_v: jax.Array
    y_p: jax.Array
    y_r: jax.Array
    l_v: jax.Array
    l_p: jax.Array
    l_r: jax.Array
    n_v: jax.Array
    n_p: jax.Array
    n_r: jax.Array
    y_A1: jax.Array
    y_theta_t: jax.Array
    l_A1: jax.Array
    l_theta_t: jax.Array
    n_A1: jax.Array
    n_theta_t: jax.Array
    iA: jax.Array
    iC: jax.Array
    iE: jax.Array
    scales: BramwellScales


def lateral_nondimensional(
    d: LateralDerivatives, heli: Helicopter, flight: Flight
) -> LateralNondimensional:
    """Bramwell's non-dimensional lateral derivatives from the dimensional ones.

    Args:
        d: the dimensional lateral derivatives (:func:`lateral_derivatives`).
        heli: the helicopter they belong to.
        flight: the flight condition they were taken in.

    Returns:
        Bramwell's non-dimensional lateral set with its scales and inertia ratios.
    """
    s = bramwell_scales(heli, flight)
    R, Om = heli.rotor.radius, heli.rotor.omega
    m = d.mass
    fr = s.force_rate
    ctrl = fr * Om * R
    mR2 = m * R**2
    iA, iC, iE = d.Ixx / mR2, d.Izz / mR2, d.Ixz / mR2
    mu = s.mu_star
    return LateralNondimensional(
        y_v=m * d.Yv / fr, y_p=m * d.Yp / (fr * R), y_r=m * d.Yr / (fr * R),
        l_v=mu * (d.Ixx * d.Lv / (fr * R)) / iA,
        l_p=(d.Ixx * d.Lp / (fr * R**2)) / iA, l_r=(d.Ixx * d.Lr / (fr * R**2)) / iA,
        n_v=mu * (d.Izz * d.Nv / (fr * R)) / iC,
        n_p=(d.Izz * d.Np / (fr * R**2)) / iC, n_r=(d.Izz * d.Nr / (fr * R**2)) / iC,
        y_A1=m * d.Y_A1 / ctrl, y_theta_t=m * d.Y_theta_t / ctrl,
        l_A1=mu * (d.Ixx * d.L_A1 / (ctrl * R)) / iA,
        l_theta_t=mu * (d.Ixx * d.L_theta_t / (ctrl * R)) / iA,
        n_A1=mu * (d.Izz * d.N_A1 / (ctrl * R)) / iC,
        n_theta_t=mu * (d.Izz * d.N_theta_t / (ctrl * R)) / iC,
        iA=iA, iC=iC, iE=iE, scales=s,
    )  # fmt: skip


# ------------------------------------------------------------------------------- body axes
BODY_STATES = ("u", "v", "w", "p", "q", "r")
CONTROLS = ("theta0", "A1", "B1", "theta_t")


#: Force rows and moment rows of :class:`BodyDerivatives`, in the order of ``F`` and ``Mo``.
BODY_FORCES = ("X", "Y", "Z")
BODY_MOMENTS = ("L", "M", "N")

#: Names of the body-axis derivatives by name (:meth:`BodyDerivatives.named`), in table order:
#: ``Xu ... Nr`` (rows X Y Z L M N, columns :data:`BODY_STATES`), then the control derivatives
#: ``X_theta0 ... N_theta_t`` (columns :data:`CONTROLS`).
BODY_NAMES = tuple(f + s for f in BODY_FORCES + BODY_MOMENTS for s in BODY_STATES) + tuple(
    f"{f}_{c}" for f in BODY_FORCES + BODY_MOMENTS for c in CONTROLS
)
#: The Ixz-primed rolling and yawing moment derivatives (Padfield's ``L'``, ``N'``), named
#: ``Lv'``, ``Nr'``, ``L_A1'``...
BODY_PRIMED_NAMES = tuple(n + "'" for n in BODY_NAMES if n[0] in "LN")


def _body_unit(name: str) -> str:
    row, col = name[0], name[1:].lstrip("_").rstrip("'")
    force = row in BODY_FORCES
    if col in CONTROLS:
        return "m/(s^2 rad)" if force else "1/s^2"
    if col in ("u", "v", "w"):
        return "1/s" if force else "rad/(m s)"
    return "m/(s rad)" if force else "1/s"


#: SI unit of every name of :data:`BODY_NAMES` and :data:`BODY_PRIMED_NAMES`, and ``Mwdot``.
BODY_UNITS = {n: _body_unit(n) for n in BODY_NAMES + BODY_PRIMED_NAMES} | {"Mwdot": "rad/m"}


class BodyDerivatives(NamedTuple):
    """Force and moment derivatives in body axes about the trim (for the coupled model).

    ``F`` (3x6) and ``Mo`` (3x6): raw force (N) and moment (N m) derivatives with respect to
    the body velocities (m/s) and rates (rad/s) in the order :data:`BODY_STATES`; ``F_c``,
    ``Mo_c`` (3x4) with respect to the controls :data:`CONTROLS` (rad). ``J`` is the body
    inertia tensor (kg m^2), ``mass`` (kg), ``velocity`` the trim body velocity (m/s).
    ``Mwdot`` (N m s^2/m) is the downwash-lag pitching moment per unit rate of change of the
    *flight-path-axes* normal velocity, ``alpha`` (rad) the body's pitch above the flight path.

    By name (Padfield's habit, MODEL.md 0): ``d.Xu`` is ``X_u / m`` (1/s), ``d.Lv`` is
    ``L_v / Ixx``, ``d.Mu`` is ``M_u / Iyy``, ``d.Nr`` is ``N_r / Izz`` (body inertias), every
    row and column of :data:`BODY_NAMES` (cross terms ``Lu``, ``Mv``, ``Lq``, ``Mp``... and
    controls ``M_B1``, ``N_theta_t``...); the Ixz-primed rows as Padfield tabulates them,
    ``L' = (Izz L + Ixz N)/(Ixx Izz - Ixz^2)``, ``N' = (Ixz L + Ixx N)/(Ixx Izz - Ixz^2)``
    (forces and moments, not per inertia), as ``d.Lv_primed``, ``d.Nr_primed``...
    (``"Lv'"`` in :meth:`named` and :meth:`table`): the roll and yaw accelerations that the
    equations of motion give. Units in :data:`BODY_UNITS`.
    """

    F: jax.Array
    Mo: jax.Array
    F_c: jax.Array
    Mo_c: jax.Array
    J: jax.Array
    mass: jax.Array
    velocity: jax.Array
    Mwdot: jax.Array
    alpha: jax.Array

    def named(self, primed: bool = True) -> dict[str, jax.Array]:
        """Every derivative of :data:`BODY_NAMES` by name (per unit mass / body inertia), then
        with ``primed`` those of :data:`BODY_PRIMED_NAMES`, then ``Mwdot`` (rad/m, per unit
        rate of change of the flight-path normal velocity). Units in :data:`BODY_UNITS`.

        Args:
            primed: include the Ixz-primed roll and yaw rows (``"Lv'"``...).

        Returns:
            Name -> value, in table order.
        """
        out = {n: _named_value(self, n) for n in BODY_NAMES}
        if primed:
            out |= {n: _named_value(self, n) for n in BODY_PRIMED_NAMES}
        out["Mwdot"] = self.Mwdot / self.J[1, 1]
        return out

    def table(self, primed: bool = True) -> str:
        """A readable table of :meth:`named` with units.

        Args:
            primed: include the Ixz-primed roll and yaw rows.

        Returns:
            One line a derivative: name, value, SI unit.
        """
        return format_table(self.named(primed), BODY_UNITS)


def _named_value(d: BodyDerivatives, name: str):
    """One named derivative of ``d`` (see :class:`BodyDerivatives`)."""
    primed = name.endswith("'")
    base = name.rstrip("'")
    row, col = base[0], base[1:].lstrip("_")
    if col in CONTROLS:
        forces, moments, j = d.F_c, d.Mo_c, CONTROLS.index(col)
    else:
        forces, moments, j = d.F, d.Mo, BODY_STATES.index(col)
    if row in BODY_FORCES:
        return forces[BODY_FORCES.index(row), j] / d.mass
    i = BODY_MOMENTS.index(row)
    if not primed:
        return moments[i, j] / d.J[i, i]
    # inertia_tensor holds -Ixz off the diagonal.
    Ixx, Izz, Ixz = d.J[0, 0], d.J[2, 2], -d.J[0, 2]
    det = Ixx * Izz - Ixz**2
    L, N = moments[0, j], moments[2, j]
    return (Izz * L + Ixz * N) / det if row == "L" else (Ixz * L + Ixx * N) / det


def _named_property(name: str) -> property:
    def get(self: BodyDerivatives) -> jax.Array:
        return _named_value(self, name)

    # The property takes its docstring from its getter (and help() and the docstring checks
    # read the getter's).
    get.__doc__ = f"``{name}`` ({BODY_UNITS[name]}); see :class:`BodyDerivatives`."
    get.__name__ = name.replace("'", "_primed")
    return property(get)


for _name in BODY_NAMES + BODY_PRIMED_NAMES:
    setattr(BodyDerivatives, _name.replace("'", "_primed"), _named_property(_name))
del _name


def body_derivatives(
    heli: Helicopter, flight: Flight, trim_state: Trim | None = None
) -> BodyDerivatives:
    """Derivatives of :func:`jaxheli.model.body_loads` at the trim, in body axes.

    Args:
        heli: the helicopter.
        flight: the flight condition.
        trim_state: the trim to linearise about; None: the full trim, solved here.

    Returns:
        The raw force (N) and moment (N m) derivatives with respect to the body velocities
        (m/s), rates (rad/s) and controls (rad), with the inertia, mass and trim velocity;
        by name through its properties.

    Raises:
        ValueError: from :func:`trim` when it is solved here (see there).
    """
    if trim_state is None:
        trim_state = trim(heli, flight)
    vel0 = _trim_body_velocity(flight, trim_state.alpha)
    controls = trim_state.controls

    def loads(states, inputs):
        # states = body velocity (m/s) and rate (rad/s) increments, then the increment of the
        # induced velocity at the tailplane (m/s); inputs = control increments
        return _body_load_rows(heli, flight.density, vel0, states, controls + inputs)[0]

    dtype = jnp.result_type(float, trim_state.alpha)
    J_states, J_inputs = state_and_control_jacobians(loads, 7, 4, dtype)
    return _body_from_jacobians(J_states, J_inputs, heli, flight, trim_state)


def _trim_body_velocity(flight: Flight, alpha: jax.Array) -> jax.Array:
    """The trimmed motion's body velocity (m/s, body axes): the flight speed along the flight
    path, the body pitched ``alpha`` (rad) above it."""
    return matvec(
        pitch_rotation(alpha), jnp.stack([flight.speed, 0.0 * flight.speed, 0.0 * flight.speed])
    )


def _body_load_rows(heli, density, vel0, states, controls):
    """The loads the body-axis derivatives differentiate, ``(force (3, N), moment (3, N m),
    rotor induced velocity (m/s))`` of :func:`jaxheli.model.body_loads`, at body velocity
    ``vel0 + states[0:3]``, rate ``states[3:6]`` and ``dv_i`` at the tailplane ``states[6]``;
    with the rotor's loads. The induced velocity's row with the tailplane's column gives Mwdot
    in the same pass."""
    out = body_loads(heli, density, vel0 + states[0:3], states[3:6], controls, states[6])
    v_i = out.rotor.lambda_i * heli.rotor.omega * heli.rotor.radius
    return jnp.concatenate([out.force, out.moment, v_i[None]]), out.rotor


def _body_from_jacobians(J_states, J_inputs, heli, flight, trim_state) -> BodyDerivatives:
    """:class:`BodyDerivatives` from the Jacobians of the body loads ``(force (3), moment (3),
    rotor induced velocity)`` with respect to ``(u, v, w, p, q, r, dv_i at the tailplane)``
    (``J_states``, 7x7) and the controls ``(theta0, A1, B1, theta_t)`` (``J_inputs``, 7x4)."""
    R = pitch_rotation(trim_state.alpha)
    Jz = jnp.concatenate([J_states[:6, :6], J_inputs[:6]], axis=1)
    # Mwdot in flight-path axes: the pitching moment is the same in body and wind axes (the
    # rotation is about y); a wind-axis w is the body velocity R @ (0, 0, 1).
    dvi_dw = J_states[6, 0] * R[0, 2] + J_states[6, 2] * R[2, 2]
    Mwdot = -downwash_lag(heli, flight, trim_state) * J_states[4, 6] * dvi_dw
    return BodyDerivatives(
        F=Jz[:3, :6], Mo=Jz[3:, :6], F_c=Jz[:3, 6:], Mo_c=Jz[3:, 6:],
        J=inertia_tensor(heli), mass=heli.mass.mass + 0.0 * Jz[0, 0],
        velocity=_trim_body_velocity(flight, trim_state.alpha),
        Mwdot=Mwdot, alpha=trim_state.alpha,
    )  # fmt: skip
