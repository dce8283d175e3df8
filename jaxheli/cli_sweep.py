"""``jaxheli locus`` and ``jaxheli map``: root loci and stability maps as PNG/SVG files.

``jaxheli locus HELI --speed 10:120:5 -o locus.png`` sweeps the speed (knots), or with
``--param PATH=SPEC`` a design parameter at one ``--speed``, and draws the mode-tracked roots
(real against imaginary part, points labelled by speed, mu or the parameter) beside their
damping ratio and natural frequency. ``jaxheli map HELI --x PATH=SPEC --y PATH=SPEC --speed 80
-o map.png`` draws the spectral abscissa (or, ``--metric damping``, the minimum damping ratio)
over two design parameters at one speed, with the stability boundary. Parameters are dotted
paths of :func:`jaxheli.with_params` in SI units (``rotor.hub_stiffness`` in N m/rad,
``tailplane.volume_ratio``, ``rotor.lambda_beta``...); ``SPEC`` is ``START:STOP:STEP`` (STOP
included when on the grid), a comma list or one number. ``--set PATH=VALUE`` changes the
helicopter first (``--set tailplane.volume_ratio=0``). ``--data FILE.npz|FILE.csv`` also saves
the numbers.

Exit status as ``jaxheli roots``: 0, 1 when the trim did not converge (or an output was not
finite) at some point (the figure is still written, those points left out), 2 on bad input
(one ``jaxheli: error:`` line on stderr).

These functions are wired into :mod:`jaxheli.cli` by :func:`register`; :func:`main` runs them
on their own with the same conventions.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from jaxheli.cli import (
    PROG,
    InputError,
    _number,
    _one_line,
    load_helicopter,
    make_flights,
    parse_speeds,
)
from jaxheli.cli import parse_values as _parse_values

#: Largest number of points one ``locus`` or ``map`` command may sweep.
MAX_POINTS = 1_000_000
FIGURE_SUFFIXES = (".png", ".svg")
DATA_SUFFIXES = (".npz", ".csv")
MODELS = ("longitudinal", "lateral")


# --------------------------------------------------------------------------- parsing
def parse_values(text: str, what: str) -> list[float]:
    """Numbers from ``START:STOP:STEP`` (STOP included when on the grid), ``a,b,c`` or ``v``."""
    return _parse_values(text, what, limit=MAX_POINTS)


def parse_assignment(text: str, option: str) -> tuple[str, list[float]]:
    """``PATH=SPEC`` -> ``(path, values)``."""
    path, eq, spec = text.partition("=")
    path = path.strip()
    if not eq or not path:
        raise InputError(f"bad {option} {text!r}: expected PATH=VALUES, e.g. rotor.lambda_beta=1.1")
    return path, parse_values(spec, f"bad {option} {text!r}")


def _check_suffix(path: Path, allowed, option: str) -> None:
    if path.suffix.lower() not in allowed:
        raise InputError(
            f"{option} {str(path)!r}: unknown format {path.suffix or '(none)'!r}, "
            f"expected {' or '.join(allowed)}"
        )


def _check_values(heli, values: dict, option: str) -> None:
    from jaxheli.sweep import check_params

    try:
        check_params(heli, values)
    except KeyError as exc:
        raise InputError(f"{option}: {_one_line(exc.args[0] if exc.args else exc)}") from None
    except (ValueError, TypeError) as exc:
        raise InputError(f"{option}: {_one_line(exc)}") from None


def _apply_sets(heli, sets: list[str]):
    from jaxheli import with_params

    for text in sets or []:
        path, values = parse_assignment(text, "--set")
        if len(values) != 1:
            raise InputError(f"bad --set {text!r}: expected one value")
        _check_values(heli, {path: values}, f"--set {text}")
        try:
            heli = with_params(heli, {path: values[0]})
        except (KeyError, ValueError) as exc:
            raise InputError(f"--set {text}: {_one_line(exc.args[0])}") from None
    return heli


def _flights(heli, speeds_kt, args):
    """Validated speeds (m/s) and the base flight (density, climb angle) of the sweep."""
    from jaxheli import KNOT

    flights = make_flights(speeds_kt, args.density, args.climb_angle)  # InputError in knots
    return np.asarray(speeds_kt, float) * KNOT, flights[0]


def _need_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError("drawing needs matplotlib: pip install 'jaxheli[plot]'") from None


def _model_fn(model: str):
    from jaxheli.sweep import lateral_roots, longitudinal_roots

    return longitudinal_roots if model == "longitudinal" else lateral_roots


def _run_sweep(heli, params, speeds_ms, base_flight, args):
    from jaxheli.sweep import sweep

    n = math.prod(len(v) for v in params.values()) * len(speeds_ms)
    if n > MAX_POINTS:
        raise InputError(f"{n:,} points to sweep, at most {MAX_POINTS:,} allowed")
    kw = {}
    if args.memory_budget is not None:
        kw["memory_budget_bytes"] = int(args.memory_budget * 2**20)
    try:
        return sweep(
            _model_fn(args.model),
            heli,
            params,
            speeds=speeds_ms,
            flight=base_flight,
            **kw,
        )
    except (KeyError, ValueError) as exc:
        raise InputError(_one_line(exc.args[0] if exc.args else exc)) from None


def _roots(res, nondim: bool) -> np.ndarray:
    lam = np.array(res["roots_hat"] if nondim else res["roots"], dtype=complex)
    lam[~res.valid] = np.nan
    return lam


def _write_outputs(fig, res, args) -> None:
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


def _finish(res, args, what: str) -> int:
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
            f"{PROG}: {res.n_invalid} of {res.n_points} points invalid ({why}): left out of "
            "the figure (jaxheli.validity lists the reasons)",
            file=sys.stderr,
        )
        return 1
    return 0


# --------------------------------------------------------------------------- commands
def cmd_locus(args) -> int:
    """``jaxheli locus``: root locus against speed or a design parameter."""
    from jaxheli.plot import locus_figure, mode_labels, param_label, track_roots

    _check_suffix(args.output, FIGURE_SUFFIXES, "--output")
    if args.data is not None:
        _check_suffix(args.data, DATA_SUFFIXES, "--data")
    _need_matplotlib()
    speeds_kt = parse_speeds(args.speed)
    heli = _apply_sets(load_helicopter(args.helicopter), args.set)
    speeds, base = _flights(heli, speeds_kt, args)
    params = {}
    if args.param is not None:
        path, values = parse_assignment(args.param, "--param")
        if path in ("speed", "flight.speed"):
            raise InputError("--param: sweep the speed with --speed (knots)")
        if len(speeds) != 1:
            raise InputError(f"--param {args.param}: give one --speed, not {len(speeds)}")
        _check_values(heli, {path: values}, f"--param {args.param}")
        params[path] = np.asarray(values, float)
    if args.label == "mu" and params:
        raise InputError("--label mu: only for a sweep over speed (no --param)")
    res = _run_sweep(heli, params, speeds, base, args)
    lam = _roots(res, args.nondim)
    tip = float(heli.rotor.omega * heli.rotor.radius)
    A, t_hat = np.asarray(res["A"]), np.asarray(res["t_hat"])
    if params:
        path = next(iter(params))
        lam, x, x_label = lam[:, 0], params[path], param_label(path)
        A, t_hat, at_speed = A[:, 0], t_hat[:, 0], np.full(len(x), speeds[0])
        fixed = f"at {speeds_kt[0]:g} kt"
    else:
        lam = lam.reshape(len(speeds), -1)
        at_speed = speeds
        if args.label == "mu":
            x, x_label = speeds / tip, "advance ratio mu"
        else:
            x, x_label = np.asarray(speeds_kt, float), "speed (kt)"
        fixed = ""
    n_lab = max(2, min(args.labels, len(x)))
    label_values = x[np.unique(np.linspace(0, len(x) - 1, n_lab).round().astype(int))]
    tracked = track_roots(lam)
    names = None
    rows = np.flatnonzero(np.all(np.isfinite(tracked), axis=1))
    if rows.size:  # name the modes where the sweep ends
        k = rows[-1]
        row = tracked[k] / t_hat[k] if args.nondim else tracked[k]
        lon = args.model == "longitudinal"
        states = ("u", "w", "q", "theta") if lon else ("v", "p", "r", "phi")
        names = mode_labels(row, A[k], states, at_speed[k])
    kind = "non-dimensional " if args.nondim else ""
    title = f"{heli.name}: {kind}{args.model} roots {fixed}".strip()
    fig = locus_figure(
        tracked,
        x,
        x_label=x_label,
        label_values=label_values,
        label_format="{:.4g}",
        title=title,
        kind=args.kind,
        nondimensional=args.nondim,
        names=names,
        tracked=True,
    )
    _write_outputs(fig, res, args)
    return _finish(res, args, f"{args.model} root locus over {x_label}")


def cmd_map(args) -> int:
    """``jaxheli map``: stability map over two design parameters at one speed."""
    from jaxheli.plot import new_figure, param_label, stability_map, stability_metric

    _check_suffix(args.output, FIGURE_SUFFIXES, "--output")
    if args.data is not None:
        _check_suffix(args.data, DATA_SUFFIXES, "--data")
    _need_matplotlib()
    speeds_kt = parse_speeds(args.speed)
    if len(speeds_kt) != 1:
        raise InputError(f"--speed {args.speed}: a map is at one speed, got {len(speeds_kt)}")
    heli = _apply_sets(load_helicopter(args.helicopter), args.set)
    speeds, base = _flights(heli, speeds_kt, args)
    (px, vx), (py, vy) = parse_assignment(args.x, "--x"), parse_assignment(args.y, "--y")
    if px == py:
        raise InputError(f"--x and --y are both {px!r}: give two different parameters")
    for opt, p, v in (("--x", px, vx), ("--y", py, vy)):
        if p in ("speed", "flight.speed"):
            raise InputError(f"{opt}: the map is at one --speed; vary a design parameter")
        if len(v) < 2:
            raise InputError(f"{opt} {p}: a map needs at least two values")
        _check_values(heli, {p: v}, f"{opt} {p}")
    params = {px: np.asarray(vx, float), py: np.asarray(vy, float)}
    res = _run_sweep(heli, params, speeds, base, args)
    lam = _roots(res, args.nondim)[:, :, 0]
    metric = stability_metric(lam, args.metric)
    fig = new_figure((7.0, 5.5))
    ax = fig.add_subplot(1, 1, 1)
    boundary = stability_map(
        ax,
        params[px],
        params[py],
        metric,
        metric=args.metric,
        xlabel=param_label(px),
        ylabel=param_label(py),
    )
    kind = "non-dimensional " if args.nondim else ""
    ax.set_title(f"{heli.name}: {kind}{args.model} stability at {speeds_kt[0]:g} kt", fontsize=10)
    _write_outputs(fig, res, args)
    finite = np.isfinite(metric)
    unstable = metric > 0 if args.metric == "abscissa" else metric < 0
    share = np.count_nonzero(unstable & finite) / max(np.count_nonzero(finite), 1)
    edge = "boundary drawn" if boundary is not None else "no stability boundary in the map"
    return _finish(res, args, f"{args.metric} map, {100 * share:.0f}% unstable, {edge}")


# --------------------------------------------------------------------------- parsers
def _add_common(sp) -> None:
    sp.add_argument("helicopter", metavar="PRESET_OR_TOML", help="preset name or TOML file")
    sp.add_argument(
        "-o", "--output", type=Path, required=True, help="figure to write (.png or .svg)"
    )
    sp.add_argument(
        "--data", type=Path, help="also write the numbers (.npz or .csv; SI: speed in m/s)"
    )
    sp.add_argument(
        "--model", choices=MODELS, default="longitudinal", help="which model (%(default)s)"
    )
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
    sp.add_argument(
        "--density",
        type=lambda s: _number(s, "bad --density"),
        default=1.225,
        help="air density in kg/m^3 (default %(default)s)",
    )
    sp.add_argument(
        "--climb-angle",
        type=lambda s: _number(s, "bad --climb-angle"),
        default=0.0,
        help="flight-path angle in degrees, climb positive (default %(default)s)",
    )
    sp.add_argument(
        "--memory-budget",
        type=lambda s: _positive(s, "bad --memory-budget"),
        default=None,
        metavar="MIB",
        help="memory budget of the sweep in MiB (default 1024)",
    )


def _positive(text: str, what: str) -> float:
    v = _number(text, what)
    if v <= 0:
        raise InputError(f"{what}: {text.strip()!r} must be positive")
    return v


def _count(text: str, what: str) -> int:
    v = _number(text, what)
    if v != int(v) or v < 2:
        raise InputError(f"{what}: {text.strip()!r} must be an integer >= 2")
    return int(v)


def register(sub) -> None:
    """Add the ``locus`` and ``map`` subcommands to ``sub`` (from ``add_subparsers``)."""
    sl = sub.add_parser(
        "locus",
        help="root locus against speed or a design parameter (PNG/SVG)",
        description="Mode-tracked root locus against speed (or --param at one speed), with "
        "damping ratio and natural frequency.",
    )
    _add_common(sl)
    sl.add_argument(
        "--speed",
        default="10:120:5",
        help="speeds in knots: START:STOP:STEP, a comma list or one number (with --param) "
        "(default %(default)s)",
    )
    sl.add_argument(
        "--param",
        metavar="PATH=SPEC",
        help="sweep this parameter (SI) at one --speed instead of the speed, e.g. "
        "rotor.lambda_beta=1.0:1.2:0.01",
    )
    sl.add_argument(
        "--label",
        choices=("speed", "mu"),
        default="speed",
        help="label the locus by speed (kt) or advance ratio mu (default %(default)s)",
    )
    sl.add_argument(
        "--labels",
        type=lambda s: _count(s, "bad --labels"),
        default=5,
        metavar="N",
        help="number of labelled points on each branch (default %(default)s)",
    )
    sl.add_argument(
        "--kind",
        choices=("both", "locus", "damping"),
        default="both",
        help="the locus, damping and frequency against x, or both (default %(default)s)",
    )
    sl.set_defaults(func=cmd_locus)

    sm = sub.add_parser(
        "map",
        help="stability map over two design parameters at one speed (PNG/SVG)",
        description="Spectral abscissa or minimum damping ratio over two design parameters at "
        "one speed, with the stability boundary.",
    )
    _add_common(sm)
    sm.add_argument("--x", required=True, metavar="PATH=SPEC", help="first parameter (SI)")
    sm.add_argument("--y", required=True, metavar="PATH=SPEC", help="second parameter (SI)")
    sm.add_argument("--speed", default="80", help="the speed in knots (default %(default)s)")
    sm.add_argument(
        "--metric",
        choices=("abscissa", "damping"),
        default="abscissa",
        help="max Re(lambda) or the minimum damping ratio (default %(default)s)",
    )
    sm.set_defaults(func=cmd_map)


def main(argv: list[str] | None = None) -> int:
    """The ``jaxheli`` CLI (:func:`jaxheli.cli.main`, which has ``locus`` and ``map``)."""
    from jaxheli import cli

    return cli.main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
