"""``jaxheli locus``: the mode-tracked root locus against speed or a design parameter.

``jaxheli locus HELI --speed 10:120:5 -o locus.png`` sweeps the speed (knots), or with
``--param PATH=SPEC`` a design parameter at one ``--speed``, and draws the roots (real against
imaginary part, points labelled by speed, mu or the parameter) beside their damping ratio and
natural frequency. Parameters are dotted paths of :func:`jaxheli.with_params` in SI units;
``--set PATH=VALUE`` changes the helicopter first; ``--data FILE.npz|FILE.csv`` also saves
the numbers with each point's validity.
"""

from __future__ import annotations

import numpy as np

from jaxheli.cli._common import (
    InputError,
    add_speed_option,
    load_helicopter,
    parse_count,
    parse_speeds,
)
from jaxheli.cli._figures import (
    add_figure_options,
    apply_sets,
    check_outputs,
    check_values,
    finish,
    need_matplotlib,
    parse_assignment,
    run_sweep,
    sweep_flights,
    write_outputs,
)


def cmd_locus(args) -> int:
    """``jaxheli locus``: root locus against speed or a design parameter."""
    from jaxheli.plot import flight_text, locus_figure, mode_names_along, param_label, track_roots

    check_outputs(args)
    need_matplotlib()
    speeds_kt = parse_speeds(args.speed)
    heli = apply_sets(load_helicopter(args.helicopter), args.set)
    speeds, base = sweep_flights(heli, speeds_kt, args)
    params = {}
    if args.param is not None:
        path, values = parse_assignment(args.param, "--param")
        if path in ("speed", "flight.speed"):
            raise InputError("--param: sweep the speed with --speed (knots)")
        if len(speeds) != 1:
            raise InputError(f"--param {args.param}: give one --speed, not {len(speeds)}")
        check_values(heli, {path: values}, f"--param {args.param}")
        params[path] = np.asarray(values, float)
    if args.label == "mu" and params:
        raise InputError("--label mu: only for a sweep over speed (no --param)")
    res = run_sweep(heli, params, speeds, base, args)
    lam = np.asarray(res["roots_hat"] if args.nondim else res["roots"], complex)
    valid = np.asarray(res.valid, bool)
    tip = float(heli.rotor.omega * heli.rotor.radius)
    A, t_hat = np.asarray(res["A"]), np.asarray(res["t_hat"])
    label_format = "{:g}"
    if params:
        path = next(iter(params))
        lam, valid, x, x_label = lam[:, 0], valid[:, 0], params[path], param_label(path)
        A, t_hat, at_speed = A[:, 0], t_hat[:, 0], np.full(len(x), speeds[0])
        unit = x_label[len(path) :].strip()
        where = f"at {speeds_kt[0]:g} kt, {path} {x[0]:.4g} to {x[-1]:.4g} {unit}".rstrip()
        label_format = "{:.4g}"
    else:
        lam, valid = lam.reshape(len(speeds), -1), valid.reshape(len(speeds))
        at_speed = speeds
        if args.label == "mu":
            x, x_label, label_format = speeds / tip, "advance ratio mu (-)", "{:.2f}"
        else:
            x, x_label, label_format = np.asarray(speeds_kt, float), "speed (kt)", "{:.0f}"
        where = f"{speeds_kt[0]:g} to {speeds_kt[-1]:g} kt"
    n_lab = max(2, min(args.labels, len(x)))
    label_values = x[np.unique(np.linspace(0, len(x) - 1, n_lab).round().astype(int))]
    tracked = track_roots(np.where(valid[:, None], lam, np.nan))
    lon = args.model == "longitudinal"
    states = ("u", "w", "q", "theta") if lon else ("v", "p", "r", "phi")
    # each root named where it is: a mode's name follows its track (a pair splitting into two
    # real roots changes name there), not a rule of speed
    names = mode_names_along(tracked, A, states, at_speed, scale=t_hat if args.nondim else None)
    kind = r"non-dimensional roots $\hat\lambda = \hat t\,\lambda$" if args.nondim else "roots"
    title = f"{heli.name}: {args.model} model, {kind}, {where}, {flight_text(base)}"
    fig = locus_figure(
        np.where(valid[:, None], tracked, lam),
        x,
        x_label=x_label,
        label_values=label_values,
        label_format=label_format,
        title=title,
        kind=args.kind,
        nondimensional=args.nondim,
        names=names,
        tracked=True,
        valid=valid,
    )
    write_outputs(fig, res, args)
    return finish(res, args, f"{args.model} root locus over {x_label}")


def register(sub) -> None:
    """Add ``locus`` to the subparsers ``sub``."""
    sl = sub.add_parser(
        "locus",
        help="root locus against speed or a design parameter (PNG/SVG)",
        description="Mode-tracked root locus against speed (or --param at one speed), with "
        "damping ratio and natural frequency.",
    )
    add_figure_options(sl)
    add_speed_option(sl, "10:120:5", "speeds in knots (one speed with --param)")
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
        type=lambda s: parse_count(s, "bad --labels", minimum=2),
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
