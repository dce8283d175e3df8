"""Eigenvalues of the linear models with robust derivatives, and what designers read from
them (MODEL.md 7): the roots, damping ratio, natural frequency, period, times to half and
double amplitude, the spectral abscissa; three backends (LAPACK, a pure-XLA Aberth-Ehrlich
iteration, closed forms for n <= 4), see ``docs/EIGENVALUES.md``."""

from jaxheli.eig._api import METHODS as METHODS
from jaxheli.eig._api import Method as Method
from jaxheli.eig._api import characteristic_polynomial as characteristic_polynomial
from jaxheli.eig._api import damp as damp
from jaxheli.eig._api import damp_table as damp_table
from jaxheli.eig._api import damping_ratio as damping_ratio
from jaxheli.eig._api import natural_frequency as natural_frequency
from jaxheli.eig._api import period as period
from jaxheli.eig._api import polynomial_roots as polynomial_roots
from jaxheli.eig._api import roots as roots
from jaxheli.eig._api import spectral_abscissa as spectral_abscissa
from jaxheli.eig._api import time_to_double as time_to_double
from jaxheli.eig._api import time_to_half as time_to_half
from jaxheli.eig._jvp import default_regularization as default_regularization
from jaxheli.eig._polynomial import ABERTH_MAX_ITER as ABERTH_MAX_ITER

__all__ = [
    "ABERTH_MAX_ITER",
    "METHODS",
    "Method",
    "characteristic_polynomial",
    "damp",
    "damp_table",
    "damping_ratio",
    "default_regularization",
    "natural_frequency",
    "period",
    "polynomial_roots",
    "roots",
    "spectral_abscissa",
    "time_to_double",
    "time_to_half",
]
