"""Write docs/VALIDATION.md: model vs published numbers for the presets with reference data.

Run from the repository root: ``python tools/make_validation.py [output]``. Sources are
../shared/reference/uh60a.md (GENHEL, NASA CR-166309) and bo105_config.md (NASA CR-3144 case
29), both second-hand; the tests in tests/validation/ hold the same comparisons.
"""

from __future__ import annotations

import sys
from pathlib import Path

import jax
import numpy as np

import jaxheli
from jaxheli.pytree import replace

jax.config.update("jax_enable_x64", True)

_trim = jax.jit(jaxheli.trim, static_argnames="lateral")
_body = jax.jit(jaxheli.body_derivatives)

WHY_AT = {
    ("Xu", 20.0): "sign differs: the stabilator's lift in the wake is normal to the body x axis "
    "and moves Xu little; the fuselage in the wake is not modelled; a nose-up trim moves it "
    "towards zero (below the table)",
    ("Mu", 20.0): "the stabilator in the skewed wake (MODEL.md 5a) gives most of it; "
    "stabilator position and chord estimated",
}
WHY = {
    "Xu": "quasi-static flapping with uniform inflow gives the full flap-back drag; GENHEL has "
    "dynamic inflow, fuselage and stabilator data",
    "Zw": "momentum + blade element with the inflow re-solved; GENHEL's inflow model differs",
    "Mu": "stabilator geometry estimated",
    "Mq": "quasi-static flapping, assumed stabilator; the wake follows the inflow, not the pitch "
    "rate, so it adds no pitch damping",
    "Lp": "offset-hinge rate damping with quasi-static flapping (no flap-regression lag)",
    "Nr": "tail-rotor, fin and main-rotor torque yaw damping; fin geometry assumed",
    "Yv": "fin and fuselage side area assumed",
    "Nv": "tail rotor and fin; fin geometry assumed",
}
GENHEL = {  # (name, kt): published, from uh60a.md; None = flagged there
    ("Xu", 0.5): -0.0150, ("Zw", 0.5): -0.2748, ("Mu", 0.5): None, ("Mq", 0.5): None,
    ("Lp", 0.5): -3.3484, ("Nr", 0.5): -0.2879, ("Yv", 0.5): -0.0465, ("Nv", 0.5): 0.0266,
    ("Xu", 20.0): 0.018, ("Zw", 20.0): -0.348, ("Mu", 20.0): 0.0299, ("Mq", 20.0): -1.03,
}  # fmt: skip
FLAGGED = {("Mu", 0.5): "+0.0016, flagged anomalous", ("Mq", 0.5): "+0.77, flagged degenerate"}
UNITS = {"Xu": "1/s", "Zw": "1/s", "Mu": "rad/(m s)", "Mq": "1/s", "Lp": "1/s", "Nr": "1/s",
         "Yv": "1/s", "Nv": "rad/(m s)"}  # fmt: skip


def uh60a_body(knots, inflow="uniform", wake="skewed", hub_x=None):
    """Body-axis derivatives and trim of the UH-60A preset at ``knots`` with ``rotor.inflow``,
    ``tailplane.wake`` and (unless None) ``rotor.hub_x`` (m)."""
    heli = jaxheli.presets.load("uh60a")
    rotor = replace(heli.rotor, inflow=inflow)
    if hub_x is not None:
        rotor = replace(rotor, hub_x=hub_x)
    heli = replace(heli, rotor=rotor, tailplane=replace(heli.tailplane, wake=wake))
    fl = jaxheli.Flight(speed=knots * jaxheli.KNOT)
    t = _trim(heli, fl, lateral=True)
    d = _body(heli, fl, t)
    vals = {k: float(v) for k, v in d.named(primed=False).items()}
    return vals, t


FIG_SPEEDS_KT = np.concatenate([[0.5], np.arange(5.0, 141.0, 5.0)])
DERIV_NAMES = ("Xu", "Zw", "Mu", "Mq", "Lp", "Nr", "Yv", "Nv")


def _speed_sweep(name):
    """Body-axis derivatives and coupled roots of preset ``name`` over FIG_SPEEDS_KT (one
    compiled vmap)."""

    def point(heli, knots):
        fl = jaxheli.Flight(speed=knots * jaxheli.KNOT)
        t = jaxheli.trim(heli, fl, lateral=True)
        d = jaxheli.body_derivatives(heli, fl, t)
        J = d.J
        vals = jax.numpy.stack(
            [
                d.F[0, 0] / d.mass,
                d.F[2, 2] / d.mass,
                d.Mo[1, 0] / J[1, 1],
                d.Mo[1, 4] / J[1, 1],
                d.Mo[0, 3] / J[0, 0],
                d.Mo[2, 5] / J[2, 2],
                d.F[1, 1] / d.mass,
                d.Mo[2, 1] / J[2, 2],
            ]
        )
        A = jaxheli.coupled(heli, fl, t).A
        return vals, jaxheli.roots(A), A, t.converged

    heli = jaxheli.presets.load(name)
    f = jax.jit(jax.vmap(point, in_axes=(None, 0)))
    vals, lam, A, ok = (np.asarray(a) for a in f(heli, jax.numpy.asarray(FIG_SPEEDS_KT)))
    if not ok.all():
        raise RuntimeError(f"{name}: trim failed at {FIG_SPEEDS_KT[~ok]} kt")
    return dict(zip(DERIV_NAMES, vals.T, strict=True)), lam, A


def _names_at(tracked, A, k) -> list[str]:
    """Mode names of the tracked columns, taken at speed index ``k``."""
    from jaxheli import modes

    states = modes.LONGITUDINAL + modes.LATERAL[:4]
    names = modes.mode_names(A[k], states, speed=float(FIG_SPEEDS_KT[k] * jaxheli.KNOT))
    ref = np.linalg.eigvals(A[k])
    ref = ref[np.lexsort((-ref.imag, -ref.real))]
    rows, cols = modes.assignment(np.abs(tracked[k][:, None] - ref[None, :]))
    return [names[c] for c in cols[np.argsort(rows)]]


def figures(outdir: Path) -> list[str]:
    """Root loci and derivatives against speed for the presets with published data; returns
    the Markdown lines that show them."""
    from jaxheli import plot

    lines = ["## Figures", ""]
    for name in ("uh60a", "bo105"):
        derivs, lam, A = _speed_sweep(name)
        fig = plot.new_figure(figsize=(11.0, 4.2))
        ax_l, ax_z, ax_w = fig.subplots(1, 3)
        tracked = plot.root_locus(
            ax_l, lam, FIG_SPEEDS_KT, label_values=[0.5, 80.0, 140.0], label_format="{:g} kt"
        )
        names = _names_at(tracked, A, int(np.argmin(np.abs(FIG_SPEEDS_KT - 80.0))))
        ax_l.set_title(f"{name}: coupled roots (1/s), 0.5-140 kt", fontsize=9)
        plot.damping_frequency((ax_z, ax_w), tracked, FIG_SPEEDS_KT, tracked=True, names=names)
        locus = f"validation_{name}_locus.png"
        plot.save_figure(fig, outdir / locus)
        fig = plot.new_figure(figsize=(11.0, 5.0))
        axes = fig.subplots(2, 4).ravel()
        for ax, d in zip(axes, DERIV_NAMES, strict=True):
            ax.plot(FIG_SPEEDS_KT, derivs[d], "-", color="C0", lw=1.4, label="model")
            if name == "uh60a":
                pts = [(kt, v) for (n, kt), v in GENHEL.items() if n == d and v is not None]
                if pts:
                    kts, vs = zip(*pts, strict=True)
                    ax.plot(kts, vs, "o", color="C3", label="GENHEL")
                    ax.legend(fontsize=7)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_title(f"{d} ({UNITS[d]})", fontsize=9)
            ax.set_xlabel("speed (kt)", fontsize=8)
            ax.grid(True, color="0.9", lw=0.6)
        fig.suptitle(f"{name}: body-axis derivatives at the full trim (per unit mass / inertia)")
        deriv = f"validation_{name}_derivatives.png"
        plot.save_figure(fig, outdir / deriv)
        lines += [
            f"### {name}",
            "",
            f"![{name} coupled root locus, damping and frequency against speed]({locus})",
            "",
            f"![{name} body-axis derivatives against speed]({deriv})",
            "",
        ]
    lines += [
        "The UH-60A points are the GENHEL values of the table above (flagged ones left out). "
        "Roots are those of the 8-state coupled model (`jaxheli.coupled`), tracked from speed "
        "to speed (`jaxheli.plot.track_roots`) and named at 80 kt (`jaxheli.modes.mode_names`).",
        "",
    ]
    return lines


def _wake_entry_knots(lambda_i):
    """Speeds (kt) at which the UH-60A's wake boundary starts and ends crossing the
    stabilator (MODEL.md 5a), with the inflow held at ``lambda_i`` and no climb."""
    heli = jaxheli.presets.load("uh60a")
    r, tp = heli.rotor, heli.tailplane
    c, s = np.cos(float(r.shaft_tilt)), np.sin(float(r.shaft_tilt))
    x = -float(heli.tail_arm) - (float(r.hub_x) - float(heli.mass.cg_x))
    z = float(r.hub_height) - float(tp.height)
    x_s, depth = c * x + s * z, c * z - s * x
    tip = float(r.omega * r.radius)
    edge, radius = float(tp.wake_edge), float(r.radius)
    return tuple(
        (abs(x_s) - radius + e) / depth * lambda_i * tip / jaxheli.KNOT for e in (-edge, edge)
    )


def _hub_x_for_pitch(pitch_deg, knots):
    """The hub offset ahead of the CG (m) at which the UH-60A preset trims at ``pitch_deg``
    at ``knots`` (uniform inflow), by bisection: the hover pitch rises with the offset."""
    heli = jaxheli.presets.load("uh60a")
    fl = jaxheli.Flight(speed=knots * jaxheli.KNOT)
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        t = _trim(replace(heli, rotor=replace(heli.rotor, hub_x=mid)), fl, lateral=True)
        if np.degrees(float(t.pitch_attitude)) < pitch_deg:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _uh60a_longitudinal_roots(knots, hub_x):
    """Roots (1/s) of the UH-60A preset's longitudinal model with ``rotor.hub_x`` (m)."""
    heli = jaxheli.presets.load("uh60a")
    heli = replace(heli, rotor=replace(heli.rotor, hub_x=hub_x))
    A = jaxheli.longitudinal(heli, jaxheli.Flight(speed=knots * jaxheli.KNOT)).A
    return sorted(np.linalg.eigvals(np.asarray(A)), key=lambda z: (z.real, z.imag))


def _fmt_root(z):
    if abs(z.imag) < 1e-9:
        return f"{z.real:.3g}"
    return f"{z.real:.3g} {'+' if z.imag > 0 else '-'} {abs(z.imag):.3g}i"


def _rel(model, pub):
    return f"{100 * (model - pub) / abs(pub):+.0f}%"


def build(figure_dir: Path | None = None) -> str:
    out = [
        "# Validation against published data",
        "",
        "Generated by `tools/make_validation.py`; do not edit by hand. The same comparisons run "
        "in `tests/validation/` (tolerance 25%, the reference files' own guidance for "
        "second-hand data; values outside it are `xfail(strict=True)` with the reason). "
        "Independent cross-checks (finite differences of the force model against every "
        "autodiff derivative; trim against `scipy.optimize.fsolve` of the equilibrium written "
        "again in NumPy) and textbook trends are in the same folder.",
        "",
        "## UH-60A (articulated): GENHEL derivatives, body axes",
        "",
        "Source: Howlett, NASA CR-166309 (GENHEL), via `../shared/reference/uh60a.md`. Model: "
        "`body_derivatives` at the full trim, per unit mass / per unit body inertia (plain, not "
        "Ixz-primed).",
        "",
        "Both inflow models side by side: `uniform` (Glauert momentum, Bramwell's) and "
        '`pitt_peters` (quasi-static first-harmonic inflow, `rotor.inflow = "pitt_peters"`, '
        "docs/MODEL.md 4b). The reasons are the uniform model's; the Pitt-Peters notes follow "
        "the table.",
        "",
        "| derivative | unit | speed | uniform | Pitt-Peters | published | uniform vs published "
        "| Pitt-Peters vs published | why they differ |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    trims = {}
    extra = {}
    for kt in (0.5, 20.0):
        vals, trims[kt] = uh60a_body(kt)
        pp, _ = uh60a_body(kt, "pitt_peters")
        extra[kt] = (vals, pp)
        for name in ("Xu", "Zw", "Mu", "Mq", "Lp", "Nr", "Yv", "Nv"):
            if (name, kt) not in GENHEL:
                continue
            pub = GENHEL[(name, kt)]
            if pub is None:
                out.append(
                    f"| {name} | {UNITS[name]} | {kt:g} kt | {vals[name]:.4g} | {pp[name]:.4g} | "
                    f"({FLAGGED[(name, kt)]}) | - | - | left out: flagged in the reference |"
                )
                continue
            out.append(
                f"| {name} | {UNITS[name]} | {kt:g} kt | {vals[name]:.4g} | {pp[name]:.4g} | "
                f"{pub:.4g} | {_rel(vals[name], pub)} | {_rel(pp[name], pub)} | "
                f"{WHY_AT.get((name, kt), WHY[name])} |"
            )
    u0, p0 = extra[0.5]
    out += [
        "",
        "Pitt-Peters: the lift moments feed back on the inflow, which lowers the effective Lock "
        "number by 1/(1 + a s/(16 lambda_0)) (about 1/1.55 here), so the disc lags the shaft more "
        "under a rate and the hub transmits more damping (Lp, Mq larger); the skewed wake's "
        "fore-aft gradient tilts the disc sideways with speed, so the hover cross derivatives "
        f"grow: Lu {u0['Lu']:.3g} -> {p0['Lu']:.3g}, Mv {u0['Mv']:.3g} -> {p0['Mv']:.3g} "
        "rad/(m s) (no published value).",
    ]
    nu, npp = (uh60a_body(20.0, inflow, wake="none")[0] for inflow in ("uniform", "pitt_peters"))
    u20, p20 = extra[20.0]
    entry, full = _wake_entry_knots(float(trims[0.5].lambda_i))
    out += [
        "",
        'The stabilator in the skewed main-rotor wake (`tailplane.wake = "skewed"` in '
        "`uh60a.toml`, docs/MODEL.md 5a; its position and chord estimated, the factor derived, "
        "not fitted): the stabilator lies outside the disc in hover; the wake's boundary crosses "
        f"it between about {entry:.1f} and {full:.0f} kt (at the hover inflow), and inside "
        "its download grows with speed. At 20 kt it raises Mu from "
        f"{nu['Mu']:.4g} to {u20['Mu']:.4g} (uniform) and from {npp['Mu']:.4g} to "
        f"{p20['Mu']:.4g} (Pitt-Peters) rad/(m s); Xu moves from {nu['Xu']:.3g} to "
        f"{u20['Xu']:.3g} (uniform), {npp['Xu']:.3g} to {p20['Xu']:.3g} (Pitt-Peters) 1/s and "
        "keeps its sign: the stabilator's force is normal to the body x axis, and the "
        "fuselage's download in the wake is not modelled.",
    ]
    t1 = trims[0.5]
    hx = _hub_x_for_pitch(5.052, 1.0)
    (s_u, t_s), (s_p, _) = (
        uh60a_body(20.0, inflow, hub_x=hx) for inflow in ("uniform", "pitt_peters")
    )
    lam100 = _uh60a_longitudinal_roots(100.0, hx)
    out += [
        "",
        f"UH-60A trim at 0.5 kt: pitch attitude {np.degrees(float(t1.pitch_attitude)):.2f} deg "
        f"(published +5.05 deg at 1 kt), roll {np.degrees(float(t1.roll_attitude)):.2f} deg "
        "(published -2.34 deg). The pitch disagreement is the preset's assumed hub_x = cg_x = 0: "
        "GENHEL's CG lies aft of the shaft, which pitches the body nose up; the reference does "
        "not give the CG station.",
        "",
        f"Not adopted: with the hub {hx:.2f} m ahead of the CG, the offset at which the 1 kt trim "
        "has the published +5.05 deg, the body pitches "
        f"{np.degrees(float(t_s.pitch_attitude)):.2f} deg at 20 kt (preset "
        f"{np.degrees(float(trims[20.0].pitch_attitude)):.2f} deg), Xu is {s_u['Xu']:.3g} "
        f"(uniform) / {s_p['Xu']:.3g} (Pitt-Peters) 1/s, Mu {s_u['Mu']:.3g} / {s_p['Mu']:.3g} "
        f"rad/(m s), Mq {s_u['Mq']:.3g} / {s_p['Mq']:.3g} 1/s: nose up, the disc is tilted "
        "forward of the body's z axis (shaft tilt and forward flapping), so the thrust's rise "
        "with speed (translational lift) has a forward component along body x"
        + ("; Xu keeps its sign. " if max(s_u["Xu"], s_p["Xu"]) < 0 else ". ")
        + "With the preset's assumed fuselage and stabilator, the same offset gives the 100 kt "
        "longitudinal roots "
        + ", ".join(_fmt_root(z) for z in lam100)
        + " 1/s"
        + (
            " (a real root in the right half-plane: a divergence)"
            if any(z.real > 0 and abs(z.imag) < 1e-9 for z in lam100)
            else ""
        )
        + ", so the preset keeps the hub over the CG until a source gives the station and "
        "cruise data to check it against.",
        "",
        "## Bo 105 (hingeless): hover trim against CR-3144 case 29",
        "",
        "Source: Heffley et al., NASA CR-3144, via `../shared/reference/bo105_config.md`. "
        "Assumed in the preset: lambda_beta 1.12, hub height 0.97 m, fuselage drag and moment "
        "volumes, tailplane lift slope, fin, tail-rotor solidity 0.12 and arm 6.0 m (see "
        "`bo105.toml`).",
        "",
        "| quantity | model | published | (model - published) / \\|published\\| | note |",
        "|---|---|---|---|---|",
    ]
    t = _trim(jaxheli.presets.load("bo105"), jaxheli.Flight(speed=0.0), lateral=True)
    names = ("theta0", "theta0_75", "theta_t", "pitch_attitude", "bank_angle", "roll_attitude")
    deg = {k: float(np.degrees(float(getattr(t, k)))) for k in names}
    rows = [
        ("collective, root (theta0)", deg["theta0"], 14.32, "compared: a 0.75 R collective "
         "of 14.3 deg would need about twice the weight, so CR-3144's value is the root one"),
        ("collective at 0.75 R", deg["theta0_75"], 14.32, "not comparable (see above)"),
        ("tail-rotor collective", deg["theta_t"], 10.17, "tail-rotor solidity and arm assumed"),
        ("pitch attitude", deg["pitch_attitude"], 2.64, "hub height and CG assumed"),
        ("bank angle", deg["bank_angle"], -2.97, "tail-rotor height and fin assumed"),
        ("roll attitude", deg["roll_attitude"], -2.97, "equals the bank in hover"),
    ]  # fmt: skip
    for label, model, pub, note in rows:
        out.append(f"| {label} (deg) | {model:.2f} | {pub:.2f} | {_rel(model, pub)} | {note} |")
    out.append("")
    if figure_dir is not None:
        out += figures(figure_dir)
    return "\n".join(out)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "docs/VALIDATION.md"
    from jaxheli.io import atomic_write_text

    atomic_write_text(path, build(path.parent))
    print(f"wrote {path} and its figures")


if __name__ == "__main__":
    main()
