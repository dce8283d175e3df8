"""Hub stiffness against tailplane size: the least tailplane for each hub stiffness.

A stiffer hub raises the pitch damping Mq but also the speed and incidence instabilities Mu and
Mw (MODEL.md 4); a bigger tailplane adds incidence stability and pitch damping at speed
(MODEL.md 5). For each hub stiffness ``K_beta`` (held fixed), the smallest tailplane volume ratio
``V_T`` is found for which, with a fixed pitch autostabiliser ``B1 = 0.1 theta + 0.05 q``, every
longitudinal root meets zeta >= 0.5 and Re <= -0.15 1/s at 0, 60 and 120 kt (a cost on V_T
pulls it down, the region holds it up). The curve ``V_T,min(K_beta)`` is the trade-off. Each row
says in words whether every bound is met and, if not, which bound fails at which speed by how
much (and whether ``V_T`` is pressed against a bound of its interval), and how the optimiser
stopped (the step budget, or early by its tolerance).

The helicopter is an argument of the compiled step, not part of its structure, so each point of
the curve reuses the one compilation: only the first optimisation pays for it.

Run: ``python -m optim.examples.stiffness_tailplane_tradeoff`` (about a minute on a 2-core CPU,
nearly all of it the first row's compilation; two minutes when the machine is busy).
"""

from __future__ import annotations

import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxheli  # noqa: E402
import optim  # noqa: E402

HUB_STIFFNESS = (4e4, 6e4, 9e4, 1.4e5, 2.2e5, 3.4e5)  # N m/rad per blade
STEPS = 250  # step budget per optimisation


def verdict(res: optim.Result, goal: optim.Goal, param: optim.Param, value: float) -> str:
    """Which bounds the best design meets, in words: each failed bound with its speed and
    margin, and whether the parameter sits at an end of its interval."""
    ev = res.after
    failed = []
    for i, kt in enumerate(ev.speeds_kt):
        if not ev.converged[i]:
            failed.append(f"trim fails at {kt:g} kt")
            continue
        if ev.zeta_margin[i] < 0:
            failed.append(
                f"zeta >= {goal.zeta_min:g} fails at {kt:g} kt by {-ev.zeta_margin[i]:.3g}"
            )
        if ev.sigma_margin[i] < 0:
            failed.append(
                f"Re <= -{goal.sigma_min:g} 1/s fails at {kt:g} kt by {-ev.sigma_margin[i]:.3g} 1/s"
            )
        if not ev.controls_ok[i]:
            failed.append(f"a control margin fails at {kt:g} kt")
        if not ev.in_model[i]:
            failed.append(f"roots beyond the flapping bound at {kt:g} kt")
    text = "meets every bound" if not failed else "INFEASIBLE: " + "; ".join(failed)
    edge = 0.02 * (param.upper - param.lower)
    if value > param.upper - edge:
        text += f" (V_T at its upper bound {param.upper:g})"
    elif value < param.lower + edge:
        text += f" (V_T at its lower bound {param.lower:g})"
    return text


def stopped(res: optim.Result, budget: int) -> str:
    """How the best start's optimiser stopped, in words."""
    info = res.starts[res.best_start]
    why = {
        "ftol": "no progress beyond ftol",
        "gtol": "gradient below gtol",
        "not finite": "non-finite objective",
    }.get(info["status"])
    if info["steps"] < budget and why:
        return f"optimiser stopped early after {info['steps']} of {budget} steps ({why})"
    return f"optimiser used its whole {budget}-step budget"


def main(stiffnesses=HUB_STIFFNESS) -> list[optim.Result]:
    t0 = time.perf_counter()
    base = jaxheli.presets.load("generic_hingeless")
    sas = np.zeros((2, 4))  # rows (B1, theta0), columns (u, w, q, theta)
    sas[0, 2], sas[0, 3] = 0.05, 0.1
    space = optim.DesignSpace(
        params=[optim.Param("tailplane.volume_ratio", 0.02, 0.5)], fixed_gains=sas
    )
    goal = optim.Goal.from_knots(
        [0, 60, 120], zeta_min=0.5, sigma_min=0.15, costs={"tailplane.volume_ratio": 0.02}
    )
    print(
        f"{'K_beta (N m/rad)':>17} {'lambda_beta':>11} {'V_T,min':>8} {'S_T (m^2)':>9} "
        f"{'time (s)':>8}  verdict; optimiser"
    )
    results = []
    vt = space.params[0]
    for k in stiffnesses:
        heli = jaxheli.with_params(base, {"rotor.hub_stiffness": float(k)})
        t = time.perf_counter()
        res = optim.place_roots(heli, space, goal, starts=3, steps=STEPS, seed=0)
        lb = float(heli.rotor.lambda_beta)
        value = res.values["tailplane.volume_ratio"]
        words = f"{verdict(res, goal, vt, value)}; {stopped(res, STEPS)}"
        print(
            f"{k:>17.4g} {lb:>11.4f} {value:>8.4f} {float(res.helicopter.tailplane.area):>9.3f} "
            f"{time.perf_counter() - t:>8.1f}  {words}"
        )
        results.append(res)
    print(f"\n(the first row includes compilation); total {time.perf_counter() - t0:.1f} s")
    return results


if __name__ == "__main__":
    main()
