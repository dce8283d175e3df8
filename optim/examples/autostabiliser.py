"""Gain design for a pitch autostabiliser ``B1 = k_theta theta + k_q q`` (MODEL.md 8).

Gains only, so the helicopter does not change and its models at the design speeds are computed
once. Two designs for ``generic_hingeless`` from hover to 140 kt with zeta >= 0.6 and
Re <= -0.15 1/s and a small gain-magnitude cost:

* one gain set for every speed (the default);
* a gain schedule, one set per speed (``Gains(..., scheduled=True)``).

Each prints its gains and the closed-loop roots; the quasi-static flapping bound (roots below a
third of gamma Omega / 16) is checked at every speed.

Run: ``python -m optim.examples.autostabiliser`` (about 40 s on a 2-core CPU, most of it
compilation; longer when the machine is busy).
"""

from __future__ import annotations

import time

import jax

jax.config.update("jax_enable_x64", True)

import jaxheli  # noqa: E402
import optim  # noqa: E402

ZETA_MIN = 0.6
SIGMA_MIN = 0.15


def main() -> tuple[optim.Result, optim.Result]:
    t0 = time.perf_counter()
    heli = jaxheli.presets.load("generic_hingeless")
    goal = optim.Goal.from_knots(
        [0, 20, 40, 60, 80, 100, 120, 140],
        zeta_min=ZETA_MIN,
        sigma_min=SIGMA_MIN,
        gain_weight=0.01,
    )
    fixed = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}))
    one = optim.place_roots(heli, fixed, goal, starts=4, steps=400, seed=0)
    print("one gain set for all speeds:")
    print(one.summary())
    sched = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}, scheduled=True))
    start = sched.init(
        heli, gains={k: v for k, v in one.gains.items()}, n_speeds=goal.n_speeds
    )  # warm start from the single set
    # from a good start, smaller steps (Adam moves every coordinate by about the learning rate)
    many = optim.place_roots(
        heli, start, goal, starts=4, steps=400, seed=0, learning_rate=0.01, gain_spread=0.02
    )
    print("\nscheduled gains (one set per speed):")
    print(many.summary())
    print("\ngain schedule:")
    print(f"{'kt':>6} {'k_theta (rad/rad)':>18} {'k_q (s)':>9}")
    for i, kt in enumerate(goal.knots):
        print(f"{kt:>6g} {many.gains['B1/theta'][i]:>18.4f} {many.gains['B1/q'][i]:>9.4f}")
    print(f"\ntotal {time.perf_counter() - t0:.1f} s")
    return one, many


if __name__ == "__main__":
    main()
