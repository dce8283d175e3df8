"""The library against what a user would otherwise write, measured side by side in one run.

Baselines (plain NumPy, no JAX: :mod:`benchmarks.numpy_model`, the same physics ported):

* **per-point loop**: for each flight condition, trim by Newton with a forward-difference
  Jacobian, stability derivatives by central differences, ``numpy.linalg.eigvals`` of A (and,
  timed separately, ``control.damp`` of the state-space model, as a MATLAB-style script would);
* **vectorised NumPy**: the same code on arrays of points (batched Newton, batched
  ``numpy.linalg.solve`` / ``eigvals`` on the stack).

The library: ``jax.jit(jax.vmap(roots(longitudinal(heli, flight).A, method="closed")))`` over
a batch of flights (public API only; the 4x4 closed-form eigenvalue backend, as the sweeps'
ready-made functions use; the default LAPACK backend is timed beside it at one batch size),
and :func:`jaxheli.sweep` for 10^6 points and more. Before any
timing, the NumPy baseline is checked against the library at a few points (trim and A,
relative difference printed) so that both provably compute the same thing.

Also measured: the coupled model's throughput (:func:`jaxheli.coupled`), the gradient of a
multi-speed objective (the smooth spectral abscissa summed over 8 speeds, w.r.t. hub stiffness
and tailplane volume ratio) by ``jax.grad`` against finite differences of the jitted forward,
the scaling of the time per point with the batch size, peak memory, JIT compile times, and the
floating-point work of one point against the machine's measured peak (:mod:`benchmarks.flops`).

``python -m benchmarks.baselines [--quick] [--big] [--out PATH]``: ``--big`` adds 10^7 points.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from benchmarks.pipeline import OUT_HELP, ROOTS_METHOD, default_out
from benchmarks.pipeline import _pipeline as _lon_pipeline
from benchmarks.sweep import peak_rss_bytes

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "baselines.json"
PRESET = "bo105"
SPEED_RANGE = (-10.0, 80.0)  # m/s, as benchmarks.pipeline
AGREEMENT_SPEEDS = (0.0, 30.0, 75.0)  # m/s
FLOP_SPEEDS = (0.0, 20.0, 40.0, 60.0, 80.0)  # m/s, the points whose work is counted one by one
GRADIENT_PRESET = "generic_hingeless"
GRADIENT_SPEEDS_KT = (0, 20, 40, 60, 80, 100, 120, 140)
SCALING = (100, 1_000, 10_000, 100_000)  # direct jit(vmap); 10^6+ through jaxheli.sweep
SWEEP_SIZES = (1_000_000,)
BIG_SWEEP_SIZES = (10_000_000,)


def _loadavg():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        return None


def _best(fn, repeats: int = 3, min_s: float = 0.5, max_repeats: int = 20) -> float:
    """Best wall time of ``fn()`` over at least ``repeats`` calls (more while under ``min_s``)."""
    import jax

    times: list[float] = []
    while len(times) < repeats or (sum(times) < min_s and len(times) < max_repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t)
    return min(times)


def speeds(n: int) -> np.ndarray:
    return np.linspace(*SPEED_RANGE, n)


def _flights(v):
    import jax.numpy as jnp

    import jaxheli

    v = jnp.asarray(v, dtype=jnp.float64)
    return jaxheli.Flight(speed=v, climb_angle=jnp.zeros_like(v), density=jnp.full_like(v, 1.225))


def _lon_pipeline_lapack(heli, flight):
    return _lon_pipeline(heli, flight, "lapack")


def _coupled_pipeline(heli, flight):
    import jaxheli

    return jaxheli.roots(jaxheli.coupled(heli, flight).A)


def _compile(fn, *args):
    """AOT-compile a jitted ``fn``; return (compiled, trace+lower s, compile s)."""
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    return compiled, t1 - t0, time.perf_counter() - t1


def _sorted_roots(lam):
    lam = np.asarray(lam)
    idx = np.lexsort((-lam.imag, -lam.real), axis=-1) if lam.ndim == 1 else None
    if idx is not None:
        return lam[idx]
    return np.stack([r[np.lexsort((-r.imag, -r.real))] for r in lam])


# ----------------------------------------------------------------------------- NumPy baselines
def numpy_point(P, v: float, model: str = "lon"):
    """One point the NumPy way: trim (FD Newton), A (central differences), eigenvalues.
    ``model``: ``"lon"`` (longitudinal trim, 4x4 A) or ``"coupled"`` (full trim, 8x8 A)."""
    from benchmarks import numpy_model as nm

    if model == "lon":
        x, _, _ = nm.trim(P, v)
        A = nm.longitudinal_A(P, v, x)
    else:
        x, _, _ = nm.trim(P, v, lateral=True)
        A = nm.coupled_A(P, v, x)
    return np.linalg.eigvals(A), A, x


def numpy_batch(P, v: np.ndarray, model: str = "lon"):
    """All points at once, the same code on arrays (``v`` of shape (n,))."""
    return numpy_point(P, v, model)


def agreement(heli, P, speeds_m_s=AGREEMENT_SPEEDS) -> dict:
    """Trim, A and roots of the NumPy baseline (loop and vectorised) against the library."""
    import jax

    import jaxheli

    lib = jax.jit(jax.vmap(lambda h, f: jaxheli.longitudinal(h, f), in_axes=(None, 0)))
    m = lib(heli, _flights(np.asarray(speeds_m_s)))
    lam_lib = np.asarray(jax.jit(jax.vmap(jaxheli.roots))(m.A))
    A_lib = np.asarray(m.A)
    x_lib = np.stack([np.asarray(m.trim.theta0), np.asarray(m.trim.B1), np.asarray(m.trim.alpha)])
    lam_v, A_v, x_v = numpy_batch(P, np.asarray(speeds_m_s, dtype=float))
    rows = []
    for i, v in enumerate(speeds_m_s):
        lam_p, A_p, x_p = numpy_point(P, float(v))
        scale = np.max(np.abs(A_lib[i]))
        rl = _sorted_roots(lam_lib[i])
        rows.append(
            {
                "speed_m_s": float(v),
                "trim_max_abs_diff_rad": float(np.max(np.abs(np.array(x_p) - x_lib[:, i]))),
                "A_max_rel_diff": float(np.max(np.abs(A_p - A_lib[i])) / scale),
                "A_vectorised_max_rel_diff": float(np.max(np.abs(A_v[i] - A_lib[i])) / scale),
                "roots_max_rel_diff": float(
                    np.max(np.abs(_sorted_roots(lam_p) - rl) / np.maximum(np.abs(rl), 1e-3))
                ),
            }
        )
    worst = {
        k: max(r[k] for r in rows)
        for k in ("trim_max_abs_diff_rad", "A_max_rel_diff", "A_vectorised_max_rel_diff")
    }
    return {"points": rows, "worst": worst, "passed": bool(max(worst.values()) < 1e-6)}


def agreement_coupled(heli, P, speeds_m_s=AGREEMENT_SPEEDS) -> dict:
    """The coupled 8x8 A of the NumPy baseline against :func:`jaxheli.coupled`."""
    import jax

    import jaxheli

    lib = jax.jit(jax.vmap(lambda h, f: jaxheli.coupled(h, f).A, in_axes=(None, 0)))
    A_lib = np.asarray(lib(heli, _flights(np.asarray(speeds_m_s))))
    _, A_v, _ = numpy_batch(P, np.asarray(speeds_m_s, dtype=float), "coupled")
    rows = []
    for i, v in enumerate(speeds_m_s):
        _, A_p, _ = numpy_point(P, float(v), "coupled")
        scale = np.max(np.abs(A_lib[i]))
        rows.append(
            {
                "speed_m_s": float(v),
                "A_max_rel_diff": float(np.max(np.abs(A_p - A_lib[i])) / scale),
                "A_vectorised_max_rel_diff": float(np.max(np.abs(A_v[i] - A_lib[i])) / scale),
            }
        )
    worst = max(max(r["A_max_rel_diff"], r["A_vectorised_max_rel_diff"]) for r in rows)
    return {"points": rows, "worst_A_rel_diff": worst, "passed": bool(worst < 1e-6)}


def time_numpy_loop(P, n: int, model: str = "lon", passes: int = 4) -> dict:
    """The per-point loop over ``n`` speeds in ``passes`` interleaved passes (each over the
    whole speed range); the time per point of the best pass, as the library's best of
    several calls: a pass slowed by another job on the machine does not count against it."""
    import control

    v = speeds(n)
    As, per_point = [], []
    for i in range(passes):
        t = time.perf_counter()
        As += [numpy_point(P, float(s), model)[1] for s in v[i::passes]]
        per_point.append((time.perf_counter() - t) / len(v[i::passes]))
    t_loop = min(per_point) * n
    k = As[0].shape[-1]
    B, C, D = np.zeros((k, 1)), np.eye(k), np.zeros((k, 1))
    t = time.perf_counter()
    for A in As:
        control.damp(control.ss(A, B, C, D), doprint=False)
    t_damp = time.perf_counter() - t
    return {
        "points": n,
        "passes": passes,
        "s_per_point_of_each_pass": per_point,
        "s_per_point": t_loop / n,
        "points_per_s": n / t_loop,
        "control_damp_s_per_point": t_damp / n,
        "with_damp_points_per_s": n / (t_loop + t_damp),
    }


def time_numpy_vectorised(P, n: int, repeats: int = 2, model: str = "lon") -> dict:
    v = speeds(n)
    best = min(_timed(lambda: numpy_batch(P, v, model)) for _ in range(repeats))
    return {"points": n, "s": best, "s_per_point": best / n, "points_per_s": n / best}


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


# ----------------------------------------------------------------------------- library
def library_batches(heli, sizes, repeats: int = 3, fn=_lon_pipeline, keep=None) -> list[dict]:
    """Throughput of jit(vmap(fn)) per batch size, with compile time and memory. ``keep``: a
    dict that receives the compiled function of each batch size."""
    import jax

    f = jax.jit(jax.vmap(fn, in_axes=(None, 0)))
    rows = []
    for n in sizes:
        args = (heli, _flights(speeds(n)))
        compiled, t_lower, t_comp = _compile(f, *args)
        out = jax.block_until_ready(compiled(*args))
        best = _best(lambda c=compiled, a=args: c(*a), repeats)
        mem = compiled.memory_analysis()
        if keep is not None:
            keep[n] = compiled
        rows.append(
            {
                "batch": n,
                "trace_lower_s": t_lower,
                "compile_s": t_comp,
                "best_s": best,
                "us_per_point": 1e6 * best / n,
                "points_per_s": n / best,
                "temp_bytes": int(getattr(mem, "temp_size_in_bytes", 0) or 0),
                "temp_bytes_per_point": int(getattr(mem, "temp_size_in_bytes", 0) or 0) // n,
                "finite_fraction": float(np.mean(np.all(np.isfinite(np.asarray(out)), -1))),
                "peak_rss_bytes_so_far": peak_rss_bytes(),
            }
        )
        print(
            f"  library batch {n:>8,}: compile {t_lower + t_comp:5.1f} s, "
            f"{n / best:>10,.0f} points/s",
            file=sys.stderr,
            flush=True,
        )
    return rows


def library_sweep(heli, n: int) -> dict:
    """``jaxheli.sweep`` over ``n`` speeds (chunked from its default memory budget); the run
    time of its chunks as the sweep reports it, its compilation (a program specialised to the
    sweep, compiled on its first chunk) apart."""
    import jaxheli

    v = speeds(n)
    res = jaxheli.sweep(_lon_pipeline, heli, speeds=v)
    run, compile_s = res.info["run_s"], res.info["compile_s"]
    row = {
        "batch": n,
        "via": "jaxheli.sweep",
        "compile_s": compile_s,
        "best_s": run,
        "us_per_point": 1e6 * run / n,
        "points_per_s": n / run,
        "chunk_size": res.info.get("chunk_size"),
        "invalid_points": int(np.sum(~res.valid)),
        "peak_rss_bytes_so_far": peak_rss_bytes(),
    }
    print(f"  library sweep {n:>10,}: {n / run:>10,.0f} points/s", file=sys.stderr, flush=True)
    return row


def library_one_by_one(heli, n: int) -> dict:
    """The library called one point at a time from a Python loop (jitted, unbatched)."""
    import jax

    f = jax.jit(_lon_pipeline)
    fl = [_flights(np.float64(s)) for s in speeds(n)]
    jax.block_until_ready(f(heli, fl[0]))
    t = time.perf_counter()
    for x in fl:
        jax.block_until_ready(f(heli, x))
    dt = time.perf_counter() - t
    return {"points": n, "s_per_point": dt / n, "points_per_s": n / dt}


# ----------------------------------------------------------------------------- gradients
def gradient_benchmark(repeats: int = 5, full: bool = True) -> dict:
    """Forward, jax.grad and finite differences of a multi-speed objective (``full``: also
    ``value_and_grad`` and finite differences in one batched call, two more compilations)."""
    import jax
    import jax.numpy as jnp

    import jaxheli
    from jaxheli import objectives

    heli = jaxheli.presets.load(GRADIENT_PRESET)
    names = ("rotor.hub_stiffness", "tailplane.volume_ratio")
    theta0 = jnp.array([float(jaxheli.get_param(heli, k)) for k in names])
    fl = _flights(np.asarray(GRADIENT_SPEEDS_KT, dtype=float) * jaxheli.KNOT)

    def objective(theta):
        h = jaxheli.with_params(heli, dict(zip(names, theta, strict=True)))
        lam = jax.vmap(lambda f: jaxheli.roots(jaxheli.longitudinal(h, f).A, ROOTS_METHOD))(fl)
        return jnp.sum(objectives.smooth_spectral_abscissa(lam))

    fwd = jax.jit(objective)
    grad = jax.jit(jax.grad(objective))
    # Forward mode (one tangent per parameter), what optim.place_roots uses by default
    # (jacobian="forward"): for a few parameters it is the cheaper of the two.
    grad_fwd = jax.jit(jax.jacfwd(objective))
    vg = jax.jit(jax.value_and_grad(objective))
    fwd_batched = jax.jit(jax.vmap(objective))  # all FD designs in one call
    out = {"preset": GRADIENT_PRESET, "params": list(names), "speeds_kt": list(GRADIENT_SPEEDS_KT)}
    cases = [("forward", fwd, theta0), ("grad", grad, theta0), ("jacfwd", grad_fwd, theta0)]
    if full:
        cases.append(("value_and_grad", vg, theta0))
        cases.append(("forward_batched_3", fwd_batched, jnp.stack([theta0] * 3)))
    for name, f, arg in cases:
        t = time.perf_counter()
        jax.block_until_ready(f(arg))
        out[f"{name}_first_call_s"] = time.perf_counter() - t
        out[f"{name}_s"] = _best(lambda f=f, a=arg: f(a), repeats)
    n = len(names)
    g_ad = np.asarray(grad(theta0))
    f0 = float(fwd(theta0))
    th = np.asarray(theta0)

    def fd_forward():
        h = 1.5e-8 * np.abs(th)
        return np.array([(float(fwd(th + h[j] * np.eye(n)[j])) - f0) / h[j] for j in range(n)])

    def fd_forward_full():  # n + 1 evaluations, f0 included
        float(fwd(th))
        return fd_forward()

    def fd_central():
        h = 6e-6 * np.abs(th)
        e = np.eye(n)
        return np.array(
            [
                (float(fwd(th + h[j] * e[j])) - float(fwd(th - h[j] * e[j]))) / (2 * h[j])
                for j in range(n)
            ]
        )

    def fd_batched():  # n + 1 designs, one vmapped call
        h = 1.5e-8 * np.abs(th)
        ths = np.vstack([th, th + np.diag(h)])
        vals = np.asarray(fwd_batched(jnp.asarray(ths)))
        return (vals[1:] - vals[0]) / h

    fds = [("fd_forward_n+1", fd_forward_full), ("fd_central_2n", fd_central)]
    if full:
        fds.append(("fd_forward_batched", fd_batched))
    for name, f in fds:
        g = f()
        out[f"{name}_s"] = _best(f, repeats)
        out[f"{name}_rel_err_vs_ad"] = float(np.max(np.abs(g - g_ad) / np.abs(g_ad)))
    out["objective"] = f0
    out["grad_ad"] = g_ad.tolist()
    out["grad_over_forward"] = out["grad_s"] / out["forward_s"]
    out["jacfwd_over_forward"] = out["jacfwd_s"] / out["forward_s"]
    out["jacfwd_rel_err_vs_grad"] = float(
        np.max(np.abs(np.asarray(grad_fwd(theta0)) - g_ad) / np.abs(g_ad))
    )
    if full:
        out["value_and_grad_over_forward"] = out["value_and_grad_s"] / out["forward_s"]
    out["fd_central_over_grad"] = out["fd_central_2n_s"] / out["grad_s"]
    out["fd_forward_over_grad"] = out["fd_forward_n+1_s"] / out["grad_s"]
    return out


# ----------------------------------------------------------------------------- flops
def flop_benchmark(heli, us_per_point: float, compiled, n: int, peak_n: int = 2048) -> dict:
    """Operations per point against the measured peak: executed from the jaxpr one point at a
    time at :data:`FLOP_SPEEDS` (the work a point needs; its Newton solves run as many
    iterations as that point takes) and on the batch of ``n`` (what the batch executes, each
    loop as long as its slowest point), and XLA's count of ``compiled`` (the pipeline
    compiled for that batch)."""
    import jax

    import jaxheli
    from benchmarks import flops

    pipeline = jax.vmap(_lon_pipeline, in_axes=(None, 0))
    singles = [flops.jaxpr_flops(pipeline, heli, _flights(np.array([v]))) for v in FLOP_SPEEDS]
    counts = {k: float(np.mean([c[k] for c in singles])) for k in singles[0]}
    batch = flops.jaxpr_flops(pipeline, heli, _flights(speeds(n)))
    xla = flops.xla_flops(compiled)
    # one evaluation of the force model alone (what finite differences repeat)
    loads = jax.vmap(
        lambda f: jaxheli.wind_loads(heli, f, 0.05, jax.numpy.array([0.15, 0.0, 0.02, 0.1]))[:2]
    )
    c_loads = flops.jaxpr_flops(loads, _flights(np.array([FLOP_SPEEDS[0]])))
    peak = flops.measured_peak(peak_n)
    limit_us = counts["total"] / peak["peak_flop_per_s"] * 1e6
    return {
        "speeds_counted_m_s": list(FLOP_SPEEDS),
        "batch_counted": n,
        "jaxpr_flops_per_point": counts,
        # per point, but the loop-body executions of the whole batch
        "jaxpr_flops_per_point_executed_in_batch": {
            k: v if k == "while_trips" else v / n for k, v in batch.items()
        },
        "xla_cost_analysis_flops_per_point": None if xla is None else xla / n,
        "wind_loads_flops_per_evaluation": c_loads["total"],
        "pipeline_in_wind_loads_evaluations": counts["total"] / c_loads["total"],
        "peak": peak,
        "limit_us_per_point": limit_us,
        "limit_points_per_s": 1e6 / limit_us,
        "measured_us_per_point": us_per_point,
        "achieved_flop_per_s": counts["total"] / (us_per_point * 1e-6),
        "fraction_of_peak": limit_us / us_per_point,
    }


# ----------------------------------------------------------------------------- driver
def run(quick: bool = False, big: bool = False) -> dict:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jaxheli
    from benchmarks import numpy_model as nm
    from benchmarks.pipeline import machine_info

    t_start = time.perf_counter()
    heli = jaxheli.presets.load(PRESET)
    P = nm.params(heli)
    res: dict = {
        "benchmark": "baselines",
        "description": __doc__.splitlines()[0],
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "numpy": np.__version__,
        "load_average_start": _loadavg(),
        "quick": quick,
        "helicopter": PRESET,
        "speed_range_m_s": list(SPEED_RANGE),
        "dtype": "float64",
    }
    print("agreement of the NumPy baseline with the library ...", file=sys.stderr, flush=True)
    res["agreement"] = agreement(heli, P)
    print("NumPy per-point loop ...", file=sys.stderr, flush=True)
    res["numpy_loop"] = time_numpy_loop(P, 20 if quick else 200)
    print("vectorised NumPy ...", file=sys.stderr, flush=True)
    res["numpy_vectorised"] = [
        time_numpy_vectorised(P, n) for n in ((1_000,) if quick else (10_000, 100_000))
    ]
    print("library ...", file=sys.stderr, flush=True)
    sizes = (256,) if quick else SCALING
    compiled: dict = {}
    res["library"] = library_batches(heli, sizes, keep=compiled)
    if not quick:
        for n in SWEEP_SIZES + (BIG_SWEEP_SIZES if big else ()):
            res["library"].append(library_sweep(heli, n))
    if not quick:
        res["library_one_point_per_call"] = library_one_by_one(heli, 200)
        res["library_lapack_roots"] = library_batches(heli, (10_000,), fn=_lon_pipeline_lapack)
    print("coupled ...", file=sys.stderr, flush=True)
    res["coupled"] = [] if quick else library_batches(heli, (10_000,), fn=_coupled_pipeline)
    if not quick:
        res["coupled_agreement"] = agreement_coupled(heli, P)
        res["coupled_numpy_loop"] = time_numpy_loop(P, 50, "coupled")
        res["coupled_numpy_vectorised"] = [time_numpy_vectorised(P, 10_000, model="coupled")]
    print("gradients ...", file=sys.stderr, flush=True)
    res["gradient"] = gradient_benchmark(3 if quick else 5, full=not quick)
    best_lib = min(r["us_per_point"] for r in res["library"])
    print("flops and peak ...", file=sys.stderr, flush=True)
    n_flops = min(compiled)
    res["flops"] = flop_benchmark(
        heli, best_lib, compiled[n_flops], n_flops, 1024 if quick else 2048
    )
    best_vec = min(r["s_per_point"] for r in res["numpy_vectorised"]) * 1e6
    res["ratios"] = {
        "library_best_us_per_point": best_lib,
        "library_batch_of_best": min(res["library"], key=lambda r: r["us_per_point"])["batch"],
        "vs_numpy_loop": res["numpy_loop"]["s_per_point"] * 1e6 / best_lib,
        "vs_numpy_loop_with_control_damp": 1e6
        / res["numpy_loop"]["with_damp_points_per_s"]
        / best_lib,
        "vs_numpy_vectorised": best_vec / best_lib,
        **(
            {
                "library_one_point_per_call_vs_numpy_loop": res["numpy_loop"]["s_per_point"]
                / res["library_one_point_per_call"]["s_per_point"]
            }
            if "library_one_point_per_call" in res
            else {}
        ),
        "grad_over_forward": res["gradient"]["grad_over_forward"],
        "jacfwd_over_forward": res["gradient"]["jacfwd_over_forward"],
        **(
            {
                "coupled_vs_numpy_loop": res["coupled_numpy_loop"]["s_per_point"]
                * 1e6
                / res["coupled"][0]["us_per_point"],
                "coupled_vs_numpy_vectorised": res["coupled_numpy_vectorised"][0]["s_per_point"]
                * 1e6
                / res["coupled"][0]["us_per_point"],
            }
            if res["coupled"]
            else {}
        ),
        "fraction_of_peak": res["flops"]["fraction_of_peak"],
        "targets": {"vs_numpy_loop": 1000, "vs_numpy_vectorised": 5, "grad_over_forward_max": 4},
    }
    res["flattening"] = flattening(res["library"])
    res["peak_rss_bytes"] = peak_rss_bytes()
    res["load_average_end"] = _loadavg()
    res["wall_s"] = time.perf_counter() - t_start
    return res


def flattening(rows, tol: float = 0.15) -> dict:
    """Where the time per point flattens: the smallest batch within ``tol`` of the best time
    per point; also the slowdown of the largest batch against the best (a batch too large for
    the caches runs slower per point: what :func:`jaxheli.sweep`'s chunking avoids)."""
    best = min(r["us_per_point"] for r in rows)
    ordered = sorted(rows, key=lambda r: r["batch"])
    knee = next((r["batch"] for r in ordered if r["us_per_point"] <= (1 + tol) * best), None)
    return {
        "batch": knee,
        "tolerance": tol,
        "best_us_per_point": best,
        "best_batch": min(rows, key=lambda r: r["us_per_point"])["batch"],
        "largest_batch": ordered[-1]["batch"],
        "largest_batch_over_best": ordered[-1]["us_per_point"] / best,
    }


def format_results(res: dict) -> str:
    m = res["machine"]
    a = res["agreement"]["worst"]
    r = res["ratios"]
    lines = [
        f"baselines: {res['helicopter']}, float64, JAX {m['jax']} ({m['backend']}), "
        f"NumPy {res['numpy']}; {m['cpu_model']}, {m['cpu_count']} CPUs; load "
        f"{res['load_average_start']} -> {res['load_average_end']}",
        f"agreement NumPy vs library at {len(res['agreement']['points'])} speeds: trim "
        f"{a['trim_max_abs_diff_rad']:.1e} rad, A {a['A_max_rel_diff']:.1e} (loop) / "
        f"{a['A_vectorised_max_rel_diff']:.1e} (vectorised) relative -> "
        f"{'OK' if res['agreement']['passed'] else 'MISMATCH'}",
        "",
        f"{'longitudinal, end to end (' + ROOTS_METHOD + ' roots)':<44} {'us/point':>10} "
        f"{'points/s':>12} {'library x':>10}",
    ]
    lib = r["library_best_us_per_point"]

    def row(name, us):
        lines.append(f"{name:<44} {us:>10.1f} {1e6 / us:>12,.0f} {us / lib:>10.1f}")

    nl = res["numpy_loop"]
    row("NumPy per-point loop (FD, eigvals)", nl["s_per_point"] * 1e6)
    row("  + control.damp per point", 1e6 / nl["with_damp_points_per_s"])
    for v in res["numpy_vectorised"]:
        row(f"vectorised NumPy, {v['points']:,} points", v["s_per_point"] * 1e6)
    if "library_one_point_per_call" in res:
        row(
            "library, jitted, one point per call",
            res["library_one_point_per_call"]["s_per_point"] * 1e6,
        )
    for q in res["library"]:
        via = " (jaxheli.sweep)" if q.get("via") else ""
        row(f"library jit(vmap), batch {q['batch']:,}{via}", q["us_per_point"])
    for q in res.get("library_lapack_roots", []):
        row(f"  the same, LAPACK roots, batch {q['batch']:,}", q["us_per_point"])
    if res["coupled"]:
        c = res["coupled"][0]
        ca = res["coupled_agreement"]
        lines += [
            "",
            f"coupled 8-state (full trim), A agrees to {ca['worst_A_rel_diff']:.1e} relative",
        ]
        lib = c["us_per_point"]
        row("NumPy per-point loop (FD, eigvals)", res["coupled_numpy_loop"]["s_per_point"] * 1e6)
        for v in res["coupled_numpy_vectorised"]:
            row(f"vectorised NumPy, {v['points']:,} points", v["s_per_point"] * 1e6)
        row(f"library jit(vmap), batch {c['batch']:,}", lib)
        lib = r["library_best_us_per_point"]
    lines.append(
        "compile (trace+lower+XLA) per batch shape: "
        + ", ".join(
            f"{q['batch']:,}: {q['trace_lower_s'] + q['compile_s']:.1f} s"
            for q in res["library"]
            if "trace_lower_s" in q  # the jit(vmap) batches; the sweeps' rows have their own
        )
    )
    fl = res["flattening"]
    lines.append(
        f"time per point within 15% of its best from batch {fl['batch']:,} (best at "
        f"{fl['best_batch']:,}; the largest batch, {fl['largest_batch']:,}, is "
        f"{fl['largest_batch_over_best']:.2f}x the best per point)"
    )
    g = res["gradient"]
    lines += [
        "",
        f"gradient of sum over {len(g['speeds_kt'])} speeds of the smooth spectral abscissa "
        f"w.r.t. {', '.join(g['params'])}:",
        f"  forward {g['forward_s'] * 1e3:.2f} ms, jax.grad {g['grad_s'] * 1e3:.2f} ms "
        f"({g['grad_over_forward']:.2f} x forward), forward-mode jax.jacfwd "
        f"{g['jacfwd_s'] * 1e3:.2f} ms ({g['jacfwd_over_forward']:.2f} x)"
        + (
            f", value_and_grad {g['value_and_grad_s'] * 1e3:.2f} ms "
            f"({g['value_and_grad_over_forward']:.2f} x)"
            if "value_and_grad_s" in g
            else ""
        ),
        f"  FD forward (n+1 calls) {g['fd_forward_n+1_s'] * 1e3:.2f} ms (rel err "
        f"{g['fd_forward_n+1_rel_err_vs_ad']:.1e}), FD central (2n) "
        f"{g['fd_central_2n_s'] * 1e3:.2f} ms (rel err {g['fd_central_2n_rel_err_vs_ad']:.1e})"
        + (
            f", FD batched (1 call) {g['fd_forward_batched_s'] * 1e3:.2f} ms"
            if "fd_forward_batched_s" in g
            else ""
        ),
    ]
    f = res["flops"]
    pp = f["jaxpr_flops_per_point"]
    lines += [
        "",
        f"work per point: {pp['total']:,.0f} flops executed (jaxpr, one point at a time; "
        f"{f['jaxpr_flops_per_point_executed_in_batch']['total']:,.0f} in a batch of "
        f"{f['batch_counted']:,}), {pp['transcendental']:,.0f} transcendental, "
        f"{pp['eig_estimate']:,.0f} eig estimate; "
        f"{f['pipeline_in_wind_loads_evaluations']:.0f} force-model evaluations' worth), "
        f"XLA cost analysis {f['xla_cost_analysis_flops_per_point'] or 0:,.0f}",
        f"measured peak (float64 matmul {f['peak']['n']}): "
        f"{f['peak']['peak_flop_per_s'] / 1e9:.1f} GFLOP/s -> limit "
        f"{f['limit_us_per_point']:.2f} us/point ({f['limit_points_per_s']:,.0f} points/s); "
        f"achieved {f['achieved_flop_per_s'] / 1e9:.2f} GFLOP/s = "
        f"{100 * f['fraction_of_peak']:.1f}% of peak",
        "",
        f"ratios: {r['vs_numpy_loop']:.0f}x the NumPy loop (target 1000), "
        f"{r['vs_numpy_vectorised']:.2f}x vectorised NumPy (target 5), "
        f"grad/forward {r['grad_over_forward']:.2f} reverse mode, "
        f"{r['jacfwd_over_forward']:.2f} forward mode (target <= 4)",
        f"peak RSS {res['peak_rss_bytes'] / 2**20:.0f} MiB; wall {res['wall_s']:.0f} s",
    ]
    return "\n".join(lines)


def main(quick: bool = False, out: str | Path | None = DEFAULT_OUT, big: bool = False) -> dict:
    """Run, print the table, write JSON to ``out`` (None: do not write); return the results."""
    res = run(quick=quick, big=big)
    if out is not None:  # first: a long run's numbers survive a failure to print them
        from jaxheli.io import atomic_write_text

        atomic_write_text(Path(out), json.dumps(res, indent=2) + "\n")
    print(format_results(res))
    if out is not None:
        print(f"wrote {out}")
    return res


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.baselines", description=__doc__)
    p.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    p.add_argument("--big", action="store_true", help="add a sweep of 10^7 points")
    p.add_argument("--out", type=Path, default=None, help=OUT_HELP)
    a = p.parse_args(argv)
    main(quick=a.quick, out=a.out or default_out(DEFAULT_OUT, a.quick), big=a.big)
    return 0


if __name__ == "__main__":
    sys.exit(cli())
