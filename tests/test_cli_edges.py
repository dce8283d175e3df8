"""The command line at its edges: outputs checked before computing, size and file guards,
Ctrl-C, documented exit statuses. Nothing here compiles a model (a guard that fails to stop
a command before its computation is caught by a stub that raises)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import pytest
from _helpers import run_cli as run

from jaxheli import cli
from jaxheli.cli import _figures as cli_figures
from optim import cli as cli_optim

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _restore_x64():
    before = jax.config.jax_enable_x64
    yield
    jax.config.update("jax_enable_x64", before)


@pytest.fixture
def no_computation(monkeypatch):
    """Fail the test if a command gets as far as sweeping or optimising."""

    def refuse(*args, **kwargs):
        raise AssertionError("the command computed before checking its input")

    monkeypatch.setattr(cli_figures, "run_sweep", refuse)
    import optim

    monkeypatch.setattr(optim, "place_roots", refuse)


def assert_one_error(rc, err, *needles):
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("jaxheli: error: "), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


# --------------------------------------------------------------------------- outputs
@pytest.mark.parametrize("command", ["locus", "map"])
def test_unwritable_figure_or_data_file_is_refused_before_computing(
    capsys, tmp_path, no_computation, command
):
    extra = ["--x", "rotor.lambda_beta=1.0,1.1", "--y", "tailplane.volume_ratio=0,0.1",
             "--speed", "60"] if command == "map" else []  # fmt: skip
    folder = tmp_path / "a_folder.png"
    folder.mkdir()
    cases = [
        (["-o", "/proc/x.png"], "/proc"),
        (["-o", str(folder)], "is a folder"),
        (["-o", str(tmp_path / "ok.png"), "--data", "/proc/x.csv"], "--data /proc/x.csv"),
    ]
    for opts, needle in cases:
        rc, out, err = run(capsys, command, "bo105", *opts, *extra)
        assert_one_error(rc, err, needle)


def test_optimise_out_that_is_a_file_or_unwritable_is_refused_before_compiling(
    capsys, tmp_path, no_computation
):
    a_file = tmp_path / "result"
    a_file.write_text("not a folder")
    base = ["optimise", "bo105", "--vary", "rotor.hub_stiffness:1e4:1e5", "--zeta-min", "0.3",
            "--speed", "20"]  # fmt: skip
    rc, _, err = run(capsys, *base, "--out", str(a_file))
    assert_one_error(rc, err, "--out", "is not a folder")
    rc, _, err = run(capsys, *base, "--out", "/proc/jaxheli_out")
    assert_one_error(rc, err, "--out /proc/jaxheli_out", "cannot write")
    rc, _, err = run(capsys, "demo", "--out", str(a_file))
    assert_one_error(rc, err, "is not a folder")


# --------------------------------------------------------------------------- sizes, files
@pytest.mark.parametrize(
    ("option", "value", "needle"),
    [
        ("--starts", "100000000", "more than the 1,024 allowed"),
        ("--steps", "1000000000", "more than the 100,000 allowed"),
    ],
)
def test_sizes_are_guarded_with_the_limit_in_the_message(capsys, no_computation, option, value,
                                                         needle):  # fmt: skip
    rc, _, err = run(capsys, "optimise", "bo105", "--vary", "rotor.hub_stiffness:1e4:1e5",
                     "--zeta-min", "0.3", option, value)  # fmt: skip
    assert_one_error(rc, err, option, needle)


def test_only_regular_files_under_the_size_limit_are_read(capsys, tmp_path):
    fifo = tmp_path / "x.toml"
    os.mkfifo(fifo)
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (2 << 20))
    for target, needle in [
        (fifo, "not a regular file"),  # would block forever if opened
        ("/dev/zero", "not a regular file"),  # would never end
        (big, "more than the 1,048,576 a helicopter file may have"),
    ]:
        rc, _, err = run(capsys, "roots", str(target), "--speed", "0")
        assert_one_error(rc, err, str(target), needle)


# --------------------------------------------------------------------------- exit statuses
def test_every_command_documents_its_exit_statuses():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in [("jaxheli", parser), *sub.choices.items()]:
        text = p.format_help()
        assert "exit status:" in text, name
        for line in ("  0 ", "  1 ", "  2 ", "  130 "):
            assert line in text, (name, line)


def test_ctrl_c_stops_cleanly_with_status_130(tmp_path):
    # a subprocess: SIGINT while it compiles
    env = dict(os.environ, PYTHONUNBUFFERED="1", JAX_ENABLE_X64="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "jaxheli", "optimise", "bo105", "--vary",
         "rotor.hub_stiffness:1e4:1e5", "--zeta-min", "0.3", "--speed", "20",
         "--out", str(tmp_path / "run")],  # fmt: skip
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    # wait until it says it is compiling, then interrupt
    line = proc.stdout.readline()
    while line and "compiling" not in line:
        line = proc.stdout.readline()
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "jaxheli: interrupted; no checkpoint was written yet" in err


def test_ctrl_c_swallowed_by_a_gc_callback_is_raised_again():
    # JAX runs Python in gc callbacks during compilation; Ctrl-C landing there is lost (Python
    # prints "Exception ignored" with a traceback and carries on). The command line's handler
    # raises it again, and keeps that message off the terminal.
    import gc
    import threading
    import types

    from jaxheli.cli._common import interrupt_guard

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers need the main thread")
    ignored, raised, collected = [], [], []

    def on_collect(phase, info):
        if phase == "start" and not raised:
            raised.append(True)
            signal.raise_signal(signal.SIGINT)  # the handler raises in this callback

    hook, sys.unraisablehook = sys.unraisablehook, lambda u: ignored.append(u.exc_type)
    gc.callbacks.append(on_collect)
    t0 = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt), interrupt_guard.installed():
            sys.unraisablehook(types.SimpleNamespace(exc_type=ValueError))  # not an interrupt
            gc.collect()
            collected.append(True)  # the first interrupt was swallowed in the callback
            while time.perf_counter() - t0 < 10.0:
                time.sleep(0.01)
    finally:
        gc.callbacks.remove(on_collect)
        sys.unraisablehook = hook
    assert raised == [True] and collected == [True]
    # other unraisable exceptions still reach the previous hook; the swallowed interrupt not
    assert ignored == [ValueError]
    assert time.perf_counter() - t0 < 6.0
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert interrupt_guard.handled()


def test_optimise_interrupted_names_its_checkpoint(tmp_path):
    from optim.solver import CHECKPOINT_NAME

    (tmp_path / CHECKPOINT_NAME).write_bytes(b"")
    note = cli_optim._checkpoint_note(str(tmp_path))
    assert str(tmp_path / CHECKPOINT_NAME) in note and "--resume" in note
    assert "no checkpoint" in cli_optim._checkpoint_note(None)
