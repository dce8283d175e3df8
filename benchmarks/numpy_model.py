"""The force-and-moment model, trim and linearisation written again in plain NumPy (no JAX).

This is the baseline a user would write without the library: the same physics as
:func:`jaxheli.model.wind_loads` (MODEL.md 4-5: blade-element rotor with uniform momentum
inflow and quasi-static flapping, fuselage, tailplane, fin, tail rotor), a trim by Newton's
method with a finite-difference Jacobian, stability derivatives by central finite differences
and the state matrix of Bramwell (5.5)-(5.7). Nothing here imports JAX: the helicopter is read
once into a :class:`Params` of Python floats (:func:`params`), the rotor's azimuth/radial
integrals are the generated polynomials of ``jaxheli/_rotor_closed_form.py`` (plain Python
arithmetic, no ``jax.numpy``; it evaluates on floats or NumPy arrays alike).

Every function is written on *components*: a vector is a tuple ``(x, y, z)`` whose entries are
floats or NumPy arrays of one common shape. Called with floats it evaluates one flight
condition (the per-point loop); called with arrays of shape ``(n,)`` it evaluates ``n``
conditions at once (the vectorised NumPy baseline): one code, two ways to run it.

Units SI; body axes x forward, y starboard, z down; wind axes x along the flight path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jaxheli.model import _rotor_closed_form as cf

#: Finite-difference steps: trim Jacobian (forward, rad), derivatives (central; m/s, rad/s, rad).
TRIM_FD_STEP = 1e-7
DERIV_STEP_VELOCITY = 1e-4
DERIV_STEP_ANGLE = 1e-5
TRIM_MAX_ITERATIONS = 20
TRIM_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Params:
    """All the numbers of a helicopter as Python floats (SI), plus the model's constants."""

    # rotor
    R: float
    chord: float
    Om: float
    a: float
    delta: float
    twist: float
    I_beta: float
    nu2: float  # lambda_beta^2
    k_hub: float  # hub moment per rad of disc tilt (N m/rad)
    blades: int
    direction: int
    hub_height: float
    hub_x: float
    shaft_tilt: float
    # mass
    m: float
    Ixx: float
    Iyy: float
    Izz: float
    Ixz: float
    cg_x: float
    # fuselage
    f_drag: float
    f_pitch: float
    f_yaw: float
    f_side: float
    # tailplane
    tp_area: float
    tp_arm: float
    tp_a: float
    tp_setting: float
    tp_k: float
    tp_height: float
    # fin
    fin_area: float
    fin_arm: float
    fin_height: float
    fin_a: float
    # tail rotor
    tr_R: float
    tr_s: float
    tr_Om: float
    tr_arm: float
    tr_height: float
    tr_cant: float
    tr_a: float
    # constants of the model
    g: float
    v_eps: float
    inflow_iterations: int

    @property
    def solidity(self) -> float:
        return self.blades * self.chord / (math.pi * self.R)

    @property
    def tail_arm(self) -> float:
        return self.tp_arm + self.cg_x

    @property
    def W(self) -> float:
        return self.m * self.g


def params(heli) -> Params:
    """Read a :class:`jaxheli.Helicopter` (scalar leaves) into plain floats, once."""
    from jaxheli.model import _airframe as airframe
    from jaxheli.model import _helicopter as helicopter
    from jaxheli.model import _inflow as inflow

    f = float
    r, ms = heli.rotor, heli.mass
    e = f(r.hinge_offset)
    ratio = f(r.hub_stiffness) / (f(r.blade_flap_inertia) * f(r.omega) ** 2) + 1.5 * e / (1 - e)
    return Params(
        R=f(r.radius), chord=f(r.chord), Om=f(r.omega), a=f(r.lift_slope),
        delta=f(r.profile_drag), twist=f(r.twist), I_beta=f(r.blade_flap_inertia),
        nu2=1.0 + ratio, k_hub=0.5 * r.blades * f(r.blade_flap_inertia) * f(r.omega) ** 2 * ratio,
        blades=int(r.blades), direction=int(r.direction), hub_height=f(r.hub_height),
        hub_x=f(r.hub_x), shaft_tilt=f(r.shaft_tilt),
        m=f(ms.mass), Ixx=f(ms.Ixx), Iyy=f(ms.Iyy), Izz=f(ms.Izz), Ixz=f(ms.Ixz),
        cg_x=f(ms.cg_x),
        f_drag=f(heli.fuselage.drag_area), f_pitch=f(heli.fuselage.pitch_moment_volume),
        f_yaw=f(heli.fuselage.yaw_moment_volume), f_side=f(heli.fuselage.side_area),
        tp_area=f(heli.tailplane.area), tp_arm=f(heli.tailplane.arm),
        tp_a=f(heli.tailplane.lift_slope), tp_setting=f(heli.tailplane.setting),
        tp_k=f(heli.tailplane.downwash_factor), tp_height=f(heli.tailplane.height),
        fin_area=f(heli.fin.area), fin_arm=f(heli.fin.arm), fin_height=f(heli.fin.height),
        fin_a=f(heli.fin.lift_slope),
        tr_R=f(heli.tail_rotor.radius), tr_s=f(heli.tail_rotor.solidity),
        tr_Om=f(heli.tail_rotor.omega), tr_arm=f(heli.tail_rotor.arm),
        tr_height=f(heli.tail_rotor.height), tr_cant=f(heli.tail_rotor.cant),
        tr_a=f(heli.tail_rotor.lift_slope),
        g=f(helicopter.G), v_eps=f(airframe.V_EPS),
        inflow_iterations=int(inflow.INFLOW_ITERATIONS),
    )  # fmt: skip


# ----------------------------------------------------------------------------- helpers
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def add(*vs):
    return tuple(sum(c) for c in zip(*vs, strict=True))


def _mat3(rows, like):
    """A (..., 3, 3) array from 3 rows of 3 components (floats or arrays)."""
    z = np.zeros(np.shape(like))
    return np.stack([np.stack([np.asarray(c) + z for c in row], axis=-1) for row in rows], -2)


# ----------------------------------------------------------------------------- rotor
def solve_inflow(P: Params, c0, c1, mu2, mu_z):
    """Glauert inflow for ``C_T = c0 + c1 lambda``: Newton with the analytic derivative."""
    x = np.sqrt(np.abs(c0) / 2.0 + 1e-8) + np.abs(mu_z)
    for _ in range(P.inflow_iterations):
        lam = x - mu_z
        s2 = mu2 + lam**2
        s = np.sqrt(s2)
        r = 2.0 * x * s - (c0 + c1 * lam)
        # At s = 0 (an unloaded rotor in hover) the library takes d(x s)/dx = 0, the limit.
        ds = np.where(s2 > 0.0, 2.0 * x * lam / np.where(s2 > 0.0, s, 1.0), 0.0)
        x = x - r / (2.0 * s + ds - c1)
    return x


def rotor_loads(P: Params, rho, v, w, th0, A1, B1):
    """Main rotor in shaft axes: ``(force, hub_moment, lambda_i, a1)`` (N, N m, -, rad)."""
    d, tw = P.direction, P.twist
    tip = P.Om * P.R
    mux, muy, muz = v[0] / tip, d * v[1] / tip, v[2] / tip
    p, q = d * w[0] / P.Om, w[1] / P.Om
    gamma = rho * P.a * P.chord * P.R**4 / P.I_beta
    out = cf.flap_harmonics(mux, muy, p, q, th0, tw, A1, B1)
    H = out[:9]
    diag = (P.nu2, -(P.nu2 - 1.0), -(P.nu2 - 1.0))
    lhs = _mat3(
        [[(diag[i] if i == j else 0.0) - gamma * H[3 * i + j] for j in range(3)] for i in range(3)],
        mux,
    )
    gyro = (0.0, 2.0 * p, -2.0 * q)
    z = np.zeros(np.shape(mux))
    rhs = np.stack(
        [
            np.stack([gamma * out[9 + i] + gyro[i] + z for i in range(3)], -1),
            np.stack([gamma * out[12 + i] + z for i in range(3)], -1),
        ],
        -1,
    )  # (..., 3, 2): [f0, f_lam]
    sol = np.linalg.solve(lhs, rhs)
    f0, f_lam = sol[..., 0], sol[..., 1]
    a_s = P.a * P.solidity
    T0, T_lam, *T_flap = cf.thrust_terms(mux, muy, p, q, th0, tw, A1, B1)
    c0 = 0.5 * a_s * (T0 + sum(T_flap[i] * f0[..., i] for i in range(3)))
    c1 = 0.5 * a_s * (T_lam + sum(T_flap[i] * f_lam[..., i] for i in range(3)))
    lam_i = solve_inflow(P, c0, c1, mux**2 + muy**2, muz)
    lam = lam_i - muz
    a0, a1, b1 = (f0[..., i] + lam * f_lam[..., i] for i in range(3))
    fT = (c0 + c1 * lam) / (0.5 * a_s)
    fx, fy, fQ = cf.inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, P.delta / P.a)
    scale = 0.5 * rho * P.a * P.chord * tip**2 * P.R * P.blades
    thrust = scale * fT
    torque = scale * P.R * fQ
    force = (scale * fx, d * scale * fy, -thrust)
    hub_moment = (d * P.k_hub * b1, P.k_hub * a1, d * torque)
    return force, hub_moment, lam_i


def tail_rotor_thrust(P: Params, rho, v_axial, v_inplane2, theta_t):
    tip = P.tr_Om * P.tr_R
    mu2 = v_inplane2 / tip**2
    mu_z = -v_axial / tip
    a_s = P.tr_a * P.tr_s
    c0 = 0.5 * a_s * theta_t * (1.0 + 1.5 * mu2) / 3.0
    c1 = -0.25 * a_s
    lam_i = solve_inflow(P, c0, c1, mu2, mu_z)
    return rho * math.pi * P.tr_R**2 * tip**2 * (c0 + c1 * (lam_i - mu_z))


# ----------------------------------------------------------------------------- whole aircraft
def body_loads(P: Params, rho, vel, omega, controls, dvi_tail=0.0):
    """Force (N) and moment (N m) about the CG in body axes, and the rotor induced velocity
    (m/s). ``controls = (theta0, A1, B1, theta_t)`` (rad)."""
    th0, A1, B1, tt = controls
    c, s = math.cos(P.shaft_tilt), math.sin(P.shaft_tilt)
    hub = (P.hub_x - P.cg_x, 0.0, -P.hub_height)
    vh = add(vel, cross(omega, hub))
    v_s = (c * vh[0] + s * vh[2], vh[1], -s * vh[0] + c * vh[2])
    w_s = (c * omega[0] + s * omega[2], omega[1], -s * omega[0] + c * omega[2])
    f, mh, lam_i = rotor_loads(P, rho, v_s, w_s, th0, A1, B1)
    f_rotor = (c * f[0] - s * f[2], f[1], s * f[0] + c * f[2])
    m_rotor = add((c * mh[0] - s * mh[2], mh[1], s * mh[0] + c * mh[2]), cross(hub, f_rotor))
    v_i = lam_i * P.Om * P.R
    half_rho = 0.5 * rho
    # fuselage
    speed = np.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2 + P.v_eps**2)
    f_fus = tuple(-half_rho * P.f_drag * speed * vel[i] for i in range(3))
    f_fus = (f_fus[0], f_fus[1] - half_rho * P.f_side * speed * vel[1], f_fus[2])
    m_fus = (0.0, half_rho * P.f_pitch * vel[0] * vel[2], half_rho * P.f_yaw * vel[0] * vel[1])
    # tailplane
    pos = (-P.tail_arm, 0.0, -P.tp_height)
    vt = add(vel, cross(omega, pos))
    u_abs = np.sqrt(vt[0] ** 2 + P.v_eps**2)
    w_t = vt[2] - P.tp_k * (v_i + dvi_tail)
    lift = half_rho * P.tp_area * P.tp_a * (u_abs * w_t + vt[0] * u_abs * P.tp_setting)
    f_tp = (0.0, 0.0, -lift)
    m_tp = cross(pos, f_tp)
    # fin
    pos = (-(P.fin_arm + P.cg_x), 0.0, -P.fin_height)
    vf = add(vel, cross(omega, pos))
    side = -half_rho * P.fin_area * P.fin_a * np.sqrt(vf[0] ** 2 + P.v_eps**2) * vf[1]
    f_fin = (0.0, side, 0.0)
    m_fin = cross(pos, f_fin)
    # tail rotor
    pos = (-(P.tr_arm + P.cg_x), 0.0, -P.tr_height)
    n = (0.0, P.direction * math.cos(P.tr_cant), -math.sin(P.tr_cant))
    vr = add(vel, cross(omega, pos))
    v_axial = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2]
    vxn = cross(vr, n)
    thrust = tail_rotor_thrust(P, rho, v_axial, vxn[0] ** 2 + vxn[1] ** 2 + vxn[2] ** 2, tt)
    f_tr = (thrust * n[0], thrust * n[1], thrust * n[2])
    m_tr = cross(pos, f_tr)
    force = add(f_rotor, f_fus, f_tp, f_fin, f_tr)
    moment = add(m_rotor, m_fus, m_tp, m_fin, m_tr)
    return force, moment, v_i


def wind_loads(P: Params, speed, rho, alpha, controls, dx=(0.0,) * 6, dc=(0.0,) * 4, dvi=0.0):
    """Loads in wind axes (x along the flight path) for disturbances ``dx = (u, v, w, p, q,
    r)`` and control increments ``dc``: ``(force, moment, v_i)``."""
    c, s = np.cos(alpha), np.sin(alpha)
    u, v, w = speed + dx[0], dx[1], dx[2]
    vel = (c * u - s * w, v, s * u + c * w)
    om = (c * dx[3] - s * dx[5], dx[4], s * dx[3] + c * dx[5])
    ctrl = tuple(controls[i] + dc[i] for i in range(4))
    f, mo, v_i = body_loads(P, rho, vel, om, ctrl, dvi)
    fw = (c * f[0] + s * f[2], f[1], -s * f[0] + c * f[2])
    mw = (c * mo[0] + s * mo[2], mo[1], -s * mo[0] + c * mo[2])
    return fw, mw, v_i


# ----------------------------------------------------------------------------- trim
def _controls(x):
    z = 0.0 * x[0]
    return (x[0], z, x[1], z) if len(x) == 3 else (x[0], x[3], x[1], x[4])


def trim_residual(P: Params, x, speed, rho, climb):
    """Scaled equilibrium (forces / W, moments / (W R)) in flight-path axes; ``x = (theta0,
    B1, alpha)`` (longitudinal) or ``(theta0, B1, alpha, A1, theta_t, phi)`` (full)."""
    f, mo, _ = wind_loads(P, speed, rho, x[2], _controls(x))
    W, WR = P.W, P.W * P.R
    if len(x) == 3:
        return [(f[0] - W * np.sin(climb)) / W, (f[2] + W * np.cos(climb)) / W, mo[1] / WR]
    phi = x[5]
    return [
        (f[0] - W * np.sin(climb)) / W,
        (f[2] + W * np.cos(climb) * np.cos(phi)) / W,
        mo[1] / WR,
        (f[1] + W * np.cos(climb) * np.sin(phi)) / W,
        mo[0] / WR,
        mo[2] / WR,
    ]


def initial_guess(P: Params, speed, rho, climb):
    """Textbook start (disc tilt = D/W, Bramwell's thrust, Glauert inflow; MODEL.md 6)."""
    tip = P.Om * P.R
    W = P.W
    mu = speed / tip
    drag = 0.5 * rho * P.f_drag * speed * np.abs(speed) + W * np.sin(climb)
    tilt = drag / W
    C_T = W / (rho * math.pi * P.R**2 * tip**2) * np.sqrt(1.0 + tilt**2)
    a_s = P.a * P.solidity
    lam_i = np.sqrt(C_T / 2.0)
    for _ in range(4):
        lam_i = C_T / (2.0 * np.sqrt(mu**2 + (lam_i + mu * tilt) ** 2))
    lam = lam_i + mu * tilt
    B1 = 0.0 * mu
    theta0 = 0.0 * mu
    for _ in range(2):
        theta0 = 3.0 * (2.0 * C_T / a_s - P.twist * (1 + mu**2) / 4.0 + (lam + mu * B1) / 2.0)
        theta0 = theta0 / (1.0 + 1.5 * mu**2)
        B1 = 2.0 * mu * (4.0 / 3.0 * theta0 + P.twist - lam - mu * B1) / (1.0 - 0.5 * mu**2)
    alpha = P.shaft_tilt - tilt
    C_Q = C_T * lam + P.solidity * P.delta / 8.0 * (1.0 + 3.0 * mu**2)
    Q = C_Q * rho * math.pi * P.R**2 * tip**2 * P.R
    T_tr = Q / ((P.tr_arm + P.cg_x) * math.cos(P.tr_cant))
    tip_tr = P.tr_Om * P.tr_R
    C_T_tr = T_tr / (rho * math.pi * P.tr_R**2 * tip_tr**2)
    theta_t = 3.0 * (2.0 * C_T_tr / (P.tr_a * P.tr_s) + np.sqrt(C_T_tr / 2.0) / 2.0)
    phi = -T_tr * math.cos(P.tr_cant) / W
    return [theta0, B1, alpha, 0.0 * mu, theta_t, phi]


def trim(P: Params, speed, rho=1.225, climb=0.0, lateral=False):
    """Newton with a forward-difference Jacobian until every scaled residual is below
    :data:`TRIM_TOLERANCE` (all points of a batch). Returns ``(x, max |residual|, iterations)``
    with ``x`` a list of the unknowns (floats or arrays)."""
    x = initial_guess(P, speed, rho, climb)
    x = [np.asarray(v, dtype=float) for v in (x if lateral else x[:3])]
    n = len(x)
    for it in range(TRIM_MAX_ITERATIONS + 1):
        r = np.array(trim_residual(P, x, speed, rho, climb))  # (n, ...)
        err = float(np.max(np.abs(r)))
        if err < TRIM_TOLERANCE or it == TRIM_MAX_ITERATIONS:
            break
        J = np.empty((n, n) + r.shape[1:])
        for j in range(n):
            xp = list(x)
            xp[j] = x[j] + TRIM_FD_STEP
            J[:, j] = (np.array(trim_residual(P, xp, speed, rho, climb)) - r) / TRIM_FD_STEP
        # batched solve: move the point axis first
        Jb = np.moveaxis(J, (0, 1), (-2, -1))
        rb = np.moveaxis(r, 0, -1)[..., None]
        dx = np.moveaxis(np.linalg.solve(Jb, rb)[..., 0], -1, 0)
        x = [x[j] - dx[j] for j in range(n)]
    return x, err, it


# ----------------------------------------------------------------------------- linearisation
#: Longitudinal perturbations z = (u, w, q, B1, theta0, dv_i tail) and their steps.
LON_STEPS = (
    DERIV_STEP_VELOCITY, DERIV_STEP_VELOCITY, DERIV_STEP_ANGLE,
    DERIV_STEP_ANGLE, DERIV_STEP_ANGLE, DERIV_STEP_VELOCITY,
)  # fmt: skip


def _lon_outputs(P, speed, rho, alpha, controls, z):
    zero = 0.0 * alpha
    dx = (z[0], zero, z[1], zero, z[2], zero)
    dc = (z[4], zero, z[3], zero)
    f, mo, v_i = wind_loads(P, speed, rho, alpha, controls, dx, dc, z[5])
    return np.array([f[0] + zero, f[2] + zero, mo[1] + zero, v_i + zero])


def longitudinal_A(P: Params, speed, x, rho=1.225, climb=0.0):
    """State matrix ``A`` (..., 4, 4) of ``(u, w, q, theta)`` about the longitudinal trim
    ``x = (theta0, B1, alpha)``, derivatives by central differences (12 load evaluations)."""
    theta0, B1, alpha = x[0], x[1], x[2]
    zero = 0.0 * alpha
    controls = (theta0, zero, B1, zero)
    J = []
    for j, h in enumerate(LON_STEPS):
        zp = [zero] * 6
        zm = [zero] * 6
        zp[j], zm[j] = zero + h, zero - h
        fp = _lon_outputs(P, speed, rho, alpha, controls, zp)
        fm = _lon_outputs(P, speed, rho, alpha, controls, zm)
        J.append((fp - fm) / (2 * h))
    J = np.stack(J, axis=1)  # (4 outputs, 6 inputs, ...)
    X, Z, M, VI = J[0] / P.m, J[1] / P.m, J[2] / P.Iyy, J[3]
    _, _, v_i = wind_loads(P, speed, rho, alpha, controls)
    lag = P.tail_arm * speed / (speed**2 + v_i**2)
    Mwdot = -lag * M[5] * VI[1]
    g = P.g
    shape = np.shape(alpha)
    A = np.zeros(shape + (4, 4))
    A[..., 0, :] = np.stack([X[0], X[1], X[2], -g * np.cos(climb) + zero], -1)
    A[..., 1, :] = np.stack([Z[0], Z[1], Z[2] + speed, -g * np.sin(climb) + zero], -1)
    A[..., 2, :] = np.stack([M[0], M[1], M[2], zero], -1)
    A[..., 3, 2] = 1.0
    A[..., 2, :] += Mwdot[..., None] * A[..., 1, :]
    return A


# ----------------------------------------------------------------------------- coupled model
def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return _mat3([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]], a)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return _mat3([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]], a)


def euler_angles(alpha, bank, climb):
    """Pitch and roll (3-2-1) of the body pitched ``alpha`` above the flight path, flight-path
    axes rolled by ``bank``, path climbing at ``climb`` (rad)."""
    shape = np.broadcast_shapes(np.shape(alpha), np.shape(bank), np.shape(climb))
    z = np.zeros(shape)
    c = _rot_y(alpha + z) @ _rot_x(bank + z) @ _rot_y(climb + z)
    return -np.arcsin(np.clip(c[..., 0, 2], -1.0, 1.0)), np.arctan2(c[..., 1, 2], c[..., 2, 2])


#: Steps of the body-axes perturbations (u, v, w, p, q, r, theta0, A1, B1, theta_t).
BODY_STEPS = (DERIV_STEP_VELOCITY,) * 3 + (DERIV_STEP_ANGLE,) * 7


def coupled_A(P: Params, speed, x, rho=1.225, climb=0.0):
    """8-state body-axes ``A`` (..., 8, 8) of ``(u, w, q, theta, v, p, r, phi)`` about the full
    trim ``x = (theta0, B1, alpha, A1, theta_t, phi)`` (Padfield 4.41-4.45, as
    :func:`jaxheli.linear.coupled_matrices`); derivatives by central differences."""
    theta0, B1, alpha, A1, tt, phi = x
    zero = 0.0 * alpha
    ca, sa = np.cos(alpha), np.sin(alpha)
    vel0 = (ca * speed + zero, zero, sa * speed + zero)
    ctrl0 = (theta0, A1, B1, tt)
    cols = []
    for j, h in enumerate(BODY_STEPS):
        outs = []
        for sgn in (1.0, -1.0):
            z = [zero] * 10
            z[j] = zero + sgn * h
            f, mo, _ = body_loads(
                P,
                rho,
                add(vel0, z[0:3]),
                tuple(z[3:6]),
                tuple(ctrl0[i] + z[6 + i] for i in range(4)),
            )
            outs.append(np.stack([np.asarray(c) + zero for c in (*f, *mo)]))
        cols.append((outs[0] - outs[1]) / (2 * h))
    Jz = np.stack(cols, axis=1)  # (6 outputs, 10 inputs, ...)
    Jz = np.moveaxis(Jz, (0, 1), (-2, -1))  # (..., 6, 10)
    F, Mo = Jz[..., :3, :6], Jz[..., 3:, :6]
    # downwash lag: d(pitching moment)/d(dv_i tail) and d(v_i)/d(w wind axes)
    ctrl = (theta0, A1, B1, tt)
    hv, hd = DERIV_STEP_VELOCITY, DERIV_STEP_VELOCITY
    z6 = (zero,) * 6
    _, mp, _ = wind_loads(P, speed, rho, alpha, ctrl, z6, (0.0,) * 4, hd)
    _, mm, _ = wind_loads(P, speed, rho, alpha, ctrl, z6, (0.0,) * 4, -hd)
    dM_dvi = (mp[1] - mm[1]) / (2 * hd)
    dxp, dxm = (zero, zero, zero + hv, zero, zero, zero), (zero, zero, zero - hv, zero, zero, zero)
    _, _, vp = wind_loads(P, speed, rho, alpha, ctrl, dxp)
    _, _, vm = wind_loads(P, speed, rho, alpha, ctrl, dxm)
    dvi_dw = (vp - vm) / (2 * hv)
    _, _, v_i = wind_loads(P, speed, rho, alpha, ctrl)
    Mwdot = -(P.tail_arm * speed / (speed**2 + v_i**2)) * dM_dvi * dvi_dw
    pitch, roll = euler_angles(alpha, phi, climb)
    U, W = vel0[0], vel0[2]
    g = P.g
    shape = np.shape(alpha)
    order = [0, 2, 4, 1, 3, 5]  # (u w q v p r) from the body columns (u v w p q r)
    Fx = F[..., :, order] / P.m
    Mx = Mo[..., :, order]
    cth, sth, cph, sph = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    Fm = np.zeros(shape + (9, 9))
    Mm = np.broadcast_to(np.eye(9), shape + (9, 9)).copy()
    lin = [0, 1, 2, 4, 5, 6]
    for row, frow in ((0, 0), (4, 1), (1, 2)):
        Fm[..., row, lin] = Fx[..., frow, :]
    for row, mrow in ((5, 0), (2, 1), (6, 2)):
        Fm[..., row, lin] = Mx[..., mrow, :]
    Fm[..., 0, 2] += -W
    Fm[..., 4, 6] += -U
    Fm[..., 4, 5] += W
    Fm[..., 1, 2] += U
    Fm[..., 0, 3] += -g * cth
    Fm[..., 4, 3] += -g * sth * sph
    Fm[..., 4, 7] += g * cth * cph
    Fm[..., 1, 3] += -g * sth * cph
    Fm[..., 1, 7] += -g * cth * sph
    J = np.array([[P.Ixx, 0.0, -P.Ixz], [0.0, P.Iyy, 0.0], [-P.Ixz, 0.0, P.Izz]])
    rot = [5, 2, 6]
    for i in range(3):
        for k in range(3):
            Mm[..., rot[i], rot[k]] = J[i, k]
    Mm[..., 2, 0] += Mwdot * np.sin(alpha)
    Mm[..., 2, 1] += -Mwdot * np.cos(alpha)
    tth = sth / cth
    Fm[..., 3, 2] = cph
    Fm[..., 3, 6] = -sph
    Fm[..., 7, 5] = 1.0
    Fm[..., 7, 2] = sph * tth
    Fm[..., 7, 6] = cph * tth
    Fm[..., 8, 2] = sph / cth
    Fm[..., 8, 6] = cph / cth
    return np.linalg.solve(Mm, Fm)[..., :8, :8]
