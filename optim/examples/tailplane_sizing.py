"""Tailplane sizing for a hingeless rotor across speed.

The smallest tailplane volume ratio ``V_T = S_T l_T / (s A R)`` (the arm held, the area
changing, MODEL.md 5) for which, with a fixed pitch autostabiliser ``B1 = 0.1 theta + 0.05 q``
(rad/rad, rad/(rad/s)), every longitudinal root of ``generic_hingeless`` has damping ratio
>= 0.4 and real part <= -0.08 1/s from 40 to 140 kt. The tailplane cost (weight on V_T's place
in its bounds) pulls it small; the root-region penalty pushes it up where the speed needs it.

Run: ``python -m optim.examples.tailplane_sizing`` (about 80 s on a busy 2-core CPU, mostly
compilation).
"""

from __future__ import annotations

import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxheli  # noqa: E402
import optim  # noqa: E402


def main() -> optim.Result:
    t0 = time.perf_counter()
    heli = jaxheli.presets.load("generic_hingeless")
    sas = np.zeros((2, 4))  # rows (B1, theta0), columns (u, w, q, theta)
    sas[0, 2], sas[0, 3] = 0.05, 0.1
    space = optim.DesignSpace(
        params=[optim.Param("tailplane.volume_ratio", 0.01, 0.6)], fixed_gains=sas
    )
    goal = optim.Goal.from_knots(
        [40, 60, 80, 100, 120, 140],
        zeta_min=0.4,
        sigma_min=0.08,
        costs={"tailplane.volume_ratio": 0.05},
    )
    result = optim.place_roots(heli, space, goal, starts=3, steps=200, seed=0)
    print(result.summary())
    vt0 = float(heli.volume_ratio)
    vt = result.values["tailplane.volume_ratio"]
    area = float(result.helicopter.tailplane.area)
    print(
        f"\ntailplane volume ratio {vt0:.4f} -> {vt:.4f} (area {heli.tailplane.area:.3f} -> "
        f"{area:.3f} m^2 at arm {heli.tailplane.arm:.2f} m); {time.perf_counter() - t0:.1f} s"
    )
    return result


if __name__ == "__main__":
    main()
