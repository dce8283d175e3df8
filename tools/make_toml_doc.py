"""Write docs/toml.md: every section and key of a helicopter TOML file, from the field metadata.

Run from the repository root: ``python tools/make_toml_doc.py [output]`` (default
``docs/toml.md``). The units, ranges, defaults and meanings come from the part classes'
``jaxheli.pytree.leaf`` / ``static`` metadata, the same metadata the range checks and
``help(jaxheli.Rotor)`` use; tests/test_toml_doc.py regenerates the file and compares.
"""

from __future__ import annotations

import sys
from pathlib import Path

from jaxheli.model._helicopter import OPTIONAL_PARTS, PART_TYPES, REQUIRED_SECTIONS
from jaxheli.pytree import field_lines

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs" / "toml.md"

#: Keys ``[rotor]`` accepts in place of a stored field (``Rotor.from_inputs`` converts them):
#: key -> (replaces, unit, range, meaning). tests/test_toml_doc.py checks the ranges against
#: what loading accepts.
ALTERNATIVES = {
    "lock_number": (
        "blade_flap_inertia",
        "-",
        "> 0 and < 30",
        "Lock number gamma = rho a c R^4 / I_beta at sea-level density 1.225 kg/m^3; "
        "converted to blade_flap_inertia",
    ),
    "lambda_beta": (
        "hub_stiffness",
        "-",
        ">= 1 and < 3 (and at least the flap frequency of the hinge offset alone, "
        "sqrt(1 + 1.5 e/(1 - e)))",
        "rotating flap frequency / Omega; converted to hub_stiffness",
    ),
}

INTRO = """\
# Helicopter TOML files

A helicopter is described in a TOML file (`jaxheli.Helicopter.from_toml`, the `HELI` argument
of every `jaxheli` command; the presets are in `jaxheli/presets/*.toml`). All values are SI
(m, kg, s, rad, N); angles are in radians. This page is generated from the part classes'
field metadata by `tools/make_toml_doc.py`: the same units and ranges are checked when a file
is loaded and listed by `help(jaxheli.Rotor)` and the other part classes.

Layout: a top-level `name` (a string; default: the file name without `.toml`) and one table a
part. `[mass]` and `[rotor]` are required. Every other part must be given too, either
described or declared absent:

```toml
[tailplane]
absent = true  # this helicopter has none: its loads are left out
```

An absent part has no other keys. A key left out takes its default; a key marked *required*
has none. Unknown sections or keys are errors, and values inside their range but implausible
for a helicopter (a radius in feet, a rotor speed in rpm) give a `PlausibilityWarning`.
The flight condition (speed, climb angle, density) is not part of the file: it is given to
each command (`--speed`, `--climb-angle`, `--density`) or as a `jaxheli.Flight`.
"""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _section(sec: str) -> list[str]:
    typ = PART_TYPES[sec]
    summary = (typ.__doc__ or "").strip().splitlines()[0]
    if sec in REQUIRED_SECTIONS:
        need = "required"
    else:
        need = "required: describe it, or declare it absent with `absent = true`"
    lines = [f"## [{sec}]", "", f"{summary} Section {need}.", ""]
    lines += ["| key | unit | range | default | meaning |", "|---|---|---|---|---|"]
    for item in field_lines(typ):
        if item["name"] == "absent":
            continue
        if item["kind"] == "leaf":
            unit = item["unit"]
        else:  # a static field: its kind from its default
            unit = "(text)" if isinstance(getattr(typ, item["name"], None), str) else "(integer)"
        if item["default"] is None:
            default = "**required**"
        else:
            default = f"`{item['default']}`"
        if sec == "rotor" and item["name"] in {v[0] for v in ALTERNATIVES.values()}:
            alt = next(k for k, v in ALTERNATIVES.items() if v[0] == item["name"])
            default += f" (or give `{alt}`)"
        cells = [f"`{item['name']}`", unit, item["range"], default, item["doc"]]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    if sec == "rotor":
        for key, (replaces, unit, rng, doc) in ALTERNATIVES.items():
            cells = [f"`{key}`", unit, rng, f"instead of `{replaces}`", doc]
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    if sec in OPTIONAL_PARTS:
        cells = ["`absent`", "(boolean)", "true or false", "`false`",
                 "true: the helicopter has no such part; no other key may be given"]  # fmt: skip
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return lines + [""]


def render() -> str:
    """The text of docs/toml.md."""
    lines = [INTRO, "## name", "", '`name = "..."`: the helicopter\'s name (a string).', ""]
    for sec in PART_TYPES:
        lines += _section(sec)
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else DEFAULT_OUT
    out.write_text(render())
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
