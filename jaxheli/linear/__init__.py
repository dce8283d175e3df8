"""The linearisation: trim, stability and control derivatives (automatic differentiation of
the force model), and the longitudinal, lateral and coupled state-space models (Bramwell ch. 5,
MODEL.md 2-3, 6)."""

from jaxheli._compile import FOR_TIME_TO_ANSWER, self_compiling
from jaxheli.linear import _trimmed
from jaxheli.linear._coupled import COUPLED_INPUTS as COUPLED_INPUTS
from jaxheli.linear._coupled import COUPLED_STATES as COUPLED_STATES
from jaxheli.linear._coupled import INFLOW_STATES as INFLOW_STATES
from jaxheli.linear._coupled import CoupledModel as CoupledModel
from jaxheli.linear._coupled import FlappingModel as FlappingModel
from jaxheli.linear._coupled import InflowModel as InflowModel
from jaxheli.linear._coupled import coupled as coupled
from jaxheli.linear._coupled import coupled_matrices as coupled_matrices
from jaxheli.linear._coupled import coupled_with_flapping as coupled_with_flapping
from jaxheli.linear._coupled import coupled_with_inflow as coupled_with_inflow
from jaxheli.linear._coupled import flapping_matrices as flapping_matrices
from jaxheli.linear._coupled import residualise as residualise
from jaxheli.linear._derivatives import BODY_FORCES as BODY_FORCES
from jaxheli.linear._derivatives import BODY_MOMENTS as BODY_MOMENTS
from jaxheli.linear._derivatives import BODY_NAMES as BODY_NAMES
from jaxheli.linear._derivatives import BODY_PRIMED_NAMES as BODY_PRIMED_NAMES
from jaxheli.linear._derivatives import BODY_STATES as BODY_STATES
from jaxheli.linear._derivatives import BODY_UNITS as BODY_UNITS
from jaxheli.linear._derivatives import CONTROLS as CONTROLS
from jaxheli.linear._derivatives import LATERAL_NAMES as LATERAL_NAMES
from jaxheli.linear._derivatives import LATERAL_UNITS as LATERAL_UNITS
from jaxheli.linear._derivatives import LONGITUDINAL_NAMES as LONGITUDINAL_NAMES
from jaxheli.linear._derivatives import LONGITUDINAL_UNITS as LONGITUDINAL_UNITS
from jaxheli.linear._derivatives import BodyDerivatives as BodyDerivatives
from jaxheli.linear._derivatives import BramwellScales as BramwellScales
from jaxheli.linear._derivatives import LateralDerivatives as LateralDerivatives
from jaxheli.linear._derivatives import LateralNondimensional as LateralNondimensional
from jaxheli.linear._derivatives import LongitudinalDerivatives as LongitudinalDerivatives
from jaxheli.linear._derivatives import NondimensionalDerivatives as NondimensionalDerivatives
from jaxheli.linear._derivatives import body_derivatives as body_derivatives
from jaxheli.linear._derivatives import bramwell_scales as bramwell_scales
from jaxheli.linear._derivatives import derivatives as derivatives
from jaxheli.linear._derivatives import downwash_lag as downwash_lag
from jaxheli.linear._derivatives import lateral_derivatives as lateral_derivatives
from jaxheli.linear._derivatives import lateral_nondimensional as lateral_nondimensional
from jaxheli.linear._derivatives import nondimensional as nondimensional
from jaxheli.linear._statespace import LATERAL_INPUTS as LATERAL_INPUTS
from jaxheli.linear._statespace import (
    LATERAL_NONDIMENSIONAL_STATES as LATERAL_NONDIMENSIONAL_STATES,
)
from jaxheli.linear._statespace import LATERAL_STATES as LATERAL_STATES
from jaxheli.linear._statespace import LONGITUDINAL_INPUTS as LONGITUDINAL_INPUTS
from jaxheli.linear._statespace import LONGITUDINAL_STATES as LONGITUDINAL_STATES
from jaxheli.linear._statespace import NONDIMENSIONAL_STATES as NONDIMENSIONAL_STATES
from jaxheli.linear._statespace import STATE_UNITS as STATE_UNITS
from jaxheli.linear._statespace import LateralModel as LateralModel
from jaxheli.linear._statespace import LinearModel as LinearModel
from jaxheli.linear._statespace import hover_cubic as hover_cubic
from jaxheli.linear._statespace import lateral as lateral
from jaxheli.linear._statespace import lateral_matrices as lateral_matrices
from jaxheli.linear._statespace import (
    lateral_nondimensional_matrices as lateral_nondimensional_matrices,
)
from jaxheli.linear._statespace import longitudinal as longitudinal
from jaxheli.linear._statespace import longitudinal_matrices as longitudinal_matrices
from jaxheli.linear._statespace import nondimensional_matrices as nondimensional_matrices
from jaxheli.linear._statespace import units_of as units_of
from jaxheli.linear._trim import TRIM_ITERATIONS as TRIM_ITERATIONS
from jaxheli.linear._trim import TRIM_TOLERANCE as TRIM_TOLERANCE
from jaxheli.linear._trim import TRIM_TOLERANCE_F32 as TRIM_TOLERANCE_F32
from jaxheli.linear._trim import Trim as Trim
from jaxheli.linear._trim import trim as trim
from jaxheli.linear._trim import trim_tolerance as trim_tolerance

# Called eagerly, the public entry points run one cached jitted program per model structure
# (jaxheli._compile); op-by-op dispatch of the trim's Newton iterations would take seconds a
# call. Inside the user's own jit/vmap/grad they compose as any jitted function.
trim = self_compiling(trim, static_argnames=("lateral",))
# Without a given trim, an eager call's program trims and differentiates in one Newton loop
# (jaxheli.linear._trimmed: one copy of the force model to compile, not two); elsewhere the
# two passes.
# Its results agree with the user's jit to rounding, not bit for bit, so these functions'
# eager programs (with a given trim too) are also compiled for time to answer
# (_compile.FOR_TIME_TO_ANSWER).
_loop = _trimmed.loop_for_its_own_trim
_fast = {"compiler_options": FOR_TIME_TO_ANSWER}
derivatives = self_compiling(_loop(derivatives, _trimmed.trimmed_derivatives), **_fast)
lateral_derivatives = self_compiling(
    _loop(lateral_derivatives, _trimmed.trimmed_lateral_derivatives), **_fast
)
body_derivatives = self_compiling(
    _loop(body_derivatives, _trimmed.trimmed_body_derivatives), **_fast
)
longitudinal = self_compiling(longitudinal, **_fast)
lateral = self_compiling(lateral, static_argnames=("heading",), **_fast)
coupled = self_compiling(
    coupled, static_argnames=("heading", "flapping", "dynamic_inflow"), **_fast
)
del _loop, _fast
# hub_acceleration may be traced (a weight in the model), so it is an argument, not static
coupled_with_flapping = self_compiling(coupled_with_flapping, static_argnames=("heading",))
coupled_with_inflow = self_compiling(coupled_with_inflow, static_argnames=("heading",))

__all__ = [
    "BODY_FORCES",
    "BODY_MOMENTS",
    "BODY_NAMES",
    "BODY_PRIMED_NAMES",
    "BODY_STATES",
    "BODY_UNITS",
    "BodyDerivatives",
    "BramwellScales",
    "CONTROLS",
    "COUPLED_INPUTS",
    "COUPLED_STATES",
    "CoupledModel",
    "FlappingModel",
    "INFLOW_STATES",
    "InflowModel",
    "LATERAL_INPUTS",
    "LATERAL_NAMES",
    "LATERAL_NONDIMENSIONAL_STATES",
    "LATERAL_STATES",
    "LATERAL_UNITS",
    "LONGITUDINAL_INPUTS",
    "LONGITUDINAL_NAMES",
    "LONGITUDINAL_STATES",
    "LONGITUDINAL_UNITS",
    "LateralDerivatives",
    "LateralModel",
    "LateralNondimensional",
    "LinearModel",
    "LongitudinalDerivatives",
    "NONDIMENSIONAL_STATES",
    "NondimensionalDerivatives",
    "STATE_UNITS",
    "TRIM_ITERATIONS",
    "TRIM_TOLERANCE",
    "TRIM_TOLERANCE_F32",
    "Trim",
    "body_derivatives",
    "bramwell_scales",
    "coupled",
    "coupled_matrices",
    "coupled_with_flapping",
    "coupled_with_inflow",
    "derivatives",
    "downwash_lag",
    "flapping_matrices",
    "hover_cubic",
    "lateral",
    "lateral_derivatives",
    "lateral_matrices",
    "lateral_nondimensional",
    "lateral_nondimensional_matrices",
    "longitudinal",
    "longitudinal_matrices",
    "nondimensional",
    "nondimensional_matrices",
    "residualise",
    "trim",
    "trim_tolerance",
    "units_of",
]
