"""jaxheli: differentiable helicopter flight stability (Bramwell, *Helicopter Dynamics*, ch. 5).

From a helicopter's description to its stability roots in ``jax.numpy``::

    import jaxheli
    heli = jaxheli.presets.load("generic_hingeless")
    model = jaxheli.longitudinal(heli, jaxheli.Flight(speed=40.0))
    jaxheli.roots(model.A)

The packages follow Bramwell's order: :mod:`jaxheli.model` (the helicopter and its physics),
:mod:`jaxheli.linear` (trim, derivatives, state-space models), :mod:`jaxheli.eig` (roots and
what designers read from them), :mod:`jaxheli.sweeps`; beside them :mod:`jaxheli.modes`,
:mod:`jaxheli.objectives`, :mod:`jaxheli.validity`, :mod:`jaxheli.pipelines`,
:mod:`jaxheli.plot` (matplotlib), :mod:`jaxheli.cli`. The names below are the ones most work
needs; each package lists the rest.
"""

import sys as _sys

if _sys.version_info < (3, 12):  # noqa: UP036 - first, so older Pythons get this line
    raise ImportError(f"jaxheli needs Python 3.12 or newer, this is {_sys.version.split()[0]}")

from jaxheli import control as control
from jaxheli import eig as eig
from jaxheli import handling as handling
from jaxheli import io as io
from jaxheli import linear as linear
from jaxheli import model as model
from jaxheli import modes as modes
from jaxheli import objectives as objectives
from jaxheli import pipelines as pipelines
from jaxheli import presets as presets
from jaxheli import pytree as pytree
from jaxheli import responses as responses
from jaxheli import sweeps as sweeps
from jaxheli import validity as validity
from jaxheli._compile import enable_compilation_cache as enable_compilation_cache
from jaxheli._compile import source_hash as source_hash
from jaxheli._compile import stored_program as stored_program
from jaxheli.eig import characteristic_polynomial as characteristic_polynomial
from jaxheli.eig import damp as damp
from jaxheli.eig import damp_table as damp_table
from jaxheli.eig import damping_ratio as damping_ratio
from jaxheli.eig import natural_frequency as natural_frequency
from jaxheli.eig import period as period
from jaxheli.eig import polynomial_roots as polynomial_roots
from jaxheli.eig import roots as roots
from jaxheli.eig import spectral_abscissa as spectral_abscissa
from jaxheli.eig import time_to_double as time_to_double
from jaxheli.eig import time_to_half as time_to_half
from jaxheli.linear import BodyDerivatives as BodyDerivatives
from jaxheli.linear import CoupledModel as CoupledModel
from jaxheli.linear import FlappingModel as FlappingModel
from jaxheli.linear import LateralDerivatives as LateralDerivatives
from jaxheli.linear import LateralModel as LateralModel
from jaxheli.linear import LateralNondimensional as LateralNondimensional
from jaxheli.linear import LinearModel as LinearModel
from jaxheli.linear import LongitudinalDerivatives as LongitudinalDerivatives
from jaxheli.linear import NondimensionalDerivatives as NondimensionalDerivatives
from jaxheli.linear import Trim as Trim
from jaxheli.linear import body_derivatives as body_derivatives
from jaxheli.linear import coupled as coupled
from jaxheli.linear import coupled_with_flapping as coupled_with_flapping
from jaxheli.linear import derivatives as derivatives
from jaxheli.linear import hover_cubic as hover_cubic
from jaxheli.linear import lateral as lateral
from jaxheli.linear import lateral_derivatives as lateral_derivatives
from jaxheli.linear import lateral_nondimensional as lateral_nondimensional
from jaxheli.linear import longitudinal as longitudinal
from jaxheli.linear import nondimensional as nondimensional
from jaxheli.linear import trim as trim
from jaxheli.linear import trim_tolerance as trim_tolerance
from jaxheli.model import KNOT as KNOT
from jaxheli.model import Fin as Fin
from jaxheli.model import Flight as Flight
from jaxheli.model import Fuselage as Fuselage
from jaxheli.model import G as G
from jaxheli.model import Helicopter as Helicopter
from jaxheli.model import Mass as Mass
from jaxheli.model import PlausibilityWarning as PlausibilityWarning
from jaxheli.model import Rotor as Rotor
from jaxheli.model import RotorLoads as RotorLoads
from jaxheli.model import Tailplane as Tailplane
from jaxheli.model import TailRotor as TailRotor
from jaxheli.model import body_loads as body_loads
from jaxheli.model import get_param as get_param
from jaxheli.model import hover_flap_modes as hover_flap_modes
from jaxheli.model import rotate_derivatives as rotate_derivatives
from jaxheli.model import rotor_loads as rotor_loads
from jaxheli.model import wind_axes_inertia as wind_axes_inertia
from jaxheli.model import wind_loads as wind_loads
from jaxheli.model import with_params as with_params
from jaxheli.sweeps import SweepResult as SweepResult
from jaxheli.sweeps import sweep as sweep
from jaxheli.validity import InvalidPointError as InvalidPointError

__version__ = "0.1.0"

__all__ = [
    "G",
    "KNOT",
    "BodyDerivatives",
    "CoupledModel",
    "Fin",
    "FlappingModel",
    "Flight",
    "Fuselage",
    "Helicopter",
    "InvalidPointError",
    "LateralDerivatives",
    "LateralModel",
    "LateralNondimensional",
    "LinearModel",
    "LongitudinalDerivatives",
    "Mass",
    "NondimensionalDerivatives",
    "PlausibilityWarning",
    "Rotor",
    "RotorLoads",
    "SweepResult",
    "TailRotor",
    "Tailplane",
    "Trim",
    "body_derivatives",
    "body_loads",
    "characteristic_polynomial",
    "control",
    "coupled",
    "coupled_with_flapping",
    "damp",
    "damp_table",
    "damping_ratio",
    "derivatives",
    "eig",
    "enable_compilation_cache",
    "handling",
    "get_param",
    "hover_cubic",
    "hover_flap_modes",
    "io",
    "lateral",
    "lateral_derivatives",
    "lateral_nondimensional",
    "linear",
    "longitudinal",
    "model",
    "modes",
    "natural_frequency",
    "nondimensional",
    "objectives",
    "period",
    "pipelines",
    "polynomial_roots",
    "presets",
    "pytree",
    "responses",
    "rotate_derivatives",
    "roots",
    "rotor_loads",
    "source_hash",
    "spectral_abscissa",
    "stored_program",
    "sweep",
    "sweeps",
    "time_to_double",
    "time_to_half",
    "trim",
    "trim_tolerance",
    "validity",
    "wind_axes_inertia",
    "wind_loads",
    "with_params",
]


def __getattr__(name: str):
    # jaxheli.plot needs matplotlib (the ``plot`` extra): imported on first use, not with jaxheli
    if name == "plot":
        import importlib

        return importlib.import_module("jaxheli.plot")
    raise AttributeError(f"module 'jaxheli' has no attribute {name!r}")
