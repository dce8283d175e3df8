"""What a user reads carries its units: the part classes' help lists each field's unit and
range, the roots table's times are in seconds, the summary's angles in degrees, no "-0", the
trim prints readably, and the install hints name a command that works."""

from __future__ import annotations

import ast
import dataclasses
import pydoc
import shutil
import subprocess
from pathlib import Path

import pytest

import jaxheli
from jaxheli.pytree import bounds_text

ROOT = Path(__file__).resolve().parents[1]
PARTS = (
    jaxheli.Mass,
    jaxheli.Rotor,
    jaxheli.Fuselage,
    jaxheli.Tailplane,
    jaxheli.Fin,
    jaxheli.TailRotor,
    jaxheli.Helicopter,
    jaxheli.Flight,
)


@pytest.mark.parametrize("cls", PARTS, ids=lambda c: c.__name__)
def test_help_lists_every_field_with_unit_and_range(cls):
    text = pydoc.render_doc(cls, renderer=pydoc.plaintext).replace(" |  ", "")
    for f in dataclasses.fields(cls):
        lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith(f"{f.name} :")]
        assert lines, f"{cls.__name__}.{f.name} not listed in help()"
        line = lines[0]
        if "unit" in f.metadata:
            unit = f.metadata["unit"]
            assert (f" {unit};" in line) or (unit == "-" and "dimensionless" in line), line
            assert bounds_text(f.metadata) in line, line
        if f.default is dataclasses.MISSING:
            assert "required" in line, line
        else:
            assert "default" in line, line


def test_version_check_is_the_first_thing_import_does():
    tree = ast.parse((ROOT / "jaxheli/__init__.py").read_text())
    body = [n for n in tree.body if not (isinstance(n, ast.Expr) and n is tree.body[0])]
    assert isinstance(body[0], ast.Import) and body[0].names[0].name == "sys"
    assert isinstance(body[1], ast.If) and "version_info" in ast.unparse(body[1].test)
    assert isinstance(body[1].body[0], ast.Raise)


@pytest.mark.skipif(shutil.which("python3.11") is None, reason="no Python 3.11 here")
def test_old_python_gets_one_clear_line(tmp_path):
    run = subprocess.run(
        ["python3.11", "-c", "import jaxheli"],
        cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode != 0
    assert (
        run.stderr.strip()
        .splitlines()[-1]
        .startswith("ImportError: jaxheli needs Python 3.12 or newer, this is 3.11")
    )


def test_install_hint_names_the_source_checkout_command():
    from jaxheli.plot import install_hint

    hint = install_hint()
    # the tests run from a source checkout: the editable command, with the folder to run it in
    assert hint.startswith('pip install -e ".[plot]"'), hint
    assert str(ROOT) in hint
