"""What a user reads carries its units: the part classes' help lists each field's unit and
range, the roots table's times are in seconds, the summary's angles in degrees, no "-0", the
trim prints readably, and the install hints name a command that works."""

from __future__ import annotations

import ast
import dataclasses
import pydoc
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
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


def test_damp_table_times_in_seconds_and_no_negative_zero():
    lam = np.array([-0.0 + 0.43j, -0.0 - 0.43j, -0.0 + 0.0j, -1e-12 + 0.0j, -1.65 + 0.0j])
    text = jaxheli.damp_table(lam, names=["a", "a", "heading", "b", "c"])
    head = text.splitlines()[0]
    for col in ("eigenvalue (1/s)", "wn (rad/s)", "period (s)", "t_half (s)", "t_double (s)"):
        assert col in head, head
    assert not re.search(r"(^|\s)-0(\.0*)?(\s|j|$)", text), text
    heading = next(ln for ln in text.splitlines() if ln.endswith("heading"))
    assert heading.split()[:4] == ["0", "+", "0", "j"], heading
    assert "period (tau)" in jaxheli.damp_table(lam, time_unit="tau").splitlines()[0]


def _trim(**changes):
    from jaxheli.linear import Trim

    values = dict.fromkeys(Trim._fields, 0.0)
    values |= {"theta0": 0.2, "B1": -0.0, "thrust": 42300.06, "torque": 19872.7, "a0": 0.05}
    values |= {"lambda_i": 0.0508, "converged": True, "residual": 3.4e-16}
    return Trim(**(values | changes))


def test_trim_prints_readably():
    text = str(_trim())
    lines = text.splitlines()
    assert lines[0] == "trim: converged (residual 3.4e-16)"
    assert re.search(r"collective theta0 +11\.4592 deg", text)  # 0.2 rad
    assert re.search(r"cyclic B1 +0\.0000 deg", text)  # -0.0 rad prints as 0
    assert re.search(r"flapping a0, a1, b1 +2\.8648 +0\.0000 +0\.0000 deg", text)
    assert re.search(r"inflow lambda_i +0\.050800$", text, re.M)
    assert re.search(r"thrust +42300\.1 N$", text, re.M)
    assert re.search(r"torque +19872\.7 N m$", text, re.M)
    assert "bank angle" not in text  # A1, theta_t and bank held at zero: a longitudinal trim
    assert "bank angle" in _trim().table() and "bank angle" not in _trim().table(lateral=False)
    full = str(_trim(bank_angle=-0.05, A1=0.01))
    assert re.search(r"bank angle +-2\.8648 deg", full) and "lateral cyclic A1" in full
    assert "-0" not in text
    assert str(_trim(converged=False, residual=0.2)).startswith(
        "trim: NOT CONVERGED (residual 0.2)"
    )


def test_batched_trim_prints_lists():
    n = 12
    t = _trim(theta0=np.linspace(0.1, 0.2, n), converged=np.arange(n) != 3,
              residual=np.full(n, 1e-12))  # fmt: skip
    text = str(t)
    assert text.splitlines()[0] == "trim: 1 of 12 NOT CONVERGED (largest residual 1e-12)"
    assert "collective theta0   [5.7296, " in text and "..." in text


def test_summary_header_and_roots_carry_units():
    from jaxheli.cli._roots import _fmt_root, _summary_header

    head = _summary_header()
    assert "theta0 deg" in head and "pitch deg" in head and "(1/s;" in head
    assert _fmt_root(complex(-0.0, 0.0), -0.0, False) == "0 (zeta 0)"
    assert _fmt_root(complex(-0.0, -0.5), -0.0, True) == "0+/-0.5j (zeta 0)"


def test_install_hint_for_an_installed_package(tmp_path):
    from jaxheli.plot import install_hint

    assert install_hint(root=tmp_path) == "pip install 'jaxheli[plot]'"
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "other"\n')
    assert install_hint(root=tmp_path) == "pip install 'jaxheli[plot]'"


def test_missing_matplotlib_names_the_command(monkeypatch):
    import sys

    from jaxheli import plot
    from jaxheli.cli._common import InputError
    from jaxheli.cli._figures import need_matplotlib

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    with pytest.raises(InputError, match=r'pip install -e "\.\[plot\]"'):
        need_matplotlib()
    with pytest.raises(ImportError, match=r"jaxheli\.plot needs matplotlib: pip install -e"):
        plot.new_figure()
