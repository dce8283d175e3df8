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
    x2 = (1/6)*gamma
    x3 = muy*x2
    x4 = -mux*x2
    x5 = muy*x0
    x6 = mux*x5
    x7 = mux**2
    x8 = muy**2
    x9 = (1/16)*gamma
    x10 = 15*th0
    x11 = A1*muy
    x12 = B1*mux
    x13 = 10*tw
    x14 = (1/3)*gamma*th0
    x15 = (1/4)*gamma
    x16 = muy*x15
    x17 = (3/16)*gamma
    x18 = mux*x15
    return (x0, -muy*x1, -mux*x1, -x3, x0, 2, x4, -2, x0, nu2, 0, 0, x4, nu2 + x6 - 1, x9*(x7 - x8 + 2), x3, x9*(x7 - x8 - 2), nu2 - x6 - 1, 0, 0, 0, -1, -1, 0, (1/120)*gamma*(10*mux*p + 10*muy*q + 12*tw + x10*x7 + x10*x8 + x10 - 20*x11 - 20*x12 + x13*x7 + x13*x8), A1*x0 + A1*x17*x8 + A1*x7*x9 - muy*x14 - 2*p - q*x0 - tw*x16 + x12*x5, B1*x0 + B1*x17*x7 + B1*x8*x9 + mux*x0*x11 - mux*x14 - p*x0 + 2*q - tw*x18, -x2, x16, x18,)


def thrust_terms(mux, muy, p, q, th0, tw, A1, B1):
    """Mean of int f_L dr = T0 + T_lam lambda + T_flap . (a0, a1, b1) + T_rate . (a0', a1',
    b1'): returns (T0, T_lam, T_a0, T_a1, T_b1, T_da0, T_da1, T_db1)."""
    x0 = 3*tw
    x1 = mux**2
    x2 = 6*th0
    x3 = muy**2
    return (-1/2*A1*muy - 1/2*B1*mux + (1/4)*mux*p + (1/4)*muy*q + (1/3)*th0 + (1/12)*x0*x1 + (1/12)*x0*x3 + (1/12)*x0 + (1/12)*x1*x2 + (1/12)*x2*x3, -1/2, 0, 0, 0, -1/3, (1/4)*muy, (1/4)*mux,)


def inplane_loads(mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, da0, da1, db1, dla):
    """Means of the in-plane force integrands and the torque integrand, (fx, fy, fQ), for a
    given inflow, flapping (a0, a1, b1) and flap rates (da0, da1, db1) = d/dpsi."""
    x0 = (1/6)*a0
    x1 = (1/4)*tw
    x2 = a1*x1
    x3 = (1/3)*da0
    x4 = (1/2)*lam
    x5 = (1/2)*dla
    x6 = (1/16)*A1
    x7 = da1*mux
    x8 = db1*muy
    x9 = mux*q
    x10 = muy*p
    x11 = da1*muy
    x12 = (1/16)*B1
    x13 = db1*mux
    x14 = (3/16)*B1
    x15 = mux*p
    x16 = muy*q
    x17 = a0*muy
    x18 = (5/16)*a1
    x19 = (7/16)*b1
    x20 = (1/4)*mux
    x21 = da0*th0
    x22 = (1/6)*da0*tw
    x23 = mux*th0
    x24 = lam*x1
    x25 = a0**2
    x26 = a1**2
    x27 = muy**2
    x28 = a0*x27
    x29 = (1/2)*muy
    x30 = a0*mux
    x31 = (1/4)*muy
    x32 = (3/16)*A1
    x33 = b1*mux
    x34 = (1/16)*b1
    x35 = b1**2
    x36 = mux**2
    x37 = 30*B1
    x38 = 60*b1
    x39 = A1*muy
    x40 = 60*lam
    x41 = 80*a0
    x42 = b1*muy
    x43 = 40*th0
    x44 = 30*tw
    x45 = 15*x27
    x46 = 60*x25
    return ((1/2)*A1*a1*muy - A1*x0 - 1/2*A1*x28 + (1/4)*B1*a1*mux + (1/4)*B1*b1*muy + (1/6)*B1*da0 + (1/4)*B1*lam - B1*x29*x30 + a0*a1*mux*muy + (1/6)*a0*b1 + (1/6)*a0*da1 + (3/4)*a0*muy*th0 + (1/2)*a0*muy*tw + (1/6)*a0*q + (1/4)*a1*b1*muy + (1/2)*a1*da0 + (1/16)*a1*db1*mux + (3/4)*a1*lam + (1/16)*a1*mux*p - 1/2*a1*th0*x27 - 1/3*a1*th0 + (1/16)*b1*da1*mux - b1*mux*muy*x1 + (1/16)*b1*mux*q - b1*x23*x29 - b1*x28 - 3/4*da0*x17 + (1/6)*db1*th0 + (1/8)*db1*tw - db1*x3 - db1*x4 - 3/2*lam*x17 - mux*x22 - mux*x24 - mux*x5 + (1/6)*p*th0 + (1/8)*p*tw - p*x3 - p*x4 - x10*x19 - x10*x6 - x11*x12 - x11*x18 - x12*x16 - x13*x14 - x14*x15 - x16*x18 - x19*x8 - x2*x27 - x2 - x20*x21 - x20*x25 - x20*x26 - x23*x4 - x6*x7 - x6*x8 - x6*x9, (1/2)*A1*a0*mux*muy - A1*a1*x20 - A1*b1*x31 + (1/6)*A1*da0 + (1/4)*A1*lam + (1/2)*B1*a0*x36 + (1/6)*B1*a0 - 1/2*B1*x33 - a0*a1*x36 + (1/6)*a0*a1 + a0*b1*mux*muy + (3/4)*a0*da0*mux + (3/2)*a0*lam*mux - 1/2*a0*mux*tw - 3/4*a0*x23 + (1/4)*a1*b1*mux + (7/16)*a1*da1*mux + (1/2)*a1*mux*muy*th0 + (1/4)*a1*mux*muy*tw + (7/16)*a1*mux*q - 1/16*a1*muy*p - 1/16*a1*x8 - 1/2*b1*da0 + (5/16)*b1*db1*mux - 3/4*b1*lam + (5/16)*b1*mux*p + (1/2)*b1*th0*x36 + (1/3)*b1*th0 + (1/4)*b1*tw*x36 + (1/4)*b1*tw + (1/6)*da1*th0 + (1/8)*da1*tw - da1*x3 - da1*x4 - db1*x0 - muy*th0*x4 - muy*x22 - muy*x24 - muy*x5 - p*x0 + (1/6)*q*th0 + (1/8)*q*tw - q*x3 - q*x4 - x10*x12 - x11*x32 - x11*x34 - x12*x7 - x12*x8 - x12*x9 - x13*x6 - x15*x6 - x16*x32 - x16*x34 - x21*x31 - x25*x31 - x31*x35, (1/8)*A1*a1*mux*muy + (1/16)*A1*b1*x36 - 1/240*A1*b1*x45 + (1/8)*A1*b1 + (1/8)*A1*da1 + (1/8)*A1*q - 1/6*A1*x30 + (1/6)*B1*a0*muy + (1/16)*B1*a1*x36 - 1/240*B1*a1*x45 - 1/6*B1*da0*mux + (1/8)*B1*db1 - 1/240*B1*mux*x40 + (1/8)*B1*p + (1/3)*a0*a1*muy + (1/3)*a0*b1*mux + (1/3)*a0*da1*mux + (1/3)*a0*mux*q + (1/4)*a1*b1*mux*muy + (1/3)*a1*da0*mux + (1/4)*a1*db1 + (1/2)*a1*lam*mux + (1/4)*a1*p - 1/240*a1*x37 - 1/4*da0**2 - 2/3*da0*lam + (1/4)*da0*th0 + (1/5)*da0*tw - 1/6*da0*x39 - 1/3*da0*x42 - 1/8*da1**2 - 1/4*da1*q - 1/240*da1*x38 - 1/8*db1**2 - 1/4*db1*p + (1/4)*dla*x27 + (1/4)*dla*x36 + (1/4)*dla - 1/2*lam**2 + (1/3)*lam*th0 + (1/4)*lam*tw - 1/2*lam*x42 - 1/240*muy*x33*x37 - 1/8*p**2 - 1/8*q**2 - 1/240*q*x38 - 1/240*x10*x41 - 1/240*x11*x43 - 1/240*x11*x44 - 1/240*x13*x43 - 1/240*x13*x44 - 1/240*x15*x43 - 1/240*x15*x44 - 1/240*x16*x43 - 1/240*x16*x44 - 3/16*x26*x36 - 1/240*x26*x45 - 1/8*x26 - 3/16*x27*x35 - 1/240*x27*x46 - 1/16*x35*x36 - 1/8*x35 - 1/240*x36*x46 - 1/240*x39*x40 - 1/240*x41*x8,)
