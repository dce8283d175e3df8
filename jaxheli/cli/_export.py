"""``jaxheli export``: the linear model at one speed as a file another tool reads.

``jaxheli export HELI --speed 80 --model coupled -o model.json`` writes the state-space model
``dx/dt = A x + B u``, ``y = C x + D u`` (full-state output: ``C = I``, ``D = 0``) with the
names and SI units of states, inputs and outputs, the trim it was linearised about, the
flight condition and the point's validity. Formats, from ``--format`` or the file's suffix:
``json`` (text, units beside every name), ``npz`` (NumPy; names as string arrays, metadata as
JSON in ``meta``), ``mat`` (MATLAB, through SciPy).
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

from jaxheli.cli._common import (
    InputError,
    add_flight_options,
    add_helicopter_argument,
    add_model_option,
    add_speed_option,
    check_output_file,
    invalid_points_message,
    load_helicopter,
    make_flights,
    parse_speeds,
)
from jaxheli.cli._roots import (
    JSON_UNITS,
    MODELS,
    TRIM_FIELDS,
    _analyse_fn,
    _mode_labels,
    _root_rows,
    point_status,
)

FORMATS = ("json", "npz", "mat")
#: What each root carries, in the order of the ``roots_*`` arrays of npz and mat files.
ROOT_KEYS = ("real_1_s", "imag_rad_s", "damping_ratio", "natural_frequency_rad_s", "period_s",
             "time_to_half_s", "time_to_double_s")  # fmt: skip


def _arrays(data: dict) -> dict:
    """The named arrays of npz and mat files: the matrices, the names and units, the trim as
    ``trim_names`` / ``trim_values`` / ``trim_units``, the roots as ``roots`` (complex)
    with one ``root_<quantity>`` array each (NaN where a time does not apply) and
    ``root_modes``, and the point's validity code ``reasons`` (:mod:`jaxheli.validity`)."""
    out = {k: data[k] for k in ("A", "B", "C", "D")}
    for k in ("states", "state_units", "inputs", "input_units", "outputs", "output_units"):
        out[k] = np.array(data[k], dtype=str)
    out["trim_names"] = np.array(list(data["trim"]), dtype=str)
    out["trim_values"] = np.array(list(data["trim"].values()), dtype=float)
    out["trim_units"] = np.array([data["trim_units"][k] for k in data["trim"]], dtype=str)
    roots = data["roots"]
    out["roots"] = np.array([complex(r["real_1_s"], r["imag_rad_s"]) for r in roots], complex)
    for k in ROOT_KEYS[2:]:
        out[f"root_{k}"] = np.array([np.nan if r[k] is None else r[k] for r in roots], float)
    out["root_modes"] = np.array([r["mode"] for r in roots], dtype=str)
    out["reasons"] = np.array(data["reasons"], dtype=np.int64)  # the validity code, 0 = valid
    return out


def model_data(heli, flight, kt, model, code: int, kind: str, lam=None) -> dict:
    """Arrays and names of one linear model (plain Python and NumPy): the matrices with the
    names and units of states, inputs and outputs, the flight condition, the trim (with
    units), the point's validity and, given its roots ``lam``, each root with its damping
    ratio, natural frequency, period, times to half and double (s) and mode name."""
    from jaxheli import validity
    from jaxheli.linear._statespace import units_of

    states, inputs = tuple(model.state_names), tuple(model.input_names)
    A, B = np.asarray(model.A, float), np.asarray(model.B, float)
    t = model.trim
    return {
        "helicopter": heli.name,
        "model": kind,
        "A": A,
        "B": B,
        "C": np.eye(len(states)),
        "D": np.zeros((len(states), len(inputs))),
        "states": list(states),
        "state_units": list(units_of(states)),
        "inputs": list(inputs),
        "input_units": list(units_of(inputs)),
        "outputs": list(states),
        "output_units": list(units_of(states)),
        "speed_kt": kt,
        "speed_m_s": float(flight.speed),
        "density_kg_m3": float(flight.density),
        "climb_angle_rad": float(flight.climb_angle),
        "trim": {f: float(getattr(t, f)) + 0.0 for f, _ in TRIM_FIELDS},
        "trim_units": {f: u for f, u in TRIM_FIELDS},
        "trim_converged": bool(t.converged),
        "valid": code == 0,
        "reasons": code,
        "reason_names": validity.reason_names(code),
        "roots": []
        if lam is None
        else _root_rows(lam, _mode_labels(model, np.asarray(lam), float(flight.speed))),
        "root_units": {k: v for k, v in JSON_UNITS.items() if k in ROOT_KEYS},
    }


#: Entries of the model data that npz and mat files hold as arrays (the rest is ``meta``).
ARRAY_KEYS = ("A", "B", "C", "D", "states", "state_units", "inputs", "input_units", "outputs",
              "output_units", "roots")  # fmt: skip


def _meta(data: dict) -> dict:
    """What npz and mat files keep as JSON text in ``meta``: all but the arrays (the trim,
    its units, the flight condition, the validity, the root units)."""
    return {k: v for k, v in data.items() if k not in ARRAY_KEYS}


def _json_bytes(data: dict) -> bytes:
    plain = {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in data.items()}
    return (json.dumps(plain, indent=1) + "\n").encode()


def _npz_bytes(data: dict) -> bytes:
    arrays = _arrays(data)
    meta = _meta(data)
    arrays["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _mat_bytes(data: dict) -> bytes:
    try:
        from scipy.io import savemat
    except ImportError:
        raise InputError(
            "--format mat needs SciPy: pip install scipy (or export json or npz)"
        ) from None
    mdict = {k: v.astype(object) if v.dtype.kind == "U" else v for k, v in _arrays(data).items()}
    mdict["meta"] = json.dumps(_meta(data))
    buf = io.BytesIO()
    savemat(buf, mdict)
    return buf.getvalue()


def _format_of(args) -> str:
    if args.format is not None:
        return args.format
    suffix = Path(args.output).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise InputError(
            f"--output {args.output}: give --format (json, npz or mat) or a file ending in "
            ".json, .npz or .mat"
        )
    return suffix


def cmd_export(args) -> int:
    from jaxheli.io import atomic_write_bytes

    fmt = _format_of(args)
    check_output_file(Path(args.output), "--output")
    speeds = parse_speeds(args.speed)
    if len(speeds) != 1:
        raise InputError(f"--speed {args.speed}: export is at one speed, got {len(speeds)}")
    heli = load_helicopter(args.helicopter)
    (flight,) = make_flights(speeds, args.density, args.climb_angle)
    model, lam, code = _analyse_fn(args.model)(heli, flight)
    code = point_status(model, code)
    data = model_data(heli, flight, speeds[0], model, code, args.model, np.asarray(lam))
    writer = {"json": _json_bytes, "npz": _npz_bytes, "mat": _mat_bytes}[fmt]
    try:
        atomic_write_bytes(args.output, writer(data))
    except OSError as exc:
        raise InputError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    print(f"wrote {args.output}: {args.model} model of {heli.name} at {speeds[0]:g} kt "
          f"({len(data['states'])} states, {len(data['inputs'])} inputs, {fmt})")  # fmt: skip
    if code:
        print(invalid_points_message({speeds[0]: code}), file=sys.stderr)
        return 1
    return 0


def register(sub) -> None:
    """Add ``export`` to the subparsers ``sub``."""
    se = sub.add_parser(
        "export",
        help="write the linear model at one speed (json, npz, mat) with names and units",
        description="The state-space model at one speed, with state, input and output names "
        "and SI units, the trim and the point's validity, as a file for other tools.",
    )
    add_helicopter_argument(se)
    add_speed_option(se, "80", "the speed in knots (one)")
    add_flight_options(se)
    add_model_option(se, MODELS)
    se.add_argument("-o", "--output", required=True, help="file to write (.json, .npz, .mat)")
    se.add_argument(
        "--format", choices=FORMATS, default=None, help="file format (default: from the suffix)"
    )
    se.set_defaults(func=cmd_export)
