"""Files survive crashes: a writer killed mid-write (SIGKILL) or failing midway leaves
the old complete file or the new one, never a torn one; an optimiser run that dies while
writing its checkpoint resumes from the last complete checkpoint and ends as an uninterrupted
run does.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import jaxheli
import jaxheli.io as jio
import optim
from optim.solver import CHECKPOINT_NAME

ROOT = Path(__file__).resolve().parents[1]


def _payload(version: int, size: int = 1 << 21) -> bytes:
    """``size`` bytes whose first 32 are the SHA-256 of the rest (so a torn file shows)."""
    body = np.random.default_rng(version).bytes(size)
    return hashlib.sha256(body).digest() + body


def _intact(data: bytes) -> bool:
    return len(data) > 32 and hashlib.sha256(data[32:]).digest() == data[:32]


def test_sigkill_during_atomic_writes_leaves_a_complete_file(tmp_path):
    """A child rewrites a 2 MB file in a loop; it is killed with SIGKILL at several moments.
    After each kill the file is one of the complete versions."""
    target = tmp_path / "result.bin"
    script = textwrap.dedent(
        f"""
        import hashlib, sys
        import numpy as np
        sys.path.insert(0, {str(ROOT)!r})
        from jaxheli.io import atomic_write_bytes
        k = 0
        while True:
            body = np.random.default_rng(k % 5).bytes(1 << 21)
            atomic_write_bytes({str(target)!r}, hashlib.sha256(body).digest() + body)
            if k == 0:
                print("ready", flush=True)
            k += 1
        """
    )
    for delay in (0.0, 0.013, 0.041, 0.1):
        child = subprocess.Popen(
            [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=tmp_path
        )
        try:
            assert child.stdout.readline().strip() == "ready"
            time.sleep(delay)
        finally:
            os.kill(child.pid, signal.SIGKILL)
            child.wait(timeout=30)
        assert child.returncode == -signal.SIGKILL
        assert _intact(target.read_bytes()), f"torn file after a kill at +{delay} s"
    # stray temporaries of killed writers may remain, but never under the target's name
    assert all(p.name.startswith(".result.bin.") for p in tmp_path.iterdir() if p != target)


class Crash(BaseException):
    """Stands for the process dying (not an Exception, so nothing catches it on the way)."""


def _crash_after_half(fh, data: bytes) -> None:
    fh.write(data[: len(data) // 2])
    fh.flush()
    raise Crash


def test_a_write_failing_midway_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "heli.toml"
    old = jaxheli.presets.load("bo105")
    old.to_toml(target)
    before = target.read_bytes()
    monkeypatch.setattr(jio, "_write_all", _crash_after_half)
    with pytest.raises(Crash):
        jaxheli.presets.load("uh60a").to_toml(target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["heli.toml"]  # temporary removed
    monkeypatch.undo()
    assert jaxheli.Helicopter.from_toml(target).rotor.radius == old.rotor.radius


# --------------------------------------------------------------------------- the optimiser
HELI = jaxheli.presets.load("generic_hingeless")
#: The cheapest optimiser problem (gains only at 60 kt, the model hoisted out of the step):
#: the same compiled step as tests/test_optim.py's ONE_SPEED problem.
SPACE = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}))
GOAL = optim.Goal.from_knots([60.0], zeta_min=0.35, sigma_min=0.05)
KW = dict(starts=1, steps=30, seed=2, checkpoint_every=10, check_every=10, learning_rate=0.02)


def test_place_roots_killed_while_checkpointing_resumes(tmp_path, monkeypatch):
    whole = optim.place_roots(HELI, SPACE, GOAL, checkpoint=tmp_path / "a", **KW)
    ckpt = tmp_path / "b" / CHECKPOINT_NAME
    writes = {"n": 0}
    real = jio._write_all

    def second_write_crashes(fh, data):
        writes["n"] += 1
        if writes["n"] == 2:  # the checkpoint at step 20
            _crash_after_half(fh, data)
        real(fh, data)

    monkeypatch.setattr(jio, "_write_all", second_write_crashes)
    with pytest.raises(Crash):
        optim.place_roots(HELI, SPACE, GOAL, checkpoint=tmp_path / "b", **KW)
    monkeypatch.undo()
    # on disk: the complete checkpoint of step 10, and nothing else
    assert sorted(p.name for p in ckpt.parent.iterdir()) == [CHECKPOINT_NAME]
    meta, n_hist = _checkpoint_step(ckpt)
    assert meta["step"] == 10 and n_hist == 10
    resumed = optim.place_roots(HELI, SPACE, GOAL, checkpoint=tmp_path / "b", resume=True, **KW)
    np.testing.assert_array_equal(np.asarray(resumed.design.gains), np.asarray(whole.design.gains))
    for key in ("value", "grad_norm", "n_feasible", "n_trim_failed", "nonfinite"):
        np.testing.assert_array_equal(resumed.history[key], whole.history[key])
    assert resumed.objective == whole.objective
    assert _checkpoint_step(ckpt)[0]["step"] == whole.steps


def _checkpoint_step(path: Path) -> tuple[dict, int]:
    """The checkpoint's meta data and number of history rows (reading it all: not torn)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    return json.loads(str(arrays["meta"])), arrays["history_value"].shape[0]
