"""Derive the rotor's flap (tip-path-plane) dynamics with SymPy; write
``jaxheli/model/_flap_dynamics_closed_form.py``.

Run from the repository root: ``python tools/derive_flap_dynamics.py`` (needs ``sympy``; not a
runtime dependency). The blade-element model is the one of ``tools/derive_rotor.py`` (documented
in ``jaxheli/model/_rotor.py``), with the first-harmonic flapping now time-varying (multiblade
coordinates, primes are derivatives with respect to the azimuth psi = Omega t):

    beta   = a0 - a1 cos(psi) - b1 sin(psi)
    beta'  = a0' - a1' cos - b1' sin + a1 sin - b1 cos
    beta'' = a0'' - a1'' cos - b1'' sin + 2 a1' sin - 2 b1' cos + a1 cos + b1 sin
    u_P    = lambda + r beta' - beta u_R - r (p sin + q cos)

and the flap equation (rigid blade about a central hinge with a hub spring; MODEL.md 4)

    beta'' + nu2 beta = gamma/2 int r f_L dr + 2 p cos - 2 q sin + p' sin + q' cos

(hub rates p, q over Omega in shaft axes; ``p', q'`` are their azimuth derivatives, the hub's
angular acceleration over Omega^2, from a Lagrangian of the blade on a rotating, pitching and
rolling shaft; ``jaxheli.rotor`` holds the rates constant and has no such term). Projected on
``(1, -2 cos, -2 sin)`` (the weights that make the mass matrix the identity) it gives

    x'' + C x' + K x = f0 + f_lam lambda + E (p', q'),     x = (a0, a1, b1),

with C, K, E, f0, f_lam functions of the advance ratios, rates and controls. With
``x' = x'' = p' = q' = 0`` it must be the harmonic balance of ``jaxheli.model.flapping``: the
script asserts that symbolically against ``tools/derive_rotor.py``, and asserts that the
thrust and in-plane loads with the flap rates set to zero are those of the quasi-static rotor.
The projection drops the b/rev periodic coefficients (the constant-coefficient approximation of
the multiblade transform, exact in hover; needs b >= 3 blades).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import sympy as sp

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("derive_rotor", HERE / "derive_rotor.py")
qs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(qs)  # the quasi-static derivation: same symbols, same model

r, c, s = qs.r, qs.c, qs.s
mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, dla = (
    qs.mux, qs.muy, qs.lam, qs.p, qs.q, qs.th0, qs.tw, qs.A1, qs.B1, qs.a0, qs.a1, qs.b1, qs.dla,
)  # fmt: skip
da0, da1, db1, dda0, dda1, ddb1, pd, qd, gamma, nu2 = sp.symbols(
    "da0 da1 db1 dda0 dda1 ddb1 pd qd gamma nu2"
)
mean = qs.mean

flap = (a0, a1, b1)
rate = (da0, da1, db1)
accel = (dda0, dda1, ddb1)
hub_acc = (pd, qd)

uT = qs.uT
uR = qs.uR
theta = qs.theta
beta = a0 - a1 * c - b1 * s
dbeta = da0 - da1 * c - db1 * s + a1 * s - b1 * c
ddbeta = dda0 - dda1 * c - ddb1 * s + 2 * da1 * s - 2 * db1 * c + a1 * c + b1 * s
uP = lam + r * dbeta - beta * uR - r * (p * s + q * c)
fL = uT**2 * theta - uT * uP
f_in = uT * theta * uP - uP**2 + dla * uT**2


def _inertial_terms_from_lagrangian() -> sp.Expr:
    """Blade inertia on a shaft that rolls and pitches by small angles (phi, theta): the
    Lagrange equation of the flap angle of a unit point mass at unit radius (per I_beta), time
    in 1/Omega. Returns it linearised, as beta'' + beta - 2 p cos + 2 q sin - p' sin - q' cos
    should be (the centrifugal stiffness 1 here; the spring adds nu2 - 1)."""
    t_, eps = sp.symbols("t epsilon")
    be, ph, th = (sp.Function(n)(t_) for n in ("beta", "phi", "theta"))
    pos = sp.Matrix([-sp.cos(t_) * sp.cos(be), sp.sin(t_) * sp.cos(be), -sp.sin(be)])
    pos = pos + sp.Matrix([ph, th, 0]).cross(pos)  # shaft axes -> inertial (small rotation)
    vel = pos.diff(t_)
    L = vel.dot(vel) / 2
    eq = sp.diff(L.diff(be.diff(t_)), t_) - L.diff(be)
    small = {be: eps * be, ph: eps * ph, th: eps * th}
    lin = sp.series(eq.subs(small).doit(), eps, 0, 2).removeO().coeff(eps)
    names = {
        be.diff(t_, 2): dda0, be.diff(t_): da0, be: a0, ph.diff(t_, 2): pd,
        th.diff(t_, 2): qd, ph.diff(t_): p, th.diff(t_): q,
    }  # fmt: skip
    lin = sp.expand(sp.trigsimp(sp.expand(lin))).subs(names)
    return sp.expand(lin.subs({sp.cos(t_): c, sp.sin(t_): s}))


# The inertial terms of the flap equation below (beta'' + beta - 2 p cos + 2 q sin - p' sin
# - q' cos for a single blade, beta = a0 here) follow from the Lagrangian.
_expected = dda0 + a0 - 2 * p * c + 2 * q * s - pd * s - qd * c
assert sp.expand(_inertial_terms_from_lagrangian() - _expected) == 0, "inertial terms"

# Flap-equation residual and its projection on (1, -2 cos, -2 sin).
MF = sp.Rational(1, 2) * r * fL
residual = ddbeta + nu2 * beta - gamma * MF - 2 * (p * c - q * s) - (pd * s + qd * c)
rows = [sp.expand(mean(residual * w)) for w in (1, -2 * c, -2 * s)]

M = sp.Matrix([[sp.diff(e, v) for v in accel] for e in rows])
C = sp.Matrix([[sp.expand(sp.diff(e, v)) for v in rate] for e in rows])
K = sp.Matrix([[sp.expand(sp.diff(e, v)) for v in flap] for e in rows])
E = sp.Matrix([[sp.expand(-sp.diff(e, v)) for v in hub_acc] for e in rows])
zero_state = {v: 0 for v in flap + rate + accel + hub_acc}
f_rest = [sp.expand(-e.subs(zero_state)) for e in rows]
f_lam = [sp.expand(sp.diff(e, lam)) for e in f_rest]
f0 = [sp.expand(e.subs(lam, 0)) for e in f_rest]

STATE = set(flap + rate + accel + hub_acc) | {lam}
assert M == sp.eye(3), M
for e in list(C) + list(K) + list(E) + f_lam:
    assert not (e.free_symbols & STATE), "the flap equation must be linear in its states"
for i in range(3):  # affine: nothing left over
    rebuilt = (
        sum(M[i, j] * accel[j] + C[i, j] * rate[j] + K[i, j] * flap[j] for j in range(3))
        - f0[i] - f_lam[i] * lam - E[i, 0] * pd - E[i, 1] * qd
    )  # fmt: skip
    assert sp.expand(rebuilt - rows[i]) == 0

# Quasi-static limit: the harmonic balance of jaxheli.model.flapping, whose rows are the
# (1, 2 cos, 2 sin) projection: lhs = diag(nu2, -(nu2-1), -(nu2-1)) - gamma H, rhs
# gamma (h0 + h_lam lambda) + (0, 2 p, -2 q).
sign = sp.diag(1, -1, -1)
lhs_qs = sp.diag(nu2, -(nu2 - 1), -(nu2 - 1)) - gamma * sp.Matrix(qs.H)
rhs0_qs = gamma * sp.Matrix(qs.h0) + sp.Matrix([0, 2 * p, -2 * q])
rhs_lam_qs = gamma * sp.Matrix(qs.h_lam)
assert (K - sign * lhs_qs).expand() == sp.zeros(3, 3), "stiffness != quasi-static balance"
assert (sp.Matrix(f0) - sign * rhs0_qs).expand() == sp.zeros(3, 1), "forcing != quasi-static"
assert (sp.Matrix(f_lam) - sign * rhs_lam_qs).expand() == sp.zeros(3, 1), "inflow forcing"

# Isolated rotor in hover (textbook): Lock damping gamma/8 on every coordinate, the rotating
# frame's Coriolis coupling 2 between the cyclic rates, the spring nu2 - 1 and the aerodynamic
# cross-stiffness gamma/8 on the cyclic pair (Johnson, Helicopter Theory, 15.3).
hover = {mux: 0, muy: 0}
g8 = gamma / 8
assert (C.subs(hover) - sp.Matrix([[g8, 0, 0], [0, g8, 2], [0, -2, g8]])).expand() == sp.zeros(3)
assert (K.subs(hover) - sp.Matrix([[nu2, 0, 0], [0, nu2 - 1, g8], [0, -g8, nu2 - 1]])).expand() == (
    sp.zeros(3)
)
assert E == sp.Matrix([[0, 0], [0, -1], [-1, 0]]), E

# Thrust (mean of int f_L dr), affine in lambda, the flapping and the flap rates.
T = mean(fL)
T_flap = [sp.expand(sp.diff(T, f)) for f in flap]
T_rate = [sp.expand(sp.diff(T, f)) for f in rate]
T_lam = sp.expand(sp.diff(T, lam))
T_rest = sp.expand(T.subs({**{v: 0 for v in flap + rate}, lam: 0}))
for e in T_flap + T_rate + [T_lam]:
    assert not (e.free_symbols & STATE), "thrust must be affine"
assert sp.expand(T.subs({v: 0 for v in rate}) - qs.T) == 0, "thrust != quasi-static"

# Loads (per blade element force / (1/2 rho a c (Omega R)^2 R), summed as b * mean).
FX = mean(fL * beta * c - f_in * s)
FY = mean(-fL * beta * s - f_in * c)
FQ = mean(r * f_in)
for new, old in ((FX, qs.FX), (FY, qs.FY), (FQ, qs.FQ)):
    assert sp.expand(new.subs({v: 0 for v in rate}) - old) == 0, "in-plane loads != quasi-static"


def main() -> None:
    ode_doc = (
        "Flap ODE in multiblade coordinates x = (a0, a1, b1), primes d/dpsi:\n"
        "    x'' + C x' + K x = f0 + f_lam lambda + E (p', q'). Returns C (9, row-major),\n"
        "    K (9), E (6, row-major 3x2), f0 (3), f_lam (3)."
    )
    thrust_doc = (
        "Mean of int f_L dr = T0 + T_lam lambda + T_flap . (a0, a1, b1) + T_rate . (a0', a1',\n"
        "    b1'): returns (T0, T_lam, T_a0, T_a1, T_b1, T_da0, T_da1, T_db1)."
    )
    loads_doc = (
        "Means of the in-plane force integrands and the torque integrand, (fx, fy, fQ), for a\n"
        "    given inflow, flapping (a0, a1, b1) and flap rates (da0, da1, db1) = d/dpsi."
    )
    ode_src = qs.emit(
        "flap_ode",
        "mux, muy, p, q, th0, tw, A1, B1, gamma, nu2",
        list(C) + list(K) + list(E) + f0 + f_lam,
        ode_doc,
    )
    thrust_src = qs.emit(
        "thrust_terms",
        "mux, muy, p, q, th0, tw, A1, B1",
        [T_rest, T_lam, *T_flap, *T_rate],
        thrust_doc,
    )
    loads_src = qs.emit(
        "inplane_loads",
        "mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, da0, da1, db1, dla",
        [FX, FY, FQ],
        loads_doc,
    )
    header = (
        '"""Closed forms of the rotor\'s flap dynamics in multiblade coordinates (generated; do\n'
        "not edit).\n\n"
        "Written by ``tools/derive_flap_dynamics.py`` from the model documented in\n"
        "``jaxheli/model/_flap_dynamics.py``. Polynomials in the advance ratios, inflow,\n"
        "rates, controls, flapping and flap rates; element-wise.\n"
        '"""\n\n'
        "# ruff: noqa\n"
        "# fmt: off\n"
    )
    out = HERE.parent / "jaxheli" / "model" / "_flap_dynamics_closed_form.py"
    out.write_text(header + "\n\n" + "\n\n\n".join([ode_src, thrust_src, loads_src]) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
