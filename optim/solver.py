"""The solver: ``optim.place_roots(heli, design, goal, ...)`` with optax.

The objective of a design (MODEL.md 8) is

    mean over speeds of [region penalties + target error + control-margin and bandwidth
    penalties (or TRIM_FAILURE_COST where the trim fails)] + design costs + user objective

(see :mod:`optim.goals`), evaluated with ``jax.vmap`` over the goal's speeds and
differentiated through trim (implicit function theorem), derivatives and eigenvalues.

How it runs
-----------
* One jitted *step* function, ``vmap``-ed over the starts, does everything: value and gradient
  at the current design, the optax update, the per-start bookkeeping (best design so far,
  stopping tests) and a report of the roots and margins at the current design. It is compiled
  once per (design space, goal structure, optimiser, number of starts, number of speeds) and
  kept in a bounded cache (the least recently used of more than a few programs is
  dropped), so the goal's numbers (thresholds, weights, step budget,
  tolerances) change without recompiling. Evaluations before and after the run reuse it.
* Starts stop on their own: when the least objective of a window of ``patience`` steps
  does not beat the previous window's by ``ftol (1 + |f|)``, when the gradient's norm (raw
  variables) falls below ``gtol``, at the step budget, or when a value or gradient is not
  finite; a stopped start is frozen while the others go on.
* Gradients with respect to helicopter parameters are taken in forward mode through the
  model (``jacobian="forward"``: one ``jvp`` per parameter, then a ``custom_vjp``), since the
  parameters are few; ``"reverse"`` differentiates the model in reverse mode instead. A design
  with no helicopter parameter never re-trims: the model is computed once per speed.
* A speed whose trim fails has NaN derivatives (:mod:`jaxheli.linear`) and is charged a fixed
  cost with zero gradient (:mod:`optim.goals`): in either mode its contribution to the
  gradient is dropped before the sum over speeds, so the other speeds keep their gradient.
* Deterministic for a given seed: random starts come from ``jax.random.key(seed)``, and the run
  is a fixed sequence of pure steps (a resumed run repeats an uninterrupted one).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import json
import math
import pickle
import time
import warnings
import zipfile
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.typing import ArrayLike

from jaxheli import source_hash, stored_program
from jaxheli.io import atomic_write_bytes, atomic_write_text
from jaxheli.model import KNOT, Helicopter, with_params
from jaxheli.validity import point_code, reason_names
from optim._progress import resolve_progress
from optim.design import Design, DesignSpace
from optim.goals import (
    Goal,
    GoalStructure,
    PointReport,
    design_costs,
    point_ok,
    point_report,
)
from optim.models import ModelKind, ModelPoint, get_model
from optim.settings import Checkpointing, Progress, Solver, SolverConfig, Stopping, resolve

#: Stop reasons per start (``Result.starts[i]["status"]``).
STATUS = {0: "running", 1: "ftol", 2: "gtol", 3: "budget", 4: "not finite"}

#: Compiled functions kept per kind (model functions, steps, evaluators): least recently used
#: first out, so that a process exploring many design spaces or goal structures does not hold
#: every compiled program it ever made.
_CACHE_SIZE = 16

CHECKPOINT_NAME = "checkpoint.npz"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that a run cannot resume from: unreadable, empty, not an ``.npz`` archive,
    truncated or damaged, not written by :func:`place_roots`, holding NaN where a resumed run
    would use it, or written by a different run. The message is one line that names the file
    and what is wrong with it (a ``ValueError``, so callers that report those as one line do
    so here too)."""


class CheckpointWarning(UserWarning):
    """Issued by :func:`place_roots` with ``resume=True`` when there is no checkpoint file to
    resume from, so the run starts afresh (and writes one)."""


# --------------------------------------------------------------------------- model points
@functools.lru_cache(maxsize=_CACHE_SIZE)
def _points_fn(kind_name: str, paths: tuple[str, ...], jacobian: str) -> Callable:
    """``f(values (P,), heli, flights) -> ModelPoint`` batched over the flights' speeds.

    Differentiable in ``values`` only. A speed the objective cannot use (its trim failed or its
    matrices are not finite, :func:`optim.goals.point_ok`) contributes exactly zero to the
    gradient, the others their own: the derivatives through a failed trim are NaN
    (:mod:`jaxheli.linear`) and the objective's cotangent there is zero, so their product is
    dropped per speed rather than summed (0 * NaN would make the whole gradient NaN).
    ``jacobian="forward"``: one ``jvp`` per parameter, a speed's tangents replaced by zeros
    where it is not usable; ``"reverse"``: one pullback per speed, its parameter gradient
    replaced by zeros there before the sum over speeds.
    """
    kind = get_model(kind_name)

    def with_values(values, heli):
        return with_params(heli, {p: values[k] for k, p in enumerate(paths)}) if paths else heli

    def raw(values, heli, flights):
        return jax.vmap(kind.point, in_axes=(None, 0))(with_values(values, heli), flights)

    if not paths:
        return raw

    def split(pt: ModelPoint):
        return (pt.A, pt.B, pt.controls, pt.flap_bandwidth), (pt.converged, pt.residual)

    def join(prim, aux) -> ModelPoint:
        A, B, controls, bw = prim
        converged, residual = aux
        return ModelPoint(A, B, controls, converged, residual, bw)

    def cotangents(ct: ModelPoint):
        return (ct.A, ct.B, ct.controls, ct.flap_bandwidth)

    @jax.custom_vjp
    def points(values, heli, flights):
        return raw(values, heli, flights)

    if jacobian == "reverse":

        def fwd(values, heli, flights):
            def one(flight):
                def f(v):
                    return split(kind.point(with_values(v, heli), flight))

                prim, pullback, aux = jax.vjp(f, values, has_aux=True)
                return prim, aux, pullback

            prim, aux, pullbacks = jax.vmap(one)(flights)
            pt = join(prim, aux)
            return pt, (pullbacks, point_ok(pt))

        def bwd(res, ct):
            pullbacks, ok = res
            g = jax.vmap(lambda pb, c: pb(c)[0])(pullbacks, cotangents(ct))  # (speeds, P)
            return jnp.sum(jnp.where(ok[:, None], g, 0.0), axis=0), None, None

    else:

        def fwd(values, heli, flights):
            basis = jnp.eye(values.shape[-1], dtype=values.dtype)

            def one(t):
                return jax.jvp(
                    lambda v: split(raw(v, heli, flights)), (values,), (t,), has_aux=True
                )

            prim, tang, aux = jax.vmap(one, out_axes=(None, -1, None))(basis)
            pt = join(prim, aux)
            ok = point_ok(pt)
            tang = jax.tree_util.tree_map(
                lambda j: jnp.where(ok.reshape(ok.shape + (1,) * (j.ndim - 1)), j, 0.0), tang
            )
            return pt, tang

        def bwd(tang, ct):
            g = sum(
                jnp.sum((c[..., None] * j).reshape(-1, j.shape[-1]), axis=0)
                for c, j in zip(cotangents(ct), tang, strict=True)
            )
            return g, None, None

    points.defvjp(fwd, bwd)
    return points


def model_points(
    kind: ModelKind,
    space: DesignSpace,
    heli: Helicopter,
    design: Design,
    flights: Any,
    jacobian: str = "forward",
) -> ModelPoint:
    """The open-loop model at every speed for ``design``'s helicopter, differentiable in
    ``design`` (a speed whose model is unusable contributes zero gradient, see
    :func:`_points_fn`).

    Args:
        kind: the model kind.
        space: the design space (which parameters vary).
        heli: the helicopter.
        design: one design.
        flights: a batched :class:`jaxheli.Flight` (one per speed).
        jacobian: ``"forward"`` or ``"reverse"``.

    Returns:
        A :class:`ModelPoint` batched over the speeds.
    """
    f = _points_fn(kind.name, space.param_names, jacobian)
    return f(space.param_values(design), heli, flights)


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _hoisted_points_fn(kind_name: str) -> Callable:
    kind = get_model(kind_name)
    raw = jax.vmap(kind.point, in_axes=(None, 0))
    jitted = jax.jit(raw)
    memo: dict = {}

    def points(heli, flights):
        # the stored program where there is one: a warm start skips tracing the model
        name = ("optim.points", kind_name, _optim_source_hash())
        stored = stored_program(name, raw, (heli, flights), f"the {kind_name} model", memo)
        return (jitted if stored is None else stored)(heli, flights)

    return points


def open_loop(heli: Helicopter, goal: Goal) -> ModelPoint:
    """The open-loop model of ``heli`` at each of the goal's speeds (the solver's own
    compiled model function, so no extra compilation for a design without helicopter
    parameters).

    Args:
        heli: the helicopter.
        goal: the goal (model kind, speeds, density, climb angle).

    Returns:
        A :class:`ModelPoint` batched over the goal's speeds.
    """
    return _hoisted_points_fn(get_model(goal.model).name)(heli, goal.flights())


# --------------------------------------------------------------------------- objective
class Aux(NamedTuple):
    """What the objective reports besides its value (per speed, or per design)."""

    report: PointReport
    costs: jax.Array
    user: jax.Array


def make_objective(
    space: DesignSpace, structure: GoalStructure, jacobian: str = "forward"
) -> Callable:
    """The objective of one design.

    Args:
        space: the design space.
        structure: the goal's static structure.
        jacobian: ``"forward"`` or ``"reverse"`` differentiation through the model.

    Returns:
        ``objective(design, heli, flights, data, points) -> (value, Aux)``; ``points`` is
        ``None`` when the model depends on the design (it is then trimmed for each
        evaluation) or the precomputed :class:`ModelPoint` batch when it does not.

    Raises:
        ValueError: for a design space and goal of different models.
    """
    kind = get_model(structure.model)
    if space.model != kind.name:
        raise ValueError(f"design space model {space.model!r} != goal model {kind.name!r}")
    n_speeds = structure.n_speeds
    shape_k = (n_speeds, kind.n_inputs, kind.n_states)

    def objective(design, heli, flights, data, points):
        if points is None:
            points = model_points(kind, space, heli, design, flights, jacobian)
        K = space.gain_matrices(design)
        K = jnp.broadcast_to(K, shape_k)
        if structure.targets:
            rows = (data["target_roots"], data["target_coeffs"], data["target_denoms"])
            rep = jax.vmap(lambda p, k, r: point_report(p, k, structure, data, r))(points, K, rows)
        else:
            rep = jax.vmap(lambda p, k: point_report(p, k, structure, data))(points, K)
        costs = design_costs(space, design, structure, data)
        value = jnp.mean(rep.penalty) + costs
        user = jnp.zeros((), dtype=value.dtype)
        if structure.objective is not None and getattr(structure.objective, "closed_loop", False):
            # an objective of the closed loop itself (optim.HandlingQualities), failed trims
            # replaced as in point_report so that neither value nor gradient is NaN
            ok = jax.vmap(point_ok)(points)
            n = points.A.shape[-1]
            A = jnp.where(ok[:, None, None], points.A, -jnp.eye(n))
            B = jnp.where(ok[:, None, None], points.B, 0.0)
            fn = structure.objective
            user = jnp.asarray(fn(rep.roots, flights.speed, A + B @ K, B), dtype=value.dtype)
            value = value + data["objective_weight"] * user
        elif structure.objective is not None:
            user = jnp.asarray(structure.objective(rep.roots, flights.speed), dtype=value.dtype)
            value = value + data["objective_weight"] * user
        return value, Aux(rep, costs, user)

    return objective


# --------------------------------------------------------------------------- the step
class State(NamedTuple):
    """Per-start optimiser state (leading axis: starts)."""

    design: Design
    opt_state: Any
    value: jax.Array
    best_value: jax.Array
    best_design: Design
    window_best: jax.Array
    ref_value: jax.Array
    step: jax.Array
    stall: jax.Array
    done: jax.Array
    status: jax.Array


class StepOut(NamedTuple):
    """Per-start output of one step, for the history and the reports.

    ``n_trim_failed``: speeds whose trim failed or whose matrices were not finite (charged
    :data:`optim.goals.TRIM_FAILURE_COST`; their matrices are never used); ``nonfinite``:
    the objective or its gradient was not finite, so no step was taken (the start stops with
    status ``"not finite"``).
    """

    value: jax.Array
    grad: Design
    grad_norm: jax.Array
    n_feasible: jax.Array
    active: jax.Array
    aux: Aux
    n_trim_failed: jax.Array
    nonfinite: jax.Array


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _compiled(space: DesignSpace, structure: GoalStructure, config: SolverConfig, hoisted: bool):
    """``(init, step, raw)``: ``init`` and ``step`` jitted and vmapped over starts, ``raw`` the
    step vmapped but not jitted (what the program store exports); cached per static
    structure."""
    objective = make_objective(space, structure, config.jacobian)
    opt = config.make()

    def init_one(design):
        s = opt.init(design)
        inf = jnp.asarray(jnp.inf, dtype=float)
        z = jnp.zeros((), jnp.int32)
        state = State(design, s, inf, inf, design, inf, inf, z, z, jnp.zeros((), bool), z)
        # strong types throughout, so that the state after a step has the same signature
        # (optax's line-search info starts weakly typed; a mismatch would compile twice)
        return jax.tree_util.tree_map(lambda x: jnp.asarray(x).astype(jnp.asarray(x).dtype), state)

    def step_one(state: State, heli, flights, data, points, ctl):
        def f(d):
            return objective(d, heli, flights, data, None if not hoisted else points)

        (value, aux), grad = jax.value_and_grad(f, has_aux=True)(state.design)
        gnorm = optax.tree.norm(grad)
        finite = jnp.isfinite(value) & jnp.isfinite(gnorm)
        safe_grad = jax.tree_util.tree_map(lambda g: jnp.where(finite, g, 0.0), grad)
        if config.scaled_by_learning_rate:
            updates, opt_state = opt.update(safe_grad, state.opt_state, state.design)
            frac = state.step.astype(float) / jnp.maximum(ctl["max_steps"], 1).astype(float)
            lr = ctl["learning_rate"] * ctl["lr_final"] ** frac
            updates = jax.tree_util.tree_map(lambda u: -lr * u, updates)
        elif not config.extra_args:
            updates, opt_state = opt.update(safe_grad, state.opt_state, state.design)
        else:
            updates, opt_state = opt.update(
                safe_grad,
                state.opt_state,
                state.design,
                value=jnp.where(finite, value, jnp.inf),
                grad=safe_grad,
                value_fn=lambda d: f(d)[0],
            )
        design = optax.apply_updates(state.design, updates)
        improved = finite & (value < state.best_value)
        best_design = jax.tree_util.tree_map(
            lambda new, old: jnp.where(improved, new, old), state.design, state.best_design
        )
        best_value = jnp.where(improved, value, state.best_value)
        # progress test over windows of `patience` steps: the least value of a window must
        # beat the previous window's by ftol (1 + |f|) (robust to Adam's oscillations)
        window_best = jnp.where(finite, jnp.minimum(state.window_best, value), state.window_best)
        stall = state.stall + 1
        window_end = stall >= ctl["patience"]
        ref = state.ref_value
        stalled = window_end & (window_best >= ref - ctl["ftol"] * (1.0 + jnp.abs(ref)))
        ref_value = jnp.where(window_end, window_best, ref)
        window_best = jnp.where(window_end, jnp.inf, window_best)
        stall = jnp.where(window_end, 0, stall)
        step = state.step + 1
        status = jnp.where(~finite, 4, 0)
        status = jnp.where((status == 0) & stalled, 1, status)
        status = jnp.where((status == 0) & (gnorm <= ctl["gtol"]), 2, status)
        status = jnp.where((status == 0) & (step >= ctl["max_steps"]), 3, status)
        new = State(
            design,
            opt_state,
            value,
            best_value,
            best_design,
            window_best,
            ref_value,
            step,
            stall,
            status != 0,
            status,
        )
        # a start that has stopped stays frozen
        out_state = jax.tree_util.tree_map(
            lambda old, nw: jnp.where(state.done, old, nw), state, new
        )
        out = StepOut(
            value=value,
            grad=grad,
            grad_norm=gnorm,
            n_feasible=jnp.sum(aux.report.feasible.astype(jnp.int32)),
            active=~state.done,
            aux=aux,
            n_trim_failed=jnp.sum((~aux.report.converged).astype(jnp.int32)),
            nonfinite=~finite,
        )
        return out_state, out

    init = jax.jit(jax.vmap(init_one))
    raw = jax.vmap(step_one, in_axes=(0, None, None, None, None, None))
    step = jax.jit(raw, compiler_options=config.compiler_options())
    return init, step, raw


# --------------------------------------------------------------------------- results
@dataclasses.dataclass
class Evaluation:
    """One design at every speed of the goal (NumPy; units as :class:`optim.goals.PointReport`).

    ``roots`` (n_speeds, n) complex 1/s; ``zeta``, ``omega`` (n_speeds, n);
    ``controls`` (n_speeds, c) trimmed controls (rad) named by ``control_names``;
    margins per speed (positive = met); ``feasible``, ``in_model`` ... (n_speeds,) bool;
    ``objective`` the total objective of the design; ``validity`` (n_speeds,) the library's
    validity codes (:mod:`jaxheli.validity`, 0 = valid; ``None`` where not computed).
    """

    speeds_kt: np.ndarray
    roots: np.ndarray
    zeta: np.ndarray
    omega: np.ndarray
    controls: np.ndarray
    control_names: tuple[str, ...]
    zeta_margin: np.ndarray
    sigma_margin: np.ndarray
    omega_low_margin: np.ndarray
    omega_high_margin: np.ndarray
    control_margins: np.ndarray
    bandwidth: np.ndarray
    bandwidth_margin: np.ndarray
    target_error: np.ndarray
    converged: np.ndarray
    in_region: np.ndarray
    controls_ok: np.ndarray
    in_model: np.ndarray
    feasible: np.ndarray
    penalty: np.ndarray
    objective: float
    costs: float
    user: float
    validity: np.ndarray | None = None

    @classmethod
    def from_aux(cls, aux: Aux, value: ArrayLike, goal: Goal, names: Sequence[str]) -> Evaluation:
        """One design's evaluation from the objective's report.

        Args:
            aux: the objective's :class:`Aux` of one design (not batched).
            value: its objective value.
            goal: the goal (its speeds).
            names: the model's control names.

        Returns:
            The evaluation (validity not yet set).
        """
        r = jax.tree_util.tree_map(np.asarray, aux.report)
        kw = {f: getattr(r, f) for f in PointReport._fields}
        return cls(
            speeds_kt=np.asarray(goal.knots),
            control_names=tuple(names),
            objective=float(value),
            costs=float(aux.costs),
            user=float(aux.user),
            **kw,
        )

    @property
    def all_feasible(self) -> bool:
        """Whether the design meets every check at every speed."""
        return bool(np.all(self.feasible))

    @property
    def outside_model(self) -> bool:
        """Whether any root breaks the quasi-static flapping bandwidth bound."""
        return bool(not np.all(self.in_model))

    def validity_text(self, i: int) -> str:
        """Speed ``i``'s validity in words.

        Args:
            i: the speed's index in the goal.

        Returns:
            ``"valid"``, the reason names of :mod:`jaxheli.validity` joined by ``"+"``, or
            ``"?"`` where it was not computed.
        """
        if self.validity is None:
            return "?"
        return "+".join(reason_names(int(self.validity[i]))) or "valid"

    @property
    def all_valid(self) -> bool:
        """Whether every speed is valid by :mod:`jaxheli.validity` (False if not computed)."""
        return self.validity is not None and not np.any(np.asarray(self.validity))

    def table(self) -> str:
        """A per-speed table: checks, margins, validity and roots.

        Returns:
            The table as text, one line per speed after a header; a speed that is invalid by
            :mod:`jaxheli.validity` is flagged ``INV`` (when no other flag applies) and its
            reasons named in the ``validity`` column.
        """
        lines = [
            f"{'kt':>6} {'feas':>5} {'zeta_m':>8} {'sigma_m':>8} {'bw_m':>7} "
            f"{'ctrl_m':>7} {'validity':>10}  roots (1/s)"
        ]
        for i, kt in enumerate(self.speeds_kt):
            flag = "yes" if self.feasible[i] else "NO"
            if not self.converged[i]:
                flag = "TRIM"
            elif not self.in_model[i]:
                flag = "OUT"
            elif self.validity is not None and self.validity[i] != 0:
                flag = "INV"
            roots = ", ".join(_fmt_roots(self.roots[i]))
            lines.append(
                f"{kt:>6.1f} {flag:>5} {_fmt(self.zeta_margin[i]):>8} "
                f"{_fmt(self.sigma_margin[i]):>8} {_fmt(self.bandwidth_margin[i]):>7} "
                f"{_fmt(np.min(self.control_margins[i])):>7} {self.validity_text(i):>10}  {roots}"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """Plain data (JSON-able).

        Returns:
            Every field by name, roots as ``[re, im]`` pairs (1/s).
        """
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "roots":
                out["roots"] = [[[float(z.real), float(z.imag)] for z in row] for row in v]
            elif isinstance(v, np.ndarray):
                out[f.name] = _jsonable(v)
            else:
                out[f.name] = v if not isinstance(v, tuple) else list(v)
        out["all_feasible"] = self.all_feasible
        out["outside_model"] = self.outside_model
        if self.validity is not None:
            out["validity_reasons"] = [reason_names(int(c)) for c in self.validity]
        return out


def _fmt(x) -> str:
    x = float(x)
    if math.isinf(x):
        return "-"
    return f"{x:.3g}"


def _fmt_roots(lam) -> list[str]:
    out, i, lam = [], 0, list(lam)
    while i < len(lam):
        a = lam[i]
        if a.imag != 0 and i + 1 < len(lam) and abs(lam[i + 1] - np.conj(a)) <= 1e-9 * abs(a):
            out.append(f"{a.real:.3g}+/-{abs(a.imag):.3g}j")
            i += 2
        else:
            out.append(f"{a.real:.3g}")
            i += 1
    return out


def _jsonable(v):
    """Array -> nested lists for JSON; non-finite floats become ``None`` (JSON null)."""
    v = np.asarray(v)
    if v.dtype == bool or np.issubdtype(v.dtype, np.integer):
        return v.tolist()
    return _clean(v.astype(float).tolist())


def _clean(obj):
    """Replace non-finite floats anywhere in a nested structure by ``None``."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        return _clean(obj.item())
    return obj


@dataclasses.dataclass
class Result:
    """The outcome of :func:`place_roots`.

    ``design`` the best design (its physical values in ``values``, ``gains``, ``K``);
    ``helicopter`` the optimised :class:`jaxheli.Helicopter`; ``before``/``after``
    :class:`Evaluation` of the initial and the best design at every speed; ``feasible`` (the
    best design meets every check at every speed) and ``feasible_per_speed``;
    ``outside_model`` (some closed-loop root exceeds the quasi-static flapping bound);
    ``starts`` one summary per start; ``history`` per step and start (``value``,
    ``grad_norm``, ``n_feasible`` speeds; NaN once a start has stopped; ``n_trim_failed``
    speeds whose trim failed, charged a fixed cost instead of their matrices; ``nonfinite``
    steps not taken because the objective or gradient was not finite); ``wall_time_s`` for
    this call, ``first_step_s`` (from the call to the end of the first step: every compilation,
    of the model and of the step, included), ``steps_per_s``.
    :meth:`invalid_steps` counts the steps that met invalid points.
    """

    space: DesignSpace
    goal: Goal
    design: Design
    values: dict[str, float]
    gains: dict[str, Any]
    K: np.ndarray
    helicopter: Helicopter
    before: Evaluation
    after: Evaluation
    best_start: int
    starts: list[dict]
    history: dict[str, np.ndarray]
    steps: int
    wall_time_s: float
    first_step_s: float
    steps_per_s: float
    config: SolverConfig
    seed: int
    settings: dict = dataclasses.field(default_factory=dict)
    message: str = ""

    @property
    def feasible(self) -> bool:
        """Whether the optimised design meets every check at every speed."""
        return self.after.all_feasible

    @property
    def feasible_per_speed(self) -> np.ndarray:
        """Whether the optimised design meets every check, per speed (bool, n_speeds)."""
        return self.after.feasible

    @property
    def outside_model(self) -> bool:
        """Whether a root of the optimised design breaks the quasi-static flapping bound."""
        return self.after.outside_model

    @property
    def objective(self) -> float:
        """The optimised design's objective value (the smoothed goal plus its costs)."""
        return self.after.objective

    def invalid_steps(self) -> dict[str, int]:
        """Over all starts' active steps: ``trim_failed`` (steps at which some speed's trim
        failed), ``trim_failed_points`` (speed evaluations with a failed trim) and
        ``nonfinite`` (steps not taken: objective or gradient not finite).

        Returns:
            Those three counts by name.
        """
        h = self.history
        act = np.asarray(h.get("active", np.zeros(0)), bool)
        ntf = np.asarray(h.get("n_trim_failed", np.zeros(act.shape)))
        nnf = np.asarray(h.get("nonfinite", np.zeros(act.shape)), bool)
        if act.size == 0 or ntf.shape != act.shape or nnf.shape != act.shape:
            return {"trim_failed": 0, "trim_failed_points": 0, "nonfinite": 0}
        return {
            "trim_failed": int(np.count_nonzero(act & (ntf > 0))),
            "trim_failed_points": int(np.sum(np.where(act, ntf, 0))),
            "nonfinite": int(np.count_nonzero(act & nnf)),
        }

    def summary(self) -> str:
        """Human-readable before/after report.

        Returns:
            The objective before and after, the design with the unit of every value, the
            per-speed tables (:meth:`Evaluation.table`, with each speed's validity), the
            verdict and any warnings (speeds invalid by :mod:`jaxheli.validity`, roots outside
            the quasi-static flapping model, failed trims, non-finite steps).
        """
        space = self.space
        units = dict(zip(space.param_names, space.param_units, strict=True))
        gain_units = dict(zip(space.gain_names, space.gain_units, strict=True))
        values = ", ".join(f"{k} = {v:.6g} {units[k]}" for k, v in self.values.items())
        gains = ", ".join(f"{k} = {_fmt_gain(v)} {gain_units[k]}" for k, v in self.gains.items())
        design = "; ".join(part for part in (values, "gains: " + gains if gains else "") if part)
        lines = [
            f"objective {self.before.objective:.6g} -> {self.after.objective:.6g} "
            f"(best of {len(self.starts)} start(s): #{self.best_start}, {self.steps} steps, "
            f"{self.wall_time_s:.1f} s)",
            "design: " + (design or "(nothing varied)"),
            "",
            "before:",
            self.before.table(),
            "",
            "after:",
            self.after.table(),
            "",
            "margins: zeta_m = min zeta - zeta_min, sigma_m = -max Re - sigma_min (1/s), "
            "bw_m = flapping bound - max |lambda| (rad/s), ctrl_m = least control authority "
            "beyond the required margin; feas: yes / NO / TRIM (trim failed) / OUT (outside "
            "the quasi-static flapping model) / INV (invalid by jaxheli.validity, reasons in "
            "the validity column)",
        ]
        if self.feasible:
            lines.append("result: FEASIBLE at every speed")
        else:
            bad = [
                f"{kt:g}"
                for kt, ok in zip(self.after.speeds_kt, self.after.feasible, strict=True)
                if not ok
            ]
            lines.append(f"result: INFEASIBLE at {len(bad)} speed(s): {', '.join(bad)} kt")
        if self.after.validity is not None and not self.after.all_valid:
            bad = [
                f"{kt:g} kt ({self.after.validity_text(i)})"
                for i, kt in enumerate(self.after.speeds_kt)
                if self.after.validity[i] != 0
            ]
            lines.append(
                f"WARNING: {len(bad)} speed(s) invalid by jaxheli.validity: {', '.join(bad)}"
            )
        if self.outside_model:
            lines.append(
                "WARNING: closed-loop roots beyond the quasi-static flapping bandwidth: the "
                "result is outside the model"
            )
        bad = self.invalid_steps()
        if bad["trim_failed"]:
            lines.append(
                f"NOTE: {bad['trim_failed']} step(s) (over all starts) met a failed trim at "
                f"{bad['trim_failed_points']} speed evaluation(s); those speeds were charged "
                "the trim-failure cost, their matrices were not used"
            )
        if bad["nonfinite"]:
            lines.append(
                f"NOTE: {bad['nonfinite']} start(s) stopped at a non-finite objective or "
                "gradient (no step taken there; status 'not finite')"
            )
        if self.message:
            lines.append(self.message)
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """Plain data (JSON-able), as ``result.json`` holds it.

        Returns:
            The feasibility, objectives, design, evaluations, history and settings.
        """
        return {
            "format": "jaxheli-optim-result",
            "version": 1,
            "feasible": self.feasible,
            "feasible_per_speed": self.feasible_per_speed.tolist(),
            "outside_model": self.outside_model,
            "objective_before": self.before.objective,
            "objective_after": self.after.objective,
            "values": self.values,
            "gains": self.gains,
            "K": np.asarray(self.K).tolist(),
            "space": self.space.to_dict(),
            "goal": self.goal.to_dict(),
            "solver": dict(self.config.to_dict(), **self.settings),
            "seed": self.seed,
            "best_start": self.best_start,
            "starts": self.starts,
            "steps": self.steps,
            "wall_time_s": self.wall_time_s,
            "first_step_s": self.first_step_s,
            "steps_per_s": self.steps_per_s,
            "before": self.before.to_dict(),
            "after": self.after.to_dict(),
            "history": {k: _jsonable(v) for k, v in self.history.items()},
            "invalid_steps": self.invalid_steps(),
            "helicopter": self.helicopter.name,
            "message": self.message,
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as strict JSON (non-finite numbers as ``null``).

        Returns:
            The JSON text.
        """
        return json.dumps(_clean(self.to_dict()), indent=1, allow_nan=False)

    def save(self, out_dir: str | Path) -> tuple[Path, Path]:
        """Write ``result.json`` and ``helicopter.toml`` (atomically) into ``out_dir``.

        Args:
            out_dir: the folder (created if missing).

        Returns:
            The two paths written.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        rj = out / "result.json"
        atomic_write_text(rj, self.to_json() + "\n")
        ht = out / "helicopter.toml"
        self.helicopter.to_toml(ht)
        return rj, ht


def _fmt_gain(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return f"{v:.4g}"


# --------------------------------------------------------------------------- checkpoints
def _fingerprint(
    heli: Helicopter,
    space: DesignSpace,
    goal: Goal,
    solver: Solver,
    n_starts: int,
    seed: int,
    stopping: Stopping,
) -> str:
    """What a resumed run must share with the run that wrote its checkpoint (a given optax
    transformation counts by kind only: its functions have no stable description)."""
    ctl = {
        "steps": solver.steps,
        "ftol": stopping.ftol,
        "gtol": stopping.gtol,
        "patience": stopping.patience,
        "learning_rate": solver.learning_rate,
        "lr_final": solver.lr_final,
    }
    data = {
        "helicopter": heli.to_dict(),
        "space": space.to_dict(),
        "goal": goal.to_dict(),
        "solver": solver.static().to_dict(),
        "starts": n_starts,
        "seed": seed,
        "ctl": {k: float(v) for k, v in ctl.items()},
    }
    return json.dumps(data, sort_keys=True, default=str)


def save_checkpoint(path: Path, state: State, initial: Design, history: dict, meta: dict) -> None:
    """Write the optimiser state, initial designs and history, atomically (one ``.npz``).

    Args:
        path: the file.
        state: the per-start state.
        initial: the initial designs.
        history: per-step arrays by name.
        meta: JSON-able metadata (fingerprint, step, version).
    """
    leaves = jax.tree_util.tree_leaves(state)
    arrays = {f"state_{i:04d}": np.asarray(x) for i, x in enumerate(leaves)}
    arrays["initial_params"] = np.asarray(initial.params)
    arrays["initial_gains"] = np.asarray(initial.gains)
    for k, v in history.items():
        arrays[f"history_{k}"] = np.asarray(v)
    arrays["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


#: What reading a damaged ``.npz`` can raise (zip structure, member data, array headers).
_NPZ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError, NotImplementedError)

#: State fields read for every start when a run resumes; the others only for the starts still
#: running (a stopped start keeps its last design and optimiser state frozen and never uses
#: them again, and the non-finite step that stopped it may have left NaN there).
_ALWAYS_USED = ("best_design", "best_value")


def _leaf_name(path) -> str:
    """A state leaf's key path as text (``.best_design.gains``, ``.opt_state[1].mu.params``)."""
    return jax.tree_util.keystr(tuple(path))


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every entry of the ``.npz`` file at ``path``, read in full; :class:`CheckpointError`
    for a missing, unreadable, empty, foreign (not zip) or damaged file."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path}: no such file") from None
    except OSError as exc:
        raise CheckpointError(f"checkpoint {path} cannot be read: {exc.strerror or exc}") from None
    if not data:
        raise CheckpointError(f"checkpoint {path} is empty (0 bytes): not a checkpoint")
    if not data.startswith(b"PK"):
        # np.load would take it for a pickle and say so, which names neither file nor fault
        raise CheckpointError(f"checkpoint {path} is not a checkpoint: not an .npz (zip) archive")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except _NPZ_ERRORS as exc:
        raise CheckpointError(
            f"checkpoint {path} is truncated or damaged ({len(data)} bytes): {_one_line(exc)}"
        ) from None


def _check_no_nan(path: Path, state: State, params, gains) -> None:
    """:class:`CheckpointError` naming the first entry a resumed run would use that holds NaN
    (the initial designs, every start's best design and value, all of a running start)."""
    running = ~np.asarray(state.done, dtype=bool)
    named = [("initial_params", params, None), ("initial_gains", gains, None)]
    for field in State._fields:
        rows = None if field in _ALWAYS_USED else running
        for key, leaf in jax.tree_util.tree_flatten_with_path(getattr(state, field))[0]:
            named.append((f"state.{field}{_leaf_name(key)}", leaf, rows))
    for name, leaf, rows in named:
        a = np.asarray(leaf)
        if not np.issubdtype(a.dtype, np.inexact):
            continue
        bad = np.isnan(a).reshape(a.shape[0], -1).any(axis=1) if a.ndim else np.isnan(a)[None]
        if rows is not None and a.ndim:
            bad = bad & rows
        if np.any(bad):
            start = int(np.argmax(bad))
            raise CheckpointError(f"checkpoint {path} is damaged: NaN in {name} (start {start})")


def load_checkpoint(path: str | Path, template: State) -> tuple:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Args:
        path: the file.
        template: the run's initial state: the checkpoint's state must have its structure,
            shapes and dtypes.

    Returns:
        ``(state, initial params, initial gains, history, meta)``.

    Raises:
        CheckpointError: (one line naming ``path``) for a file that is missing, unreadable,
            empty, not an ``.npz`` archive, truncated or damaged, not written by
            :func:`save_checkpoint` (or by another version of it), of a different state, or
            holding NaN in what a resumed run would use (see :func:`_check_no_nan`).
    """
    path = Path(path)
    z = _read_npz(path)
    if "meta" not in z:
        raise CheckpointError(
            f"checkpoint {path} is not a place_roots checkpoint: it has no 'meta' entry"
        )
    try:
        meta = json.loads(str(z["meta"]))
    except (json.JSONDecodeError, UnicodeError):
        meta = None
    if not isinstance(meta, dict):
        raise CheckpointError(f"checkpoint {path} is not a place_roots checkpoint: bad 'meta'")
    if meta.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"checkpoint {path} has version {meta.get('version')!r}; this solver reads version "
            f"{CHECKPOINT_VERSION}: delete it or run without resume"
        )
    leaves, treedef = jax.tree_util.tree_flatten(template)
    names = [f"state_{i:04d}" for i in range(len(leaves))] + ["initial_params", "initial_gains"]
    missing = [k for k in names if k not in z]
    if missing:
        more = ", ..." if len(missing) > 3 else ""
        raise CheckpointError(
            f"checkpoint {path} is not a complete place_roots checkpoint: it lacks "
            f"{len(missing)} entries ({', '.join(missing[:3])}{more})"
        )
    new = []
    for i, t in enumerate(leaves):
        a = z[f"state_{i:04d}"]
        if a.shape != np.shape(t) or a.dtype != np.asarray(t).dtype:
            raise CheckpointError(f"checkpoint {path}: state does not fit this run")
        new.append(jnp.asarray(a))
    if f"state_{len(leaves):04d}" in z:
        raise CheckpointError(f"checkpoint {path}: state does not fit this run")
    state = jax.tree_util.tree_unflatten(treedef, new)
    _check_no_nan(path, state, z["initial_params"], z["initial_gains"])
    hist = {k[len("history_") :]: v for k, v in z.items() if k.startswith("history_")}
    return state, z["initial_params"], z["initial_gains"], hist, meta


# --------------------------------------------------------------------------- place_roots
def _as_initial(heli, design, goal, starts: int, seed: int, gain_spread: float) -> Design:
    if isinstance(design, DesignSpace):
        design = design.init(heli, n_speeds=goal.n_speeds)
    if not isinstance(design, Design):
        raise TypeError(f"design must be a DesignSpace or a Design, got {type(design).__name__}")
    if design.batch_size is None:
        design = design.space.starts(design, starts, seed=seed, gain_spread=gain_spread)
    elif starts not in (1, design.batch_size):
        raise ValueError(f"a batch of {design.batch_size} designs given with starts={starts}")
    n_sched = design.gains.shape[1]
    if design.space.scheduled and n_sched != goal.n_speeds:
        raise ValueError(
            f"scheduled gains for {n_sched} speeds but the goal has {goal.n_speeds} speeds"
        )
    if not design.space.scheduled and n_sched != 1:
        raise ValueError("unscheduled gains must have one gain set")
    return design


class _Problem(NamedTuple):
    """What one run optimises: the helicopter, the initial designs (one per start) and the
    goal split into its static structure and traced data."""

    heli: Helicopter
    goal: Goal
    kind: ModelKind
    initial: Design
    structure: GoalStructure
    data: dict
    flights: Any
    points: ModelPoint | None  # the model at every speed when the design does not change it

    @property
    def space(self) -> DesignSpace:
        return self.initial.space

    @property
    def n_starts(self) -> int:
        return int(self.initial.batch_size)


def _problem(heli, design, goal, starts: int, seed: int, gain_spread: float) -> _Problem:
    kind = get_model(goal.model)
    initial = _as_initial(heli, design, goal, starts, seed, gain_spread)
    space = initial.space
    if space.model != kind.name:
        raise ValueError(f"design space model {space.model!r} != goal model {kind.name!r}")
    missing = sorted(set(goal.costs) - set(space.param_names))
    if missing:
        raise ValueError(f"goal costs for parameter(s) {missing} that the design does not vary")
    flights = goal.flights()
    points = _hoisted_points_fn(kind.name)(heli, flights) if space.n_params == 0 else None
    return _Problem(heli, goal, kind, initial, goal.structure(), goal.data(), flights, points)


def _controls(solver: Solver, stopping: Stopping) -> dict[str, jax.Array]:
    """The traced solver numbers (a change does not recompile)."""
    return {
        "max_steps": jnp.asarray(solver.steps, jnp.int32),
        "ftol": jnp.asarray(stopping.ftol, float),
        "gtol": jnp.asarray(stopping.gtol, float),
        "patience": jnp.asarray(stopping.patience, jnp.int32),
        "learning_rate": jnp.asarray(solver.learning_rate, float),
        "lr_final": jnp.asarray(solver.lr_final, float),
    }


def _stepper(problem: _Problem, config: SolverConfig, ctl: dict) -> tuple[Callable, Callable]:
    """``(init(designs) -> State, step(State) -> (State, StepOut))`` of the cached program."""
    hoisted = problem.points is not None
    init_fn, step_fn, raw = _compiled(problem.space, problem.structure, config.static(), hoisted)
    p = problem
    name = _stored_name(problem.space, problem.structure, config.static(), hoisted)
    program: list = []

    def step(state):
        args = (state, p.heli, p.flights, p.data, p.points, ctl)
        if not program:  # the stored program where there is one (a warm start skips tracing)
            stored = None
            if name is not None:
                stored = stored_program(
                    name, raw, args, "the optimiser's step", _STORED,
                    config.compiler_options(),
                )  # fmt: skip
            program.append(step_fn if stored is None else stored)
        return program[0](*args)

    return init_fn, step


# The optimiser's steps read from or written to jaxheli's program store, by key.
_STORED: dict = {}


@functools.cache
def _optim_source_hash() -> str:
    # jaxheli hashes only its own source into a stored program's key; the step is optim's too
    return source_hash(Path(__file__).resolve().parent)


def _stored_name(space, structure, config, hoisted) -> tuple | None:
    """What identifies the compiled step beside its arguments: everything it closes over, by
    the bytes of its pickle (exact values, e.g. fixed gains). None where that cannot be stable
    across processes: a user objective function or an optax transformation of the user's."""
    if structure.objective is not None or not isinstance(config.optimizer, str):
        return None
    try:
        blob = pickle.dumps((space, structure, config, hoisted))
    except Exception:  # noqa: BLE001 - not picklable: compile as usual
        return None
    return ("optim.step", hashlib.sha256(blob).hexdigest(), _optim_source_hash())


#: Per-step history kept for each start (``Result.history``).
_HISTORY = ("value", "grad_norm", "n_feasible", "active", "n_trim_failed", "nonfinite")


def _resumed(ckpt: Path, state0: State, problem: _Problem, fp: str):
    """``(state, history)`` of a run continued from ``ckpt`` (checked against this run), or
    the fresh ``(state0, empty history)`` with a :class:`CheckpointWarning` when there is
    none."""
    hist = {k: [] for k in _HISTORY}
    if not ckpt.exists():
        warnings.warn(
            f"no checkpoint {ckpt} to resume from: starting a fresh run",
            CheckpointWarning,
            stacklevel=3,
        )
        return state0, hist
    state, p0, g0, h, meta = load_checkpoint(ckpt, state0)
    if meta.get("fingerprint") != fp:
        raise CheckpointError(
            f"checkpoint {ckpt} was written by a different run (helicopter, design "
            "space, goal, solver settings, starts or seed differ)"
        )
    initial = problem.initial
    if not (np.array_equal(p0, initial.params) and np.array_equal(g0, initial.gains)):
        raise CheckpointError(f"checkpoint {ckpt}: the initial designs differ from this run's")
    missing = sorted(set(hist) - set(h))
    if missing:
        raise CheckpointError(
            f"checkpoint {ckpt} lacks history {missing} (written by an older version): "
            "delete it or run without resume"
        )
    n_rows, n_starts = meta.get("step"), problem.n_starts
    if any(np.shape(h[k]) != (n_rows, n_starts) for k in hist):
        raise CheckpointError(
            f"checkpoint {ckpt} is damaged: its history does not hold {n_rows} steps "
            f"of {n_starts} starts"
        )
    return state, {k: list(np.asarray(h[k])) for k in hist}


class _Loop:
    """The host loop: steps until the budget or until every start has stopped, keeping the
    history, writing checkpoints and calling ``progress``."""

    def __init__(self, step, problem, solver, stopping, ckpt, every, fp, progress, t_start):
        self.step, self.problem, self.solver, self.stopping = step, problem, solver, stopping
        self.ckpt, self.ckpt_every, self.fp = ckpt, every, fp
        self.progress, self.t_start = progress, t_start
        self.pending: list[StepOut] = []

    def flush(self, hist: dict) -> None:
        for o in self.pending:
            for key in _HISTORY:
                hist[key].append(np.asarray(getattr(o, key)))
        self.pending.clear()

    def save(self, state: State, hist: dict, k: int) -> None:
        meta = {"fingerprint": self.fp, "step": k, "version": CHECKPOINT_VERSION}
        save_checkpoint(self.ckpt, state, self.problem.initial, _hist_arrays(hist), meta)

    def run(self, state: State, hist: dict, k: int) -> tuple[State, int, float]:
        """Steps from ``k`` on; returns the final state, the steps done and steps/s."""
        steps, every = self.solver.steps, self.stopping.check_every
        t_loop, k0 = time.perf_counter(), k
        while k < steps and not (k % every == 0 and bool(np.all(np.asarray(state.done)))):
            state, out = self.step(state)
            self.pending.append(out)
            k += 1
            if self.ckpt is not None and k % self.ckpt_every == 0:
                self.flush(hist)
                self.save(state, hist, k)
            if k % every == 0 or k == steps:
                self.flush(hist)
                if self.progress is not None:
                    p = self.problem
                    self.progress(
                        _progress(state, k, steps, p.n_starts, p.goal.n_speeds, hist, self.t_start)
                    )
        self.flush(hist)
        jax.block_until_ready(state.value)
        loop_s = time.perf_counter() - t_loop
        rate = (k - k0) / loop_s if loop_s > 0 and k > k0 else float("nan")
        if self.ckpt is not None:
            self.save(state, hist, k)
        return state, k, rate


def _validity_codes(heli: Helicopter, goal: Goal, aux: Aux) -> np.ndarray:
    """The library's validity code (:func:`jaxheli.validity.point_code`) of each speed."""
    out = {"roots": aux.report.roots, "converged": aux.report.converged}
    return np.asarray(_validity_fn()(heli, goal.flights(), out))


@functools.lru_cache(maxsize=1)
def _validity_fn() -> Callable:
    return jax.jit(jax.vmap(point_code, in_axes=(None, 0, 0)))


def _evaluation(problem: _Problem, heli: Helicopter, aux: Aux, value, i: int) -> Evaluation:
    """Start ``i``'s :class:`Evaluation` from a step's batched output, with validity codes."""
    one = jax.tree_util.tree_map(lambda x: x[i], aux)
    ev = Evaluation.from_aux(one, value[i], problem.goal, problem.kind.controls)
    ev.validity = _validity_codes(heli, problem.goal, one)
    return ev


def _best(step, state: State) -> tuple[int, StepOut, np.ndarray, np.ndarray]:
    """Each start's best design evaluated by the same step; the best start (feasible first,
    then the lowest objective), the step's output, the values and feasibility per start."""
    best_state = state._replace(design=state.best_design, done=jnp.zeros_like(state.done))
    _, out = step(best_state)
    vals = np.asarray(out.value)
    feas = np.asarray(jnp.all(out.aux.report.feasible, axis=-1))
    order = np.lexsort((np.where(np.isfinite(vals), vals, np.inf), ~feas))
    return int(order[0]), out, vals, feas


def place_roots(
    heli: Helicopter | Any,
    design: DesignSpace | Design | Any = None,
    goal: Goal | Any = None,
    *,
    solver: SolverConfig | None = None,
    stopping: Stopping | None = None,
    checkpointing: Checkpointing | None = None,
    starts: int | None = None,
    seed: int = 0,
    gain_spread: float | None = None,
    progress: bool | Callable[[Progress], None] | None = None,
    config: SolverConfig | None = None,
    **settings: Any,
) -> Result | Any:
    """Optimise ``design`` so that ``heli``'s closed-loop roots meet ``goal`` at every speed.

    ``heli`` may also be a linear plant (an :class:`optim.LinearPlant`, a list of them, or an
    :class:`optim.PlantFunction`): see :func:`optim.plant.place_roots_plant`, which the call
    is then handed to.

    Args:
        heli: the helicopter (its parameters are the start of the design).
        design: a :class:`DesignSpace` (start at ``heli``'s values, zero gains), one
            :class:`Design`, or a batch of designs (one start each). With one initial design,
            ``starts - 1`` random starts are added (:meth:`DesignSpace.starts`, ``seed``,
            ``gain_spread`` in gain units); all starts run together in one ``vmap``.
        goal: the :class:`Goal`.
        solver: a :class:`Solver` (optimiser: ``"adam"``, ``"lbfgs"`` or any
            ``optax.GradientTransformation``; learning rate, step budget, Jacobian mode), or a
            :class:`SolverConfig` (static settings only).
        stopping: a :class:`Stopping` (tolerances, patience, check interval).
        checkpointing: a :class:`Checkpointing` (directory, interval, resume).
        starts, seed, gain_spread: the multi-start (see ``design``; defaults 1 start and
            0.1 gain units for a helicopter).
        progress: ``None`` (default): a progress line on stderr when stderr is a terminal,
            as the command line shows it, with a note that the first step compiles; ``True``
            / ``False``: that line always / never; a callable: called with a
            :class:`Progress` every ``check_every`` steps instead.
        config: the older name of ``solver``.
        **settings: each setting of those objects by keyword, as :data:`optim.settings.KEYWORDS`
            lists: ``optimizer``, ``jacobian``, ``learning_rate``, ``lr_final``, ``steps``,
            ``ftol``, ``gtol``, ``patience``, ``check_every``, ``checkpoint`` (a folder),
            ``checkpoint_every``, ``resume``. A setting given both as a keyword and in an
            object must agree with it.

    Returns:
        A :class:`Result`: the best design over the starts (feasible first, then the lowest
        objective), the optimised helicopter, evaluations before and after, history and
        timings.

    Raises:
        ValueError: for a setting given twice with different values, settings out of range,
            a design space and goal of different models, goal costs for parameters the design
            does not vary, or a damaged or foreign checkpoint (:class:`CheckpointError`).
        TypeError: for an unknown keyword, or a design or goal of the wrong type.
    """
    from optim.plant import is_plant, place_roots_plant

    callback, owned = resolve_progress(progress)
    try:
        if is_plant(heli):
            return place_roots_plant(
                heli, design, goal, solver=solver, stopping=stopping,
                checkpointing=checkpointing, starts=starts, seed=seed, gain_spread=gain_spread,
                progress=callback, config=config, **settings,
            )  # fmt: skip
        return _place_roots_helicopter(
            heli, design, goal, solver, stopping, checkpointing, starts, seed, gain_spread,
            callback, owned, config, settings,
        )  # fmt: skip
    finally:
        if owned:
            callback.close()


def _place_roots_helicopter(
    heli, design, goal, solver, stopping, checkpointing, starts, seed, gain_spread, progress,
    announce, config, settings,
) -> Result:  # fmt: skip
    """:func:`place_roots` for a helicopter (``progress`` resolved to a callable or None;
    ``announce``: it is the library's own progress line, which also notes the compilation)."""
    t_start = time.perf_counter()
    if not isinstance(goal, Goal):
        raise TypeError(f"a helicopter's goal must be an optim.Goal, got {type(goal).__name__}")
    solver, stopping, checkpointing = resolve(
        solver, stopping, checkpointing, config=config, **settings
    )
    starts = 1 if starts is None else starts
    gain_spread = 0.1 if gain_spread is None else gain_spread
    problem = _problem(heli, design, goal, starts, seed, gain_spread)
    init_fn, step = _stepper(problem, solver, _controls(solver, stopping))
    state0 = init_fn(problem.initial)
    fp = _fingerprint(heli, problem.space, goal, solver, problem.n_starts, seed, stopping)
    ckpt = checkpointing.directory
    ckpt = Path(ckpt) / CHECKPOINT_NAME if ckpt is not None else None
    state, hist = state0, {k: [] for k in _HISTORY}
    if checkpointing.resume:
        state, hist = _resumed(ckpt, state0, problem, fp)

    # "before": the initial designs, evaluated by the same compiled step. Timed from the call:
    # a design without helicopter parameters compiles its model (points) before this step.
    if announce:
        progress.note(
            f"optimise: the first step compiles the {goal.model} model, its roots and their "
            "gradients for this problem, once..."
        )
    new_state, out0 = step(state0)
    jax.block_until_ready(out0.value)
    first_step_s = time.perf_counter() - t_start
    heli0 = problem.space.helicopter(heli, problem.initial[0])
    before = _evaluation(problem, heli0, out0.aux, out0.value, 0)
    loop = _Loop(step, problem, solver, stopping, ckpt, checkpointing.every, fp, progress, t_start)
    k = len(hist["value"])
    if k == 0:  # fresh run: the first step is already done
        state, k = new_state, 1
        loop.pending.append(out0)
    state, k, steps_per_s = loop.run(state, hist, k)

    b, out_b, vals, feas_all = _best(step, state)
    return _result(problem, state, b, out_b, vals, feas_all, before, hist, k, solver, stopping,
                   seed, gain_spread, t_start, first_step_s, steps_per_s)  # fmt: skip


def _result(problem, state, b, out_b, vals, feas_all, before, hist, k, solver, stopping, seed,
            gain_spread, t_start, first_step_s, steps_per_s) -> Result:  # fmt: skip
    """The :class:`Result` of a finished run whose best start is ``b``."""
    space, heli = problem.space, problem.heli
    best = state.best_design[b]
    desc = space.describe(best)
    heli_opt = space.helicopter(heli, best)
    after = _evaluation(problem, heli_opt, out_b.aux, out_b.value, b)
    message = ""
    try:
        heli_opt = Helicopter.from_dict(heli_opt.to_dict(), name=heli.name)
    except (ValueError, TypeError) as exc:
        message = f"the optimised helicopter does not pass validation: {exc}"
    status = np.asarray(state.status)
    steps_done = np.asarray(state.step)
    start_info = [
        {
            "start": i,
            "objective": _jsonable(vals[i]),
            "feasible": bool(feas_all[i]),
            "status": STATUS[int(status[i])],
            "steps": int(steps_done[i]),
            "design": space.describe(state.best_design[i]),
        }
        for i in range(problem.n_starts)
    ]
    return Result(
        space=space,
        goal=problem.goal,
        design=best,
        values=desc["params"],
        gains=desc["gains"],
        K=np.asarray(desc["K"]),
        helicopter=heli_opt,
        before=before,
        after=after,
        best_start=b,
        starts=start_info,
        history=_hist_arrays(hist),
        steps=int(k),
        wall_time_s=time.perf_counter() - t_start,
        first_step_s=first_step_s,
        steps_per_s=steps_per_s,
        config=solver.static(),
        seed=seed,
        settings={
            "learning_rate": solver.learning_rate,
            "lr_final": solver.lr_final,
            "steps": solver.steps,
            "ftol": stopping.ftol,
            "gtol": stopping.gtol,
            "patience": stopping.patience,
            "starts": problem.n_starts,
            "gain_spread": gain_spread,
        },
        message=message,
    )


def _hist_arrays(hist: dict) -> dict[str, np.ndarray]:
    out = {}
    for key, rows in hist.items():
        if rows:
            out[key] = np.stack(rows)
        else:
            out[key] = np.zeros((0,))
    if "active" in out and out["active"].size:
        act = out["active"].astype(bool)
        for key in ("value", "grad_norm"):
            out[key] = np.where(act, out[key].astype(float), np.nan)
    return out


def _progress(state, k, steps, n_starts, n_speeds, hist, t_start) -> Progress:
    bv = np.asarray(state.best_value)
    done = np.asarray(state.done)
    nf = hist["n_feasible"][-1] if hist["n_feasible"] else np.zeros(n_starts)
    return Progress(
        step=int(k),
        max_steps=int(steps),
        best_value=float(np.min(bv)),
        active_starts=int(np.sum(~done)),
        n_starts=n_starts,
        feasible_starts=int(np.sum(np.asarray(nf) == n_speeds)),
        elapsed_s=time.perf_counter() - t_start,
    )


# --------------------------------------------------------------------------- evaluation
def batch_evaluator(
    heli: Helicopter,
    space: DesignSpace,
    goal: Goal,
    n: int,
    *,
    optimizer: str | optax.GradientTransformation = "adam",
    jacobian: str = "forward",
) -> Callable[[Design], StepOut]:
    """An evaluator of batches of designs through the *solver's own* compiled step (the one
    :func:`place_roots` uses with ``starts=n`` and the same optimiser), so that evaluating a
    grid or finite differences costs no compilation of its own. The optimiser update it also
    computes is discarded.

    Args:
        heli: the helicopter.
        space: the design space.
        goal: the goal.
        n: the batch size every call must have.
        optimizer: as :class:`SolverConfig` (it selects the compiled step).
        jacobian: ``"forward"`` or ``"reverse"``.

    Returns:
        ``f(designs) -> StepOut``: value, gradient (raw variables, a :class:`Design`) and the
        report of every speed; ``f`` raises ``ValueError`` for a batch of another size.

    Raises:
        ValueError: for an unknown optimiser or Jacobian mode.
    """
    config = SolverConfig(optimizer=optimizer, jacobian=jacobian)
    structure = goal.structure()
    data = goal.data()
    flights = goal.flights()
    hoisted = space.n_params == 0
    kind = get_model(goal.model)
    points = _hoisted_points_fn(kind.name)(heli, flights) if hoisted else None
    init_fn, step_fn, _ = _compiled(space, structure, config, hoisted)
    ctl = {
        "max_steps": jnp.asarray(1, jnp.int32),
        "ftol": jnp.asarray(0.0, float),
        "gtol": jnp.asarray(0.0, float),
        "patience": jnp.asarray(1, jnp.int32),
        "learning_rate": jnp.asarray(0.0, float),
        "lr_final": jnp.asarray(1.0, float),
    }

    def f(designs: Design) -> StepOut:
        if designs.batch_size != n:
            raise ValueError(f"expected a batch of {n} designs, got {designs.batch_size}")
        _, out = step_fn(init_fn(designs), heli, flights, data, points, ctl)
        return out

    return f


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _evaluate_fn(space: DesignSpace, structure: GoalStructure):
    objective = make_objective(space, structure, "reverse")
    return jax.jit(
        jax.vmap(lambda d, h, f, g: objective(d, h, f, g, None), in_axes=(0, None, None, None))
    )


def evaluate(heli: Helicopter, design: Design, goal: Goal) -> list[Evaluation] | Evaluation:
    """Objective, roots, margins and validity of a design, forward only (its own
    compilation, independent of the solver's).

    Args:
        heli: the helicopter (the design's parameters replace its values).
        design: one design or a batch.
        goal: the goal.

    Returns:
        One :class:`Evaluation`, or a list (one per design of a batch).
    """
    single = design.batch_size is None
    batch = Design(design.space, design.params[None], design.gains[None]) if single else design
    kind = get_model(goal.model)
    fn = _evaluate_fn(batch.space, goal.structure())
    value, aux = fn(batch, heli, goal.flights(), goal.data())
    evals = []
    for i in range(batch.batch_size):
        one = jax.tree_util.tree_map(lambda x, i=i: x[i], aux)
        ev = Evaluation.from_aux(one, value[i], goal, kind.controls)
        ev.validity = _validity_codes(batch.space.helicopter(heli, batch[i]), goal, one)
        evals.append(ev)
    return evals[0] if single else evals


def objective_values(heli: Helicopter, design: Design, goal: Goal) -> np.ndarray:
    """Objective of each design of a batch (forward only).

    Args:
        heli: the helicopter.
        design: a batch of S designs.
        goal: the goal.

    Returns:
        The objectives (S,).
    """
    fn = _evaluate_fn(design.space, goal.structure())
    value, _ = fn(design, heli, goal.flights(), goal.data())
    return np.asarray(value)


def value_and_grad(
    heli: Helicopter, design: Design, goal: Goal, *, jacobian: str = "forward"
) -> tuple[jax.Array, Design]:
    """The objective and its gradient at one design (its own compilation).

    Args:
        heli: the helicopter.
        design: one design.
        goal: the goal.
        jacobian: ``"forward"`` or ``"reverse"`` differentiation through the model.

    Returns:
        ``(value, gradient)``, the gradient a :class:`Design` of raw variables.
    """
    fn = _vg_fn(design.space, goal.structure(), jacobian, design.space.n_params == 0)
    points = None
    if design.space.n_params == 0:
        points = _hoisted_points_fn(goal.model)(heli, goal.flights())
    return fn(design, heli, goal.flights(), goal.data(), points)


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _vg_fn(space, structure, jacobian, hoisted):
    objective = make_objective(space, structure, jacobian)

    def f(d, h, fl, g, pts):
        return objective(d, h, fl, g, pts if hoisted else None)[0]

    return jax.jit(jax.value_and_grad(f))


__all__ = [
    "KNOT",
    "Checkpointing",
    "CheckpointError",
    "CheckpointWarning",
    "batch_evaluator",
    "Evaluation",
    "Progress",
    "Result",
    "Solver",
    "SolverConfig",
    "Stopping",
    "evaluate",
    "make_objective",
    "model_points",
    "objective_values",
    "open_loop",
    "place_roots",
    "value_and_grad",
]
