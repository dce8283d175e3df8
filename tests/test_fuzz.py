"""Fuzzing the helicopter loader: malformed TOML files and tables always give a clean
``ValueError``/``TypeError`` naming what is wrong, raised by the loader's own checks (never a
traceback from deep inside), or load a helicopter that passes validation. No JAX compilation.
"""

from __future__ import annotations

import math
import os
import tempfile
import traceback
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jaxheli
from jaxheli.model._helicopter import PART_TYPES, Helicopter, _toml_string

BASE = jaxheli.presets.load("generic_hingeless").to_dict()
BASE.pop("name")
SECTIONS = sorted(BASE)
KEYS = [(sec, key) for sec in SECTIONS for key in BASE[sec]]
#: Files of the package whose frames may raise a loader error (the checks themselves).
OWN_FILES = ("_helicopter.py", "pytree.py")
STATS = {"inputs": 0, "loaded": 0, "errors": 0}


def to_toml(data: dict) -> str:
    """A small TOML writer for the fuzzed tables (values: numbers, strings, bools, lists,
    tables; anything else as a string)."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            if math.isnan(v):
                return "nan"
            if math.isinf(v):
                return "inf" if v > 0 else "-inf"
            return repr(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
        return _toml_string(str(v))

    lines = []
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    for k, v in data.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {value(v)}")
    for sec, table in tables.items():
        lines.append(f"[{sec}]")
        for k, v in table.items():
            lines.append(f"{k} = {value(v)}")
    return "\n".join(lines) + "\n"


def load_text(text: str | bytes) -> Helicopter | BaseException:
    """Load ``text`` as a TOML file; return the helicopter or the (clean) exception."""
    STATS["inputs"] += 1
    fd, name = tempfile.mkstemp(suffix=".toml")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("utf-8") if isinstance(text, str) else text)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # plausibility warnings are not errors
            try:
                heli = Helicopter.from_toml(name)
            except (ValueError, TypeError) as exc:
                check_clean(exc)
                STATS["errors"] += 1
                return exc
        STATS["loaded"] += 1
        return heli
    finally:
        os.unlink(name)


def check_clean(exc: BaseException) -> None:
    """A readable one-line message, raised by the loader's own checks."""
    msg = str(exc)
    assert msg and len(msg) < 600 and "Traceback" not in msg, msg
    last = traceback.extract_tb(exc.__traceback__)[-1]
    assert Path(last.filename).name in OWN_FILES, (last.filename, last.name, msg)


def check_loaded(heli: Helicopter) -> None:
    for sec in PART_TYPES:
        part = getattr(heli, sec)
        for name in part._data_fields:
            assert math.isfinite(float(getattr(part, name))), (sec, name)


# --------------------------------------------------------------------------- strategies
junk_values = st.one_of(
    st.text(max_size=8),
    st.booleans(),
    st.lists(st.floats(-10, 10), max_size=3),
    st.dictionaries(st.sampled_from(["a", "radius"]), st.floats(0, 1), max_size=2),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), 0.0, -1.0, 1e12, -1e12, 1e300]),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=False, allow_infinity=False),
)


@st.composite
def mutated(draw) -> dict:
    """The preset's table with 1 to 3 mutations: a value replaced by junk, a key removed or
    misspelt, a section removed, renamed or replaced by a value, an extra top-level key."""
    data = {sec: dict(t) for sec, t in BASE.items()}
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["value", "drop_key", "typo", "drop_sec", "sec", "top"]))
        sec = draw(st.sampled_from(sorted(data)))
        table = data[sec]
        if kind == "value" and isinstance(table, dict) and table:
            key = draw(st.sampled_from(sorted(table)))
            table[key] = draw(junk_values)
        elif kind == "drop_key" and isinstance(table, dict) and table:
            table.pop(draw(st.sampled_from(sorted(table))))
        elif kind == "typo" and isinstance(table, dict) and table:
            key = draw(st.sampled_from(sorted(table)))
            table[key + draw(st.sampled_from(["s", "_", "x"]))] = table.pop(key)
        elif kind == "drop_sec":
            data.pop(sec)
        elif kind == "sec":
            data[sec] = draw(junk_values)
        else:
            data[draw(st.sampled_from(["nmae", "engine", "name"]))] = draw(junk_values)
        if not data:
            break
    return data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_tables_load_or_fail_cleanly(data):
    out = load_text(to_toml(data))
    if isinstance(out, Helicopter):
        check_loaded(out)
    else:
        assert isinstance(out, (ValueError, TypeError))


@settings(max_examples=100, deadline=None)
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200)))
def test_garbage_files_fail_cleanly(text):
    out = load_text(text)
    if isinstance(out, Helicopter):  # e.g. a valid empty-ish file cannot load
        pytest.fail("garbage loaded as a helicopter")
    assert isinstance(out, ValueError)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.sampled_from(to_toml(BASE).splitlines()), min_size=0, max_size=40),
)
def test_shuffled_and_truncated_files_fail_cleanly_or_load(lines):
    """Lines of a valid file in any order and number: sections missing, keys moved into the
    wrong section or repeated (a TOML error)."""
    out = load_text("\n".join(lines) + "\n")
    if isinstance(out, Helicopter):
        check_loaded(out)


def test_a_missing_file_and_a_folder_are_reported(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        Helicopter.from_toml(tmp_path / "nope.toml")
    with pytest.raises(ValueError, match="is a folder"):
        Helicopter.from_toml(tmp_path)


def test_fuzz_counts_are_recorded():
    """Runs last in this file: the fuzzers above tried inputs and saw errors."""
    assert STATS["inputs"] >= 300 and STATS["errors"] > 0, STATS
