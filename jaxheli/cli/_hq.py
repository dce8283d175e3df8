"""``jaxheli hq``: ADS-33E-PRF predicted handling-qualities Levels at each speed.

``jaxheli hq HELI --speed 0:120:20`` trims the helicopter at each speed (knots) and prints, for
pitch (longitudinal model, ``theta / B1``) and roll (lateral model, ``phi / A1``), the attitude
bandwidth (rad/s), phase delay (s), ``omega_180`` (rad/s), the short-term and mid-term margins
and predicted Levels, and the overall Level (:mod:`jaxheli.handling`). ``--model longitudinal``
(pitch only), ``lateral`` (roll only) or ``coupled`` (both from the coupled model) choose the
model; ``--delay`` and ``--lag`` put an effective delay and an actuator lag in series with the
controls. Boundaries not verified against the standard are named under the table.
"""

from __future__ import annotations

import csv
import json
import sys

from jaxheli.cli._common import (
    add_flight_options,
    add_helicopter_argument,
    add_speed_option,
    invalid_points_message,
    load_helicopter,
    make_flights,
    parse_nonnegative,
    parse_speeds,
)

MODELS = ("both", "longitudinal", "lateral", "coupled")
FORMATS = ("table", "csv", "json")
#: Columns of ``--format csv``: one row per speed and axis, units in the names.
CSV_COLUMNS = (
    "speed_kt", "regime", "valid", "axis", "omega_bw_rad_s", "omega_bw_phase_rad_s",
    "omega_bw_gain_rad_s", "omega_180_rad_s", "tau_p_s", "has_omega_180",
    "short_term_margin_1_rad_s", "short_term_margin_2_rad_s", "mid_term_margin_1",
    "mid_term_margin_2", "short_term_level", "mid_term_level", "overall_level",
)  # fmt: skip


def cmd_hq(args) -> int:
    """``jaxheli hq``: predicted Levels per speed."""
    import math

    from jaxheli import handling, validity

    speeds = parse_speeds(args.speed)
    heli = load_helicopter(args.helicopter)
    make_flights(speeds, args.density, args.climb_angle)  # validates the flight conditions
    axes = {"both": ("pitch", "roll"), "longitudinal": ("pitch",), "lateral": ("roll",),
            "coupled": ("pitch", "roll")}[args.model]  # fmt: skip
    report = handling.assess(
        heli,
        speeds,
        axes=axes,
        model="coupled" if args.model == "coupled" else "separate",
        response_type=args.response_type,
        delay=args.delay,
        lag=args.lag,
        density=args.density,
        climb_angle=math.radians(args.climb_angle),
    )
    doc = report.to_dict()
    if args.format == "table":
        print(report.table())
    elif args.format == "json":
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        writer = csv.DictWriter(sys.stdout, CSV_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for p in doc["points"]:
            for ax in axes:
                row = {"speed_kt": p["speed_kt"], "regime": p["regime"], "valid": int(p["valid"]),
                       "axis": ax, "overall_level": p["overall_level"]}  # fmt: skip
                for k in CSV_COLUMNS[4:-1]:
                    v = p[ax][k]
                    row[k] = "" if v is None else (int(v) if isinstance(v, bool) else v)
                writer.writerow(row)
    codes = {kt: (0 if ok else validity.TRIM_FAILED) for kt, ok in zip(speeds, report.valid,
                                                                        strict=True)}  # fmt: skip
    if any(codes.values()):
        print(invalid_points_message(codes), file=sys.stderr)
        return 1
    return 0


def register(sub) -> None:
    """Add ``hq`` to the subparsers ``sub``."""
    sp = sub.add_parser(
        "hq",
        help="ADS-33E-PRF predicted handling-qualities Levels (pitch, roll) per speed",
        description="Attitude bandwidth, phase delay and mid-term damping against the "
        "ADS-33E-PRF boundaries (target acquisition and tracking): the predicted Level of each "
        "criterion and the overall Level at each speed, with the margins to each boundary. "
        "Hover and low-speed boundaries below 45 kt, forward flight from 45 kt.",
    )
    add_helicopter_argument(sp)
    add_speed_option(sp, "0:120:20")
    add_flight_options(sp)
    sp.add_argument(
        "--model",
        choices=MODELS,
        default="both",
        help="both (pitch from the longitudinal, roll from the lateral model), longitudinal "
        "(pitch only), lateral (roll only), coupled (both from the coupled 8-state model) "
        "(default %(default)s)",
    )
    sp.add_argument(
        "--response-type",
        choices=("rate", "attitude"),
        default="rate",
        help="rate: bandwidth = min(gain, phase bandwidth); attitude (attitude command): "
        "the phase bandwidth (default %(default)s)",
    )
    sp.add_argument(
        "--delay",
        type=lambda s: parse_nonnegative(s, "bad --delay (s)"),
        default=0.0,
        help="effective time delay in series with the controls, s (default %(default)s)",
    )
    sp.add_argument(
        "--lag",
        type=lambda s: parse_nonnegative(s, "bad --lag (s)"),
        default=0.0,
        help="first-order actuator lag time constant, s (default %(default)s)",
    )
    sp.add_argument(
        "--format",
        choices=FORMATS,
        default="table",
        help="table (for reading), csv (one row per speed and axis) or json (everything, "
        "with the boundaries used) on standard output (default %(default)s)",
    )
    sp.set_defaults(func=cmd_hq)
