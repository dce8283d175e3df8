"""Derive the main rotor's closed forms with SymPy and write
``jaxheli/model/_rotor_closed_form.py``.

Run from the repository root: ``python tools/derive_rotor.py`` (needs ``sympy``; not a
runtime dependency). The blade-element model is the one documented in ``jaxheli/model/_rotor.py``:

    u_T = r + mu_x sin(psi) + mu_y cos(psi)            u_R = -mu_x cos(psi) + mu_y sin(psi)
    theta = theta0 + twist r - A1 cos(psi) - B1 sin(psi)
    beta = a0 - a1 cos(psi) - b1 sin(psi)              beta' = a1 sin(psi) - b1 cos(psi)
    u_P = lambda + r beta' - beta u_R - r (p sin(psi) + q cos(psi))
    f_L = u_T^2 theta - u_T u_P                        (lift / (1/2 rho a c (Omega R)^2))
    f_in = u_T theta u_P - u_P^2 + (delta/a) u_T^2     (in-plane drag, same units)

with the flap equation ``beta'' + nu2 beta = gamma/2 int r f_L dr + 2 p cos - 2 q sin``.
Every integrand is a polynomial in r, cos(psi), sin(psi), so the azimuth means and radial
integrals are exact: the mean of cos^i sin^j over a revolution is
``(i-1)!! (j-1)!! / (i+j)!!`` for even i, j and zero otherwise.
"""

from __future__ import annotations

from pathlib import Path

import sympy as sp

r, c, s = sp.symbols("r c s")
mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, dla = sp.symbols(
    "mux muy lam p q th0 tw A1 B1 a0 a1 b1 dla"
)


def _dfact(n: int) -> int:
    return 1 if n <= 0 else n * _dfact(n - 2)


def mean(expr) -> sp.Expr:
    """Azimuth mean and radial integral over 0 <= r <= 1 of a polynomial in r, c, s."""
    poly = sp.Poly(sp.expand(expr), r, c, s)
    total = sp.Integer(0)
    for (n, i, j), coeff in poly.terms():
        if i % 2 or j % 2:
            continue
        avg = sp.Rational(_dfact(i - 1) * _dfact(j - 1), _dfact(i + j))
        total += coeff * avg / (n + 1)
    return sp.expand(total)


uT = r + mux * s + muy * c
uR = -mux * c + muy * s
theta = th0 + tw * r - A1 * c - B1 * s
beta = a0 - a1 * c - b1 * s
dbeta = a1 * s - b1 * c
uP = lam + r * dbeta - beta * uR - r * (p * s + q * c)
fL = uT**2 * theta - uT * uP
f_in = uT * theta * uP - uP**2 + dla * uT**2

# Harmonic balance (aerodynamic part, per unit gamma): mean, cos and sin coefficients of
# (1/2) int r f_L dr.
MF = sp.Rational(1, 2) * r * fL
harmonics = [mean(MF), 2 * mean(MF * c), 2 * mean(MF * s)]
flap = (a0, a1, b1)
# harmonics = h0 + H flap (affine in the flapping): split out the matrix and the rest.
H = [[sp.expand(sp.diff(h, f)) for f in flap] for h in harmonics]
h_rest = [sp.expand(h.subs({a0: 0, a1: 0, b1: 0})) for h in harmonics]
h_lam = [sp.expand(sp.diff(h, lam)) for h in h_rest]
h0 = [sp.expand(h.subs(lam, 0)) for h in h_rest]

# Thrust integrand mean, affine in lambda and the flapping.
T = mean(fL)
T_flap = [sp.expand(sp.diff(T, f)) for f in flap]
T_lam = sp.expand(sp.diff(T, lam))
T_rest = sp.expand(T.subs({a0: 0, a1: 0, b1: 0, lam: 0}))
for e in T_flap + [T_lam]:
    assert not (e.free_symbols & {a0, a1, b1, lam}), "thrust must be affine"

# Loads (per blade element force / (1/2 rho a c (Omega R)^2 R), summed as b * mean).
FX = mean(fL * beta * c - f_in * s)
FY = mean(-fL * beta * s - f_in * c)
FQ = mean(r * f_in)


def emit(name: str, args: str, outputs: list, doc: str) -> str:
    # Each polynomial in Horner's nested form (in the order of the arguments), then common
    # subexpressions: about 40% fewer operations than the expanded sums of products. Every
    # operation is repeated by automatic differentiation (the stability derivatives are
    # first derivatives of these loads, their design gradients second derivatives), and the
    # time to trace and compile a program grows with its operations.
    gens = sp.symbols(args)
    nested = [e if sp.sympify(e).is_number else sp.horner(sp.Poly(e, *gens)) for e in outputs]
    replacements, reduced = sp.cse(nested, symbols=sp.numbered_symbols("x"), optimizations="basic")
    lines = [f"def {name}({args}):", f'    """{doc}"""']
    for sym, expr in replacements:
        lines.append(f"    {sym} = {sp.pycode(expr)}")
    lines.append("    return (" + ", ".join(sp.pycode(e) for e in reduced) + ",)")
    return "\n".join(lines)


def main() -> None:
    flap_doc = (
        "Harmonic balance of the flap equation: aerodynamic harmonics (mean, cos, sin) of\n"
        "    (1/2) int r f_L dr = h0 + h_lam lambda + H (a0, a1, b1). Returns H (9, row-major),\n"
        "    h0 (3), h_lam (3)."
    )
    thrust_doc = (
        "Mean of int f_L dr = T0 + T_lam lambda + T_flap . (a0, a1, b1): returns\n"
        "    (T0, T_lam, T_a0, T_a1, T_b1)."
    )
    loads_doc = (
        "Means of the in-plane force integrands and the torque integrand:\n"
        "    (fx, fy, fQ) for a given inflow and flapping."
    )
    flap_src = emit(
        "flap_harmonics",
        "mux, muy, p, q, th0, tw, A1, B1",
        [e for row in H for e in row] + h0 + h_lam,
        flap_doc,
    )
    thrust_src = emit(
        "thrust_terms", "mux, muy, p, q, th0, tw, A1, B1", [T_rest, T_lam, *T_flap], thrust_doc
    )
    loads_src = emit(
        "inplane_loads",
        "mux, muy, lam, p, q, th0, tw, A1, B1, a0, a1, b1, dla",
        [FX, FY, FQ],
        loads_doc,
    )
    # Symmetric flight (no side velocity, roll rate or lateral cyclic: the longitudinal trim
    # and derivatives) drops every term in mu_y, p and A1: the in-plane loads lose about 60%
    # of their operations.
    sym = {muy: 0, p: 0, A1: 0}
    sym_doc = "The same for symmetric flight, mu_y = p = A1 = 0."
    flap_sym_src = emit(
        "flap_harmonics_symmetric",
        "mux, q, th0, tw, B1",
        [sp.expand(e.subs(sym)) for row in H for e in row]
        + [sp.expand(e.subs(sym)) for e in h0 + h_lam],
        sym_doc,
    )
    thrust_sym_src = emit(
        "thrust_terms_symmetric",
        "mux, q, th0, tw, B1",
        [sp.expand(e.subs(sym)) for e in [T_rest, T_lam, *T_flap]],
        sym_doc,
    )
    loads_sym_src = emit(
        "inplane_loads_symmetric",
        "mux, lam, q, th0, tw, B1, a0, a1, b1, dla",
        [sp.expand(e.subs(sym)) for e in [FX, FY, FQ]],
        sym_doc,
    )
    sources = [flap_src, thrust_src, loads_src, flap_sym_src, thrust_sym_src, loads_sym_src]
    header = (
        '"""Closed forms of the main rotor\'s blade-element integrals (generated; do not edit).\n\n'
        "Written by ``tools/derive_rotor.py`` from the model documented in\n"
        "``jaxheli/model/_rotor.py``. Polynomials in the advance ratios, inflow, rates,\n"
        "controls and flapping; element-wise, so they vectorise under ``vmap``.\n"
        '"""\n\n'
        "# ruff: noqa\n"
        "# fmt: off\n"
    )
    out = Path(__file__).resolve().parents[1] / "jaxheli" / "model" / "_rotor_closed_form.py"
    out.write_text(header + "\n\n" + "\n\n\n".join(sources) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
