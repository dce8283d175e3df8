"""UH-60A against GENHEL with Pitt-Peters inflow (rotor.inflow = "pitt_peters", MODEL.md 4b).

The same data as test_uh60a.py (../shared/reference/uh60a.md, second-hand, a 25% check),
body axes, per unit mass / body inertia. Targets: at 20 kt Xu of GENHEL's sign and Mu, Mq
within 25%; at 0.5 kt no derivative further from GENHEL than with uniform inflow (2% of the
published value as slack). Misses are ``xfail(strict=True)`` with the numbers and the reason.
"""

import numpy as np
import pytest
from _validation_common import body_derivatives, flight, load, trim

import jaxheli
from jaxheli.pytree import replace

REL = 0.25
HOVER = {"Xu": -0.0150, "Zw": -0.2748, "Lp": -3.3484, "Nr": -0.2879, "Yv": -0.0465, "Nv": 0.0266}
AT_20KT = {"Mu": 0.0299, "Mq": -1.03}


def _derivatives(inflow, knots):
    heli = load("uh60a")
    heli = replace(heli, rotor=replace(heli.rotor, inflow=inflow))
    fl = flight(knots * jaxheli.KNOT)
    t = trim(heli, fl, lateral=True)
    assert bool(t.converged)
    d = body_derivatives(heli, fl, t)
    return {k: float(v) for k, v in d.named(primed=False).items()}


_cache = {}


def _get(inflow, knots):
    if (inflow, knots) not in _cache:
        _cache[(inflow, knots)] = _derivatives(inflow, knots)
    return _cache[(inflow, knots)]


WORSE = {
    "Xu": "Pitt-Peters -0.0215 vs uniform -0.0198 (GENHEL -0.0150): the fore-aft inflow"
    " gradient adds flap-back with speed at hover",
    "Lp": "Pitt-Peters -4.34 vs uniform -2.83 (GENHEL -3.35): the moment feedback lowers the"
    " effective Lock number by 1/(1 + a s/(16 lambda_0)) = 1/1.55, so the disc lags the shaft"
    " more and the hub transmits more roll damping (MODEL.md 4b)",
}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            n, marks=[pytest.mark.xfail(strict=True, reason=WORSE[n])] if n in WORSE else []
        )
        for n in HOVER
    ],
)
def test_hover_no_worse_than_uniform_inflow(name):
    want = HOVER[name]
    pp, uniform = _get("pitt_peters", 0.5)[name], _get("uniform", 0.5)[name]
    assert abs(pp - want) <= abs(uniform - want) + 0.02 * abs(want), (pp, uniform, want)


@pytest.mark.xfail(
    strict=True,
    reason="Pitt-Peters Xu -0.019 at 20 kt (uniform -0.017, GENHEL +0.018): neither the"
    " quasi-static inflow nor the stabilator in the skewed wake (a force normal to the body x"
    " axis) gives the sign; GENHEL's comes with its fuselage in the wake and its trim attitude"
    " (the hub moved to give the published hover pitch: -0.005, docs/VALIDATION.md)",
)
def test_20kt_xu_has_genhel_sign():
    assert _get("pitt_peters", 20.0)["Xu"] > 0.0


@pytest.mark.parametrize(
    "name",
    [
        "Mu",
        "Mq",
    ],
)
def test_20kt_against_genhel(name):
    assert _get("pitt_peters", 20.0)[name] == pytest.approx(AT_20KT[name], rel=REL)


def test_pitt_peters_gives_hover_lu_and_mv_of_the_estimate_sign():
    """MODEL.md 4b: the skewed wake's fore-aft gradient makes Lu, Mv positive (anticlockwise
    rotor), several times the uniform inflow's."""
    pp, uniform = _get("pitt_peters", 0.5), _get("uniform", 0.5)
    assert pp["Lu"] > 0.0 and pp["Mv"] > 0.0
    assert pp["Lu"] > 3.0 * abs(uniform["Lu"]) and pp["Mv"] > 1.5 * abs(uniform["Mv"])
    assert np.isfinite(pp["Lv"]) and np.isfinite(pp["Mu"])
