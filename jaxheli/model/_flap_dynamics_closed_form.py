"""Closed forms of the rotor's flap dynamics in multiblade coordinates (generated; do
not edit).

Written by ``tools/derive_flap_dynamics.py`` from the model documented in
``jaxheli/model/_flap_dynamics.py``. Polynomials in the advance ratios, inflow,
rates, controls, flapping and flap rates; element-wise.
"""

# ruff: noqa
# fmt: off


def flap_ode(mux, muy, p, q, th0, tw, A1, B1, gamma, nu2):
    """Flap ODE in multiblade coordinates x = (a0, a1, b1), primes d/dpsi:
    x'' + C x' + K x = f0 + f_lam lambda + E (p', q'). Returns C (9, row-major),
    K (9), E (6, row-major 3x2), f0 (3), f_lam (3)."""
    x0 = (1/8)*gamma
    x1 = (1/12)*gamma
    x2 = muy*x1
    x3 = (1/6)*gamma
    x4 = muy*x3
    x5 = -mux*x3
    x6 = mux*muy*x0
    x7 = mux**2
    x8 = muy**2
    x9 = (1/16)*gamma
    x10 = x8 + 2
    x11 = 12*tw
    x12 = A1*muy
    x13 = 3*th0 + 2*tw
    x14 = 2*p
    x15 = (1/4)*gamma
    return (x0, -x2, -mux*x1, -x4, x0, 2, x5, -2, x0, nu2, 0, 0, x5, nu2 + x6 - 1, x9*(x7 - x8 + 2), x4, x9*(-x10 + x7), nu2 - x6 - 1, 0, 0, 0, -1, -1, 0, (1/120)*gamma*(5*mux*(-4*B1 + mux*x13 + x14) + 10*muy*q + 15*th0 + x11 - 20*x12 + 5*x13*x8), (1/16)*A1*gamma*(3*x8 + 2) + (1/16)*gamma*mux*(A1*mux + 2*B1*muy) - q*x0 - x14 - x2*(4*th0 + 3*tw), B1*x10*x9 + (1/48)*gamma*mux*(9*B1*mux - 16*th0 - x11 + 6*x12) - p*x0 + 2*q, -x3, muy*x15, mux*x15,)


def thrust_terms(mux, muy, p, q, th0, tw, A1, B1):
    """Mean of int f_L dr = T0 + T_lam lambda + T_flap . (a0, a1, b1) + T_rate . (a0', a1',
    b1'): returns (T0, T_lam, T_a0, T_a1, T_b1, T_da0, T_da1, T_db1)."""
    x0 = 2*th0 + tw
    return (-1/2*A1*muy + (1/4)*mux*(-2*B1 + mux*x0 + p) + (1/4)*muy**2*x0 + (1/4)*muy*q + (1/3)*th0 + (1/4)*tw, -1/2, 0, 0, 0, -1/3, (1/4)*muy, (1/4)*mux,)


def inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, da0, da1, db1, dla):
    """Means of the in-plane force integrands and the torque integrand, (fx, fy, fQ), for a
    given inflow, flapping (a0, a1, b1) and flap rates (da0, da1, db1) = d/dpsi."""
    x0 = 16*da0
    x1 = A1*db1
    x2 = 3*muy
    x3 = 4*B1
    x4 = 12*lam
    x5 = 4*th0 + 3*tw
    x6 = -x4 + x5
    x7 = 3*da1
    x8 = muy*x7
    x9 = 8*da0 + x4
    x10 = 8*a0
    x11 = 3*B1
    x12 = muy*x11
    x13 = 15*muy
    x14 = 3*A1
    x15 = muy*x14
    x16 = b1*muy
    x17 = 24*lam
    x18 = -8*th0 - 6*tw + x0 + x17
    x19 = muy**2
    x20 = 2*th0 + tw
    x21 = A1*muy
    x22 = -12*tw
    x23 = 24*da0 + 36*lam - 16*th0 + 12*x16 + x22
    x24 = 2*da1
    x25 = 9*muy
    x26 = 3*x19
    x27 = 2*b1
    x28 = 3*th0
    x29 = 2*tw
    x30 = x28 + x29
    x31 = muy*x30
    x32 = 24*dla
    x33 = x20*x4
    x34 = A1 - b1
    x35 = 3*q
    x36 = 4*da0
    x37 = 3*p
    x38 = 4*a1
    x39 = 3*a1
    x40 = 2*B1
    x41 = 4*muy
    x42 = x20*x41
    x43 = 3*b1
    x44 = muy*x39
    x45 = 2*db1
    x46 = 2*a1
    x47 = -a0*x2 + x40
    x48 = 5*b1
    x49 = 4*b1
    x50 = 6*lam
    x51 = muy*x5
    x52 = -4*db1
    x53 = x19 + 2
    x54 = 6*b1
    x55 = muy*x54
    return ((1/48)*B1*(-x8 + x9) - 1/12*a0*(2*A1*(x26 + 1) + da0*x25 + 18*lam*muy - x24 + x27*(6*x19 - 1) - 3*x31) + (1/48)*a1*(-da1*x13 - 12*x19*x20 + 24*x21 + x23) + (1/16)*b1*muy*(-7*db1 + x3) - 1/48*db1*x0 + (1/24)*db1*x6 - 1/48*mux*(A1*x7 + 9*B1*db1 + 12*a0*(a0 - muy*x38 + muy*x40) + x30*x36 + x32 + x33 + x34*x35 + x37*(-a1 + x11) - x39*(db1 + x3 - x38) - x43*(da1 - x42)) - 1/48*p*(x15 + 21*x16 + x18) - 1/48*q*(a1*x13 - x10 + x12) - 1/48*x1*x2, (1/48)*A1*(-da1*x25 + x9) + (1/12)*a0*(-x45 + x46 + x47) - 1/48*b1*(12*x21 + x23 + x8) + (1/24)*da1*x6 - 1/48*db1*x12 - 1/48*db1*x44 + (1/16)*mux*(-B1*da1 + 4*a0*(3*da0 + muy*x49 + 2*x21 - x28 - x29 + x50) + a1*(-4*A1 + 7*da1 + x42 + x49) - b1*(8*B1 - 5*db1) + 4*mux*(2*a0*(B1 - x46) + b1*x20) - p*(A1 - x48) - q*(B1 - 7*a1) - x1) - 1/48*muy*x32 - 1/48*muy*x33 - 1/48*p*(x10 + x12 + x44) - 1/48*q*(3*x16 + x18 + 9*x21) - 1/48*x36*(4*da1 + x31), -1/24*A1*(da0*x41 + muy*x50 - x7) + (1/8)*B1*db1 + (1/12)*a0*muy*(x38 + x47 + x52) + (1/16)*a1*(-B1*x53 - a1*x53 - x52) - 1/24*da1*(x51 + x7) - 1/8*db1**2 + (1/4)*dla*(x19 + 1) + (1/12)*lam*(x5 - x50) + (1/48)*mux*(-B1*x55 + 16*a0*q + 8*a0*(-A1 + x24 + x27) + 2*a1*(x15 + x55 + x9) + 3*mux*(-4*a0**2 + a1*(B1 - x39) + b1*x34 + 4*dla) - 2*p*x5 - x3*(2*da0 + 3*lam) - x45*x5) - 1/24*p*(-6*a1 + 6*db1 + muy*x10 - x11 + x37) - 1/24*q*(6*da1 - x14 + x35 + x51 + x54) - 1/240*x36*(15*da0 + 40*lam - 15*th0 + x22) - 1/240*x48*(12*da1 + muy*x0 + muy*x17 - x14*(2 - x19) + x43*(x26 + 2)),)
