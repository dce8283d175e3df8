"""jaxheli: differentiable helicopter flight stability (Bramwell, *Helicopter Dynamics*, ch. 5).

From a helicopter's description to its stability roots in ``jax.numpy``::

    import jaxheli
    heli = jaxheli.presets.load("generic_hingeless")
    model = jaxheli.longitudinal(heli, jaxheli.Flight(speed=40.0))
    jaxheli.roots(model.A)
"""

from jaxheli import modes, objectives, presets, validity
from jaxheli.derivatives import (
    BodyDerivatives,
    LateralDerivatives,
    LateralNondimensional,
    LongitudinalDerivatives,
    NondimensionalDerivatives,
    body_derivatives,
    derivatives,
    lateral_derivatives,
    lateral_nondimensional,
    nondimensional,
    rotate_derivatives,
    wind_axes_inertia,
)
from jaxheli.flap_dynamics import FlappingModel, coupled_with_flapping, hover_flap_modes
from jaxheli.flight import KNOT, Flight
from jaxheli.forces import body_loads, wind_loads
from jaxheli.helicopter import (
    Fin,
    Fuselage,
    G,
    Helicopter,
    Mass,
    Rotor,
    Tailplane,
    TailRotor,
    get_param,
    with_params,
)
from jaxheli.roots import (
    characteristic_polynomial,
    damp,
    damp_table,
    damping_ratio,
    natural_frequency,
    period,
    polynomial_roots,
    roots,
    spectral_abscissa,
    time_to_double,
    time_to_half,
)
from jaxheli.rotor import RotorLoads, rotor_loads
from jaxheli.statespace import (
    CoupledModel,
    LateralModel,
    LinearModel,
    coupled,
    hover_cubic,
    lateral,
    longitudinal,
)
from jaxheli.sweep import SweepResult, sweep
from jaxheli.trim import Trim, trim
from jaxheli.validity import InvalidPointError

__version__ = "0.1.0"

__all__ = [
    "SweepResult",
    "sweep",
    "FlappingModel",
    "coupled_with_flapping",
    "hover_flap_modes",
    "BodyDerivatives",
    "CoupledModel",
    "LateralDerivatives",
    "LateralModel",
    "LateralNondimensional",
    "body_derivatives",
    "coupled",
    "lateral",
    "lateral_derivatives",
    "lateral_nondimensional",
    "rotate_derivatives",
    "wind_axes_inertia",
    "G",
    "KNOT",
    "Fin",
    "Flight",
    "Fuselage",
    "Helicopter",
    "LinearModel",
    "LongitudinalDerivatives",
    "Mass",
    "NondimensionalDerivatives",
    "Rotor",
    "RotorLoads",
    "TailRotor",
    "Tailplane",
    "Trim",
    "body_loads",
    "characteristic_polynomial",
    "damp",
    "damp_table",
    "damping_ratio",
    "derivatives",
    "get_param",
    "hover_cubic",
    "longitudinal",
    "natural_frequency",
    "nondimensional",
    "period",
    "polynomial_roots",
    "presets",
    "modes",
    "objectives",
    "validity",
    "InvalidPointError",
    "spectral_abscissa",
    "roots",
    "rotor_loads",
    "time_to_double",
    "time_to_half",
    "trim",
    "with_params",
    "wind_loads",
]


def __getattr__(name: str):
    # jaxheli.plot needs matplotlib (the ``plot`` extra): imported on first use, not with jaxheli
    if name == "plot":
        import importlib

        return importlib.import_module("jaxheli.plot")
    raise AttributeError(f"module 'jaxheli' has no attribute {name!r}")
