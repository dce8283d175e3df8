"""``jaxheli presets``: the built-in helicopters, one line each."""

from __future__ import annotations

from jaxheli.cli._common import one_line


def cmd_presets(args) -> int:
    from jaxheli import presets

    for name in presets.names():
        try:
            h = presets.load(name)
        except (ValueError, TypeError) as exc:
            print(f"{name:<20} (cannot be loaded: {one_line(exc)})")
            continue
        print(
            f"{name:<20} mass {h.mass.mass:7.0f} kg, rotor radius {h.rotor.radius:5.2f} m "
            f"({h.rotor.blades} blades), lambda_beta {float(h.rotor.lambda_beta):.3f}, "
            f"tailplane volume ratio {float(h.volume_ratio):.3f}"
        )
    return 0


def register(sub) -> None:
    """Add ``presets`` to the subparsers ``sub``."""
    sp = sub.add_parser("presets", help="list the built-in helicopters")
    sp.set_defaults(func=cmd_presets)
