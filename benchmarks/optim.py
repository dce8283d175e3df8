"""Benchmark of the root-placement optimiser: time to convergence and step cost.

Cases (float64, CPU by default):

* ``lon``: ``generic_hingeless``, 2 helicopter parameters (hub stiffness, log scale; tailplane
  volume ratio) + 2 gains (``B1 = k_theta theta + k_q q``) over 8 speeds (0-140 kt),
  longitudinal model, region zeta >= 0.35, Re <= -0.05 1/s, 4 starts, Adam.
  Target: converged in under 30 s *including* compilation.
* ``lon-lbfgs``: the same with L-BFGS (``optax.lbfgs``, zoom line search): it converges (stops
  on ``ftol``) where Adam runs to its budget, but its step compiles the objective twice;
* ``coupled``: 3 parameters (hub stiffness, tailplane volume ratio, fin area) + 5 gains
  (pitch, roll and yaw loops) over 8 speeds on the coupled model, when the library has it.

Measured per case:

* ``first_run``: a fresh :func:`optim.place_roots` (compilation included): wall time, the first
  step (compilation + one step), steps taken and why each start stopped;
* ``second_run``: the same call again (the step is cached: compilation excluded);
* ``step_s``: one optimiser step for all starts (value, gradient, update, report), best of
  several; ``steps_per_s`` its inverse;
* ``objective_s``: one forward-only objective evaluation of the same batch of designs
  (separately compiled, its compile time reported too);
* ``grad_step_over_objective``: their ratio (target: at most 4).

Run ``python -m benchmarks.optim`` (``--quick`` for the lon case with a short budget,
``--out PATH``; default ``benchmarks/results/optim.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from benchmarks.pipeline import OUT_HELP, default_out

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "optim.json"
SPEEDS_KT = (0, 20, 40, 60, 80, 100, 120, 140)


def _problem(case: str):
    import jaxheli
    import optim

    heli = jaxheli.presets.load("generic_hingeless")
    if case in ("lon", "lon-lbfgs"):
        params = [
            optim.Param("rotor.hub_stiffness", 2e4, 6e5, "log"),
            optim.Param("tailplane.volume_ratio", 0.02, 0.5),
        ]
        model, gains = optim.Gains.preset("lon")
        costs = {"rotor.hub_stiffness": 0.02, "tailplane.volume_ratio": 0.02}
        zeta_min, sigma_min = 0.35, 0.05
    elif case == "coupled":
        params = [
            optim.Param("rotor.hub_stiffness", 2e4, 6e5, "log"),
            optim.Param("tailplane.volume_ratio", 0.02, 0.5),
            optim.Param("fin.area", 0.3, 3.0),
        ]
        model, gains = optim.Gains.preset("coupled")
        costs = {"tailplane.volume_ratio": 0.02, "fin.area": 0.02}
        zeta_min, sigma_min = 0.2, 0.02
    else:
        raise ValueError(f"unknown case {case!r}")
    space = optim.DesignSpace(params=params, gains=gains, model=model)
    goal = optim.Goal.from_knots(
        SPEEDS_KT, model=model, zeta_min=zeta_min, sigma_min=sigma_min, costs=costs,
        gain_weight=0.01,
    )  # fmt: skip
    return heli, space, goal


def _loadavg():
    """1, 5 and 15 minute load averages (the machine may be shared: timings depend on it)."""
    try:
        return list(os.getloadavg())
    except OSError:  # pragma: no cover
        return None


def _best_time(fn, repeats: int) -> float:
    import jax

    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best


def run_case(case: str, *, steps: int, starts: int, repeats: int) -> dict:
    import jax
    import jax.numpy as jnp

    import optim
    from optim.solver import SolverConfig, _compiled, _evaluate_fn

    heli, space, goal = _problem(case)
    optimizer = "lbfgs" if case.endswith("lbfgs") else "adam"
    out: dict = {
        "optimizer": optimizer,
        "case": case,
        "model": goal.model,
        "params": list(space.param_names),
        "gains": list(space.gain_names),
        "speeds_kt": list(SPEEDS_KT),
        "starts": starts,
        "step_budget": steps,
    }
    t = time.perf_counter()
    r1 = optim.place_roots(
        heli, space, goal, starts=starts, steps=steps, seed=0, optimizer=optimizer
    )
    out["first_run"] = {
        "wall_s": time.perf_counter() - t,
        "first_step_s": r1.first_step_s,
        "steps": r1.steps,
        "status": [s["status"] for s in r1.starts],
        "steps_per_start": [s["steps"] for s in r1.starts],
        "objective_before": r1.before.objective,
        "objective_after": r1.objective,
        "feasible": r1.feasible,
        "outside_model": r1.outside_model,
        "values": r1.values,
        "gains": r1.gains,
    }
    t = time.perf_counter()
    r2 = optim.place_roots(
        heli, space, goal, starts=starts, steps=steps, seed=0, optimizer=optimizer
    )
    out["second_run"] = {
        "wall_s": time.perf_counter() - t,
        "steps": r2.steps,
        "same_result": r2.objective == r1.objective,
    }
    # step cost and objective cost on the same batch of designs
    designs = space.starts(space.init(heli), starts, seed=0)
    init_fn, step_fn = _compiled(space, goal.structure(), SolverConfig(optimizer=optimizer), False)
    state = init_fn(designs)
    ctl = {
        "max_steps": jnp.asarray(10**9, jnp.int32),
        "ftol": jnp.asarray(0.0),
        "gtol": jnp.asarray(0.0),
        "patience": jnp.asarray(10**9, jnp.int32),
        "learning_rate": jnp.asarray(0.05),
        "lr_final": jnp.asarray(1.0),
    }
    flights, data = goal.flights(), goal.data()
    step_s = _best_time(lambda: step_fn(state, heli, flights, data, None, ctl)[1].value, repeats)
    ev = _evaluate_fn(space, goal.structure())
    t = time.perf_counter()
    jax.block_until_ready(ev(designs, heli, flights, data)[0])
    obj_compile = time.perf_counter() - t
    obj_s = _best_time(lambda: ev(designs, heli, flights, data)[0], repeats)
    out.update(
        step_s=step_s,
        steps_per_s=1.0 / step_s,
        objective_s=obj_s,
        objective_first_call_s=obj_compile,
        grad_step_over_objective=step_s / obj_s,
        target_first_run_under_30_s=bool(out["first_run"]["wall_s"] < 30.0),
        target_ratio_at_most_4=bool(step_s / obj_s <= 4.0),
    )
    return out


def main(quick: bool = False, out: str | Path | None = None, cases=None) -> dict:
    """Run the benchmark and write its JSON; return the results."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import optim
    from benchmarks.pipeline import machine_info

    if cases is None:
        cases = (
            ["lon"]
            if quick
            else ["lon", "lon-lbfgs"] + (["coupled"] if "coupled" in optim.model_names() else [])
        )
    steps = 100 if quick else 300
    repeats = 5 if quick else 20
    results = {
        "benchmark": "optim",
        "description": "optim.place_roots: time to convergence, step and objective cost",
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "dtype": "float64",
        "quick": quick,
        "machine": machine_info(),
        "load_average_start": _loadavg(),
        "cases": [],
    }
    for case in cases:
        print(f"optim benchmark: {case} ...", flush=True)
        res = run_case(case, steps=steps, starts=4, repeats=repeats)
        results["cases"].append(res)
        fr = res["first_run"]
        print(
            f"  first run {fr['wall_s']:.1f} s (first step {fr['first_step_s']:.1f} s, "
            f"{fr['steps']} steps, {fr['status']}), second run "
            f"{res['second_run']['wall_s']:.2f} s; step {res['step_s'] * 1e3:.2f} ms "
            f"({res['steps_per_s']:.0f}/s), objective {res['objective_s'] * 1e3:.2f} ms, "
            f"ratio {res['grad_step_over_objective']:.2f}; feasible {fr['feasible']}",
            flush=True,
        )
    results["load_average_end"] = _loadavg()
    path = Path(out) if out is not None else DEFAULT_OUT
    from jaxheli.io import atomic_write_text
    from optim.solver import _clean

    atomic_write_text(path, json.dumps(_clean(results), indent=1) + "\n")
    print(f"wrote {path}")
    return results


def _cli(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.optim", description=__doc__)
    p.add_argument("--quick", action="store_true", help="lon case only, short budget")
    p.add_argument("--out", default=None, help=OUT_HELP)
    p.add_argument("--case", action="append", choices=("lon", "lon-lbfgs", "coupled"), default=None)
    a = p.parse_args(argv)
    main(quick=a.quick, out=a.out or default_out(DEFAULT_OUT, a.quick), cases=a.case)
    return 0


if __name__ == "__main__":
    sys.exit(_cli())
