"""A sweep over two processes (``jax.distributed`` on localhost, Gloo collectives, two host
devices each: four devices over two "hosts") gives the single-process result."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _multihost_case import CASE

import jaxheli

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_two_process_sweep_equals_one_process(tmp_path):
    port = str(_free_port())
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    env.pop("XLA_FLAGS", None)
    outs = [tmp_path / f"p{i}.npy" for i in range(2)]
    procs = [
        subprocess.Popen(
            [sys.executable, str(ROOT / "tests/_multihost_worker.py"), str(i), port, str(outs[i])],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for i in range(2)
    ]
    logs = []
    for p in procs:
        try:
            logs.append(p.communicate(timeout=240)[0])
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            pytest.fail("two-process sweep timed out")
    if any(p.returncode for p in procs):
        if any("gloo" in log.lower() and "not" in log.lower() for log in logs):
            pytest.skip("this jaxlib has no Gloo CPU collectives")
        pytest.fail("two-process sweep failed:\n" + "\n".join(log[-3000:] for log in logs))
    r = jaxheli.sweep(CASE.fn, jaxheli.presets.load(CASE.preset), CASE.params, CASE.speeds)
    want = r.values["loads"]
    for out in outs:
        np.testing.assert_allclose(np.load(out), want, rtol=1e-12, atol=1e-14)
