"""The sweep, the gradient and the optimisation on a GPU, in one call of a few minutes.

``python -m benchmarks.gpu`` on a machine with a CUDA GPU (``jax[cuda12]`` installed): float64
throughput of ``roots(longitudinal(heli, flight).A)`` under ``jit(vmap)`` for batches 10^3 to
10^6, :func:`jaxheli.sweep` over 10^7 points, the coupled model at 10^5, the multi-speed
gradient against its forward (:func:`benchmarks.baselines.gradient_benchmark`) and the ``lon``
root-placement case of :mod:`benchmarks.optim`; results, with the card's name, in
``benchmarks/results/gpu.json`` (rewritten after every part, so a run cut short keeps what it
measured). Parts run in that order while the time budget (``--budget-s``, default 420 s)
lasts; a part that fails is recorded with its error and the next one runs.

The eigenvalue backend: ``jaxheli.roots``'s default LAPACK route is tried first; if the GPU
build of JAX has no non-symmetric eigensolver, the pure-XLA ``"closed"`` method (n <= 4) is used
for the longitudinal model and ``"aberth"`` for the coupled one (recorded in the JSON).

Without a GPU it prints why and exits 0 having written nothing. ``--dry-run`` runs the same
code on the CPU with tiny sizes (a check of this script, not a benchmark).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import traceback
from datetime import UTC, datetime
from pathlib import Path

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "gpu.json"
BATCHES = (1_000, 10_000, 100_000, 1_000_000)
SWEEP = 10_000_000
COUPLED_BATCH = 100_000
DRY = {"batches": (64, 256), "sweep": 2048, "coupled": 64, "steps": 5}


def gpu_devices() -> list:
    import jax

    for name in ("cuda", "gpu", "rocm"):
        try:
            devs = jax.devices(name)
        except RuntimeError:
            continue
        if devs:
            return devs
    return []


def card_info(devices) -> dict:
    info = {
        "device_kind": devices[0].device_kind if devices else None,
        "devices": [str(d) for d in devices],
    }
    try:
        q = "name,memory.total,driver_version,clocks.max.sm"
        out = subprocess.run(
            ["nvidia-smi", f"--query-gpu={q}", "--format=csv,noheader"],
            capture_output=True,
            text=True,
            timeout=20,
        )
        if out.returncode == 0:
            info["nvidia_smi"] = out.stdout.strip().splitlines()
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def _pipeline_fn(model: str, method: str):
    import jaxheli

    if model == "lon":

        def fn(heli, flight):
            return jaxheli.roots(jaxheli.longitudinal(heli, flight).A, method=method)

    else:

        def fn(heli, flight):
            return jaxheli.roots(jaxheli.coupled(heli, flight).A, method=method)

    return fn


def throughput(heli, model: str, method: str, sizes, device) -> list[dict]:
    import jax
    import numpy as np

    from benchmarks.baselines import _best, _compile, _flights, speeds

    f = jax.jit(jax.vmap(_pipeline_fn(model, method), in_axes=(None, 0)))
    rows = []
    for n in sizes:
        args = jax.device_put((heli, _flights(speeds(n))), device)
        compiled, t_lower, t_comp = _compile(f, *args)
        out = jax.block_until_ready(compiled(*args))
        best = _best(lambda c=compiled, a=args: c(*a), 3)
        rows.append(
            {
                "model": model,
                "roots_method": method,
                "batch": n,
                "trace_lower_s": t_lower,
                "compile_s": t_comp,
                "best_s": best,
                "us_per_point": 1e6 * best / n,
                "points_per_s": n / best,
                "finite_fraction": float(np.mean(np.all(np.isfinite(np.asarray(out)), -1))),
            }
        )
        print(f"  {model} batch {n:>9,}: {n / best:>12,.0f} points/s", flush=True)
    return rows


def pick_method(heli, model: str, device) -> str:
    """``"lapack"`` if it compiles and runs on ``device``, else the pure-XLA fallback."""
    try:
        throughput(heli, model, "lapack", (8,), device)
        return "lapack"
    except Exception as e:  # noqa: BLE001 - no GPU eigensolver in this JAX build
        print(f"  lapack roots unavailable on {device}: {type(e).__name__}", flush=True)
        return "closed" if model == "lon" else "aberth"


PARTS = ("longitudinal", "sweep", "coupled", "gradient", "optimisation")


def run(dry: bool, budget_s: float, out: Path | None, only=None) -> dict:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jaxheli
    from benchmarks.pipeline import machine_info

    devices = jax.devices("cpu") if dry else gpu_devices()
    device = devices[0]
    t0 = time.perf_counter()
    res: dict = {
        "benchmark": "gpu",
        "dry_run": dry,
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "card": card_info(devices),
        "dtype": "float64",
        "budget_s": budget_s,
        "parts": {},
        "skipped": [],
    }
    heli = jaxheli.presets.load("bo105")
    sizes = DRY["batches"] if dry else BATCHES
    n_sweep = DRY["sweep"] if dry else SWEEP
    n_coupled = DRY["coupled"] if dry else COUPLED_BATCH

    def save():
        res["wall_s"] = time.perf_counter() - t0
        if out is not None:
            from jaxheli.io import atomic_write_text

            atomic_write_text(out, json.dumps(res, indent=2, default=str) + "\n")

    def lon_sweep():
        method = res["parts"].get("longitudinal", {}).get("roots_method") or "lapack"
        fn = _pipeline_fn("lon", method)
        import numpy as np

        from benchmarks.baselines import speeds

        v = speeds(n_sweep)
        # The sweep times its chunks itself, its compilation (on the first chunk) apart.
        r = jaxheli.sweep(fn, heli, speeds=v, devices=[device])
        dt = r.info["run_s"]
        return {
            "points": n_sweep,
            "compile_s": r.info["compile_s"],
            "s": dt,
            "us_per_point": 1e6 * dt / n_sweep,
            "points_per_s": n_sweep / dt,
            "chunk_size": r.info.get("chunk_size"),
            "invalid_points": int(np.sum(~r.valid)),
        }

    def lon():
        method = pick_method(heli, "lon", device)
        return {"roots_method": method, "rows": throughput(heli, "lon", method, sizes, device)}

    def coupled():
        method = pick_method(heli, "coupled", device)
        return {
            "roots_method": method,
            "rows": throughput(heli, "coupled", method, (n_coupled,), device),
        }

    def gradient():
        from benchmarks.baselines import gradient_benchmark

        with jax.default_device(device):
            return gradient_benchmark(3)

    def optimisation():
        from benchmarks import optim

        with jax.default_device(device):
            return optim.run_case("lon", steps=DRY["steps"] if dry else 300, starts=4, repeats=3)

    for name, part in (
        ("longitudinal", lon),
        ("sweep", lon_sweep),
        ("coupled", coupled),
        ("gradient", gradient),
        ("optimisation", optimisation),
    ):
        if only and name not in only:
            continue
        if time.perf_counter() - t0 > budget_s:
            res["skipped"].append(name)
            continue
        print(f"{name} ...", flush=True)
        t = time.perf_counter()
        try:
            res["parts"][name] = part()
        except Exception as e:  # noqa: BLE001 - record and go on
            res["parts"][name] = {"error": f"{type(e).__name__}: {e}"[:2000]}
            traceback.print_exc()
        res["parts"][name]["part_wall_s"] = time.perf_counter() - t
        save()
    save()
    return res


def format_results(res: dict) -> str:
    card = res["card"].get("device_kind")
    lines = [f"gpu benchmark on {card} ({'DRY RUN on the CPU' if res['dry_run'] else 'GPU'})"]
    for name in ("longitudinal", "coupled"):
        p = res["parts"].get(name, {})
        for r in p.get("rows", []):
            lines.append(
                f"  {name:<12} batch {r['batch']:>9,} ({r['roots_method']}): "
                f"{r['us_per_point']:8.3f} us/point, {r['points_per_s']:>13,.0f} points/s, "
                f"compile {r['trace_lower_s'] + r['compile_s']:.1f} s"
            )
        if "error" in p:
            lines.append(f"  {name}: {p['error'][:200]}")
    s = res["parts"].get("sweep", {})
    if "points" in s:
        lines.append(f"  sweep {s['points']:,} points: {s['points_per_s']:,.0f} points/s")
    g = res["parts"].get("gradient", {})
    if "grad_over_forward" in g:
        lines.append(
            f"  gradient: forward {g['forward_s'] * 1e3:.2f} ms, grad {g['grad_s'] * 1e3:.2f} ms "
            f"({g['grad_over_forward']:.2f} x)"
        )
    o = res["parts"].get("optimisation", {})
    if "first_run" in o:
        lines.append(
            f"  optim lon: {o['first_run']['wall_s']:.1f} s incl. compile, second run "
            f"{o['second_run']['wall_s']:.2f} s"
        )
    for name, p in res["parts"].items():
        if "error" in p and name not in ("longitudinal", "coupled"):
            lines.append(f"  {name}: {p['error'][:200]}")
    if res["skipped"]:
        lines.append(f"  skipped (time budget): {', '.join(res['skipped'])}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.gpu", description=__doc__)
    p.add_argument("--dry-run", action="store_true", help="tiny sizes on the CPU (a check)")
    p.add_argument("--budget-s", type=float, default=420.0, help="time budget (%(default)s s)")
    p.add_argument("--out", type=Path, default=None, help=f"JSON output (default {DEFAULT_OUT})")
    p.add_argument("--only", default=None, help=f"comma list of parts among {','.join(PARTS)}")
    a = p.parse_args(argv)
    only = [x.strip() for x in a.only.split(",")] if a.only else None
    if only and set(only) - set(PARTS):
        p.error(f"unknown part(s) {sorted(set(only) - set(PARTS))}; choose among {PARTS}")
    if not a.dry_run:
        devs = gpu_devices()
        if not devs:
            import jax

            print(
                "benchmarks.gpu: no GPU visible to JAX (default backend "
                f"{jax.default_backend()!r}, devices {jax.devices()}); nothing run, nothing "
                "written. Install jax[cuda12] on a GPU machine, or use --dry-run to check "
                "this script on the CPU."
            )
            return 0
    out = a.out or (Path("/tmp/jaxheli_gpu_dry_run.json") if a.dry_run else DEFAULT_OUT)
    res = run(a.dry_run, a.budget_s, out, only)
    print(format_results(res))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
