"""Goals: where the roots must be, what the design costs, and the constraints that always hold.

A :class:`Goal` states, at a set of speeds (evaluated together with ``jax.vmap``):

* **root regions** (MODEL.md 7 conventions, dimensional roots in 1/s): every closed-loop root
  with damping ratio ``zeta >= zeta_min``, real part ``Re <= -sigma_min`` (1/s), and every
  oscillatory root (``Im != 0``) with natural frequency in ``[omega_min, omega_max]`` (rad/s);
* **target roots** instead of (or as well as) regions: matched through the characteristic
  polynomial's coefficients, which is smooth and needs no pairing of roots to targets;
* **costs** of the design: a weight per helicopter parameter on its position in its bounds
  (0 at the lower, 1 at the upper bound: tailplane size, hub stiffness...), and a weight on
  the mean squared gain;
* a user **objective** ``fn(roots, speeds) -> scalar`` (roots (n_speeds, n) complex, speeds
  (n_speeds,) m/s), added with its weight.

Two constraints always apply, as penalties and as hard checks in the result:

* **trim with control margins** at every speed: the trim must converge
  (:attr:`jaxheli.Trim.converged`), and each trimmed control must keep a fraction
  ``control_margin`` of its authority: ``|u| <= (1 - control_margin) limit``, with the limits
  of :data:`DEFAULT_CONTROL_LIMITS` (rad) unless given. A speed whose trim fails costs
  :data:`TRIM_FAILURE_COST` with zero gradient and never counts as feasible.
* **quasi-static flapping** (MODEL.md 8): the flap regressing mode has a time constant of about
  ``16/(gamma Omega)``, and the model is valid only while the closed-loop roots stay well below
  it, so every root must satisfy ``|lambda| <= bandwidth_fraction gamma Omega / 16`` (default
  fraction 1/3, about 5.3 rad/s for ``generic_hingeless``). A result whose roots break this bound
  is flagged *outside the model* at that speed.

Penalties
---------
The root penalties are those of :mod:`jaxheli.objectives` (symmetric functions of the roots,
smooth, finite gradients at repeated and splitting roots): each violation ``v`` (positive when
violated) enters through the soft hinge ``t softplus(v / t)``, about ``max(v, 0)`` and slightly
positive at the boundary, so a feasible design is pushed a few temperatures inside. Each term is
divided by its scale so that the terms are comparable: ``zeta_scale`` (0.1) for damping ratios,
``sigma_scale`` (0.1 1/s) for real parts, a tenth of the bound for frequencies (the band and the
flapping bound), 0.1 for control margins; the temperature is ``softness`` (0.1) times the scale.
Target roots are matched by :func:`jaxheli.objectives.coefficient_distance` (characteristic
polynomial coefficients in units of the targets' largest ``|root|``; no pairing of roots).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxheli.eig import characteristic_polynomial, damping_ratio, natural_frequency, roots
from jaxheli.model import KNOT, Flight
from jaxheli.objectives import (
    coefficient_distance,
    frequency_penalty,
    region_penalty,
    smooth_abs,
    soft_hinge,
)
from optim.models import ModelPoint, get_model

#: Default control limits, max |trimmed value| in rad (typical full authority ranges of a
#: Bramwell-type helicopter, not data of any aircraft): root collective theta0 20 deg,
#: longitudinal cyclic B1 12 deg; lateral cyclic A1 8 deg and pedal theta_t 25 deg (checked with
#: the lateral and coupled models, whose trim is the full one).
DEFAULT_CONTROL_LIMITS: dict[str, float] = {
    "theta0": math.radians(20.0),
    "B1": math.radians(12.0),
    "A1": math.radians(8.0),
    "theta_t": math.radians(25.0),
}

#: Objective added (with zero gradient) for each speed whose trim does not converge.
TRIM_FAILURE_COST = 100.0

#: A root counts as oscillatory (for the frequency band) when |Im| exceeds this (rad/s).
OSCILLATORY_IMAG = 1e-6

#: Smoothing of ``|control|`` in the control margins (rad): a finite gradient at zero.
CONTROL_EPS = 1e-8
#: Tolerance of the hard feasibility checks on the margins (same units as each margin).
FEASIBILITY_TOL = 1e-9


# --------------------------------------------------------------------------- penalties
# The penalties themselves are the library's (jaxheli.objectives): one definition each.
def oscillatory_weight(lam: jax.Array) -> jax.Array:
    """``Im^2 / (Im^2 + 1e-4)``: about 1 for oscillatory roots, 0 for real ones (the
    frequency band applies to oscillatory roots only).

    Args:
        lam: roots (1/s).

    Returns:
        The weights, the shape of ``lam``.
    """
    return lam.imag**2 / (lam.imag**2 + 1e-4)


def goal_region_penalty(lam: jax.Array, structure: GoalStructure, data: dict) -> jax.Array:
    """The goal's root-region penalty at one speed: each term of
    :func:`jaxheli.objectives.region_penalty` on its own, at its own temperature and divided by
    its scale (see the module notes), the frequency band over oscillatory roots only.

    The terms are separate calls because the library's function gives every term one
    temperature (and one weight set), while the goal scales each term by its own unit.

    Args:
        lam: the closed-loop roots (n,) (1/s).
        structure: the goal's :class:`GoalStructure` (which bounds are on).
        data: the goal's :meth:`Goal.data` (thresholds, scales, softness).

    Returns:
        The penalty (scalar, dimensionless).
    """
    t = data["softness"]
    zeta_on, sigma_on, lo_on, hi_on = structure.region
    total = jnp.zeros((), dtype=lam.real.dtype)
    if zeta_on:
        zs = data["zeta_scale"]
        total = total + region_penalty(lam, zeta_min=data["zeta_min"], zeta_temperature=t * zs) / zs
    if sigma_on:
        ss = data["sigma_scale"]
        total = total + region_penalty(lam, sigma_min=data["sigma_min"], temperature=t * ss) / ss
    gate = oscillatory_weight(lam)
    if lo_on:
        sc = 0.1 * data["omega_min"]
        lo = region_penalty(lam, omega_min=data["omega_min"], temperature=t * sc, weights=gate)
        total = total + lo / sc
    if hi_on:
        sc = 0.1 * data["omega_max"]
        hi = region_penalty(lam, omega_max=data["omega_max"], temperature=t * sc, weights=gate)
        total = total + hi / sc
    return total


def charpoly_coefficients(target_roots: Any) -> np.ndarray:
    """Real characteristic-polynomial coefficients (highest power first) of target roots.

    Args:
        target_roots: (..., n) roots (1/s), closed under conjugation; the imaginary parts of
            the result (round-off) are dropped after a check.

    Returns:
        The coefficients (..., n + 1).

    Raises:
        ValueError: for roots not closed under conjugation.
    """
    r = np.asarray(target_roots, dtype=complex)
    flat = r.reshape(-1, r.shape[-1])
    out = []
    for row in flat:
        c = np.poly(row)
        if np.max(np.abs(c.imag)) > 1e-9 * max(1.0, np.max(np.abs(c))):
            raise ValueError(f"target roots {row} are not closed under complex conjugation")
        out.append(c.real)
    return np.array(out).reshape(r.shape[:-1] + (r.shape[-1] + 1,))


def charpoly_denominators(coeffs: Any) -> np.ndarray:
    """Scales for relative coefficient errors: ``|c_k|``, floored at 1e-6 max_k |c_k|.

    Args:
        coeffs: coefficients (..., n + 1).

    Returns:
        The scales, the shape of ``coeffs``.
    """
    c = np.abs(np.asarray(coeffs, dtype=float))
    floor = 1e-6 * np.max(c, axis=-1, keepdims=True)
    return np.maximum(c, floor)


def charpoly_error(A_cl: jax.Array, target_coeffs: jax.Array, denominators: jax.Array) -> jax.Array:
    """Relative errors of the characteristic polynomial of ``A_cl`` against the target's
    coefficients (leading 1 excluded).

    Args:
        A_cl: the closed-loop matrix (n, n).
        target_coeffs: the target's coefficients (n + 1,).
        denominators: their scales (:func:`charpoly_denominators`).

    Returns:
        The errors (n,).
    """
    c = characteristic_polynomial(A_cl)
    return (c[..., 1:] - target_coeffs[..., 1:]) / denominators[..., 1:]


# --------------------------------------------------------------------------- the goal
@dataclasses.dataclass(frozen=True, eq=False)
class Goal:
    """What the optimiser aims at, over ``speeds`` (m/s; see :meth:`from_knots`).

    Root regions: ``zeta_min`` (-), ``sigma_min`` (1/s), ``omega_min``/``omega_max``
    (rad/s, oscillatory roots); ``None`` switches a bound off. ``targets``: target roots
    (1/s), shape (n,) for every speed or (n_speeds, n), conjugate-closed. ``costs``: parameter
    path -> weight on its normalised value. ``gain_weight`` on ``mean((k / gain_ref)^2)``.
    ``objective(roots, speeds)``: a user function of the closed-loop roots. Constraints:
    ``control_limits`` (name -> max |value|, rad; defaults :data:`DEFAULT_CONTROL_LIMITS`),
    ``control_margin`` (fraction of each limit kept free), ``bandwidth_fraction`` (of
    ``gamma Omega / 16``). ``*_weight`` weigh the terms (``bandwidth_weight=0`` or
    ``control_weight=0`` keep the check and the flag in the result but drop the penalty).
    ``density`` (kg/m^3) and ``climb_angle`` (rad) fix the flights.
    """

    speeds: Sequence[float]
    model: str = "longitudinal"
    zeta_min: float | None = None
    sigma_min: float | None = None
    omega_min: float | None = None
    omega_max: float | None = None
    region_weight: float = 1.0
    targets: Any = None
    target_weight: float = 1.0
    costs: Mapping[str, float] = dataclasses.field(default_factory=dict)
    gain_weight: float = 0.0
    gain_ref: float = 1.0
    objective: Callable | None = None
    objective_weight: float = 1.0
    control_limits: Mapping[str, float] | None = None
    control_margin: float = 0.1
    control_weight: float = 10.0
    bandwidth_fraction: float = 1.0 / 3.0
    bandwidth_weight: float = 10.0
    softness: float = 0.1
    zeta_scale: float = 0.1
    sigma_scale: float = 0.1
    density: float = 1.225
    climb_angle: float = 0.0

    def __post_init__(self):
        speeds = tuple(float(v) for v in np.atleast_1d(np.asarray(self.speeds, dtype=float)))
        if not speeds:
            raise ValueError("a goal needs at least one speed")
        object.__setattr__(self, "speeds", speeds)
        kind = get_model(self.model)
        object.__setattr__(self, "model", kind.name)
        limits = dict(DEFAULT_CONTROL_LIMITS)
        unknown = sorted(set(self.control_limits or {}) - set(limits))
        if unknown:
            raise ValueError(
                f"control limits for unknown control(s) {unknown}: known {list(limits)}"
            )
        limits.update(self.control_limits or {})
        object.__setattr__(self, "control_limits", {c: float(limits[c]) for c in kind.controls})
        for c, v in self.control_limits.items():
            if not v > 0:
                raise ValueError(f"control limit for {c} must be positive, got {v:g}")
        if not 0.0 <= self.control_margin < 1.0:
            raise ValueError(f"control_margin must be in [0, 1), got {self.control_margin:g}")
        if not self.bandwidth_fraction > 0:
            raise ValueError("bandwidth_fraction must be positive")
        for name in ("omega_min", "omega_max"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ValueError(f"{name} must be positive, got {v:g}")
        if (
            self.omega_min is not None
            and self.omega_max is not None
            and not self.omega_min < self.omega_max
        ):
            raise ValueError("omega_min must be below omega_max")
        object.__setattr__(self, "costs", {str(k): float(v) for k, v in self.costs.items()})
        if self.targets is not None:
            t = np.asarray(self.targets, dtype=complex)
            n = kind.n_states
            if t.shape == (n,):
                t = np.broadcast_to(t, (len(speeds), n))
            if t.shape != (len(speeds), n):
                raise ValueError(
                    f"targets of shape {t.shape}: expected ({n},) or ({len(speeds)}, {n})"
                )
            charpoly_coefficients(t)  # conjugate-closed check
            object.__setattr__(self, "targets", np.array(t))
        has_aim = (
            any(
                v is not None
                for v in (self.zeta_min, self.sigma_min, self.omega_min, self.omega_max)
            )
            or self.targets is not None
            or self.objective is not None
            or any(self.costs.values())
            or self.gain_weight
        )
        if not has_aim:
            raise ValueError(
                "the goal sets nothing to aim at: give a root region (zeta_min, sigma_min, "
                "omega_min, omega_max), targets, costs, gain_weight or an objective"
            )

    @classmethod
    def from_knots(cls, knots: Sequence[float], **kw) -> Goal:
        """A goal at speeds given in knots.

        Args:
            knots: the speeds (kt).
            **kw: the other fields of :class:`Goal`.

        Returns:
            The goal.
        """
        return cls(speeds=[k * KNOT for k in np.atleast_1d(knots)], **kw)

    @property
    def n_speeds(self) -> int:
        return len(self.speeds)

    @property
    def knots(self) -> tuple[float, ...]:
        return tuple(v / KNOT for v in self.speeds)

    def flights(self) -> Flight:
        """The flight conditions of the goal.

        Returns:
            A batched :class:`jaxheli.Flight` over the goal's speeds.
        """
        return Flight(
            speed=jnp.asarray(self.speeds),
            climb_angle=jnp.full(self.n_speeds, float(self.climb_angle)),
            density=jnp.full(self.n_speeds, float(self.density)),
        )

    # ---- split into static structure and traced data
    def structure(self) -> GoalStructure:
        """The hashable part (which terms exist): one compilation per structure.

        Returns:
            The :class:`GoalStructure`.
        """
        return GoalStructure(
            model=self.model,
            n_speeds=self.n_speeds,
            region=(
                self.zeta_min is not None,
                self.sigma_min is not None,
                self.omega_min is not None,
                self.omega_max is not None,
            ),
            targets=self.targets is not None,
            cost_paths=tuple(sorted(self.costs)),
            gains_cost=bool(self.gain_weight),
            objective=self.objective,
            controls=tuple(self.control_limits),
        )

    def data(self) -> dict[str, jax.Array]:
        """The numbers (thresholds, weights, targets): traced, so changing them does not
        recompile.

        Returns:
            Arrays by name.
        """
        f = float
        d = {
            "zeta_min": f(self.zeta_min or 0.0),
            "sigma_min": f(self.sigma_min or 0.0),
            "omega_min": f(self.omega_min or 1.0),
            "omega_max": f(self.omega_max or 1.0),
            "region_weight": f(self.region_weight),
            "target_weight": f(self.target_weight),
            "cost_weights": np.array([self.costs[p] for p in sorted(self.costs)], dtype=float),
            "gain_weight": f(self.gain_weight),
            "gain_ref": f(self.gain_ref),
            "objective_weight": f(self.objective_weight),
            "control_limits": np.array(list(self.control_limits.values()), dtype=float),
            "control_margin": f(self.control_margin),
            "control_weight": f(self.control_weight),
            "bandwidth_fraction": f(self.bandwidth_fraction),
            "bandwidth_weight": f(self.bandwidth_weight),
            "softness": f(self.softness),
            "zeta_scale": f(self.zeta_scale),
            "sigma_scale": f(self.sigma_scale),
        }
        if self.targets is not None:
            c = charpoly_coefficients(self.targets)
            d["target_roots"] = np.asarray(self.targets, dtype=complex)
            d["target_coeffs"] = c
            d["target_denoms"] = charpoly_denominators(c)
        return {
            k: jnp.asarray(v, dtype=complex if np.iscomplexobj(v) else float) for k, v in d.items()
        }

    def to_dict(self) -> dict:
        """Plain description (for the result file); the user objective by name only.

        Returns:
            A JSON-able dict.
        """
        out = {
            "model": self.model,
            "speeds_m_s": list(self.speeds),
            "speeds_kt": list(self.knots),
            "density": self.density,
            "climb_angle": self.climb_angle,
        }
        for name in (
            "zeta_min",
            "sigma_min",
            "omega_min",
            "omega_max",
            "region_weight",
            "target_weight",
            "gain_weight",
            "gain_ref",
            "objective_weight",
            "control_margin",
            "control_weight",
            "bandwidth_fraction",
            "bandwidth_weight",
            "softness",
            "zeta_scale",
            "sigma_scale",
        ):
            out[name] = getattr(self, name)
        out["costs"] = dict(self.costs)
        out["control_limits_rad"] = dict(self.control_limits)
        out["targets"] = (
            None
            if self.targets is None
            else [[[float(z.real), float(z.imag)] for z in row] for row in self.targets]
        )
        out["objective"] = (
            None
            if self.objective is None
            else getattr(self.objective, "__qualname__", repr(self.objective))
        )
        return out


@dataclasses.dataclass(frozen=True)
class GoalStructure:
    """Static (hashable) structure of a :class:`Goal`."""

    model: str
    n_speeds: int
    region: tuple[bool, bool, bool, bool]
    targets: bool
    cost_paths: tuple[str, ...]
    gains_cost: bool
    objective: Callable | None
    controls: tuple[str, ...]


# --------------------------------------------------------------------------- evaluation
class PointReport(NamedTuple):
    """What one speed contributes and how it stands (all per speed; arrays under vmap).

    ``roots`` closed-loop roots (n,) 1/s in :func:`jaxheli.roots` order; ``zeta``, ``omega``
    their damping ratios and natural frequencies; margins (positive = satisfied):
    ``zeta_margin = min zeta - zeta_min``, ``sigma_margin = -max Re - sigma_min`` (1/s),
    ``omega_low_margin``/``omega_high_margin`` (rad/s, over oscillatory roots; +inf if none or
    unbounded), ``control_margins`` (c,) ``1 - |u|/limit - control_margin`` (fraction of
    authority), ``bandwidth_margin`` ``bound - max |lambda|`` (rad/s), ``bandwidth`` the bound;
    ``target_error`` the largest relative char-poly coefficient error (0 without targets);
    ``converged`` the trim flag; ``in_region``, ``controls_ok``, ``in_model`` and ``feasible``
    the hard checks; ``penalty`` the smooth per-speed objective.
    """

    roots: jax.Array
    zeta: jax.Array
    omega: jax.Array
    controls: jax.Array
    zeta_margin: jax.Array
    sigma_margin: jax.Array
    omega_low_margin: jax.Array
    omega_high_margin: jax.Array
    control_margins: jax.Array
    bandwidth: jax.Array
    bandwidth_margin: jax.Array
    target_error: jax.Array
    converged: jax.Array
    in_region: jax.Array
    controls_ok: jax.Array
    in_model: jax.Array
    feasible: jax.Array
    penalty: jax.Array


def point_ok(point: ModelPoint) -> jax.Array:
    """Whether the objective uses a speed's model (bool, per speed under ``vmap``): its trim
    converged and its matrices are finite. Elsewhere the speed is charged
    :data:`TRIM_FAILURE_COST` with zero gradient: its matrices are replaced before use, and
    the derivatives through the failed trim (NaN, :mod:`jaxheli.linear`) are dropped by the
    solver's model function (:func:`optim.solver.model_points`)."""
    finite = jnp.all(jnp.isfinite(point.A), axis=(-2, -1)) & jnp.all(
        jnp.isfinite(point.B), axis=(-2, -1)
    )
    return point.converged & finite


def point_report(
    point: ModelPoint,
    K: jax.Array,
    structure: GoalStructure,
    data: dict,
    target_row: tuple | None = None,
) -> PointReport:
    """Closed-loop roots, penalty and margins at one speed.

    Args:
        point: the open-loop model.
        K: the gains (inputs, states).
        structure: the goal's structure.
        data: the goal's traced numbers (:meth:`Goal.data`).
        target_row: ``(roots, coeffs, denominators)`` of this speed's targets (when the goal
            has targets).

    Returns:
        The speed's :class:`PointReport`.
    """
    ok = point_ok(point)
    n = point.A.shape[-1]
    # A failed trim gives garbage (maybe NaN) matrices: replace them before the eigenvalue
    # solver so that neither the value nor the gradient becomes NaN; the speed is charged
    # TRIM_FAILURE_COST instead.
    A = jnp.where(ok, point.A, -jnp.eye(n))
    B = jnp.where(ok, point.B, 0.0)
    A_cl = A + B @ K
    lam = roots(A_cl)
    zeta = damping_ratio(lam)
    wn = natural_frequency(lam)
    w = data["softness"]
    zeta_on, sigma_on, lo_on, hi_on = structure.region
    penalty = data["region_weight"] * goal_region_penalty(lam, structure, data)
    # control margins: fraction of authority left beyond the required margin
    controls = jnp.where(ok, point.controls, 0.0)
    cm = 1.0 - smooth_abs(controls, CONTROL_EPS) / data["control_limits"] - data["control_margin"]
    penalty = penalty + data["control_weight"] * jnp.sum(soft_hinge(-cm, 0.1 * w)) / 0.1
    # quasi-static flapping: |lambda| <= fraction * gamma Omega / 16
    bw = data["bandwidth_fraction"] * point.flap_bandwidth
    sc = 0.1 * bw
    penalty = penalty + data["bandwidth_weight"] * frequency_penalty(lam, None, bw, w * sc) / sc
    target_error = jnp.zeros((), dtype=A.dtype)
    if structure.targets:
        target_roots, coeffs, denoms = target_row
        penalty = penalty + data["target_weight"] * coefficient_distance(A_cl, target_roots)
        target_error = jnp.max(jnp.abs(charpoly_error(A_cl, coeffs, denoms)))
    penalty = jnp.where(ok, penalty, TRIM_FAILURE_COST)

    inf = jnp.asarray(jnp.inf, dtype=A.dtype)
    osc = jnp.abs(lam.imag) > OSCILLATORY_IMAG
    zeta_margin = jnp.min(zeta) - data["zeta_min"] if zeta_on else inf
    sigma_margin = -jnp.max(lam.real) - data["sigma_min"] if sigma_on else inf
    lo_margin = jnp.min(jnp.where(osc, wn - data["omega_min"], inf)) if lo_on else inf
    hi_margin = jnp.min(jnp.where(osc, data["omega_max"] - wn, inf)) if hi_on else inf
    raw_cm = 1.0 - jnp.abs(controls) / data["control_limits"] - data["control_margin"]
    bw_margin = bw - jnp.max(wn)
    tol = FEASIBILITY_TOL
    in_region = (
        (zeta_margin >= -tol) & (sigma_margin >= -tol) & (lo_margin >= -tol) & (hi_margin >= -tol)
    )
    controls_ok = jnp.all(raw_cm >= -tol)
    in_model = bw_margin >= -tol
    feasible = ok & in_region & controls_ok & in_model
    return PointReport(
        roots=lam,
        zeta=zeta,
        omega=wn,
        controls=controls,
        zeta_margin=zeta_margin * jnp.ones(()),
        sigma_margin=sigma_margin * jnp.ones(()),
        omega_low_margin=lo_margin * jnp.ones(()),
        omega_high_margin=hi_margin * jnp.ones(()),
        control_margins=raw_cm,
        bandwidth=bw,
        bandwidth_margin=bw_margin,
        target_error=target_error,
        converged=ok,
        in_region=in_region,
        controls_ok=controls_ok,
        in_model=in_model,
        feasible=feasible,
        penalty=penalty,
    )


def design_costs(space: Any, design: Any, structure: GoalStructure, data: dict) -> jax.Array:
    """Costs of the design itself: parameter weights on normalised values, gain magnitude.

    Args:
        space: the :class:`optim.DesignSpace`.
        design: one :class:`optim.Design`.
        structure: the goal's structure.
        data: the goal's traced numbers.

    Returns:
        The cost (scalar).
    """
    total = jnp.zeros((), dtype=float)
    if structure.cost_paths:
        vals = space.param_values(design)
        names = space.param_names
        for k, path in enumerate(structure.cost_paths):
            prm = space.params[names.index(path)]
            total = total + data["cost_weights"][k] * prm.normalised(vals[..., names.index(path)])
    if structure.gains_cost and space.n_gains:
        k = space.gain_values(design)
        total = total + data["gain_weight"] * jnp.mean((k / data["gain_ref"]) ** 2)
    return total
