"""Resuming from a checkpoint that cannot be used: one-line errors naming the file.

``place_roots(..., checkpoint=DIR, resume=True)`` reads ``DIR/checkpoint.npz``. A truncated,
empty, foreign or random file, or one holding NaN where the resumed run would use it, raises
:class:`optim.CheckpointError` (a ``ValueError``) whose one-line message names the file and
what is wrong; no file at all starts a fresh run with a :class:`optim.CheckpointWarning`.
Settings given both in ``config=`` and as keyword arguments must agree.

One tiny problem throughout (gains only at one speed, one start, a few steps: the model is
computed once and the step is cheap to compile), the same as ``tests/test_optim.py``'s
``ONE_SPEED`` single-start runs; its checkpoint is written once per module.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

import jaxheli
import optim
from optim.solver import CHECKPOINT_NAME

HELI = jaxheli.presets.load("generic_hingeless")
SPACE = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}))
GOAL = optim.Goal.from_knots([60.0], zeta_min=0.35, sigma_min=0.05)
RUN = dict(steps=6, checkpoint_every=2, check_every=2)


class Stop(Exception):
    pass


def _stop(progress):
    raise Stop


@pytest.fixture(scope="module")
def good_checkpoint(tmp_path_factory) -> bytes:
    """The bytes of a checkpoint written at step 2 of 6 (the start still running)."""
    d = tmp_path_factory.mktemp("good")
    with pytest.raises(Stop):
        optim.place_roots(HELI, SPACE, GOAL, checkpoint=d, progress=_stop, **RUN)
    return (d / CHECKPOINT_NAME).read_bytes()


def _resume(folder):
    return optim.place_roots(HELI, SPACE, GOAL, checkpoint=folder, resume=True, **RUN)


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _with_nan_design(data: bytes) -> bytes:
    """The checkpoint with one NaN in the running start's current gains (``state_0001``,
    the second leaf of the design)."""
    with np.load(io.BytesIO(data)) as z:
        arrays = {k: z[k] for k in z.files}
    gains = arrays["state_0001"].copy()
    assert gains.dtype.kind == "f" and gains.size
    gains.flat[0] = np.nan
    arrays["state_0001"] = gains
    return _npz(**arrays)


CASES = {
    "truncated": (lambda good: good[: len(good) // 2], "truncated or damaged"),
    "empty": (lambda good: b"", "is empty"),
    "foreign npz": (lambda good: _npz(x=np.arange(3.0)), "not a place_roots checkpoint"),
    "random bytes": (lambda good: np.random.default_rng(0).bytes(4096), "not an .npz"),
}


def _assert_refused(folder, what):
    path = folder / CHECKPOINT_NAME
    with pytest.raises(optim.CheckpointError, match=what) as info:
        _resume(folder)
    message = str(info.value)
    assert isinstance(info.value, ValueError)
    assert str(path) in message
    assert "\n" not in message


@pytest.mark.parametrize("case", list(CASES))
def test_unusable_checkpoint_is_a_one_line_error_naming_the_file(case, good_checkpoint, tmp_path):
    make, what = CASES[case]
    (tmp_path / CHECKPOINT_NAME).write_bytes(make(good_checkpoint))
    _assert_refused(tmp_path, what)


def test_checkpoint_with_a_nan_leaf_is_refused(good_checkpoint, tmp_path):
    """The same checkpoint resumes without the NaN."""
    path = tmp_path / CHECKPOINT_NAME
    path.write_bytes(good_checkpoint)
    assert _resume(tmp_path).steps == RUN["steps"]
    path.write_bytes(_with_nan_design(good_checkpoint))
    _assert_refused(tmp_path, r"NaN in state\.design\.gains \(start 0\)")


def test_resume_without_a_checkpoint_warns_and_starts_fresh(tmp_path):
    path = tmp_path / CHECKPOINT_NAME
    with pytest.warns(optim.CheckpointWarning, match="starting a fresh run") as record:
        result = _resume(tmp_path)
    assert any(str(path) in str(w.message) for w in record)
    assert result.steps == RUN["steps"]
    assert path.exists()  # and it writes one


def test_a_setting_given_both_in_config_and_as_keyword_must_agree():
    conflicts = [
        ({"optimizer": "lbfgs"}, optim.SolverConfig()),
        ({"jacobian": "reverse"}, optim.SolverConfig(jacobian="forward")),
        ({"optimizer": "adam"}, optim.SolverConfig(optimizer="lbfgs")),
    ]
    for given, config in conflicts:
        ((key, value),) = given.items()
        with pytest.raises(ValueError, match=f"{key}={value!r}.*config.{key}=") as info:
            optim.place_roots(HELI, SPACE, GOAL, config=config, steps=1, **given)
        assert repr(getattr(config, key)) in str(info.value)
    config = optim.SolverConfig(optimizer="adam", jacobian="forward")
    result = optim.place_roots(
        HELI, SPACE, GOAL, config=config, optimizer="adam", jacobian="forward", steps=1
    )
    assert result.config == config
