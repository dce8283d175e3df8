"""UH-60A hover and 20 kt derivatives against GENHEL; Bo 105 hover trim against CR-3144.

Issue 7, deliverable 4. UH-60A: ../shared/reference/uh60a.md (Howlett, NASA CR-166309,
GENHEL, body axes, per unit mass / per unit inertia), second-hand: the file's own guidance is
a 10-25% check; we use 25% and leave out the flagged hover Mu and Mq. The model's values are
``body_derivatives`` at the full trim (body axes, already the reference's axes), divided by m
and by the body inertias. Hover lateral Lp, Nr, Yv, Nv are in tests/test_lateral.py.

Values outside 25% are marked ``xfail(strict=True)`` with the numbers and the reason (they
fail the 25% check; the mark turns into a failure if the model ever agrees).
"""

import numpy as np
import pytest
from _validation_common import body_derivatives, flight, load, trim

import jaxheli

REL = 0.25
# (name, speed in kt, published, model attribute) ; published from uh60a.md.
PUBLISHED = {
    ("Xu", 0.5): -0.0150,
    ("Zw", 0.5): -0.2748,
    ("Xu", 20.0): 0.018,
    ("Zw", 20.0): -0.348,
    ("Mu", 20.0): 0.0299,
    ("Mq", 20.0): -1.03,
}
OUTSIDE = {
    ("Xu", 0.5): "model -0.0198 vs -0.0150 (32% larger magnitude): quasi-static flapping"
    " with uniform inflow gives the full flap-back drag; GENHEL's dynamic inflow and fuselage"
    " data reduce it",
    ("Xu", 20.0): "model -0.017 vs +0.018 (sign): the stabilator's lift in the skewed wake is"
    " normal to the body x axis and changes Xu little; GENHEL's positive Xu comes with its"
    " fuselage in the wake, its inflow transition and a nose-up trim attitude (its CG aft of"
    " the shaft), which the preset does not have; with the hub moved to give the published"
    " hover pitch, Xu rises to -0.004 and keeps its sign (docs/VALIDATION.md)",
    ("Mq", 20.0): "model -0.59 vs -1.03 (-43%): the blade-element in-plane force under a pitch"
    " rate halves the thrust-times-hub-height part of Mq against a rotor force normal to the"
    " tip-path plane (tests/test_derivatives.py); an assumed stabilator; the wake moves with the"
    " rotor's inflow, not with the pitch rate, so it adds no pitch damping",
}


def _model(name, knots):
    heli = load("uh60a")
    fl = flight(knots * jaxheli.KNOT)
    t = trim(heli, fl, lateral=True)
    assert bool(t.converged)
    d = body_derivatives(heli, fl, t)
    m, J = float(heli.mass.mass), np.asarray(d.J)
    F, Mo = np.asarray(d.F) / m, np.asarray(d.Mo)
    return {
        "Xu": F[0, 0],
        "Zw": F[2, 2],
        "Mu": Mo[1, 0] / J[1, 1],
        "Mq": Mo[1, 4] / J[1, 1],
    }[name]


def _params():
    for key in PUBLISHED:
        marks = [pytest.mark.xfail(strict=True, reason=OUTSIDE[key])] if key in OUTSIDE else []
        yield pytest.param(*key, marks=marks, id=f"{key[0]}-{key[1]}kt")


@pytest.mark.parametrize("name, knots", list(_params()))
def test_uh60a_derivative_against_genhel(name, knots):
    want = PUBLISHED[(name, knots)]
    assert _model(name, knots) == pytest.approx(want, rel=REL)


def test_bo105_hover_trim_against_cr3144_case29():
    """CR-3144 case 29 (bo105_config.md): collective 14.32 deg, TR collective 10.17 deg,
    Theta 2.64 deg, Phi -2.97 deg. The preset assumes lambda_beta 1.12, hub height 0.97 m,
    fin, tail-rotor solidity 0.12 and arm 6.0 m, fuselage moments (see bo105.toml).

    Collective: we compare the root collective ``theta0``. At 0.75 R momentum + blade element
    give ~8 deg for C_T/s = 0.067 (6 C_T/(s a) + 1.5 lambda_i); 14.3 deg at 0.75 R would need
    about twice the weight, so CR-3144's 14.32 deg must be the root (or control) value. Angles
    to 1 deg (pitch and bank are small, so a relative tolerance would be meaningless), the
    collectives to 25% (second-hand data, assumed tail-rotor geometry). Pitch attitude is also
    checked in tests/test_lateral.py; it is repeated here to keep case 29 together."""
    t = trim(load("bo105"), flight(0.0), lateral=True)
    assert bool(t.converged)
    assert np.degrees(float(t.theta0)) == pytest.approx(14.32, rel=REL)
    assert np.degrees(float(t.theta0_75)) != pytest.approx(14.32, rel=REL)
    assert np.degrees(float(t.theta_t)) == pytest.approx(10.17, rel=REL)
    assert np.degrees(float(t.pitch_attitude)) == pytest.approx(2.64, abs=1.0)
    assert np.degrees(float(t.bank_angle)) == pytest.approx(-2.97, abs=1.0)


def test_validation_document_is_up_to_date():
    """docs/VALIDATION.md's tables are what tools/make_validation.py computes now (rerun it
    after a physics change: ``python tools/make_validation.py``)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location(
        "make_validation", root / "tools/make_validation.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    committed = (root / "docs/VALIDATION.md").read_text().split("## Figures")[0]
    assert mod.build(None).strip() == committed.strip()
