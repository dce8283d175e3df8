"""What ``jaxheli locus`` and ``jaxheli map`` share: parameter assignments, the sweep they
run, the options they both have, and writing the figure and the data."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from jaxheli.cli._common import (
    PROG,
    InputError,
    add_flight_options,
    add_helicopter_argument,
    add_model_option,
    check_output_file,
    make_flights,
    one_line,
    parse_positive,
    parse_values,
)

#: Largest number of points one ``locus`` or ``map`` command may sweep.
MAX_POINTS = 1_000_000
# Up to this many points a command's sweep compiles for time to answer
# (jaxheli._compile.FOR_TIME_TO_ANSWER): that machine code runs a few times slower a point
# and compiles seconds faster, which pays while compilation is most of the command's time.
QUICK_COMPILE_POINTS = 100_000
FIGURE_SUFFIXES = (".png", ".svg")
DATA_SUFFIXES = (".npz", ".csv")
MODELS = ("longitudinal", "lateral")


def parse_assignment(text: str, option: str) -> tuple[str, list[float]]:
    """``PATH=SPEC`` -> ``(path, values)``."""
    path, eq, spec = text.partition("=")
    path = path.strip()
    if not eq or not path:
        raise InputError(f"bad {option} {text!r}: expected PATH=VALUES, e.g. rotor.lambda_beta=1.1")
    return path, parse_values(spec, f"bad {option} {text!r}", limit=MAX_POINTS)


def _check_suffix(path: Path, allowed, option: str) -> None:
    if path.suffix.lower() not in allowed:
        raise InputError(
            f"{option} {str(path)!r}: unknown format {path.suffix or '(none)'!r}, "
            f"expected {' or '.join(allowed)}"
        )


def check_outputs(args) -> None:
    """The figure and data files: known formats, writable, checked before any computation."""
    _check_suffix(args.output, FIGURE_SUFFIXES, "--output")
    check_output_file(args.output, "--output")
    if args.data is not None:
        _check_suffix(args.data, DATA_SUFFIXES, "--data")
        check_output_file(args.data, "--data")


def check_values(heli, values: dict, option: str) -> None:
    from jaxheli.sweeps._points import check_params

    try:
        check_params(heli, values)
    except KeyError as exc:
        raise InputError(f"{option}: {one_line(exc.args[0] if exc.args else exc)}") from None
    except (ValueError, TypeError) as exc:
        raise InputError(f"{option}: {one_line(exc)}") from None


def apply_sets(heli, sets: list[str]):
    from jaxheli import with_params

    for text in sets or []:
        path, values = parse_assignment(text, "--set")
        if len(values) != 1:
            raise InputError(f"bad --set {text!r}: expected one value")
        check_values(heli, {path: values}, f"--set {text}")
        try:
            heli = with_params(heli, {path: values[0]})
        except (KeyError, ValueError) as exc:
            raise InputError(f"--set {text}: {one_line(exc.args[0])}") from None
    return heli


def sweep_flights(heli, speeds_kt, args):
    """Validated speeds (m/s) and the base flight (density, climb angle) of the sweep."""
    from jaxheli import KNOT

    flights = make_flights(speeds_kt, args.density, args.climb_angle)  # InputError in knots
    return np.asarray(speeds_kt, float) * KNOT, flights[0]


def need_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        from jaxheli.plot import install_hint

        raise InputError(f"drawing needs matplotlib: {install_hint()}") from None


def model_fn(model: str):
    from jaxheli.pipelines import lateral_roots, longitudinal_roots

    return longitudinal_roots if model == "longitudinal" else lateral_roots


def run_sweep(heli, params, speeds_ms, base_flight, args):
    from jaxheli._compile import FOR_TIME_TO_ANSWER
    from jaxheli.sweeps._sweep import sweep

    n = math.prod(len(v) for v in params.values()) * len(speeds_ms)
    if n > MAX_POINTS:
        raise InputError(f"{n:,} points to sweep, at most {MAX_POINTS:,} allowed")
    kw = {}
    if n <= QUICK_COMPILE_POINTS:
        kw["compiler_options"] = FOR_TIME_TO_ANSWER
    if args.memory_budget is not None:
        kw["memory_budget_bytes"] = int(args.memory_budget * 2**20)
    try:
        return sweep(
            model_fn(args.model),
            heli,
            params,
            speeds=speeds_ms,
            flight=base_flight,
            **kw,
        )
    except (KeyError, ValueError) as exc:
        raise InputError(one_line(exc.args[0] if exc.args else exc)) from None


def roots_of(res, nondim: bool) -> np.ndarray:
    lam = np.array(res["roots_hat"] if nondim else res["roots"], dtype=complex)
    lam[~res.valid] = np.nan
    return lam


def write_outputs(fig, res, args) -> None:
    from jaxheli.plot import save_figure

    try:
        save_figure(fig, args.output)
        if args.data is not None:
            if args.data.suffix.lower() == ".csv":
                res.to_csv(args.data)
            else:
                res.to_npz(args.data)
    except OSError as exc:
        where = exc.filename or args.output
        raise InputError(f"cannot write {where}: {exc.strerror or exc}") from None


def finish(res, args, what: str) -> int:
    written = f"wrote {args.output}" + (f" and {args.data}" if args.data else "")
    print(f"{written}: {what}, {res.n_points} points")
    if res.n_invalid:
        counts = res.reason_counts()
        why = ", ".join(
            f"{'trim NOT CONVERGED' if k == 'trim_failed' else k} at {v}"
            for k, v in counts.items()
            if v
        )
        print(
            f"{PROG}: {res.n_invalid} of {res.n_points} points invalid ({why}): marked with "
            "hollow grey markers in the figure, not drawn as results (jaxheli.validity lists "
            "the reasons)",
            file=sys.stderr,
        )
        return 1
    return 0


def add_figure_options(sp) -> None:
    """The options of both figure commands (besides ``--speed``)."""
    add_helicopter_argument(sp)
    sp.add_argument(
        "-o", "--output", type=Path, required=True, help="figure to write (.png or .svg)"
    )
    sp.add_argument(
        "--data", type=Path, help="also write the numbers (.npz or .csv; SI: speed in m/s)"
    )
    add_model_option(sp, MODELS)
    sp.add_argument(
        "--nondim",
        action="store_true",
        help="Bramwell's non-dimensional roots lambda_hat = t_hat lambda",
    )
    sp.add_argument(
        "--set",
        action="append",
        metavar="PATH=VALUE",
        help="change a parameter first (SI), e.g. tailplane.volume_ratio=0; repeatable",
    )
    add_flight_options(sp)
    sp.add_argument(
        "--memory-budget",
        type=lambda s: parse_positive(s, "bad --memory-budget"),
        default=None,
        metavar="MIB",
        help="memory budget of the sweep in MiB (default 1024)",
    )
