"""``jaxheli map``: a stability map over two design parameters at one speed.

``jaxheli map HELI --x PATH=SPEC --y PATH=SPEC --speed 80 -o map.png`` draws the spectral
abscissa (or, ``--metric damping``, the minimum damping ratio) over two design parameters
(dotted paths of :func:`jaxheli.with_params`, SI) at one speed, with the stability boundary.
"""

from __future__ import annotations

import numpy as np

from jaxheli.cli._common import InputError, add_speed_option, load_helicopter, parse_speeds
from jaxheli.cli._figures import (
    add_figure_options,
    apply_sets,
    check_outputs,
    check_values,
    finish,
    need_matplotlib,
    parse_assignment,
    roots_of,
    run_sweep,
    sweep_flights,
    write_outputs,
)


def cmd_map(args) -> int:
    """``jaxheli map``: stability map over two design parameters at one speed."""
    from jaxheli.plot import flight_text, new_figure, param_label, stability_map, stability_metric

    check_outputs(args)
    need_matplotlib()
    speeds_kt = parse_speeds(args.speed)
    if len(speeds_kt) != 1:
        raise InputError(f"--speed {args.speed}: a map is at one speed, got {len(speeds_kt)}")
    heli = apply_sets(load_helicopter(args.helicopter), args.set)
    speeds, base = sweep_flights(heli, speeds_kt, args)
    (px, vx), (py, vy) = parse_assignment(args.x, "--x"), parse_assignment(args.y, "--y")
    if px == py:
        raise InputError(f"--x and --y are both {px!r}: give two different parameters")
    for opt, p, v in (("--x", px, vx), ("--y", py, vy)):
        if p in ("speed", "flight.speed"):
            raise InputError(f"{opt}: the map is at one --speed; vary a design parameter")
        if len(v) < 2:
            raise InputError(f"{opt} {p}: a map needs at least two values")
        check_values(heli, {p: v}, f"{opt} {p}")
    params = {px: np.asarray(vx, float), py: np.asarray(vy, float)}
    res = run_sweep(heli, params, speeds, base, args)
    lam = roots_of(res, args.nondim)[:, :, 0]
    metric = stability_metric(lam, args.metric)
    valid = np.asarray(res.valid, bool)[:, :, 0]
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
        valid=valid,
    )
    kind = "non-dimensional " if args.nondim else ""
    ax.set_title(
        f"{heli.name}: {args.model} model, {kind}stability at {speeds_kt[0]:g} kt, "
        f"{flight_text(base)}",
        fontsize=10,
    )
    write_outputs(fig, res, args)
    finite = np.isfinite(metric)
    unstable = metric > 0 if args.metric == "abscissa" else metric < 0
    share = np.count_nonzero(unstable & finite) / max(np.count_nonzero(finite), 1)
    edge = "boundary drawn" if boundary is not None else "no stability boundary in the map"
    return finish(res, args, f"{args.metric} map, {100 * share:.0f}% unstable, {edge}")


def register(sub) -> None:
    """Add ``map`` to the subparsers ``sub``."""
    sm = sub.add_parser(
        "map",
        help="stability map over two design parameters at one speed (PNG/SVG)",
        description="Spectral abscissa or minimum damping ratio over two design parameters at "
        "one speed, with the stability boundary.",
    )
    add_figure_options(sm)
    sm.add_argument("--x", required=True, metavar="PATH=SPEC", help="first parameter (SI)")
    sm.add_argument("--y", required=True, metavar="PATH=SPEC", help="second parameter (SI)")
    add_speed_option(sm, "80", "the speed in knots (one)")
    sm.add_argument(
        "--metric",
        choices=("abscissa", "damping"),
        default="abscissa",
        help="max Re(lambda) or the minimum damping ratio (default %(default)s)",
    )
    sm.set_defaults(func=cmd_map)
