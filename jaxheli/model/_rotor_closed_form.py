"""Closed forms of the main rotor's blade-element integrals (generated; do not edit).

Written by ``tools/derive_rotor.py`` from the model documented in
``jaxheli/model/_rotor.py``. Polynomials in the advance ratios, inflow, rates,
controls and flapping; element-wise, so they vectorise under ``vmap``.
"""

# ruff: noqa
# fmt: off


def flap_harmonics(mux, muy, p, q, th0, tw, A1, B1):
    """Harmonic balance of the flap equation: aerodynamic harmonics (mean, cos, sin) of
    (1/2) int r f_L dr = h0 + h_lam lambda + H (a0, a1, b1). Returns H (9, row-major),
    h0 (3), h_lam (3)."""
    x0 = (1/8)*mux*muy
    x1 = mux**2
    x2 = muy**2
    x3 = x2 + 2
    x4 = 12*tw
    x5 = A1*muy
    x6 = 3*th0 + 2*tw
    return (0, 0, 0, -1/6*mux, x0, (1/16)*x1 - 1/16*x2 + 1/8, (1/6)*muy, (1/16)*x1 - 1/16*x3, -x0, (1/24)*mux*(-4*B1 + mux*x6 + 2*p) + (1/12)*muy*q + (1/8)*th0 + (1/24)*x2*x6 + (1/120)*x4 - 1/6*x5, -1/16*A1*(3*x2 + 2) - 1/16*mux*(A1*mux + 2*B1*muy) + (1/12)*muy*(4*th0 + 3*tw) + (1/8)*q, -1/16*B1*x3 - 1/48*mux*(9*B1*mux - 16*th0 - x4 + 6*x5) + (1/8)*p, -1/6, -1/4*muy, -1/4*mux,)


def thrust_terms(mux, muy, p, q, th0, tw, A1, B1):
    """Mean of int f_L dr = T0 + T_lam lambda + T_flap . (a0, a1, b1): returns
    (T0, T_lam, T_a0, T_a1, T_b1)."""
    x0 = 2*th0 + tw
    return (-1/2*A1*muy + (1/4)*mux*(-2*B1 + mux*x0 + p) + (1/4)*muy**2*x0 + (1/4)*muy*q + (1/3)*th0 + (1/4)*tw, -1/2, 0, 0, 0,)


def inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, dla):
    """Means of the in-plane force integrands and the torque integrand:
    (fx, fy, fQ) for a given inflow and flapping."""
    x0 = 8*a0
    x1 = 3*B1
    x2 = muy*x1
    x3 = A1*muy
    x4 = 3*x3
    x5 = b1*muy
    x6 = 24*lam - 8*th0 - 6*tw
    x7 = 2*th0 + tw
    x8 = muy**2
    x9 = 3*x8
    x10 = 3*x5
    x11 = 4*th0
    x12 = 3*tw
    x13 = 9*lam + x10 - x11 - x12
    x14 = lam*muy
    x15 = 2*b1
    x16 = 3*th0
    x17 = 2*tw
    x18 = 3*muy
    x19 = 4*a0
    x20 = A1 - b1
    x21 = -a1
    x22 = 4*a1
    x23 = 4*lam
    x24 = muy*x7
    x25 = 4*b1
    x26 = 2*B1
    x27 = 3*mux
    x28 = 12*lam
    x29 = 2*a1
    x30 = -a0*x18 + x26
    x31 = 3*a1
    x32 = 6*lam
    x33 = x11 + x12
    x34 = 6*a1
    x35 = 6*b1
    return ((1/4)*B1*b1*muy + (1/4)*B1*lam + (1/12)*a1*(x13 + 6*x3 - x7*x9) - 1/48*p*(x4 + 21*x5 + x6) - 1/48*q*(15*a1*muy - x0 + x2) - 1/48*x19*(2*A1*(x9 + 1) + 18*x14 + x15*(6*x8 - 1) - x18*(x16 + x17)) - 1/48*x27*(8*dla + p*(x1 + x21) + q*x20 + x19*(a0 - muy*x22 + muy*x26) - x22*(B1 + x21) + x23*x7 + x24*x25), (1/4)*A1*lam + (1/12)*a0*(x29 + x30) - 1/2*dla*muy + (1/16)*mux*(-8*B1*b1 + 4*a0*(-x16 - x17 + 2*x3 + x32 + 4*x5) + 4*a1*(-A1 + b1 + x24) + 4*mux*(2*a0*(B1 - x29) + b1*x7) - p*(A1 - 5*b1) - q*(B1 - 7*a1)) - 1/48*p*(muy*x31 + x0 + x2) - 1/48*q*(x10 + 9*x3 + x6) - 1/48*x24*x28 - 1/48*x25*(x13 + x4), (1/12)*a0*muy*(x22 + x30) - 1/16*b1*(A1*(x8 - 2) + b1*(x9 + 2) + 8*x14) + (1/4)*dla*(x8 + 1) + (1/12)*lam*(-x32 + x33) - 1/48*mux*(B1*muy*x35 + B1*x28 - 16*a0*q + 2*p*x33 + x0*(A1 - x15) - x27*(-4*a0**2 + a1*(B1 - x31) + b1*x20 + 4*dla) - x34*(muy*x15 + x23 + x3)) + (1/24)*p*(-muy*x0 - 3*p + x1 + x34) - 1/24*q*(-3*A1 + muy*x33 + 3*q + x35) - 1/48*x28*x3 - 1/48*x31*(B1 + a1)*(x8 + 2),)


def flap_harmonics_symmetric(mux, q, th0, tw, B1):
    """The same for symmetric flight, mu_y = p = A1 = 0."""
    x0 = mux**2
    x1 = 12*tw
    return (0, 0, 0, -1/6*mux, 0, (1/16)*x0 + 1/8, 0, (1/16)*x0 - 1/8, 0, -1/24*mux*(4*B1 - mux*(3*th0 + 2*tw)) + (1/8)*th0 + (1/120)*x1, (1/8)*q, -1/8*B1 + (1/48)*mux*(-9*B1*mux + 16*th0 + x1), -1/6, 0, -1/4*mux,)


def thrust_terms_symmetric(mux, q, th0, tw, B1):
    """The same for symmetric flight, mu_y = p = A1 = 0."""
    return ((1/12)*(-3*mux*(2*B1 - mux*(2*th0 + tw)) + 4*th0 + 3*tw), -1/2, 0, 0, 0,)


def inplane_loads_symmetric(mux, lam, q, th0, tw, B1, a0, a1, b1, dla):
    """The same for symmetric flight, mu_y = p = A1 = 0."""
    x0 = 12*lam
    x1 = B1*x0
    x2 = 8*a0
    x3 = 4*th0 + 3*tw
    x4 = -9*lam + x3
    x5 = 4*a1
    x6 = 4*a0**2
    x7 = 2*th0 + tw
    x8 = 3*mux
    x9 = B1 + a1
    x10 = -6*lam
    x11 = b1**2
    x12 = 16*a0
    return ((1/48)*b1*x2 + (1/48)*q*x2 + (1/48)*x1 - 1/48*x4*x5 - 1/48*x8*(-b1*q + 8*dla + 4*lam*x7 - x5*(B1 - a1) + x6), (1/12)*b1*x4 + (1/24)*q*(-x0 + x3) + (1/48)*x2*x9 - 1/48*x8*(8*B1*b1 + 4*a0*(3*th0 + 2*tw + x10) - b1*x5 - 4*mux*(2*a0*(B1 - 2*a1) + b1*x7) + q*(B1 - 7*a1)), -1/8*a1*x9 + (1/4)*dla + (1/12)*lam*(x10 + x3) + (1/48)*mux*(24*a1*lam + b1*x12 + q*x12 - x1 - x8*(-a1*(B1 - 3*a1) - 4*dla + x11 + x6)) - 1/8*q*(2*b1 + q) - 1/8*x11,)
