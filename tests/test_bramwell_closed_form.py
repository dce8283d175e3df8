"""Independent cross-check of the rotor model and its derivatives against closed forms.

The issue asks: "For a centrally hinged rotor at small mu, the autodiff derivatives (stability
and control) agree with Bramwell's closed-form expressions written independently in the test
(NumPy)."

Part 1 (plain NumPy/SciPy, nothing from ``jaxheli``):

* ``closed_form_hub_loads``: the classical closed forms of a centrally hinged rotor
  (lambda_beta = 1), uniform inflow, linear twist, in hub (shaft) axes: thrust, coning,
  flapping, H-force, side force, torque. They are complete in mu (no truncation) within the
  usual blade-element assumptions (small angles, no reversed flow, no radial drag, mean profile
  drag), so where the library is exact (it is for this model) they agree to rounding.
* ``brute_force_hub_loads``: the same blade-element problem solved by brute force, with the
  blade kinematics and the force resolution built from 3-D vectors (not from the u_P formula)
  and integrated on fine midpoint grids (Richardson-extrapolated in r), first-harmonic
  flapping by numerical harmonic balance.
  It validates the algebra of the closed forms (and is itself an independent implementation).
* ``NumpyRotorcraft``: the isolated rotor (hub above the CG) in wind axes with the frame
  transformations wind -> body (alpha) -> shaft (shaft tilt) written out, the inflow re-solved
  by Glauert's momentum equation (SciPy ``brentq``) at every perturbed state; stability and
  control derivatives by 4th-order central differences.
* ``hover_closed_form_derivatives``: exact analytic hover derivatives from the closed forms
  (Zw of MODEL.md 9, Z_theta0, X_B1 = g, M_B1, Xu, Xq, Mu, Mq), and the textbook
  approximations (MODEL.md 9 Mq, Bramwell's x_u) for comparison at a stated looser tolerance.

Part 2 compares ``jaxheli`` (``rotor_loads``, ``trim``, ``derivatives``) against Part 1 for the
generic articulated preset with the hinge offset, hub spring and the airframe switched off.

Conventions (those of ``jaxheli/rotor.py`` and MODEL.md 1): blade pitch relative to the shaft
``theta = theta0 + twist r - A1 cos psi - B1 sin psi`` (theta0 at the root), flapping relative to
the shaft ``beta = a0 - a1 cos psi - b1 sin psi``, psi from downwind, anticlockwise rotor seen
from above, inflow ``lam`` positive DOWN through the disc (Bramwell's own lambda is positive up:
``lambda_Bramwell = -lam``), hub rates ``p_hat = p/Omega``, ``q_hat = q/Omega`` in shaft axes.
"""

from __future__ import annotations

import jax
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

G0 = 9.80665  # standard gravity (m/s^2), as in the library

# =============================================================================================
# Part 1: NumPy only.
# =============================================================================================


def closed_form_flapping(mu, lam, p, q, theta0, twist, A1, B1, gamma):
    """Coning and first-harmonic flapping relative to the shaft, lambda_beta = 1.

    Bramwell ch. 3 (relative to the no-feathering plane, untwisted, no rates):
    ``a0 = (gamma/8)[theta0 (1 + mu^2) + 4/3 lambda_B]``,
    ``a1 = 2 mu (4/3 theta0 + lambda_B)/(1 - mu^2/2)``, ``b1 = 4/3 mu a0 / (1 + mu^2/2)``;
    twist and hub-rate terms as in Johnson, *Helicopter Theory* ch. 5 (hub-plane flapping).
    With ``lambda_B = -lam_nfp`` and the no-feathering-plane inflow ``lam_nfp = lam + mu B1``
    (the NFP is tilted forward by B1 against the shaft), the tilts relative to the shaft are
    ``a1 = a1_nfp - B1``, ``b1 = b1_nfp + A1`` (MODEL.md 4). Exact in mu for this model.
    """
    lam_nfp = lam + mu * B1
    a0 = gamma * (
        theta0 / 8.0 * (1.0 + mu**2)
        + twist / 10.0 * (1.0 + 5.0 / 6.0 * mu**2)
        - lam_nfp / 6.0
        + mu * p / 12.0
    )
    a1_nfp = (2.0 * mu * (4.0 / 3.0 * theta0 + twist - lam_nfp) + p - 16.0 * q / gamma) / (
        1.0 - mu**2 / 2.0
    )
    b1_nfp = (4.0 / 3.0 * mu * a0 - q - 16.0 * p / gamma) / (1.0 + mu**2 / 2.0)
    return a0, a1_nfp - B1, b1_nfp + A1


def closed_form_thrust(mu, lam, p, theta0, twist, B1):
    """``C_T/(s a)`` (= Bramwell's t_c / a), hub plane, exact in mu for this model.

    ``C_T/(s a) = 1/2 [theta0/3 (1 + 3/2 mu^2) + twist/4 (1 + mu^2) - lam_nfp/2 + mu p/4]``,
    ``lam_nfp = lam + mu B1``; Bramwell's ``t_c = (a/4)[2/3 theta0 (1 + 3/2 mu^2) + lambda_B]``
    for an untwisted rotor in the no-feathering plane. In the hub plane the flapping drops out
    (the ``mu beta cos psi`` and ``r beta'`` terms cancel), so the thrust depends on the cyclic.
    Sign of the B1 term: the advancing blade (psi = 90 deg) sees ``-B1``, and the advancing
    blade's dynamic pressure carries the weight 2 r mu sin psi, hence ``-mu B1/4``.
    """
    return 0.5 * (
        theta0 / 3.0 * (1.0 + 1.5 * mu**2)
        + twist / 4.0 * (1.0 + mu**2)
        - (lam + mu * B1) / 2.0
        + mu * p / 4.0
    )


def closed_form_hub_loads(mu, lam, p, q, theta0, twist, A1, B1, gamma, delta_a):
    """All hub-plane coefficients per ``s a``: thrust ``t``, H-force ``h`` (rearward +), side
    force ``y`` (on the aircraft, starboard +), torque ``qc`` (``Q/(rho s a pi R^3 (Omega R)^2)``),
    and the flapping. ``delta_a = delta / a``.

    H, Y and Q are the hub-plane blade-element integrals (Johnson, *Helicopter Theory* ch. 5,
    "rotor forces in the hub plane": ``C_H/sigma a = mu delta/(4a) + 1/2 [theta0 (a1/3 +
    mu lam/2) + ...]``), written out complete for linear twist, cyclic and hub rates; each term
    was verified against ``brute_force_hub_loads`` (tests below), which is the check the brief
    of this test asks for before a closed form is relied on.
    """
    a0, a1, b1 = closed_form_flapping(mu, lam, p, q, theta0, twist, A1, B1, gamma)
    t = closed_form_thrust(mu, lam, p, theta0, twist, B1)
    h = (
        mu * delta_a / 4.0
        + theta0 * (a1 / 6.0 + mu * lam / 4.0 - p / 12.0)
        + twist * (a1 / 8.0 + mu * lam / 8.0 - p / 16.0)
        + lam * (-B1 / 8.0 - 3.0 * a1 / 8.0 + p / 4.0)
        + a0 * (A1 - b1 - q) / 12.0
        + mu
        * (
            a0**2 / 8.0
            + a1**2 / 8.0
            - B1 * a1 / 8.0
            + (A1 * q + 3.0 * B1 * p - a1 * p - b1 * q) / 32.0
        )
    )
    y = (
        theta0 * (b1 / 6.0 + q / 12.0 + mu**2 * b1 / 4.0 - 3.0 * mu * a0 / 8.0)
        + twist * (b1 / 8.0 + q / 16.0 + mu**2 * b1 / 8.0 - mu * a0 / 4.0)
        + lam * (A1 / 8.0 + 3.0 * mu * a0 / 4.0 - 3.0 * b1 / 8.0 - q / 4.0)
        + a0 * (B1 + a1 - p) / 12.0
        + mu**2 * a0 * (B1 / 4.0 - a1 / 2.0)
        + mu
        * (
            -A1 * a1 / 8.0
            - A1 * p / 32.0
            - B1 * b1 / 4.0
            - B1 * q / 32.0
            + a1 * b1 / 8.0
            + 7.0 * a1 * q / 32.0
            + 5.0 * b1 * p / 32.0
        )
    )
    qc = (
        delta_a * (1.0 + mu**2) / 8.0
        - lam**2 / 4.0
        + lam * (theta0 / 6.0 + twist / 8.0 - mu * B1 / 8.0 + mu * a1 / 4.0)
        + (
            A1 * b1
            + A1 * q
            - B1 * a1
            + B1 * p
            - a1**2
            + 2.0 * a1 * p
            - b1**2
            - 2.0 * b1 * q
            - p**2
            - q**2
        )
        / 16.0
        + mu**2 * (A1 * b1 + B1 * a1 - 3.0 * a1**2 - b1**2) / 32.0
        - mu**2 * a0**2 / 8.0
        + mu
        * (a0 * b1 / 6.0 + a0 * q / 6.0 - A1 * a0 / 12.0 - p * theta0 / 12.0 - p * twist / 16.0)
    )
    return dict(t=t, h=h, y=y, qc=qc, a0=a0, a1=a1, b1=b1)


def brute_force_hub_loads(mux, muz, lam_i, p, q, theta0, twist, A1, B1, gamma, delta_a):
    """Richardson extrapolation of :func:`midpoint_hub_loads` on 2000 and 4000 radial
    points (the midpoint rule errs by c h^2 + O(h^4); the azimuth rule is exact)."""
    args = (mux, muz, lam_i, p, q, theta0, twist, A1, B1, gamma, delta_a)
    coarse, fine = midpoint_hub_loads(*args, n_r=2000), midpoint_hub_loads(*args, n_r=4000)
    return {k: (4.0 * fine[k] - coarse[k]) / 3.0 for k in fine}


def midpoint_hub_loads(
    mux, muz, lam_i, p, q, theta0, twist, A1, B1, gamma, delta_a, n_r=2000, n_psi=72
):
    """The same rotor by brute force: vector kinematics on a midpoint (r, psi) grid.

    The integrands are trigonometric polynomials of degree < 10 in psi, so the 72-point
    azimuth rule is exact; the radial midpoint rule errs by ~1e-8 at 2000 points.

    Shaft axes x forward, y starboard, z down; hub velocity ``Omega R (mux, 0, muz)`` through
    the air, induced velocity ``lam_i Omega R`` down, body rate ``Omega (p, q, 0)``. The blade
    element at ``r e_r`` (``e_r = (-cos psi, sin psi, 0)``, anticlockwise from downwind) flaps
    to ``r (e_r - beta e_z)`` and moves with ``r (e_t - beta' e_z) + omega x (r e_r)``
    (products of the flapping with the body rates dropped, as in the theory). The air
    velocity relative to the element ``W`` is projected on the direction of motion ``e_t``
    (u_T) and on the blade's upward normal ``n = -e_z - beta e_r`` (u_P). Lift
    ``u_T^2 theta - u_T u_P`` acts along n tilted back by the inflow angle, profile drag
    ``delta/a u_T^2`` along ``-e_t``. The flap equation
    ``beta'' + beta = gamma/2 int r f_n dr + gyroscopic`` (the Coriolis moment
    ``2 (omega_hat x e_t) . e_z`` computed from the vectors) is balanced on its mean, cos and
    sin harmonics. Returns the same coefficients as :func:`closed_form_hub_loads`.
    """
    r = (np.arange(n_r) + 0.5) / n_r
    psi = 2.0 * np.pi * (np.arange(n_psi) + 0.5) / n_psi
    R, PSI = np.meshgrid(r, psi, indexing="ij")
    c, s = np.cos(PSI), np.sin(PSI)
    zero, one = np.zeros_like(c), np.ones_like(c)
    e_r = np.stack([-c, s, zero])
    e_t = np.stack([s, c, zero])
    e_z = np.stack([zero, zero, one])
    omega = np.array([p, q, 0.0])[:, None, None] * one
    v_hub = np.array([mux, 0.0, muz])[:, None, None] * one
    theta = theta0 + twist * R - A1 * c - B1 * s

    def dot(u, v):
        return np.sum(u * v, axis=0)

    def cross(u, v):
        return np.cross(u, v, axis=0)

    def mean_int(f):  # azimuth mean of the radial integral (midpoint rule in both)
        return np.mean(np.sum(f, axis=0) / n_r)

    def element(coeffs):
        a0, a1, b1 = coeffs
        beta = a0 - a1 * c - b1 * s
        dbeta = a1 * s - b1 * c
        # Element velocity: rotation, flapping, and the body rate acting on the unflapped
        # position (products of beta with the body rates are dropped, as in the theory).
        vel = R * (e_t - dbeta * e_z) + cross(omega, R * e_r)
        W = -v_hub + lam_i * e_z - vel  # air relative to the element / (Omega R)
        n = -e_z - beta * e_r  # upward normal of the flapped blade (first order in beta)
        uT = -dot(W, e_t)
        uP = -dot(W, n)
        fn = uT**2 * theta - uT * uP  # lift, along n tilted back by the inflow angle uP/uT
        f_in = fn * uP / uT + delta_a * uT**2  # in-plane drag: induced + profile
        force = fn * n - f_in * e_t
        return fn, f_in, force

    # Coriolis force -2 omega x (r e_t) per unit mass: its upward part times r, over
    # I_beta Omega^2, is the flap moment 2 (omega_hat x e_t) . e_z (the same at every r).
    gyro = 2.0 * dot(cross(omega, e_t), e_z)[0]

    def harmonic_residual(coeffs):
        fn, _, _ = element(coeffs)
        moment = 0.5 * gamma * np.sum(R * fn, axis=0) / n_r + gyro
        a0 = coeffs[0]
        # beta'' + beta = moment: its mean is a0, its first harmonics vanish.
        return np.array(
            [
                np.mean(moment) - a0,
                np.mean(2.0 * np.cos(psi) * moment),
                np.mean(2.0 * np.sin(psi) * moment),
            ]
        )

    # The residual is affine in (a0, a1, b1): assemble and solve.
    r0 = harmonic_residual(np.zeros(3))
    J = np.stack([harmonic_residual(e) - r0 for e in np.eye(3)], axis=1)
    coeffs = np.linalg.solve(J, -r0)
    fn, f_in, force = element(coeffs)
    fx, fy, fz = (mean_int(force[k]) for k in range(3))
    # Per blade, force / (1/2 rho a c (Omega R)^2 R); b blades = b x azimuth mean; / (s a) -> /2.
    return dict(
        t=-fz / 2.0,
        h=-fx / 2.0,
        y=fy / 2.0,
        qc=mean_int(R * f_in) / 2.0,
        a0=coeffs[0],
        a1=coeffs[1],
        b1=coeffs[2],
    )


def glauert_inflow(ct_of_lam, mu, muz):
    """Induced inflow from ``C_T(lam) = 2 lam_i sqrt(mu^2 + lam^2)``, ``lam = lam_i - muz``."""

    def residual(lam_i):
        lam = lam_i - muz
        return 2.0 * lam_i * np.sqrt(mu**2 + lam**2) - ct_of_lam(lam)

    return brentq(residual, 1e-9, 1.0, xtol=1e-16, rtol=4.0 * np.finfo(float).eps, maxiter=500)


class NumpyRotorcraft:
    """An isolated centrally hinged rotor on a rigid body: forces in wind axes, NumPy.

    ``cfg``: radius, omega, density, lift_slope, solidity, delta, twist, gamma, mass, Iyy,
    hub_height (above the CG), hub_x (forward of the CG), shaft_tilt (forward).
    """

    def __init__(self, cfg):
        self.c = dict(cfg)
        c = self.c
        self.tip = c["omega"] * c["radius"]
        self.sa = c["solidity"] * c["lift_slope"]
        # rho s a pi R^2 (Omega R)^2: force per unit coefficient C/(s a).
        self.K = c["density"] * self.sa * np.pi * c["radius"] ** 2 * self.tip**2

    @staticmethod
    def wind_to_body(alpha):
        """Rows: body axes in wind axes, body pitched nose-up by alpha (z down)."""
        ca, sa = np.cos(alpha), np.sin(alpha)
        x_b = [ca, 0.0, -sa]  # the nose points above the flight path
        z_b = [sa, 0.0, ca]
        return np.array([x_b, [0.0, 1.0, 0.0], z_b])

    @staticmethod
    def body_to_shaft(tilt):
        """Rows: shaft axes in body axes; the shaft's upward axis leans forward by ``tilt``."""
        ct, st = np.cos(tilt), np.sin(tilt)
        up = np.array([st, 0.0, -ct])
        z_s = -up
        x_s = np.array([ct, 0.0, st])
        return np.array([x_s, [0.0, 1.0, 0.0], z_s])

    def rotor(self, v_shaft, omega_shaft, theta0, A1, B1):
        """Closed-form hub loads with the inflow re-solved; force on the aircraft, shaft axes."""
        c = self.c
        mux, muy, muz = v_shaft / self.tip
        assert abs(muy) < 1e-14  # longitudinal problem
        p, q = omega_shaft[0] / c["omega"], omega_shaft[1] / c["omega"]
        args = (p, q, theta0, c["twist"], A1, B1, c["gamma"], c["delta"] / c["lift_slope"])
        lam_i = glauert_inflow(
            lambda lam: self.sa * closed_form_thrust(mux, lam, p, theta0, c["twist"], B1),
            abs(mux),
            muz,
        )
        out = closed_form_hub_loads(mux, lam_i - muz, *args)
        force = self.K * np.array([-out["h"], out["y"], -out["t"]])
        return force, out, lam_i

    def wind_loads(self, V, alpha, theta0, B1, u=0.0, w=0.0, q=0.0):
        """(X, Z, M) in wind axes (N, N, N m) for the disturbance (u, w, q) of the flight V."""
        c = self.c
        Rw = self.wind_to_body(alpha)
        S = self.body_to_shaft(c["shaft_tilt"])
        v_body = Rw @ np.array([V + u, 0.0, w])
        omega_body = Rw @ np.array([0.0, q, 0.0])
        hub = np.array([c["hub_x"], 0.0, -c["hub_height"]])
        v_hub = v_body + np.cross(omega_body, hub)
        f_shaft, _, _ = self.rotor(S @ v_hub, S @ omega_body, theta0, 0.0, B1)
        f_body = S.T @ f_shaft
        # No hub spring: the hub moment is the torque reaction alone, about the shaft axis,
        # which has no pitch component; the pitching moment is that of the rotor force.
        m_body = np.cross(hub, f_body)
        f_w, m_w = Rw.T @ f_body, Rw.T @ m_body
        return np.array([f_w[0], f_w[2], m_w[1]])

    def derivatives(self, V, alpha, theta0, B1):
        """Longitudinal derivatives per unit mass / Iyy by 4th-order central differences."""
        c = self.c
        steps = {  # ~1e-4 of the natural unit of each variable
            "u": 1e-4 * self.tip,
            "w": 1e-4 * self.tip,
            "q": 1e-4 * c["omega"],
            "B1": 1e-4,
            "theta0": 1e-4,
        }

        def f(var, dv):
            kw = dict(theta0=theta0, B1=B1, u=0.0, w=0.0, q=0.0)
            kw[var] += dv
            return self.wind_loads(V, alpha, **kw)

        out = {}
        for var, hstep in steps.items():
            d = (
                8.0 * (f(var, hstep) - f(var, -hstep)) - (f(var, 2 * hstep) - f(var, -2 * hstep))
            ) / (12.0 * hstep)
            suffix = var if var in ("u", "w", "q") else "_" + var
            out["X" + suffix] = d[0] / c["mass"]
            out["Z" + suffix] = d[1] / c["mass"]
            out["M" + suffix] = d[2] / c["Iyy"]
        return out


def hover_closed_form_derivatives(cfg, theta0, lam):
    """Exact hover derivatives of the isolated rotor (hub at height h above the CG, zero
    shaft tilt, trimmed: B1 = a1 = b1 = 0, T = W), per unit mass / Iyy, from the closed forms.

    * Heave: ``C_T = 2 lam^2``, ``dC_T = -(s a/4) d lam``, ``lam = lam_i - mu_z`` give
      ``Zw = -(rho pi R^2 Omega R/m) 2 a s lam/(16 lam + a s)`` (MODEL.md 9; Bramwell's
      ``z_w = -2 a lam/(16 lam + a s)``) and ``Z_theta0 = -(rho pi R^2 (Omega R)^2/m)
      (a s/6) 16 lam/(16 lam + a s)`` (Bramwell's ``z_theta0 = -(8/3) a lam/(16 lam + a s)``).
    * In hover ``C_H/(s a) = -B1 C_T/(s a)`` exactly (the force follows the disc): ``X_B1 = T/m
      = g``, ``M_B1 = -h T/Iyy``.
    * ``d(C_H/sa)/d mu = delta/(4a) + a0^2/72 + lam (theta0/4 + twist/8)
      + (theta0/6 + twist/8 - 3 lam/8) 2 (4/3 theta0 + twist - lam)`` (the last factor is
      ``da1/dmu``; a0^2/72 = a0^2/8 minus the a0 b1/12 term with ``db1/dmu = 4/3 a0``), and
      ``d(C_H/sa)/d q_hat = -(16/gamma)(theta0/6 + twist/8 - 3 lam/8)`` (``da1/dq_hat =
      -16/gamma``; the a0 q and a0 b1 terms cancel since ``db1/dq_hat = -1``). The hub moves
      aft by ``q h``: ``Xq = -(K/m)(-h/(Omega R) dh/dmu + dh/dq_hat / Omega)``,
      ``Mq = -h m Xq/Iyy``, ``Mu = -h m Xu/Iyy``.
    """
    c = cfg
    R, Om, rho, m, h = c["radius"], c["omega"], c["density"], c["mass"], c["hub_height"]
    a, s, tw, gamma = c["lift_slope"], c["solidity"], c["twist"], c["gamma"]
    tip = Om * R
    A = np.pi * R**2
    K = rho * a * s * A * tip**2
    a0 = gamma * (theta0 / 8.0 + tw / 10.0 - lam / 6.0)
    t = theta0 / 6.0 + tw / 8.0 - lam / 4.0
    T = K * t
    dh_dmu = (
        c["delta"] / (4.0 * a)
        + a0**2 / 72.0
        + lam * (theta0 / 4.0 + tw / 8.0)
        + (theta0 / 6.0 + tw / 8.0 - 3.0 * lam / 8.0) * 2.0 * (4.0 / 3.0 * theta0 + tw - lam)
    )
    dh_dq = -(16.0 / gamma) * (theta0 / 6.0 + tw / 8.0 - 3.0 * lam / 8.0)
    Xu = -K / (m * tip) * dh_dmu
    Xq = -K / m * (-h / tip * dh_dmu + dh_dq / Om)
    exact = dict(
        Zw=-(rho * A * tip / m) * 2.0 * a * s * lam / (16.0 * lam + a * s),
        Z_theta0=-(rho * A * tip**2 / m) * (a * s / 6.0) * 16.0 * lam / (16.0 * lam + a * s),
        X_B1=T / m,
        M_B1=-h * T / c["Iyy"],
        Xu=Xu,
        Xq=Xq,
        Mu=-h * m * Xu / c["Iyy"],
        Mq=-h * m * Xq / c["Iyy"],
        thrust=T,
    )
    # Textbook approximations, both "the rotor force stays normal to the tip-path plane":
    # Bramwell's hover x_u = -(t_c da1/dmu + dh_c/dmu) with the profile H-force only,
    # dh_c/dmu ~ delta/4, and MODEL.md 9's Mq ~ -(16/(gamma Omega)) T h / Iyy
    # (lambda_beta = 1, the rotational part only). Against the exact forms above they drop
    # the induced in-plane force of the flapping disc: for Xu the terms
    # ``lam (theta0/4 + twist/8) - (lam/8) da1/dmu + a0^2/72`` (~15% here); for Mq the term
    # ``-(lam/8) da1/dq_hat`` in dh/dq_hat, i.e. a factor ``1 - lam/(8 t)`` with
    # ``t = C_T/(s a)``, which is ``1 - s a/(8 sqrt(2 C_T))`` ~ 0.42 for this rotor, and the
    # hub-translation part ``-h^2 (K/(m Omega R)) dh/dmu m/Iyy`` (~14% of Mq here).
    Xu_approx = -K / (m * tip) * (t * 2.0 * (4.0 / 3.0 * theta0 + tw - lam) + c["delta"] / (4 * a))
    Mq_rot_approx = -(16.0 / (gamma * Om)) * T * h / c["Iyy"]
    approx = dict(
        Xu=Xu_approx,
        Mq=Mq_rot_approx,
        Mq_rot=Mq_rot_approx * (1.0 - lam / (8.0 * t)),
        Mq_translation=-h * K / tip * h * dh_dmu / c["Iyy"],
    )
    return exact, approx


# =============================================================================================
# Part 2: the library against Part 1.
# =============================================================================================

import jaxheli  # noqa: E402

#: Isolated centrally hinged rotor: hinge offset, hub spring, shaft tilt and the airframe off.
#: The tail rotor stays (cant 0: its thrust is purely lateral, so it has no X, Z or pitching
#: moment; the agreement below confirms it).
ISOLATED = {
    "rotor.hinge_offset": 0.0,
    "rotor.hub_stiffness": 0.0,
    "rotor.shaft_tilt": 0.0,
    "fuselage.drag_area": 0.0,
    "fuselage.pitch_moment_volume": 0.0,
    "tailplane.area": 0.0,
    "fin.area": 0.0,
}

#: (name, advance ratio, climb angle, extra parameters). The last case exercises the frames:
#: a climb, a tilted shaft and a hub ahead of the CG make wind, body and shaft axes all differ
#: (trim alpha = 0.078 rad: the rotor force must pass through the CG and point up).
CASES = [
    ("hover", 0.0, 0.0, {}),
    ("mu0.05", 0.05, 0.0, {}),
    ("mu0.1", 0.1, 0.0, {}),
    ("mu0.1-frames", 0.1, 0.06, {"rotor.shaft_tilt": 0.05, "rotor.hub_x": 0.3}),
]

DERIVATIVE_NAMES = (
    "Xu", "Xw", "Xq", "Zu", "Zw", "Zq", "Mu", "Mw", "Mq",
    "X_B1", "X_theta0", "Z_B1", "Z_theta0", "M_B1", "M_theta0",
)  # fmt: skip


def _float(x):
    return float(np.asarray(x))


def _numpy_config(heli, flight):
    r, mass = heli.rotor, heli.mass
    R, c = _float(r.radius), _float(r.chord)
    rho = _float(flight.density)
    return dict(
        radius=R,
        omega=_float(r.omega),
        density=rho,
        lift_slope=_float(r.lift_slope),
        solidity=r.blades * c / (np.pi * R),
        delta=_float(r.profile_drag),
        twist=_float(r.twist),
        gamma=rho * _float(r.lift_slope) * c * R**4 / _float(r.blade_flap_inertia),
        mass=_float(mass.mass),
        Iyy=_float(mass.Iyy),
        hub_height=_float(r.hub_height),
        hub_x=_float(r.hub_x) - _float(mass.cg_x),
        shaft_tilt=_float(r.shaft_tilt),
    )


@pytest.fixture(scope="module")
def base_heli():
    return jaxheli.with_params(jaxheli.presets.load("generic_articulated"), ISOLATED)


@pytest.fixture(scope="module")
def library_results(base_heli):
    """Trim and derivatives of every case, from one jitted function (compiled once)."""

    @jax.jit
    def run(heli, flight):
        t = jaxheli.trim(heli, flight, lateral=False)
        return t, jaxheli.derivatives(heli, flight, t)

    tip = _float(base_heli.rotor.omega * base_heli.rotor.radius)
    out = {}
    for name, mu, climb, extra in CASES:
        heli = jaxheli.with_params(base_heli, extra) if extra else base_heli
        flight = jaxheli.Flight(speed=mu * tip, climb_angle=climb)
        t, d = run(heli, flight)
        out[name] = (heli, flight, t, d)
    return out


# ---------------------------------------------------------------- closed forms vs brute force

STATES = [
    # (mux, muz, lam_i, p_hat, q_hat, theta0, twist, A1, B1, gamma, delta/a)
    (0.0, 0.0, 0.057, 0.0, 0.0, 0.26, -0.14, 0.0, 0.0, 9.37, 0.0021),
    (0.1, 0.01, 0.03, 0.0, 0.0, 0.23, -0.14, 0.0, 0.033, 9.37, 0.0021),
    (0.3, -0.02, 0.02, 0.004, -0.006, 0.2, -0.1, 0.02, 0.06, 6.0, 0.002),
    (0.05, 0.0, 0.05, -0.01, 0.008, 0.25, 0.05, -0.03, -0.02, 12.0, 0.003),
]


@pytest.mark.parametrize("state", STATES)
def test_closed_forms_match_brute_force(state):
    """Validates the algebra of every closed form against the vector-kinematics quadrature.

    Tolerance: the 72-point azimuth rule is exact for these trigonometric polynomials; the
    radial midpoint rule errs by ~h^2/24 (measured 1e-8 to 2e-7 of the scale at 2000 points,
    quartering with each doubling), and its Richardson extrapolation leaves O(h^4): measured
    <= 7e-15. So 1e-12 of each coefficient's scale (thrust for the forces, coning for the
    flapping): any wrong term of a closed form shows up many orders above that.
    """
    mux, muz, lam_i, p, q, th0, tw, A1, B1, gamma, da = state
    cf = closed_form_hub_loads(mux, lam_i - muz, p, q, th0, tw, A1, B1, gamma, da)
    bf = brute_force_hub_loads(mux, muz, lam_i, p, q, th0, tw, A1, B1, gamma, da)
    for k in ("t", "h", "y", "qc"):
        assert abs(bf[k] - cf[k]) < 1e-12 * abs(cf["t"]), (k, bf[k], cf[k])
    for k in ("a0", "a1", "b1"):
        assert abs(bf[k] - cf[k]) < 1e-12 * abs(cf["a0"]), (k, bf[k], cf[k])


def test_energy_identity_of_closed_forms():
    """Power balance, not used to write the closed forms: in the linearised theory the lift
    does no work on the air relative to the element and the flap moment does none over a
    revolution of steady first-harmonic flapping, so with no hub rates
    ``C_Q/(s a) = lam C_T/(s a) - mu C_H/(s a) + delta/(8 a) (1 + 3 mu^2)`` exactly
    (hub plane, lam down +, H rearward +; the profile power ``(1 + 3 mu^2)`` is shared between
    the torque ``(1 + mu^2)`` and the profile H-force's ``mu^2/4 x 2``)."""
    for mux, muz, lam_i, _, _, th0, tw, A1, B1, gamma, da in STATES:
        lam = lam_i - muz
        cf = closed_form_hub_loads(mux, lam, 0.0, 0.0, th0, tw, A1, B1, gamma, da)
        rhs = lam * cf["t"] - mux * cf["h"] + da / 8.0 * (1.0 + 3.0 * mux**2)
        assert abs(cf["qc"] - rhs) < 1e-15, (cf["qc"], rhs)


def test_truncated_textbook_forms():
    """Bramwell's small-mu forms (dropping the mu^2 factors) sit within O(mu^2) of the
    complete ones. Tolerance 5 mu^2 relative: the flapping differs by the factors
    ``1 -+ mu^2/2`` (mu^2/2), the thrust by ``mu^2 (theta0/4 + twist/8)`` against a thrust
    ``~ theta0/6 + twist/8 - lam/4``, about 3 mu^2 here."""
    for mu in (0.05, 0.1):
        th0, tw, lam, gamma = 0.25, -0.14, 0.04, 9.37
        cf = closed_form_hub_loads(mu, lam, 0.0, 0.0, th0, tw, 0.0, 0.0, gamma, 0.002)
        t_small = 0.5 * (th0 / 3.0 + tw / 4.0 - lam / 2.0)
        a1_small = 2.0 * mu * (4.0 / 3.0 * th0 + tw - lam)
        b1_small = 4.0 / 3.0 * mu * cf["a0"]
        for small, full in ((t_small, cf["t"]), (a1_small, cf["a1"]), (b1_small, cf["b1"])):
            assert abs(small - full) <= 5.0 * mu**2 * abs(full)


# ---------------------------------------------------------------- library rotor vs closed forms


@pytest.fixture(scope="module")
def library_rotor(base_heli):
    return jax.jit(jaxheli.rotor_loads)


@pytest.mark.parametrize("state", STATES[1:])
def test_library_rotor_matches_closed_forms(base_heli, library_rotor, state):
    """rotor_loads (exact quadrature) against the closed forms at the same hub state.

    Same model, exact on both sides: 1e-11 relative (rounding and the library's fixed-count
    inflow Newton; measured <= 7e-16).
    """
    mux, muz, _, p, q, th0, tw, A1, B1, gamma, da = state
    rho = 1.225
    r = base_heli.rotor
    inertia = rho * r.lift_slope * r.chord * r.radius**4 / gamma  # Lock number gamma at rho
    heli = jaxheli.with_params(
        base_heli,
        {
            "rotor.twist": tw,
            "rotor.blade_flap_inertia": inertia,
            "rotor.profile_drag": da * r.lift_slope,
        },
    )
    cfg = _numpy_config(heli, jaxheli.Flight(density=rho))
    np_rotor = NumpyRotorcraft(cfg)
    tip = np_rotor.tip
    v = np.array([mux, 0.0, muz]) * tip
    om = np.array([p, q, 0.0]) * cfg["omega"]
    force, cf, lam_i = np_rotor.rotor(v, om, th0, A1, B1)
    rl = library_rotor(heli.rotor, rho, v, om, np.array([th0, A1, B1]))
    assert abs(_float(rl.lambda_i) - lam_i) < 1e-11 * lam_i
    for k in ("a0", "a1", "b1"):
        assert abs(_float(getattr(rl, k)) - cf[k]) < 1e-11 * abs(cf["a0"]), k
    T = np_rotor.K * cf["t"]
    np.testing.assert_allclose(np.asarray(rl.force), force, rtol=0, atol=1e-11 * T)
    np.testing.assert_allclose(_float(rl.thrust), T, rtol=1e-11)
    Q = np_rotor.K * cfg["radius"] * cf["qc"]
    np.testing.assert_allclose(_float(rl.torque), Q, rtol=1e-11)


# ---------------------------------------------------------------- derivatives


def _unit_scales(cfg):
    """Natural units of the derivatives (per unit mass / Iyy) for absolute tolerances."""
    tip = cfg["omega"] * cfg["radius"]
    fv = cfg["density"] * cfg["solidity"] * cfg["lift_slope"] * np.pi * cfg["radius"] ** 2 * tip
    fv /= cfg["mass"]  # force per velocity per mass (1/s)
    mom = cfg["mass"] * cfg["radius"] / cfg["Iyy"]
    units = {}
    for n in DERIVATIVE_NAMES:
        u = fv
        if n.endswith("q"):
            u *= cfg["radius"]
        if "_" in n:
            u *= tip
        if n.startswith("M"):
            u *= mom
        units[n] = u
    return units


def test_trim_is_an_equilibrium_of_the_numpy_model(library_results):
    """The library's trim (theta0, B1, alpha) balances gravity in the NumPy model too."""
    for name, _, climb, _ in CASES:
        heli, flight, t, _ = library_results[name]
        assert bool(t.converged), name
        cfg = _numpy_config(heli, flight)
        W = cfg["mass"] * G0
        X, Z, M = NumpyRotorcraft(cfg).wind_loads(
            _float(flight.speed), _float(t.alpha), _float(t.theta0), _float(t.B1)
        )
        res = [(X - W * np.sin(climb)) / W, (Z + W * np.cos(climb)) / W, M / (W * cfg["radius"])]
        assert np.max(np.abs(res)) < 1e-9, (name, res)


@pytest.mark.parametrize("case", [c[0] for c in CASES])
def test_derivatives_match_numpy_closed_forms(library_results, case):
    """Autodiff derivatives against central differences of the NumPy closed-form model.

    Tolerance: both sides are exact for this model (the library's rotor is exact, the closed
    forms are complete in mu), so only the differencing errs: 4th-order central differences
    with steps of 1e-4 of each variable's natural unit, truncation ~(1e-4/lam)^4 ~ 1e-11 and
    rounding ~1e-12 (measured: worst 2.5e-12 relative over all cases). 1e-9 relative plus
    1e-11 of the natural unit (for the derivatives that vanish by symmetry in hover).
    """
    heli, flight, t, d = library_results[case]
    cfg = _numpy_config(heli, flight)
    ref = NumpyRotorcraft(cfg).derivatives(
        _float(flight.speed), _float(t.alpha), _float(t.theta0), _float(t.B1)
    )
    units = _unit_scales(cfg)
    for n in DERIVATIVE_NAMES:
        lib = _float(getattr(d, n))
        assert abs(lib - ref[n]) <= 1e-9 * abs(ref[n]) + 1e-11 * units[n], (case, n, lib, ref[n])
    assert _float(d.Mwdot) == 0.0


def test_hover_exact_closed_form_derivatives(library_results):
    """Hover derivatives against the analytic closed forms (both exact: 1e-10 relative;
    measured 1e-15)."""
    heli, flight, t, d = library_results["hover"]
    cfg = _numpy_config(heli, flight)
    exact, approx = hover_closed_form_derivatives(cfg, _float(t.theta0), _float(t.lambda_i))
    np.testing.assert_allclose(exact["thrust"], cfg["mass"] * G0, rtol=1e-10)
    np.testing.assert_allclose(_float(d.X_B1), G0, rtol=1e-9)
    for n in ("Zw", "Z_theta0", "X_B1", "M_B1", "Xu", "Xq", "Mu", "Mq"):
        np.testing.assert_allclose(_float(getattr(d, n)), exact[n], rtol=1e-10, err_msg=n)
    units = _unit_scales(cfg)
    for n in ("Xw", "Zu", "Zq", "Mw", "X_theta0", "Z_B1", "M_theta0"):  # zero by symmetry
        assert abs(_float(getattr(d, n))) < 1e-12 * units[n], n
    # Textbook approximations (see hover_closed_form_derivatives). Xu: within 20%.
    np.testing.assert_allclose(_float(d.Xu), approx["Xu"], rtol=0.2)
    # MODEL.md 9's Mq is NOT within 20% here: this model's hover Mq is -0.115 1/s against the
    # formula's -0.234 1/s. The exact split shows why: the rotational part is the formula
    # times ``1 - lam/(8 t)`` (the disc's in-plane force), plus the hub translation.
    Mq = _float(d.Mq)
    assert 0.4 < Mq / approx["Mq"] < 0.6
    np.testing.assert_allclose(Mq, approx["Mq_rot"] + approx["Mq_translation"], rtol=1e-9)
