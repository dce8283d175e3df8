"""Reliability: validation at the boundary, reason codes inside jit, checked mode,
the optimiser's record of invalid points, float32 against float64, property-based tests.

Compile cost: the real model is compiled once per precision, as one ``jit(vmap)`` over a
fixed batch of :data:`BATCH` points (``_batched``), shared by the float32 comparison and the
hypothesis tests (each example is a whole batch of random helicopters and flights).
"""

from __future__ import annotations

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jaxheli
import optim
from jaxheli import validity as V
from jaxheli.model import PlausibilityWarning, plausibility_warnings
from jaxheli.pytree import replace

S = jaxheli.sweeps

HELI = jaxheli.presets.load("generic_hingeless")
PRESETS = {n: jaxheli.presets.load(n) for n in jaxheli.presets.names()}


def preset_dict(name="generic_hingeless") -> dict:
    d = PRESETS[name].to_dict()
    d.pop("name")
    return d


# --------------------------------------------------------------------------- boundary checks
@pytest.mark.parametrize(
    "edit, exc, words",
    [
        (lambda d: d["rotor"].update(radus=5.0), ValueError, ["rotor.radus", "allowed"]),
        (lambda d: d.pop("mass"), ValueError, ["missing section [mass]"]),
        (lambda d: d["rotor"].update(radius="5 m"), TypeError, ["rotor.radius", "'5 m'", "number"]),
        (lambda d: d["rotor"].update(radius=-1.0), ValueError, ["rotor.radius = -1", "> 0"]),
        (lambda d: d["mass"].update(mass=float("nan")), ValueError, ["mass.mass", "finite"]),
        (lambda d: d["rotor"].update(hinge_offset=0.5), ValueError, ["hinge_offset", "< 0.3"]),
        (lambda d: d.update(engine={}), ValueError, ["unknown section", "engine"]),
        (lambda d: d.update(rotor=3.0), TypeError, ["[rotor] must be a table"]),
    ],
)
def test_loader_refuses_bad_input_naming_field_value_and_range(edit, exc, words):
    d = preset_dict()
    edit(d)
    with pytest.raises(exc) as info:
        jaxheli.Helicopter.from_dict(d)
    for w in words:
        assert w in str(info.value)


def test_presets_load_without_plausibility_warnings():
    for name in jaxheli.presets.names():
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            jaxheli.presets.load(name)
        assert plausibility_warnings(PRESETS[name]) == []


@pytest.mark.parametrize(
    "edit, words",
    [
        # a radius in feet: 5.5 m -> 18 ft
        (
            lambda d: d["rotor"].update(radius=d["rotor"]["radius"] * 3.2808),
            ["rotor.radius", "feet"],
        ),
        # a rotor speed in rpm
        (lambda d: d["rotor"].update(omega=d["rotor"]["omega"] * 60 / (2 * np.pi)), ["rpm"]),
        # a hub stiffness of 1e12 N m/rad
        (lambda d: d["rotor"].update(hub_stiffness=1e12), ["rotor.hub_stiffness", "lambda_beta"]),
        # a CG offset in mm
        (lambda d: d["mass"].update(cg_x=120.0), ["mass.cg_x", "rotor radii"]),
        # an inertia in lb in^2 (x 3417)
        (lambda d: d["mass"].update(Iyy=d["mass"]["Iyy"] * 3417.0), ["mass.Iyy", "gyration"]),
    ],
)
def test_unit_mistakes_are_warned_about(tmp_path, edit, words):
    d = preset_dict()
    edit(d)
    h = jaxheli.Helicopter.from_dict(d, name="typo")
    path = tmp_path / "typo.toml"
    h.to_toml(path)
    with pytest.warns(PlausibilityWarning) as record:
        jaxheli.Helicopter.from_toml(path)
    text = " | ".join(str(r.message) for r in record)
    for w in words:
        assert w in text, text


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"speed": 200.0}, ["flight.speed = 200", "< 150"]),
        ({"density": 12.25}, ["flight.density", "< 1.6"]),
        ({"climb_angle": 30.0}, ["flight.climb_angle = 30", "<= 0.5"]),
        ({"speed": "fast"}, ["flight.speed", "'fast'"]),
    ],
)
def test_flight_refuses_bad_values(kw, words):
    with pytest.raises((ValueError, TypeError)) as info:
        jaxheli.Flight(**kw)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize(
    "spec, words",
    [
        ("rotor.hinge_offset:0:0.5", ["rotor.hinge_offset", "0:0.5", "< 0.3"]),
        ("rotor.radus:1:2", ["rotor.radus", "unknown path", "radius"]),
        ("tailplane.volume_ratio:-0.1:0.3", ["volume_ratio", ">= 0"]),
        ("rotor.lambda_beta:1:4", ["lambda_beta", "< 3"]),
    ],
)
def test_design_space_refuses_bounds_outside_the_allowed_range(spec, words):
    with pytest.raises(ValueError) as info:
        optim.DesignSpace(params=[spec])
    for w in words:
        assert w in str(info.value)
    optim.DesignSpace(params=["rotor.hinge_offset:0:0.3"])  # an open limit may be a bound


# --------------------------------------------------------------------------- reason codes
def test_point_code_flags_each_reason():
    tip = float(HELI.rotor.tip_speed)
    ok = {"roots": jnp.array([-1.0 + 0.5j, -0.2]), "converged": jnp.array(True)}
    assert int(V.point_code(HELI, jaxheli.Flight(speed=30.0), ok)) == 0
    bad_trim = dict(ok, converged=jnp.array(False))
    assert V.reason_names(V.point_code(HELI, jaxheli.Flight(speed=30.0), bad_trim)) == [
        "trim_failed"
    ]
    nan = dict(ok, x=jnp.array([1.0, jnp.nan]))
    assert V.reason_names(V.point_code(HELI, jaxheli.Flight(speed=30.0), nan)) == ["nonfinite"]
    fast = replace(jaxheli.Flight(), speed=jnp.asarray(0.6 * tip))
    assert V.reason_names(V.point_code(HELI, fast, ok)) == ["high_advance_ratio"]
    slow_rotor = jaxheli.with_params(HELI, {"rotor.omega": 0.5 * float(HELI.rotor.omega)})
    codes = V.reason_names(V.point_code(slow_rotor, fast, ok))
    assert codes == ["high_advance_ratio", "reversed_flow"]
    bound = float(HELI.rotor.lock_number(1.225) * HELI.rotor.omega / 16)
    stiff = dict(ok, roots=jnp.array([-1.1 * bound, -0.2]))
    assert V.reason_names(V.point_code(HELI, jaxheli.Flight(speed=30.0), stiff)) == [
        "flap_bandwidth"
    ]
    assert "flap regressing" in V.describe(V.FLAP_BANDWIDTH)
    assert V.describe(0) == "valid"


def toy(heli, flight):
    """Cheap: NaN above 70 m/s, unconverged at 50 to 60 m/s."""
    v = flight.speed
    val = jnp.where(v > 70.0, jnp.nan, v * heli.rotor.radius)
    return {"value": val, "converged": (v < 50.0) | (v > 60.0)}


@pytest.fixture(scope="module")
def toy_sweep():
    tip = float(HELI.rotor.tip_speed)
    speeds = np.array([0.0, 20.0, 55.0, 60.0, 75.0, 0.55 * tip, 0.45 * tip])
    return S.sweep(toy, HELI, {"mass.cg_x": [0.0, 0.1]}, speeds=speeds), speeds


def test_sweep_reports_reasons_counts_and_where(toy_sweep, tmp_path):
    res, speeds = toy_sweep
    tip = float(HELI.rotor.tip_speed)
    # per speed: valid, valid, trim, trim, NaN, NaN (> 70) + mu > 0.5, NaN (0.45 tip > 70)
    assert res.n_invalid == 2 * 5
    counts = res.reason_counts()
    assert counts == {
        "trim_failed": 2 * 2,
        "nonfinite": 2 * 3,
        "high_advance_ratio": 2 * 1,
        "reversed_flow": 0,
        "flap_bandwidth": 0,
        "parameter_out_of_range": 0,  # every leaf within its documented range
        "blade_stall": 0,  # the toy has no thrust output
    }
    assert res.info["reason_counts"] == counts and res.info["n_invalid"] == 10
    where = res.invalid_points("high_advance_ratio")
    np.testing.assert_allclose(where["speed"], [0.55 * tip] * 2)
    np.testing.assert_array_equal(where["index"], [[0, 5], [1, 5]])
    assert set(res.invalid_points()["speed"]) == {55.0, 60.0, 75.0, 0.55 * tip, 0.45 * tip}
    text = res.validity_summary()
    assert "10 of 14 points invalid" in text and "trim_failed: 4" in text
    assert "speed=55" in text
    np.testing.assert_array_equal(res.valid, res.reasons == 0)
    res.to_npz(tmp_path / "r.npz")
    back = S.SweepResult.from_npz(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.reasons, res.reasons)
    assert back.reason_counts() == counts
    with pytest.raises(ValueError, match="unknown reason"):
        res.invalid_points("bad")
    assert speeds.size == res.shape[1]


def test_checked_sweep_raises_at_the_first_invalid_point():
    with pytest.raises(V.InvalidPointError) as info:
        S.sweep(toy, HELI, {"mass.cg_x": [0.0, 0.1]}, speeds=[10.0, 55.0, 75.0], checked=True)
    msg = str(info.value)
    assert "point 1" in msg and "speed = 55" in msg and "mass.cg_x = 0" in msg
    assert "trim_failed" in msg
    ok = S.sweep(toy, HELI, {"mass.cg_x": [0.0, 0.1]}, speeds=[10.0, 20.0], checked=True)
    assert ok.n_invalid == 0


def test_checked_function_raises_inside_jit_and_vmap():
    f = V.checked(toy)
    assert float(f(HELI, jaxheli.Flight(speed=10.0))["value"]) == pytest.approx(
        10.0 * float(HELI.rotor.radius)
    )
    with pytest.raises(V.InvalidPointError, match="trim_failed"):
        f(HELI, jaxheli.Flight(speed=55.0))
    with pytest.raises(ValueError, match="nonfinite"):
        f(HELI, jaxheli.Flight(speed=75.0))
    fb = V.checked(toy, vmap=True)
    heli_b = jax.tree.map(lambda x: jnp.full((3,), x), HELI)
    out = fb(heli_b, jaxheli.Flight(speed=jnp.array([1.0, 2.0, 3.0])))
    assert out["value"].shape == (3,)
    with pytest.raises(V.InvalidPointError, match="trim_failed"):
        fb(heli_b, jaxheli.Flight(speed=jnp.array([1.0, 55.0, 3.0])))


def test_points_mode_takes_the_given_points():
    res = S.sweep(toy, HELI, {"mass.cg_x": [0.0, 0.1, 0.2], "speed": [10.0, 55.0, 20.0]},
                  mode="points")  # fmt: skip
    assert res.shape == (3,)
    np.testing.assert_array_equal(res.valid, [True, False, True])
    with pytest.raises(ValueError, match="one length"):
        S.sweep(toy, HELI, {"mass.cg_x": [0.0, 0.1], "speed": [1.0]}, mode="points")


# --------------------------------------------------------------------------- the optimiser
def test_optimiser_records_steps_at_failed_trims():
    """Gains only, at a speed where the trim fails (mu = 0.45): every step says so."""
    tip = float(HELI.rotor.tip_speed)
    goal = optim.Goal(speeds=[0.45 * tip], zeta_min=0.35, sigma_min=0.05)
    space = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}))
    res = optim.place_roots(HELI, space, goal, steps=6, check_every=3)
    assert not res.after.converged[0]
    h = res.history
    assert h["n_trim_failed"].shape == h["value"].shape
    bad = res.invalid_steps()
    assert bad["trim_failed"] == int(np.sum(h["active"])) and bad["trim_failed_points"] > 0
    assert "met a failed trim" in res.summary()
    assert res.to_dict()["invalid_steps"] == bad


# --------------------------------------------------------------------------- batched model
# The real model runs through ``sweep(longitudinal_roots, ...)`` with at most four swept leaves
# (so K = 4 columns and one 256-point chunk): the same compiled program as
# tests/test_sweep.py's longitudinal grid. Other presets and random base helicopters are
# renamed to the same name, so they share the program too (their leaves are arguments).
BATCH = 32
NAME = HELI.name


def _as_base(h):
    return replace(h, name=NAME)


#: Stated float32 tolerance on the presets' roots: |lambda32 - lambda64| <= ROOT_RTOL32
#: max(|lambda64|, 0.05 1/s) (docs/PRECISION.md).
ROOT_RTOL32 = 1e-3


def _match(a, b):
    """Largest |a_i - b_pi(i)| / max(|a_i|, 0.05) over a greedy matching of each row."""
    worst = 0.0
    for ra, rb in zip(a, b, strict=True):
        rb = list(rb)
        for x in ra:
            j = int(np.argmin([abs(x - y) for y in rb]))
            worst = max(worst, abs(x - rb.pop(j)) / max(abs(x), 0.05))
    return worst


def test_float32_agrees_with_float64_on_the_presets():
    """Each preset from hover to mu = 0.35: the same points valid, the roots within
    ROOT_RTOL32, float32 trim residuals below the float32 tolerance."""
    for name, h in PRESETS.items():
        speeds = np.array([0.0, 0.1, 0.2, 0.35]) * float(h.rotor.tip_speed)
        r64 = S.sweep(jaxheli.pipelines.longitudinal_roots, _as_base(h), speeds=speeds)
        with jax.enable_x64(False):
            r32 = S.sweep(jaxheli.pipelines.longitudinal_roots, _as_base(h), speeds=speeds)
        assert r32["roots"].dtype == np.complex64 and r64["roots"].dtype == np.complex128
        assert r64.n_invalid == 0 and r32.n_invalid == 0, (name, r32.reason_counts())
        err = _match(r64["roots"], r32["roots"])
        assert err < ROOT_RTOL32, (name, err)


@st.composite
def random_points(draw):
    """A random valid base helicopter and flight (variations of the generic hingeless preset:
    mass, rotor speed, fuselage pitch moment, density, climb angle) and BATCH random points
    (lambda_beta, tailplane volume ratio, CG, speed up to mu = 0.6, so that some points are
    outside the model)."""
    f = st.floats
    base = jaxheli.with_params(
        HELI,
        {
            "mass.mass": float(HELI.mass.mass) * draw(f(0.7, 1.3)),
            "rotor.omega": float(HELI.rotor.omega) * draw(f(0.85, 1.15)),
            "fuselage.pitch_moment_volume": draw(f(0.0, 4.0)),
        },
    )
    flight = jaxheli.Flight(climb_angle=draw(f(-0.1, 0.1)), density=draw(f(0.8, 1.3)))
    tip = float(base.rotor.tip_speed)

    def column(lo, hi):
        return np.array(draw(st.lists(f(lo, hi), min_size=BATCH, max_size=BATCH)))

    params = {
        "rotor.lambda_beta": column(1.0, 1.3),
        "tailplane.volume_ratio": column(0.0, 0.3),
        "mass.cg_x": column(-0.3, 0.3),
        "speed": column(-10.0, min(0.6 * tip, 149.0)),
    }
    return base, flight, params


_PROPERTY_STATS = {"points": 0, "flagged": 0}


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_points())
def test_random_valid_points_are_finite_or_flagged(case):
    base, flight, params = case
    res = S.sweep(
        jaxheli.pipelines.longitudinal_roots, _as_base(base), params, mode="points", flight=flight
    )
    assert res.shape == (BATCH,)
    assert res["A"].shape == (BATCH, 4, 4) and res["B"].shape == (BATCH, 4, 2)
    assert res["roots"].shape == (BATCH, 4)
    code = res.reasons
    for i in range(BATCH):
        finite = all(np.all(np.isfinite(res[k][i])) for k in ("A", "B", "roots", "roots_hat"))
        # every point is either clean (finite, converged) or carries a reason
        if code[i] == 0:
            assert finite and res["converged"][i]
        else:
            assert V.reason_names(code[i])
        assert finite or code[i] & V.NONFINITE
        assert res["converged"][i] or code[i] & V.TRIM_FAILED
        mu = abs(params["speed"][i]) / float(base.rotor.tip_speed)
        assert bool(code[i] & V.HIGH_ADVANCE_RATIO) == (mu > V.MU_MAX)
    _PROPERTY_STATS["points"] += BATCH
    _PROPERTY_STATS["flagged"] += int(np.count_nonzero(code))


def test_results_without_codes_count_their_invalid_points_as_unknown():
    """A SweepResult built by hand (or read from a file written before reason codes)."""
    r = S.SweepResult(
        ("point",), {"x": np.arange(3.0)}, {"v": np.zeros(3)}, np.array([1, 0, 1], bool), "random"
    )
    assert r.n_invalid == 1 and r.reason_counts()["unknown"] == 1
    assert r.reason_counts()["trim_failed"] == 0
    assert "1 of 3 points invalid" in r.validity_summary()
