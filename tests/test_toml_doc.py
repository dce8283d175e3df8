"""docs/toml.md is generated from the part classes' field metadata (tools/make_toml_doc.py):
it must match a fresh rendering, name every key with its unit, and its hand-written ranges of
the rotor's input alternatives must be the ones loading enforces."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import pytest

import jaxheli
from jaxheli.model._helicopter import OPTIONAL_PARTS, PART_TYPES

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    spec = importlib.util.spec_from_file_location("make_toml_doc", ROOT / "tools/make_toml_doc.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


TOOL = _tool()


def test_committed_file_matches_the_metadata():
    committed = (ROOT / "docs/toml.md").read_text()
    assert committed == TOOL.render(), "docs/toml.md is stale: python tools/make_toml_doc.py"


def test_every_key_with_its_unit_and_default():
    text = TOOL.render()
    for sec, typ in PART_TYPES.items():
        assert f"## [{sec}]" in text
        body = text.split(f"## [{sec}]")[1].split("\n## ")[0]
        for f in dataclasses.fields(typ):
            if f.name == "absent":
                continue
            row = next((r for r in body.splitlines() if r.startswith(f"| `{f.name}` |")), None)
            assert row is not None, f"{sec}.{f.name} missing from docs/toml.md"
            if "unit" in f.metadata:
                assert f"| {f.metadata['unit']} |" in row, row
            if f.default is dataclasses.MISSING:
                assert "**required**" in row, row
            else:
                assert "required**" not in row, row
        assert ("| `absent` |" in body) == (sec in OPTIONAL_PARTS)
    assert "absent = true" in text


def _rotor_table(**changes):
    data = jaxheli.presets.load("generic_hingeless").to_dict()
    rotor = data["rotor"]
    for key, value in changes.items():
        rotor.pop(TOOL.ALTERNATIVES[key][0], None)
        rotor[key] = value
    return data


#: Each alternative's documented range, as (values just outside it, values just inside).
EDGES = {
    "lock_number": ("> 0 and < 30", [0.0, 30.0], [1e-3, 29.99]),
    "lambda_beta": (">= 1 and < 3", [0.999, 3.0], [1.0, 2.99]),
}


@pytest.mark.filterwarnings("ignore::jaxheli.model.PlausibilityWarning")
@pytest.mark.parametrize("key", sorted(EDGES))
def test_alternative_ranges_are_the_enforced_ones(key):
    rng, outside, inside = EDGES[key]
    assert TOOL.ALTERNATIVES[key][2].startswith(rng)
    for v in outside:
        with pytest.raises(ValueError, match=key):
            jaxheli.Helicopter.from_dict(_rotor_table(**{key: v}))
    for v in inside:
        jaxheli.Helicopter.from_dict(_rotor_table(**{key: v}))
