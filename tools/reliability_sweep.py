"""The 1e5-point random sweep of docs/PRECISION.md: how many points are flagged and
why, whether any unflagged point is non-finite, and float32 against float64 on the same points.

Run: ``python tools/reliability_sweep.py`` (about a minute on a 2-core CPU).
"""

from __future__ import annotations

import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxheli  # noqa: E402

S = jaxheli.sweeps
N = 100_000
SPEEDS_M_S = np.array([-10.0, 149.0])


def _params(h) -> dict[str, np.ndarray]:
    m, om = float(h.mass.mass), float(h.rotor.omega)
    return {
        "rotor.lambda_beta": np.array([1.0, 1.3]),
        "tailplane.volume_ratio": np.array([0.0, 0.3]),
        "mass.cg_x": np.array([-0.3, 0.3]),
        "mass.mass": np.array([0.7 * m, 1.3 * m]),
        "rotor.omega": np.array([0.85 * om, 1.15 * om]),
        "flight.density": np.array([0.8, 1.3]),
        "flight.climb_angle": np.array([-0.1, 0.1]),
    }


def _run(h):
    t = time.perf_counter()
    r = S.sweep(
        jaxheli.pipelines.longitudinal_roots, h, _params(h), speeds=SPEEDS_M_S, mode="random",
        n=N, seed=0, progress=False,
    )  # fmt: skip
    return r, time.perf_counter() - t


def _worst_match(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row, the largest |a_i - b_j| / max(|a_i|, 0.05) over a greedy matching."""
    out = np.empty(len(a))
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        y, w = list(y), 0.0
        for z in x:
            j = int(np.argmin([abs(z - q) for q in y]))
            w = max(w, abs(z - y.pop(j)) / max(abs(z), 0.05))
        out[k] = w
    return out


def main() -> None:
    h = jaxheli.presets.load("generic_hingeless")
    r, wall = _run(h)
    codes = np.asarray(r.reasons).reshape(-1)
    roots = np.asarray(r["roots"]).reshape(r.n_points, -1)
    valid = codes == 0
    print(
        f"float64: {r.n_points} points in {wall:.1f} s; flagged {r.n_invalid}: {r.reason_counts()}"
    )
    print(
        f"non-finite among the {int(valid.sum())} unflagged:",
        int(np.sum(~np.isfinite(roots[valid]).all(1))),
    )
    cols = r.columns()
    mu = np.abs(cols["speed"]) / (cols["rotor.omega"] * float(h.rotor.radius))
    failed = (codes & 1) != 0
    print(
        f"trim failures: smallest mu {mu[failed].min():.3f}, "
        f"{int(np.sum(failed & (mu <= 0.5)))} at mu <= 0.5"
    )
    with jax.enable_x64(False):
        r32, wall32 = _run(h)
    codes32 = np.asarray(r32.reasons).reshape(-1)
    both = valid & (codes32 == 0)
    roots32 = np.asarray(r32["roots"]).reshape(r32.n_points, -1).astype(complex)
    err = _worst_match(roots[both], roots32[both])
    print(
        f"float32: {wall32:.1f} s; flagged {r32.n_invalid}: {r32.reason_counts()}; valid in both "
        f"{int(both.sum())}, validity changes {int(np.sum(valid != (codes32 == 0)))}; roots "
        f"median {np.median(err):.1e}, 99.9% {np.quantile(err, 0.999):.1e}, worst {err.max():.1e}"
    )


if __name__ == "__main__":
    main()
