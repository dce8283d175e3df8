"""Throughput of the whole pipeline: trim + derivatives + roots of A over a batch of flights.

The pipeline ``f(heli, flight) = roots(longitudinal(heli, flight).A, "closed")`` is compiled as
``jax.jit(jax.vmap(f, in_axes=(None, 0)))`` and run on a batch of flight conditions (a
:class:`jaxheli.Flight` whose leaves are arrays). Measured, in float64 on the CPU by default:

* the first call split into tracing + lowering, XLA compilation and the first run;
* steady-state points per second, best of a few repeats (``block_until_ready``), per batch size;
* a breakdown at one batch size: trim alone, derivatives alone (given the trim), and the
  assembly of A plus its roots (given the derivatives), each compiled on its own.

Run ``python -m benchmarks`` (all benchmarks) or ``python -m benchmarks.pipeline``; ``--quick``
for a tiny batch, ``--out PATH`` for the JSON file (default ``benchmarks/results/pipeline.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from datetime import UTC, datetime
from functools import partial
from pathlib import Path

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "pipeline.json"
BATCH_SIZES = (1_000, 10_000, 100_000)
QUICK_BATCH_SIZES = (256,)
#: Speeds of the batch (m/s): rearward flight to fast cruise, where the presets trim.
SPEED_RANGE = (-10.0, 80.0)
#: Eigenvalue backend of the 4x4 pipeline in every benchmark, as the sweeps' ready-made
#: functions (``jaxheli.pipelines.READY_MADE_ROOTS_METHOD``); benchmarks.baselines also times
#: LAPACK.
ROOTS_METHOD = "closed"


#: ``--out`` of a module run alone (:func:`default_out`).
OUT_HELP = "JSON output (default results/<part>.json; with --quick <part>_quick.json)"


def default_out(full: Path, quick: bool) -> Path:
    """Where a module run alone writes its JSON: ``full`` (``results/<part>.json``) for a full
    run, ``results/<part>_quick.json`` for ``--quick``, so that a smoke test never overwrites a
    full run's numbers (as ``python -m benchmarks`` names them)."""
    return full.with_name(f"{full.stem}_quick{full.suffix}") if quick else full


def machine_info() -> dict:
    import jax
    import jaxlib

    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    return {
        "cpu_model": model,
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "usable_cpus": usable,
        "machine": platform.machine(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "backend": jax.default_backend(),
        "devices": [str(d) for d in jax.devices()],
        "x64": bool(jax.config.jax_enable_x64),
    }


def flights(n: int):
    """A batch of ``n`` level flights at sea level over :data:`SPEED_RANGE`."""
    import jax.numpy as jnp

    from jaxheli import Flight

    return Flight(
        speed=jnp.linspace(*SPEED_RANGE, n),
        climb_angle=jnp.zeros(n),
        density=jnp.full(n, 1.225),
    )


def _pipeline(heli, flight, method: str = ROOTS_METHOD):
    """Roots of the longitudinal ``A`` (trim, derivatives, matrix, eigenvalues by ``method``)."""
    import jaxheli

    return jaxheli.roots(jaxheli.longitudinal(heli, flight).A, method=method)


def _block(tree):
    import jax

    return jax.block_until_ready(tree)


def compile_timed(fn, *args) -> tuple[object, dict, object]:
    """AOT-compile ``fn`` (a jitted function) for ``args``; time each stage and a first run.
    Returns the compiled function, the times and the first run's output."""
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    out = _block(compiled(*args))
    t3 = time.perf_counter()
    stages = {"trace_lower_s": t1 - t0, "compile_s": t2 - t1, "first_run_s": t3 - t2}
    stages["first_call_s"] = t3 - t0
    return compiled, stages, out


#: Small batches are repeated until about this much time is spent (noise on shared machines).
MIN_TIMED_S = 1.0
MAX_REPEATS = 30


def best_time(compiled, args, repeats: int) -> tuple[float, list[float]]:
    """Best of at least ``repeats`` timed calls, more (up to :data:`MAX_REPEATS`) while
    their total is under :data:`MIN_TIMED_S`."""
    times: list[float] = []
    while len(times) < repeats or (sum(times) < MIN_TIMED_S and len(times) < MAX_REPEATS):
        t0 = time.perf_counter()
        _block(compiled(*args))
        times.append(time.perf_counter() - t0)
    return min(times), times


def run(batch_sizes=BATCH_SIZES, breakdown_batch=10_000, repeats=3, preset="bo105") -> dict:
    """Run the benchmark; return the results as a JSON-ready dict."""
    import jax
    import numpy as np

    import jaxheli
    from jaxheli.linear import longitudinal_matrices

    heli = jaxheli.presets.load(preset)
    in_axes = (None, 0)
    full = jax.jit(jax.vmap(_pipeline, in_axes=in_axes))
    trim_ok = jax.jit(
        jax.vmap(lambda h, f: jaxheli.trim(h, f, lateral=False).converged, in_axes=in_axes)
    )

    results: dict = {
        "benchmark": "pipeline",
        "description": f"roots(longitudinal(heli, flight).A, {ROOTS_METHOD!r}) under jit(vmap)",
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "dtype": "float64" if jax.config.jax_enable_x64 else "float32",
        "helicopter": preset,
        "speed_range_m_s": list(SPEED_RANGE),
        "repeats": f"best of >= {repeats} calls (more for small batches, see times_s)",
        "pipeline": [],
        "breakdown": None,
    }
    for n in batch_sizes:
        args = (heli, flights(n))
        compiled, stages, out = compile_timed(full, *args)
        assert out.shape == (n, 4), out.shape
        best, times = best_time(compiled, args, repeats)
        row = {
            "batch": n,
            **stages,
            "best_s": best,
            "times_s": times,
            "points_per_s": n / best,
            "us_per_point": 1e6 * best / n,
            "roots_dtype": str(out.dtype),
            "finite_fraction": float(np.mean(np.all(np.isfinite(np.asarray(out)), axis=-1))),
        }
        if n == min(batch_sizes):
            row["trim_converged_fraction"] = float(np.mean(np.asarray(trim_ok(*args))))
        results["pipeline"].append(row)
        print(
            f"  pipeline batch {n:>7}: first call {stages['first_call_s']:.2f} s, "
            f"{n / best:,.0f} points/s",
            file=sys.stderr,
        )

    if breakdown_batch:
        n = breakdown_batch
        fl = flights(n)
        # the trim longitudinal() linearises about: Bramwell's symmetric-flight split
        trim_f = jax.jit(jax.vmap(partial(jaxheli.trim, lateral=False), in_axes=in_axes))
        deriv_f = jax.jit(jax.vmap(jaxheli.derivatives, in_axes=(None, 0, 0)))
        roots_f = jax.jit(
            jax.vmap(lambda d, f: jaxheli.roots(longitudinal_matrices(d, f)[0], ROOTS_METHOD))
        )
        c_trim, s_trim, trims = compile_timed(trim_f, heli, fl)
        c_der, s_der, ders = compile_timed(deriv_f, heli, fl, trims)
        c_roots, s_roots, _ = compile_timed(roots_f, ders, fl)
        rows = []
        for name, compiled, args, stages in (
            ("trim (longitudinal)", c_trim, (heli, fl), s_trim),
            ("derivatives (given trim)", c_der, (heli, fl, trims), s_der),
            ("A + roots (given derivatives)", c_roots, (ders, fl), s_roots),
        ):
            best, times = best_time(compiled, args, repeats)
            rows.append(
                {
                    "stage": name,
                    **stages,
                    "best_s": best,
                    "times_s": times,
                    "points_per_s": n / best,
                    "us_per_point": 1e6 * best / n,
                }
            )
        full_row = next((r for r in results["pipeline"] if r["batch"] == n), None)
        results["breakdown"] = {
            "batch": n,
            "stages": rows,
            "sum_of_stages_s": sum(r["best_s"] for r in rows),
            "full_pipeline_s": full_row["best_s"] if full_row else None,
        }
    return results


def format_results(res: dict) -> str:
    m = res["machine"]
    lines = [
        f"pipeline benchmark: {res['helicopter']}, {res['dtype']}, backend {m['backend']}, "
        f"JAX {m['jax']}",
        f"machine: {m['cpu_model'] or m['machine']}, {m['cpu_count']} CPUs "
        f"({m['usable_cpus']} usable), Python {m['python']}",
        "",
        f"{'batch':>8} {'trace+lower':>12} {'compile':>9} {'1st run':>9} {'best':>9} "
        f"{'points/s':>11} {'us/point':>9}",
    ]
    for r in res["pipeline"]:
        lines.append(
            f"{r['batch']:>8} {r['trace_lower_s']:>11.2f}s {r['compile_s']:>8.2f}s "
            f"{r['first_run_s']:>8.3f}s {r['best_s']:>8.4f}s {r['points_per_s']:>11,.0f} "
            f"{r['us_per_point']:>9.1f}"
        )
    conv = [r["trim_converged_fraction"] for r in res["pipeline"] if "trim_converged_fraction" in r]
    if conv:
        lines.append(f"trim converged on {100 * conv[0]:.1f}% of the smallest batch")
    b = res.get("breakdown")
    if b:
        lines += [
            "",
            f"breakdown at batch {b['batch']} (each stage compiled alone):",
            f"{'stage':<31} {'compile':>9} {'best':>9} {'points/s':>11} {'us/point':>9}",
        ]
        for r in b["stages"]:
            lines.append(
                f"{r['stage']:<31} {r['compile_s']:>8.2f}s {r['best_s']:>8.4f}s "
                f"{r['points_per_s']:>11,.0f} {r['us_per_point']:>9.1f}"
            )
        lines.append(f"{'sum of stages':<31} {'':>9} {b['sum_of_stages_s']:>8.4f}s")
        if b["full_pipeline_s"] is not None:
            lines.append(f"{'full pipeline (fused)':<31} {'':>9} {b['full_pipeline_s']:>8.4f}s")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.pipeline", description=__doc__.splitlines()[0]
    )
    p.add_argument("--quick", action="store_true", help="a tiny batch (a smoke test)")
    p.add_argument("--out", type=Path, default=None, help=OUT_HELP)
    p.add_argument(
        "--batch", type=int, nargs="+", default=None, help=f"batch sizes (default {BATCH_SIZES})"
    )
    p.add_argument("--repeats", type=int, default=None, help="timed repeats (best is kept)")
    p.add_argument("--preset", default="bo105", help="helicopter preset (default %(default)s)")
    p.add_argument(
        "--platform", default="cpu", help="JAX platform: cpu (default), gpu..., or 'default'"
    )
    args = p.parse_args(argv)

    import jax

    if args.platform != "default":
        jax.config.update("jax_platforms", args.platform)
    jax.config.update("jax_enable_x64", True)

    sizes = tuple(args.batch) if args.batch else (QUICK_BATCH_SIZES if args.quick else BATCH_SIZES)
    if any(n < 1 for n in sizes):
        p.error("batch sizes must be positive")
    repeats = args.repeats or (2 if args.quick else 3)
    breakdown = sizes[0] if args.quick else (10_000 if 10_000 in sizes else sizes[0])
    res = run(sizes, breakdown_batch=breakdown, repeats=repeats, preset=args.preset)
    res["quick"] = bool(args.quick)
    print(format_results(res))

    from jaxheli.io import atomic_write_text

    out = args.out or default_out(DEFAULT_OUT, args.quick)
    atomic_write_text(out, json.dumps(res, indent=2) + "\n")
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
