"""Command-line interface: ``jaxheli presets`` and ``jaxheli roots``.

``jaxheli roots HELI --speed 0:120:20`` trims the helicopter (a preset name or a TOML file) at
each speed (knots), and prints the trim, the longitudinal stability derivatives and the roots
of the longitudinal model. The analysis is compiled once (``jax.jit``) and called per speed;
the CLI runs in float64.

Exit status: 0 on success, 1 when the trim did not converge at some speed (flagged
``NOT CONVERGED`` in the output), 2 on bad input (one line on stderr starting with
``jaxheli: error:``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np

#: Largest number of speeds one ``--speed`` may expand to.
MAX_SPEEDS = 10_000

PROG = "jaxheli"


class InputError(Exception):
    """Bad user input: reported as one ``jaxheli: error:`` line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise :class:`InputError` instead of exiting."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(message)


# --------------------------------------------------------------------------- input parsing
def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{what}: {text.strip()!r} is not a finite number")
    return value


def parse_values(
    text: str, what: str, *, limit: int = 1_000_000, unit: str = "", noun: str = "values"
) -> list[float]:
    """Numbers from ``START:STOP:STEP`` (STOP included when it lies on the grid), a comma list
    ``a,b,c`` or a single number; at most ``limit`` of them. ``what`` starts every error
    message, ``unit`` (e.g. ``" (knots)"``) and ``noun`` word it."""
    spec = text.strip()
    if not spec:
        raise InputError(f"{what}: empty")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError(f"{what}: expected START:STOP:STEP{unit}, a comma list or a number")
        start, stop, step = (_number(p, what) for p in parts)
        if step == 0.0:
            raise InputError(f"{what}: STEP must not be zero")
        if (stop - start) * step < 0:
            raise InputError(f"{what}: STEP {step:g} does not lead from {start:g} to {stop:g}")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > limit:
            raise InputError(f"{what}: {count} {noun}, at most {limit} allowed")
        # round away the float noise of start + i step (0.1 + 0.2...)
        return [round(start + i * step, 12) + 0.0 for i in range(count)]
    items = spec.split(",")
    if len(items) > limit:
        raise InputError(f"{what}: {len(items)} {noun}, at most {limit} allowed")
    out = []
    for item in items:
        if not item.strip():
            raise InputError(f"{what}: empty item in the comma list")
        out.append(_number(item, what))
    return out


def parse_speeds(text: str) -> list[float]:
    """Speeds in knots from ``START:STOP:STEP`` (STOP included when it lies on the grid), a
    comma list ``0,40,80`` or a single number."""
    return parse_values(
        text, f"bad --speed {text!r}", limit=MAX_SPEEDS, unit=" (knots)", noun="speeds"
    )


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def load_helicopter(spec: str):
    """A preset by name, else a TOML file by path."""
    from jaxheli import Helicopter, presets

    names = presets.names()
    if spec in names:
        try:
            return presets.load(spec)
        except (ValueError, TypeError) as exc:  # a broken preset file
            raise InputError(f"preset {spec!r}: {_one_line(exc)}") from None
    path = Path(spec)
    looks_like_path = path.suffix.lower() == ".toml" or os.sep in spec or "/" in spec
    if not looks_like_path and not path.exists():
        raise InputError(
            f"unknown preset {spec!r}: available are {', '.join(names)} "
            "(or give the path of a .toml file)"
        )
    try:
        return Helicopter.from_toml(path)
    except FileNotFoundError as exc:
        raise InputError(_one_line(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot read helicopter file {spec}: {exc.strerror or exc}") from None
    except (ValueError, TypeError) as exc:
        msg = _one_line(exc)
        if str(path) not in msg:
            msg = f"{spec}: {msg}"
        raise InputError(msg) from None


def make_flights(speeds_kt, density: float, climb_deg: float):
    """Validated :class:`jaxheli.Flight` objects, one per speed (knots)."""
    from jaxheli import KNOT, Flight

    try:
        Flight(speed=0.0, density=density)
    except (ValueError, TypeError) as exc:
        raise InputError(f"--density {density:g}: {_one_line(exc)}") from None
    climb = math.radians(climb_deg)
    try:
        Flight(speed=0.0, climb_angle=climb)
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"--climb-angle {climb_deg:g} deg: {_one_line(exc)} "
            f"(that is +/-{math.degrees(0.5):.1f} deg)"
        ) from None
    flights = []
    for kt in speeds_kt:
        try:
            flights.append(Flight(speed=kt * KNOT, climb_angle=climb, density=density))
        except (ValueError, TypeError) as exc:
            lo, hi = -30.0 / KNOT, 150.0 / KNOT
            raise InputError(
                f"--speed {kt:g} kt: {_one_line(exc)} (that is {lo:.1f} to {hi:.1f} kt)"
            ) from None
    return flights


# --------------------------------------------------------------------------- analysis
_ANALYSE: dict = {}
AXES = ("longitudinal", "lateral", "coupled")


def _analyse_fn(axis: str = "longitudinal"):
    """``jit`` of (model, roots of A) for ``axis``, built once per process and axis."""
    if axis not in _ANALYSE:
        import jax

        import jaxheli

        build = {
            "longitudinal": jaxheli.longitudinal,
            "lateral": jaxheli.lateral,
            "coupled": jaxheli.coupled,
        }[axis]

        def analyse(heli, flight):
            model = build(heli, flight)
            return model, jaxheli.roots(model.A)

        _ANALYSE[axis] = jax.jit(analyse)
    return _ANALYSE[axis]


def _enable_x64():
    import jax

    jax.config.update("jax_enable_x64", True)


def _fmt_root(lam: complex, zeta: float, paired: bool) -> str:
    if paired:
        return f"{lam.real:.4g}+/-{abs(lam.imag):.4g}j (zeta {zeta:.3g})"
    return f"{lam.real:.4g} (zeta {zeta:.3g})"


def _group_roots(lam) -> list[tuple[complex, bool]]:
    """Roots with conjugate pairs merged: ``(root with Im >= 0, is_pair)``."""
    out, i = [], 0
    lam = list(lam)
    while i < len(lam):
        a = lam[i]
        if (
            a.imag != 0.0
            and i + 1 < len(lam)
            and np.isclose(lam[i + 1], np.conj(a), rtol=1e-9, atol=1e-12)
        ):
            out.append((complex(a.real, abs(a.imag)), True))
            i += 2
        else:
            out.append((complex(a), False))
            i += 1
    return out


def _deg(x) -> float:
    return math.degrees(float(x))


def _report(heli, flight, kt, model, lam, nondim: bool, axis: str = "longitudinal") -> str:
    import jaxheli

    t = model.trim
    mu = float(flight.advance_ratio(heli))
    converged = bool(t.converged)
    lines = [
        "=" * 78,
        f"{heli.name}: V = {kt:g} kt = {flight.speed:.4g} m/s, mu = {mu:.4f}, "
        f"rho = {flight.density:g} kg/m^3, climb angle = {math.degrees(flight.climb_angle):g} deg",
        "=" * 78,
    ]
    status = "converged" if converged else "NOT CONVERGED"
    lines.append(f"trim: {status} (residual {float(t.residual):.3g})")
    if not converged:
        lines.append("  WARNING: trim NOT CONVERGED: the derivatives and roots below are not valid")
    lines += [
        f"  collective theta0   {_deg(t.theta0):10.4f} deg  "
        f"(theta0_75 {_deg(t.theta0_75):.4f} deg)",
        f"  cyclic B1           {_deg(t.B1):10.4f} deg",
        f"  pitch attitude      {_deg(t.pitch_attitude):10.4f} deg  "
        f"(alpha above the flight path {_deg(t.alpha):.4f} deg)",
        f"  flapping a0, a1, b1 {_deg(t.a0):10.4f} {_deg(t.a1):10.4f} {_deg(t.b1):10.4f} deg",
        f"  inflow lambda_i     {float(t.lambda_i):10.6f}",
        f"  thrust              {float(t.thrust):10.1f} N",
    ]
    if axis != "longitudinal":
        lines += [
            f"  lateral cyclic A1   {_deg(t.A1):10.4f} deg",
            f"  pedal theta_t       {_deg(t.theta_t):10.4f} deg",
            f"  bank angle          {_deg(t.bank_angle):10.4f} deg  "
            f"(roll attitude {_deg(t.roll_attitude):.4f} deg)",
        ]
    if axis == "longitudinal":
        lines += ["", "derivatives (wind axes, per unit mass / Iyy):", model.derivatives.table()]
    elif axis == "lateral":
        lines += [
            "",
            "derivatives (flight-path axes, per unit mass / Ixx, Izz in those axes):",
            model.derivatives.table(),
        ]
    else:
        lines += ["", f"coupled body-axis model, states {', '.join(model.state_names)}"]
    if nondim and axis == "longitudinal":
        nd = model.nondimensional
        s = nd.scales
        names = [f for f in nd._fields if f != "scales"]
        from jaxheli.derivatives import format_table

        lines += [
            "",
            "Bramwell non-dimensional derivatives:",
            format_table({n: getattr(nd, n) for n in names}, dict.fromkeys(names, "-")),
            f"  t_hat = {float(s.t_hat):.5g} s, mu_star = {float(s.mu_star):.5g}, "
            f"w_c = {float(s.w_c):.5g}, iB = {float(s.iB):.5g}, mu = {float(s.mu):.5g}",
        ]
    lam = np.asarray(lam)
    which = "" if axis == "longitudinal" else f" ({axis})"
    names = _mode_labels(model, lam, float(flight.speed))
    lines += ["", f"roots of A{which}:", jaxheli.damp_table(lam, names=names)]
    if axis != "coupled":
        t_hat = float(model.t_hat)
        lines += [
            "",
            "non-dimensional roots lambda_hat = t_hat lambda (tau = t / t_hat, "
            f"t_hat = {t_hat:.5g} s; times in units of t_hat):",
            jaxheli.damp_table(lam * t_hat, time_unit="tau"),
        ]
    lines.append("")
    return "\n".join(lines)


def _mode_labels(model, lam, speed: float) -> list[str]:
    """Mode names (phugoid, Dutch roll, ...) for the roots ``lam`` of ``model.A``.

    :func:`jaxheli.modes.mode_names` orders its names like :func:`jaxheli.roots`; they are
    matched to ``lam`` by nearest root so that ties in the ordering cannot swap two names.
    """
    from jaxheli.modes import mode_names

    A = np.asarray(model.A)
    names = mode_names(A, tuple(model.state_names), speed=speed)
    ref = np.linalg.eigvals(A)
    ref = ref[np.lexsort((-ref.imag, -ref.real))]
    taken = np.zeros(len(ref), bool)
    out = []
    for root in lam:
        dist = np.where(taken, np.inf, np.abs(ref - root))
        j = int(np.argmin(dist))
        taken[j] = True
        out.append(names[j] or "-")
    return out


def _summary_header() -> str:
    return (
        f"{'kt':>7} {'m/s':>8} {'mu':>7} {'theta0':>8} {'pitch':>8}  {'trim':<13} "
        "roots (1/s, damping ratio)"
    )


def _summary_line(heli, flight, kt, model, lam) -> str:
    import jaxheli

    t = model.trim
    pieces = []
    lam = np.asarray(lam)
    names = dict(zip(lam.tolist(), _mode_labels(model, lam, float(flight.speed)), strict=True))
    for root, paired in _group_roots(lam):
        zeta = float(jaxheli.damping_ratio(np.asarray(root)))
        pieces.append(f"{_fmt_root(root, zeta, paired)} {names.get(complex(root), '-')}")
    status = "ok" if bool(t.converged) else "NOT CONVERGED"
    return (
        f"{kt:>7g} {float(flight.speed):>8.3f} {float(flight.advance_ratio(heli)):>7.4f} "
        f"{_deg(t.theta0):>8.3f} {_deg(t.pitch_attitude):>8.3f}  {status:<13} " + ", ".join(pieces)
    )


# --------------------------------------------------------------------------- commands
def cmd_presets(args) -> int:
    from jaxheli import presets

    for name in presets.names():
        try:
            h = presets.load(name)
        except (ValueError, TypeError) as exc:
            print(f"{name:<20} (cannot be loaded: {_one_line(exc)})")
            continue
        print(
            f"{name:<20} mass {h.mass.mass:7.0f} kg, rotor radius {h.rotor.radius:5.2f} m "
            f"({h.rotor.blades} blades), lambda_beta {float(h.rotor.lambda_beta):.3f}, "
            f"tailplane volume ratio {float(h.volume_ratio):.3f}"
        )
    return 0


def cmd_roots(args) -> int:
    if args.summary and args.nondim:
        raise InputError(
            "--nondim adds the non-dimensional derivative tables, which --summary leaves out: "
            "give one of them"
        )
    speeds = parse_speeds(args.speed)
    heli = load_helicopter(args.helicopter)
    flights = make_flights(speeds, args.density, args.climb_angle)
    analyse = _analyse_fn(args.axis)
    failed = []
    if args.summary:
        print(f"{heli.name}: rho = {args.density:g} kg/m^3, climb angle = {args.climb_angle:g} deg")
        print(_summary_header())
    for kt, flight in zip(speeds, flights, strict=True):
        model, lam = analyse(heli, flight)
        if not bool(model.trim.converged):
            failed.append(kt)
        if args.summary:
            print(_summary_line(heli, flight, kt, model, lam))
        else:
            print(_report(heli, flight, kt, model, lam, args.nondim, args.axis))
        sys.stdout.flush()
    if failed:
        shown = ", ".join(f"{kt:g}" for kt in failed)
        print(
            f"{PROG}: trim NOT CONVERGED at {len(failed)} of {len(speeds)} speed(s): {shown} kt",
            file=sys.stderr,
        )
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    from jaxheli import __version__

    p = _Parser(
        prog=PROG,
        description="Helicopter flight stability (Bramwell ch. 5) in JAX: roots, sweeps, loci, "
        "stability maps and root placement.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    sp = sub.add_parser("presets", help="list the built-in helicopters")
    sp.set_defaults(func=cmd_presets)

    sr = sub.add_parser(
        "roots",
        help="trim, derivatives and roots over a range of speeds",
        description="Trim, stability derivatives and roots at each speed, of the longitudinal "
        "model or, with --axis, the lateral or the coupled one.",
    )
    sr.add_argument("helicopter", metavar="PRESET_OR_TOML", help="preset name or TOML file")
    sr.add_argument(
        "--speed",
        default="0:120:20",
        help="speeds in knots: START:STOP:STEP (STOP included when on the grid), a comma "
        "list 0,40,80 or one number; write --speed=-20:0:10 for negative starts "
        "(default %(default)s)",
    )
    sr.add_argument(
        "--density",
        type=lambda s: _number(s, "bad --density"),
        default=1.225,
        help="air density in kg/m^3 (default %(default)s)",
    )
    sr.add_argument(
        "--climb-angle",
        type=lambda s: _number(s, "bad --climb-angle"),
        default=0.0,
        help="flight-path angle in degrees, climb positive (default %(default)s)",
    )
    sr.add_argument(
        "--nondim",
        action="store_true",
        help="also print Bramwell's non-dimensional derivatives (the non-dimensional roots "
        "are always printed; not with --summary)",
    )
    sr.add_argument("--summary", action="store_true", help="one line per speed")
    sr.add_argument(
        "--axis",
        choices=AXES,
        default="longitudinal",
        help="longitudinal (u, w, q, theta; symmetric trim), lateral (v, p, r, phi, psi) or "
        "coupled (8-state body axes); the last two about the full trim",
    )
    sr.set_defaults(func=cmd_roots)

    # local imports: these modules import this one
    from jaxheli.cli_optim import add_parsers as add_optim_parsers
    from jaxheli.cli_sweep import register

    register(sub)
    add_optim_parsers(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the CLI on ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    _enable_x64()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.func(args)
    except InputError as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else 0
    except BrokenPipeError:  # output piped into `head`: stop quietly
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
