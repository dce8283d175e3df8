"""``jaxheli roots``: trim, stability derivatives and roots at each speed.

``jaxheli roots HELI --speed 0:120:20`` trims the helicopter (a preset name or a TOML file) at
each speed (knots) and prints the trim, the stability derivatives and the roots of the linear
model (``--model longitudinal``, the default; ``lateral``; ``coupled``), each point with its
validity (:mod:`jaxheli.validity`). The analysis is compiled once per model (``jax.jit``) and
called per speed; the command runs in float64.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from jaxheli._numerics import format_number as _num
from jaxheli.cli._common import (
    InputError,
    add_flight_options,
    add_helicopter_argument,
    add_model_option,
    add_speed_option,
    invalid_points_message,
    load_helicopter,
    make_flights,
    parse_speeds,
)

_ANALYSE: dict = {}
MODELS = ("longitudinal", "lateral", "coupled")


def _analyse_fn(kind: str = "longitudinal"):
    """``jit`` of (model, roots of A, validity code) for the model ``kind``, built once per
    process."""
    if kind not in _ANALYSE:
        import jaxheli
        from jaxheli import validity
        from jaxheli._compile import FOR_TIME_TO_ANSWER, self_compiling

        build = {
            "longitudinal": jaxheli.longitudinal,
            "lateral": jaxheli.lateral,
            "coupled": jaxheli.coupled,
        }[kind]

        def analyse(heli, flight):
            model = build(heli, flight)
            lam = jaxheli.roots(model.A)
            out = {"converged": model.trim.converged, "roots": lam, "A": model.A,
                   "thrust": model.trim.thrust}  # fmt: skip
            return model, lam, validity.point_code(heli, flight, out)

        _ANALYSE[kind] = self_compiling(
            analyse, label=f"the {kind} model", compiler_options=FOR_TIME_TO_ANSWER
        )
    return _ANALYSE[kind]


def _fmt_root(lam: complex, zeta: float, paired: bool) -> str:
    if paired:
        return f"{_num(lam.real, '.4g')}+/-{_num(abs(lam.imag), '.4g')}j (zeta {_num(zeta, '.3g')})"
    return f"{_num(lam.real, '.4g')} (zeta {_num(zeta, '.3g')})"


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


def point_status(model, code) -> int:
    """The validity code of one analysed point (:mod:`jaxheli.validity`), with the trim's own
    flag folded in."""
    from jaxheli import validity

    code = int(code)
    if not bool(model.trim.converged):
        code |= validity.TRIM_FAILED
    return code


def _validity_lines(code: int) -> list[str]:
    from jaxheli import validity

    if code == 0:
        return ["validity: valid (inside the model)"]
    lines = [f"validity: INVALID (code {code}): {', '.join(validity.reason_names(code))}"]
    for name in validity.reason_names(code):
        lines.append(f"  WARNING: {name}: {validity.REASON_TEXT[name]}")
    lines.append("  WARNING: the derivatives and roots below are not valid at this point")
    return lines


def _report(
    heli, flight, kt, model, lam, nondim: bool, kind: str = "longitudinal", code: int = 0
) -> str:
    import jaxheli

    t = model.trim
    mu = float(flight.advance_ratio(heli))
    lines = [
        "=" * 78,
        f"{heli.name}: V = {kt:g} kt = {flight.speed:.4g} m/s, mu = {mu:.4f}, "
        f"rho = {flight.density:g} kg/m^3, climb angle = {math.degrees(flight.climb_angle):g} deg",
        "=" * 78,
    ]
    lines.append(f"trim: {t.status()}")
    lines += _validity_lines(code)
    lines.append(t.table(lateral=kind != "longitudinal"))
    if kind == "longitudinal":
        lines += ["", "derivatives (wind axes, per unit mass / Iyy):", model.derivatives.table()]
    elif kind == "lateral":
        lines += [
            "",
            "derivatives (flight-path axes, per unit mass / Ixx, Izz in those axes):",
            model.derivatives.table(),
        ]
    else:
        lines += ["", f"coupled body-axis model, states {', '.join(model.state_names)}"]
    if nondim and kind == "longitudinal":
        nd = model.nondimensional
        s = nd.scales
        names = [f for f in nd._fields if f != "scales"]
        from jaxheli.linear._derivatives import format_table

        lines += [
            "",
            "Bramwell non-dimensional derivatives:",
            format_table({n: getattr(nd, n) for n in names}, dict.fromkeys(names, "-")),
            f"  t_hat = {float(s.t_hat):.5g} s, mu_star = {float(s.mu_star):.5g}, "
            f"w_c = {float(s.w_c):.5g}, iB = {float(s.iB):.5g}, mu = {float(s.mu):.5g}",
        ]
    lam = np.asarray(lam)
    which = "" if kind == "longitudinal" else f" ({kind})"
    names = _mode_labels(model, lam, float(flight.speed))
    lines += ["", f"roots of A{which}:", jaxheli.damp_table(lam, names=names, validity=code)]
    if kind != "coupled":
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
        f"{'kt':>7} {'m/s':>8} {'mu':>7} {'theta0 deg':>11} {'pitch deg':>11}  {'trim':<13} "
        f"{'validity':<18} roots (1/s; damping ratio)"
    )


def _summary_line(heli, flight, kt, model, lam, code: int = 0) -> str:
    import jaxheli
    from jaxheli import validity

    t = model.trim
    pieces = []
    lam = np.asarray(lam)
    names = dict(zip(lam.tolist(), _mode_labels(model, lam, float(flight.speed)), strict=True))
    for root, paired in _group_roots(lam):
        zeta = float(jaxheli.damping_ratio(np.asarray(root)))
        pieces.append(f"{_fmt_root(root, zeta, paired)} {names.get(complex(root), '-')}")
    status = "ok" if bool(t.converged) else "NOT CONVERGED"
    valid = "+".join(validity.reason_names(code)) or "valid"
    return (
        f"{kt:>7g} {float(flight.speed):>8.3f} {float(flight.advance_ratio(heli)):>7.4f} "
        f"{_fit(_deg(t.theta0), 11)} {_fit(_deg(t.pitch_attitude), 11)}  {status:<13} {valid:<18} "
        + ", ".join(pieces)
    )


def _fit(x: float, width: int = 8) -> str:
    """``x`` with three decimals in ``width`` characters, or in 3 significant digits where
    that does not fit (absurd values of invalid points keep the columns aligned)."""
    text = f"{_num(x, '.3f'):>{width}}"
    return text if len(text) <= width else f"{x:>{width}.2e}"


#: A unit as it ends a column name: ``theta0_rad``, ``torque_N_m``.
UNIT_SUFFIX = {"rad": "rad", "-": "nondim", "N": "N", "N m": "N_m"}
#: Trim quantities in the machine-readable outputs: (field of Trim, unit).
TRIM_FIELDS = (
    ("theta0", "rad"), ("theta0_75", "rad"), ("B1", "rad"), ("A1", "rad"), ("theta_t", "rad"),
    ("alpha", "rad"), ("pitch_attitude", "rad"), ("bank_angle", "rad"), ("roll_attitude", "rad"),
    ("a0", "rad"), ("a1", "rad"), ("b1", "rad"), ("lambda_i", "-"), ("thrust", "N"),
    ("torque", "N m"), ("residual", "-"),
)  # fmt: skip
#: Output formats of ``--format``.
FORMATS = ("table", "csv", "json")
#: Columns of ``--format csv``: one row a root, the unit in each name; the point's flight
#: condition, validity and trim repeated on each of its rows.
CSV_COLUMNS = (
    "speed_kt", "speed_m_s", "mu", "density_kg_m3", "climb_angle_rad", "model", "valid",
    "reasons", "reason_names", "trim_converged",
    *(f"trim_{f}_{UNIT_SUFFIX[u]}" for f, u in TRIM_FIELDS),
    "root", "real_1_s", "imag_rad_s", "damping_ratio", "natural_frequency_rad_s", "period_s",
    "time_to_half_s", "time_to_double_s", "mode",
)  # fmt: skip
#: Units of the JSON output's plain numbers (the trim and derivatives carry their own).
JSON_UNITS = {
    "speed_kt": "kt", "speed_m_s": "m/s", "mu": "-", "density_kg_m3": "kg/m^3",
    "climb_angle_rad": "rad", "real_1_s": "1/s", "imag_rad_s": "rad/s", "damping_ratio": "-",
    "natural_frequency_rad_s": "rad/s", "period_s": "s", "time_to_half_s": "s",
    "time_to_double_s": "s", "A": "SI (m/s, rad, rad/s per state)", "B": "SI per rad of input",
}  # fmt: skip


def _finite_or_none(x: float) -> float | None:
    """JSON has no inf or NaN: ``None`` (null) where a time does not apply."""
    x = float(x)
    return x if np.isfinite(x) else None


def _root_rows(lam, names) -> list[dict]:
    import jaxheli

    lam = np.asarray(lam)
    quantities = {
        "damping_ratio": jaxheli.damping_ratio(lam),
        "natural_frequency_rad_s": jaxheli.natural_frequency(lam),
        "period_s": jaxheli.period(lam),
        "time_to_half_s": jaxheli.time_to_half(lam),
        "time_to_double_s": jaxheli.time_to_double(lam),
    }
    rows = []
    for i, root in enumerate(lam):
        row = {"real_1_s": float(root.real) + 0.0, "imag_rad_s": float(root.imag) + 0.0}
        row |= {k: _finite_or_none(np.asarray(v)[i]) for k, v in quantities.items()}
        row["mode"] = names[i]
        rows.append(row)
    return rows


def _derivative_items(model) -> dict:
    from jaxheli.linear._derivatives import (
        LATERAL_NAMES,
        LATERAL_UNITS,
        LONGITUDINAL_NAMES,
        LONGITUDINAL_UNITS,
    )

    d = model.derivatives
    if hasattr(d, "Xu"):
        names, units = LONGITUDINAL_NAMES, LONGITUDINAL_UNITS
    elif hasattr(d, "Yv"):
        names, units = LATERAL_NAMES, LATERAL_UNITS
    else:  # the coupled model: the state matrix itself carries them
        return {}
    return {n: {"value": float(getattr(d, n)) + 0.0, "unit": units[n]} for n in names}


def point_record(heli, flight, kt, model, lam, code: int, kind: str) -> dict:
    """One analysed point as plain data with units: speed, validity, trim, derivatives, the
    state matrix and the roots with what designers read from them."""
    from jaxheli import validity

    t = model.trim
    names = _mode_labels(model, np.asarray(lam), float(flight.speed))
    return {
        "speed_kt": kt,
        "speed_m_s": float(flight.speed),
        "mu": float(flight.advance_ratio(heli)),
        "density_kg_m3": float(flight.density),
        "climb_angle_rad": float(flight.climb_angle),
        "model": kind,
        "valid": code == 0,
        "reasons": code,
        "reason_names": validity.reason_names(code),
        "trim": {
            "converged": bool(t.converged),
            **{f: {"value": float(getattr(t, f)) + 0.0, "unit": u} for f, u in TRIM_FIELDS},
        },
        "derivatives": _derivative_items(model),
        "states": list(model.state_names),
        "inputs": list(model.input_names),
        "A": np.asarray(model.A).tolist(),
        "B": np.asarray(model.B).tolist(),
        "roots": _root_rows(lam, names),
    }


def _csv_rows(record: dict) -> list[dict]:
    """The rows of one point for ``--format csv``: a dict a root, keyed by
    :data:`CSV_COLUMNS`; numbers as ``repr`` (exact round trip), a time that does not apply
    empty."""
    trim = record["trim"]
    head = {k: record[k] for k in CSV_COLUMNS[:5]} | {"model": record["model"]}
    head |= {"valid": int(record["valid"]), "reasons": record["reasons"],
             "reason_names": ";".join(record["reason_names"]),
             "trim_converged": int(trim["converged"])}  # fmt: skip
    for f, u in TRIM_FIELDS:
        head[f"trim_{f}_{UNIT_SUFFIX[u]}"] = repr(trim[f]["value"])
    rows = []
    for i, root in enumerate(record["roots"]):
        values = {c: "" if root[c] is None else repr(root[c]) for c in CSV_COLUMNS[-8:-1]}
        rows.append(head | {"root": i} | values | {"mode": root["mode"]})
    return rows


def _machine_readable(args, heli, speeds, flights, analyse) -> dict:
    """Run every point and write them as ``--format csv`` or ``json`` on stdout."""
    import csv
    import json

    codes, records = {}, []
    for kt, flight in zip(speeds, flights, strict=True):
        model, lam, code = analyse(heli, flight)
        codes[kt] = code = point_status(model, code)
        records.append(point_record(heli, flight, kt, model, lam, code, args.model))
    if args.format == "json":
        doc = {"helicopter": heli.name, "model": args.model, "units": JSON_UNITS,
               "points": records}  # fmt: skip
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        writer = csv.DictWriter(sys.stdout, CSV_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for record in records:
            writer.writerows(_csv_rows(record))
    return codes


def cmd_roots(args) -> int:
    if args.summary and args.nondim:
        raise InputError(
            "--nondim adds the non-dimensional derivative tables, which --summary leaves out: "
            "give one of them"
        )
    if args.format != "table" and (args.summary or args.nondim):
        raise InputError(f"--format {args.format} holds everything: no --summary or --nondim")
    speeds = parse_speeds(args.speed)
    heli = load_helicopter(args.helicopter)
    flights = make_flights(speeds, args.density, args.climb_angle)
    analyse = _analyse_fn(args.model)
    if args.format != "table":
        codes = _machine_readable(args, heli, speeds, flights, analyse)
        if any(codes.values()):
            print(invalid_points_message(codes), file=sys.stderr)
            return 1
        return 0
    codes = {}
    if args.summary:
        print(f"{heli.name}: rho = {args.density:g} kg/m^3, climb angle = {args.climb_angle:g} deg")
        print(_summary_header())
    for kt, flight in zip(speeds, flights, strict=True):
        model, lam, code = analyse(heli, flight)
        codes[kt] = code = point_status(model, code)
        if args.summary:
            print(_summary_line(heli, flight, kt, model, lam, code))
        else:
            print(_report(heli, flight, kt, model, lam, args.nondim, args.model, code))
        sys.stdout.flush()
    if any(codes.values()):
        print(invalid_points_message(codes), file=sys.stderr)
        return 1
    return 0


def register(sub) -> None:
    """Add ``roots`` to the subparsers ``sub``."""
    sr = sub.add_parser(
        "roots",
        help="trim, derivatives and roots over a range of speeds",
        description="Trim, stability derivatives and roots at each speed, of the longitudinal "
        "model or, with --model, the lateral or the coupled one; each point with its validity.",
    )
    add_helicopter_argument(sr)
    add_speed_option(sr, "0:120:20")
    add_flight_options(sr)
    sr.add_argument(
        "--nondim",
        action="store_true",
        help="also print Bramwell's non-dimensional derivatives (the non-dimensional roots "
        "are always printed; not with --summary)",
    )
    sr.add_argument("--summary", action="store_true", help="one line per speed")
    sr.add_argument(
        "--format",
        choices=FORMATS,
        default="table",
        help="table (for reading), csv (one row a root) or json (everything, with units) "
        "on standard output (default %(default)s)",
    )
    add_model_option(sr, MODELS)
    sr.set_defaults(func=cmd_roots)
