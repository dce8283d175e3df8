"""Which linear model the optimiser closes the loop on (``model=`` in goals and gains).

A *model kind* says how to build the linear model ``dx/dt = A x + B u`` of a helicopter in a
flight condition, and names its states, inputs and the trim controls whose margins are checked.
Three are registered: ``longitudinal`` (``lon``: state ``(u, w, q, theta)`` in wind axes,
inputs ``(B1, theta0)``, about the symmetric trim, MODEL.md 1-2), ``lateral`` (``lat``: state
``(v, p, r, phi)``, inputs ``(A1, theta_t)``) and ``coupled`` (the eight states of both, all
four inputs), the last two about the full trim and without the heading state. Others plug in
with :func:`register_model`; nothing else in :mod:`optim` is specific to one model.

Every model kind is reduced, per flight condition, to a :class:`ModelPoint`: the matrices,
the trim controls (rad), whether the trim converged, and the flap-regressing bandwidth that
bounds the validity of quasi-static flapping (MODEL.md 8).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

import jaxheli
from jaxheli.linear import COUPLED_INPUTS, COUPLED_STATES, LATERAL_INPUTS, LATERAL_STATES
from jaxheli.model import Flight, Helicopter


class ModelPoint(NamedTuple):
    """The linear model at one flight condition, reduced to what the goals need.

    ``A`` (n, n) and ``B`` (n, m) in SI (states m/s, rad, rad/s; inputs rad);
    ``controls`` (c,) the trimmed control angles named by :attr:`ModelKind.controls` (rad);
    ``converged`` (bool) and ``residual`` (max scaled trim residual, -) from :func:`jaxheli.trim`;
    ``flap_bandwidth`` = gamma Omega / 16 (rad/s), the inverse of the flap regressing mode's
    time constant 16/(gamma Omega) with the Lock number gamma at the flight's air density.
    """

    A: jax.Array
    B: jax.Array
    controls: jax.Array
    converged: jax.Array
    residual: jax.Array
    flap_bandwidth: jax.Array


@dataclasses.dataclass(frozen=True)
class ModelKind:
    """A linear model the optimiser can close a loop on.

    ``build(heli, flight)`` returns an object with ``.A``, ``.B`` and ``.trim`` (a
    :class:`jaxheli.Trim`); ``states``/``inputs`` name the rows of ``A`` and columns of ``B``
    (gain structures refer to them by name); ``controls`` names the :class:`jaxheli.Trim`
    fields whose trimmed values must stay within their limits (control margins).
    """

    name: str
    build: Callable[[Helicopter, Flight], object]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    controls: tuple[str, ...]

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    def point(self, heli: Helicopter, flight: Flight) -> ModelPoint:
        """The :class:`ModelPoint` of ``heli`` at one ``flight`` (traceable, differentiable)."""
        m = self.build(heli, flight)
        t = m.trim
        controls = jnp.stack([getattr(t, c) for c in self.controls])
        gamma = heli.rotor.lock_number(flight.density)
        return ModelPoint(
            A=m.A,
            B=m.B,
            controls=controls,
            converged=t.converged,
            residual=t.residual,
            flap_bandwidth=gamma * heli.rotor.omega / 16.0,
        )


#: SI unit of each state name the registered models use (inputs are control angles, rad).
STATE_UNITS: dict[str, str] = {
    "u": "m/s",
    "v": "m/s",
    "w": "m/s",
    "p": "rad/s",
    "q": "rad/s",
    "r": "rad/s",
    "theta": "rad",
    "phi": "rad",
    "psi": "rad",
}


def gain_unit(input_unit: str, state_unit: str) -> str:
    """The unit of a gain from a state to an input, e.g. ``rad/rad``, ``rad/(m/s)``,
    ``rad/(rad/s)`` (which is ``s``).

    Args:
        input_unit: the input's unit (``rad``).
        state_unit: the state's unit (``m/s``, ``rad``, ``rad/s``; ``-`` for none).

    Returns:
        The unit as text.
    """
    if state_unit in ("-", ""):
        return input_unit
    if "/" in state_unit:
        return f"{input_unit}/({state_unit})"
    return f"{input_unit}/{state_unit}"


_MODELS: dict[str, ModelKind] = {}
_ALIASES: dict[str, str] = {}


def register_model(kind: ModelKind, *aliases: str) -> None:
    """Make ``kind`` available by its name (and ``aliases``) to :func:`get_model`.

    Args:
        kind: the model kind.
        *aliases: other names for it.
    """
    _MODELS[kind.name] = kind
    for a in aliases:
        _ALIASES[a] = kind.name


def get_model(name: str | ModelKind) -> ModelKind:
    """A registered model kind by name.

    Args:
        name: ``"longitudinal"``/``"lon"``, ``"lateral"``/``"lat"``, ``"coupled"``, one added
            with :func:`register_model`, or a :class:`ModelKind` (returned as it is).

    Returns:
        The :class:`ModelKind`.

    Raises:
        ValueError: for an unknown name (the message lists the known ones).
    """
    if isinstance(name, ModelKind):
        return name
    key = _ALIASES.get(name, name)
    if key not in _MODELS:
        known = sorted(set(_MODELS) | set(_ALIASES))
        raise ValueError(f"unknown model {name!r}: available are {', '.join(known)}")
    return _MODELS[key]


def model_names() -> list[str]:
    """Names of the registered model kinds.

    Returns:
        The names, sorted.
    """
    return sorted(_MODELS)


register_model(
    ModelKind(
        name="longitudinal",
        build=jaxheli.longitudinal,
        states=tuple(jaxheli.LinearModel.state_names),
        inputs=tuple(jaxheli.LinearModel.input_names),
        controls=("theta0", "B1"),
    ),
    "lon",
)


# The lateral and coupled models are used without the heading state psi (the last of the
# library's states), whose root is zero in level flight and could never meet a root region.
# Their trim is the full one, so all four controls have margins.
FULL_TRIM_CONTROLS = ("theta0", "B1", "A1", "theta_t")


def _lateral(heli, flight):
    return jaxheli.lateral(heli, flight, heading=False)


def _coupled(heli, flight):
    return jaxheli.coupled(heli, flight, heading=False)


register_model(
    ModelKind(
        name="lateral",
        build=_lateral,
        states=LATERAL_STATES[:4],
        inputs=LATERAL_INPUTS,
        controls=FULL_TRIM_CONTROLS,
    ),
    "lat",
)
register_model(
    ModelKind(
        name="coupled",
        build=_coupled,
        states=COUPLED_STATES[:8],
        inputs=COUPLED_INPUTS,
        controls=FULL_TRIM_CONTROLS,
    ),
)
