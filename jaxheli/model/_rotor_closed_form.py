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
    x0 = mux*muy
    x1 = (1/8)*x0
    x2 = mux**2
    x3 = muy**2
    x4 = 15*th0
    x5 = 10*tw
    x6 = 6*A1
    x7 = 6*B1
    return (0, 0, 0, -1/6*mux, x1, (1/16)*x2 - 1/16*x3 + 1/8, (1/6)*muy, (1/16)*x2 - 1/16*x3 - 1/8, -x1, -1/6*A1*muy - 1/6*B1*mux + (1/12)*mux*p + (1/12)*muy*q + (1/10)*tw + (1/120)*x2*x4 + (1/120)*x2*x5 + (1/120)*x3*x4 + (1/120)*x3*x5 + (1/120)*x4, -1/16*A1*x2 - 3/16*A1*x3 + (1/3)*muy*th0 + (1/4)*muy*tw + (1/8)*q - 1/48*x0*x7 - 1/48*x6, -3/16*B1*x2 - 1/16*B1*x3 + (1/3)*mux*th0 + (1/4)*mux*tw + (1/8)*p - 1/48*x0*x6 - 1/48*x7, -1/6, -1/4*muy, -1/4*mux,)


def thrust_terms(mux, muy, p, q, th0, tw, A1, B1):
    """Mean of int f_L dr = T0 + T_lam lambda + T_flap . (a0, a1, b1): returns
    (T0, T_lam, T_a0, T_a1, T_b1)."""
    x0 = 3*tw
    x1 = mux**2
    x2 = 6*th0
    x3 = muy**2
    return (-1/2*A1*muy - 1/2*B1*mux + (1/4)*mux*p + (1/4)*muy*q + (1/3)*th0 + (1/12)*x0*x1 + (1/12)*x0*x3 + (1/12)*x0 + (1/12)*x1*x2 + (1/12)*x2*x3, -1/2, 0, 0, 0,)


def inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, dla):
    """Means of the in-plane force integrands and the torque integrand:
    (fx, fy, fQ) for a given inflow and flapping."""
    x0 = (1/6)*a0
    x1 = (1/4)*tw
    x2 = a1*x1
    x3 = (1/2)*dla
    x4 = (1/2)*lam
    x5 = (1/16)*A1
    x6 = muy*p
    x7 = B1*mux
    x8 = muy*q
    x9 = (1/16)*B1
    x10 = mux*th0
    x11 = lam*x1
    x12 = a0**2
    x13 = (1/4)*mux
    x14 = a1**2
    x15 = muy**2
    x16 = a0*x15
    x17 = (1/2)*muy
    x18 = (1/4)*muy
    x19 = mux*p
    x20 = (1/16)*muy
    x21 = b1*q
    x22 = b1**2
    x23 = mux**2
    x24 = 6*B1
    x25 = 12*lam
    x26 = 6*tw
    x27 = 3*x15
    x28 = 12*x12
    return ((1/2)*A1*a1*muy - A1*x0 - 1/2*A1*x16 + (1/4)*B1*a1*mux + (1/4)*B1*b1*muy + (1/4)*B1*lam + a0*a1*mux*muy + (1/6)*a0*b1 - 3/2*a0*lam*muy + (3/4)*a0*muy*th0 + (1/2)*a0*muy*tw + (1/6)*a0*q - a0*x17*x7 + (1/4)*a1*b1*muy + (3/4)*a1*lam + (1/16)*a1*mux*p - 1/2*a1*th0*x15 - 1/3*a1*th0 - 5/16*a1*x8 - b1*mux*muy*x1 + (1/16)*b1*mux*q - b1*x10*x17 - b1*x16 - 7/16*b1*x6 - mux*q*x5 - mux*x11 - mux*x3 + (1/6)*p*th0 + (1/8)*p*tw - p*x4 - 3/16*p*x7 - x10*x4 - x12*x13 - x13*x14 - x15*x2 - x2 - x5*x6 - x8*x9, (1/2)*A1*a0*mux*muy - A1*a1*x13 - A1*b1*x18 + (1/4)*A1*lam - 3/16*A1*x8 + (1/2)*B1*a0*x23 + (1/6)*B1*a0 - a0*a1*x23 + (1/6)*a0*a1 + a0*b1*mux*muy + (3/2)*a0*lam*mux - 1/2*a0*mux*tw - 3/4*a0*x10 + (1/4)*a1*b1*mux + (1/2)*a1*mux*muy*th0 + (1/4)*a1*mux*muy*tw + (7/16)*a1*mux*q - a1*p*x20 - 3/4*b1*lam + (5/16)*b1*mux*p + (1/2)*b1*th0*x23 + (1/3)*b1*th0 + (1/4)*b1*tw*x23 + (1/4)*b1*tw - 1/2*b1*x7 - muy*th0*x4 - muy*x11 - muy*x3 - p*x0 + (1/6)*q*th0 + (1/8)*q*tw - q*x4 - 1/16*q*x7 - x12*x18 - x18*x22 - x19*x5 - x20*x21 - x6*x9, -1/6*A1*a0*mux + (1/8)*A1*a1*mux*muy + (1/16)*A1*b1*x23 - 1/48*A1*b1*x27 + (1/8)*A1*b1 - 1/48*A1*muy*x25 + (1/8)*A1*q + (1/6)*B1*a0*muy + (1/16)*B1*a1*x23 - 1/48*B1*a1*x27 + (1/8)*B1*p + (1/3)*a0*a1*muy + (1/3)*a0*b1*mux + (1/3)*a0*mux*q - 1/3*a0*x6 + (1/4)*a1*b1*mux*muy + (1/2)*a1*lam*mux + (1/4)*a1*p - 1/48*a1*x24 - 1/2*b1*lam*muy - 1/48*b1*mux*muy*x24 + (1/4)*dla*x15 + (1/4)*dla*x23 + (1/4)*dla - 1/2*lam**2 + (1/3)*lam*th0 + (1/4)*lam*tw - 1/8*p**2 - 1/6*p*x10 - 1/8*q**2 - 1/6*th0*x8 - 3/16*x14*x23 - 1/48*x14*x27 - 1/8*x14 - 3/16*x15*x22 - 1/48*x15*x28 - 1/48*x19*x26 - 1/4*x21 - 1/16*x22*x23 - 1/8*x22 - 1/48*x23*x28 - 1/48*x25*x7 - 1/48*x26*x8,)


def flap_harmonics_symmetric(mux, q, th0, tw, B1):
    """The same for symmetric flight, mu_y = p = A1 = 0."""
    x0 = mux**2
    x1 = 15*th0
    return (0, 0, 0, -1/6*mux, 0, (1/16)*x0 + 1/8, 0, (1/16)*x0 - 1/8, 0, -1/6*B1*mux + (1/12)*tw*x0 + (1/10)*tw + (1/120)*x0*x1 + (1/120)*x1, (1/8)*q, -3/16*B1*x0 - 1/8*B1 + (1/3)*mux*th0 + (1/4)*mux*tw, -1/6, 0, -1/4*mux,)


def thrust_terms_symmetric(mux, q, th0, tw, B1):
    """The same for symmetric flight, mu_y = p = A1 = 0."""
    x0 = 3*tw
    x1 = mux**2
    return (-1/2*B1*mux + (1/2)*th0*x1 + (1/3)*th0 + (1/12)*x0*x1 + (1/12)*x0, -1/2, 0, 0, 0,)


def inplane_loads_symmetric(mux, lam, q, th0, tw, B1, a0, a1, b1, dla):
    """The same for symmetric flight, mu_y = p = A1 = 0."""
    x0 = 12*tw
    x1 = 24*mux
    x2 = a0**2
    x3 = 12*mux
    x4 = a1**2
    x5 = (1/6)*a0
    x6 = b1*th0
    x7 = (1/4)*b1
    x8 = tw*x7
    x9 = (1/2)*B1
    x10 = mux*q
    x11 = a0*mux
    x12 = mux**2
    x13 = a0*x12
    x14 = b1**2
    return ((1/4)*B1*a1*mux + (1/4)*B1*lam + (1/6)*a0*b1 + (1/6)*a0*q + (3/4)*a1*lam - 1/3*a1*th0 - 1/48*a1*x0 + (1/16)*b1*mux*q - 1/48*dla*x1 - 1/48*lam*mux*x0 - 1/48*lam*th0*x1 - 1/48*x2*x3 - 1/48*x3*x4, -1/16*B1*x10 + B1*x5 + a1*mux*x7 + (7/16)*a1*x10 - a1*x13 + a1*x5 - 3/4*b1*lam - b1*mux*x9 - 1/2*lam*q + (3/2)*lam*x11 + (1/6)*q*th0 + (1/8)*q*tw - 3/4*th0*x11 - 1/2*tw*x11 + (1/2)*x12*x6 + x12*x8 + x13*x9 + (1/3)*x6 + x8, (1/16)*B1*a1*x12 - 1/8*B1*a1 - 1/48*B1*lam*x3 + (1/3)*a0*b1*mux + (1/3)*a0*mux*q + (1/2)*a1*lam*mux - 1/4*b1*q + (1/4)*dla*x12 + (1/4)*dla - 1/2*lam**2 + (1/3)*lam*th0 + (1/4)*lam*tw - 1/8*q**2 - 1/16*x12*x14 - 1/4*x12*x2 - 3/16*x12*x4 - 1/8*x14 - 1/8*x4,)
