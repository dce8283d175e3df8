"""Static output feedback for a linear plant: COMPleib's HE1 helicopter (any plant works).

HE1 (Leibfritz's COMPleib collection; Singh and Coelho's VTOL helicopter, longitudinal motion)
has four states, two inputs and one measured output, and is unstable (a pair at
``+0.276 +/- 0.258j`` 1/s). The design is the gain matrix ``K`` (2 x 1) of ``u = K y`` that
minimises the closed-loop spectral abscissa ``max Re lambda(A + B K C)`` plus a small cost
``0.01 sum K^2`` on the gains (without it the abscissa keeps falling as the gains grow without
bound). Defaults: 16 starts and an annealed temperature (:class:`optim.SpectralAbscissa`).

Then the same gains for two operating points at once (the plant and one with ``A`` 10 % larger),
and a gain schedule (one ``K`` per operating point).

Run: ``python -m optim.examples.output_feedback`` (about a minute on a busy 2-core CPU, mostly
compilation).
"""

from __future__ import annotations

import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import optim  # noqa: E402

A = np.array(
    [
        [-0.0366, 0.0271, 0.0188, -0.4555],
        [0.0482, -1.01, 0.0024, -4.0208],
        [0.1002, 0.3681, -0.7070, 1.42],
        [0.0, 0.0, 1.0, 0.0],
    ]
)
B = np.array([[0.4422, 0.1761], [3.5446, -7.5922], [-5.52, 4.49], [0.0, 0.0]])
C = np.array([[0.0, 1.0, 0.0, 0.0]])


def main() -> list[optim.PlantResult]:
    t0 = time.perf_counter()
    goal = optim.SpectralAbscissa(gain_weight=0.01)
    plant = optim.LinearPlant(A, B, C)
    one = optim.place_roots(plant, optim.OutputFeedback(), goal)
    print(one.summary())
    print("K =", np.array2string(one.K, precision=5))
    plants = [plant, optim.LinearPlant(1.1 * A, B, C)]
    both = optim.place_roots(plants, optim.OutputFeedback(), goal)
    print("\none gain set for two operating points:")
    print(both.summary())
    sched = optim.place_roots(plants, optim.OutputFeedback(scheduled=True), goal)
    print("\none gain set per operating point:")
    print(sched.summary())
    print(f"\ntotal {time.perf_counter() - t0:.1f} s")
    return [one, both, sched]


if __name__ == "__main__":
    main()
