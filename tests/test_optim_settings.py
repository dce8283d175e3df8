"""optim's settings objects (Solver, Stopping, Checkpointing), any optax transformation as the
optimiser, bounded caches, Design as a jaxheli.pytree part, and the summary's validity column
and units. One small helicopter run (gains only, one speed) is shared by the tests."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import optax
import pytest

import jaxheli
import optim
from jaxheli.validity import HIGH_ADVANCE_RATIO
from optim.settings import resolve

HELI = jaxheli.presets.load("generic_hingeless")
SPACE = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}))
GOAL = optim.Goal.from_knots([60.0], zeta_min=0.35, sigma_min=0.05)
# steps of at most 1e-3 raw units: plain gradient descent that cannot overshoot
SGD = optax.chain(optax.clip_by_global_norm(1.0), optax.sgd(1e-3))


@pytest.fixture(scope="module")
def sgd_run():
    return optim.place_roots(HELI, SPACE, GOAL, optimizer=SGD, steps=4, check_every=2)


def test_keywords_fill_the_settings_objects():
    solver, stopping, ckpt = resolve(
        steps=7, learning_rate=0.1, ftol=0.0, patience=3, checkpoint="d", checkpoint_every=2
    )
    assert (solver.steps, solver.learning_rate, solver.optimizer) == (7, 0.1, "adam")
    assert (stopping.ftol, stopping.patience, stopping.gtol) == (0.0, 3, 1e-8)
    assert (ckpt.directory, ckpt.every, ckpt.resume) == ("d", 2, False)
    # a static config leaves the traced settings to the keywords
    solver, _, _ = resolve(config=optim.SolverConfig(optimizer="lbfgs"), steps=5)
    assert (solver.optimizer, solver.steps) == ("lbfgs", 5)
    assert solver.static() == optim.SolverConfig(optimizer="lbfgs")


def test_a_setting_given_twice_is_a_clear_error():
    with pytest.raises(ValueError, match=r"steps=5 against solver.steps=7"):
        resolve(optim.Solver(steps=7), steps=5)
    with pytest.raises(ValueError, match=r"ftol=0.1 against stopping.ftol=0.2"):
        resolve(stopping=optim.Stopping(ftol=0.2), ftol=0.1)
    with pytest.raises(ValueError, match=r"checkpoint='b' against checkpointing.directory='a'"):
        resolve(checkpointing=optim.Checkpointing("a"), checkpoint="b")
    with pytest.raises(ValueError, match="solver= or config="):
        resolve(optim.Solver(), config=optim.SolverConfig())
    with pytest.raises(TypeError, match="unexpected keyword"):
        resolve(stepz=3)
    with pytest.raises(ValueError, match="resume=True needs checkpoint=DIR"):
        resolve(resume=True)
    with pytest.raises(ValueError, match="steps must be at least 1"):
        optim.Solver(steps=0)
    with pytest.raises(TypeError, match="GradientTransformation"):
        optim.Solver(optimizer=3)
    # equal values given twice are one setting
    solver, _, _ = resolve(optim.Solver(steps=7), steps=7)
    assert solver.steps == 7


def test_any_optax_transformation_drives_the_helicopter_solver(sgd_run):
    res = sgd_run
    assert res.config.optimizer is SGD and res.config.to_dict()["optimizer"] == "optax"
    assert res.steps == 4 and np.isfinite(res.objective)
    value = np.asarray(res.history["value"])[:, 0]
    assert np.all(np.diff(value) < 0)  # small gradient steps lower the objective
    assert res.to_json()  # a transformation object is described by kind, not serialised


def test_summary_names_validity_and_units(sgd_run):
    text = sgd_run.summary()
    assert "validity" in text and " valid " in text
    assert "B1/theta = " in text and "rad/rad" in text and "rad/(rad/s)" in text
    invalid = dataclasses.replace(sgd_run.after, validity=np.array([HIGH_ADVANCE_RATIO]))
    table = invalid.table()
    assert "high_advance_ratio" in table and " yes " not in table
    bad = dataclasses.replace(sgd_run, after=invalid)
    assert "invalid by jaxheli.validity: 60 kt (high_advance_ratio)" in bad.summary()


def test_units_of_design_values():
    space = optim.DesignSpace(
        params=[
            optim.Param("rotor.hub_stiffness", 2e4, 6e5, "log"),
            optim.Param("tailplane.volume_ratio", 0.02, 0.5),
        ],
        gains=optim.Gains({"B1": ("u", "theta", "q")}),
    )
    assert space.param_units == ("N m/rad", "-")
    assert space.gain_units == ("rad/(m/s)", "rad/(rad/s)", "rad/rad")


def test_design_is_a_pytree_part_and_caches_are_bounded():
    d = SPACE.init(HELI)
    paths = [jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_flatten_with_path(d)[0]]
    assert paths == [".params", ".gains"]
    with pytest.raises(ValueError, match="must be finite"):
        optim.Design(SPACE, d.params, d.gains * np.nan)
    from optim import plant, solver

    for fn in (solver._compiled, solver._points_fn, solver._evaluate_fn, plant._compiled):
        assert fn.cache_info().maxsize is not None


def test_a_helicopter_needs_a_goal():
    with pytest.raises(TypeError, match="optim.Goal"):
        optim.place_roots(HELI, SPACE, optim.SpectralAbscissa())
