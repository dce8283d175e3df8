"""Throughput and peak memory of :func:`jaxheli.sweep` over the longitudinal model.

Each configuration runs in a fresh Python process (so that its peak RSS is its own, and so that
``XLA_FLAGS=--xla_force_host_platform_device_count=4`` can be set before JAX starts): a grid of
speed x hub stiffness of ``generic_hingeless``, ``fn = roots(longitudinal(heli, flight).A,
"closed")`` plus the trim's ``converged`` flag (trim + derivatives + roots per point), chunked
from the default 1 GiB memory budget, float64 (``--precision float32`` or ``both``: float32
too, its roots compared with float64's). Reported per configuration: compile time, run
time (all chunks, compile excluded), points per second, chunk size and count, the process's peak RSS
(``VmHWM`` of ``/proc/self/status``: interpreter, JAX, the XLA compiler and the sweep together;
not ``ru_maxrss``, which on Linux keeps the parent's peak across fork and exec), the sweep's own
estimate of its memory (results + chunks in flight) and the machine's load average before and
after (other jobs on a shared 2-core machine change the timings by up to 2x). The 4-device
results are compared with the 1-device ones on the first points.

Sizes: ``--quick`` 4096 points; default 10^6 (this 2-core CPU does about 1.7-2.6 x 10^5 points/s
in float64, 3.5-4.9 x 10^5 in float32, so about 20 s per configuration with the compilation);
``--sizes 1e7`` for 10^7 (about a minute per configuration here).
``python -m benchmarks.sweep [--quick] [--sizes 1e6,1e7] [--precision float64|float32|both]
[--out PATH]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from datetime import UTC, datetime
from pathlib import Path

from benchmarks.pipeline import OUT_HELP, default_out

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "benchmarks" / "results" / "sweep.json"
SIZES = (10**6,)
QUICK_SIZES = (4096,)
DEVICE_COUNTS = (1, 4)
PRESET = "generic_hingeless"
SPEED_RANGE = (10.0, 80.0)  # m/s
HUB_STIFFNESS_RANGE = (0.0, 1.5e5)  # N m/rad
SAMPLE = 2048  # points compared between 1 and 4 devices


def longitudinal_roots_only(heli, flight):
    """Roots of the longitudinal ``A`` and the trim's ``converged`` flag."""
    import jaxheli

    m = jaxheli.longitudinal(heli, flight)
    from benchmarks.pipeline import ROOTS_METHOD

    return {"roots": jaxheli.roots(m.A, method=ROOTS_METHOD), "converged": m.trim.converged}


def grid(n: int):
    """Speeds and hub stiffnesses of a grid of about ``n`` points (``a x b``, ``a b = n``)."""
    import numpy as np

    a = int(round(n**0.5))
    while n % a:
        a -= 1
    b = n // a
    return np.linspace(*HUB_STIFFNESS_RANGE, a), np.linspace(*SPEED_RANGE, b)


def peak_rss_bytes() -> int:
    """This process's peak resident set (bytes): ``VmHWM`` where Linux has it. ``ru_maxrss``
    only as the fallback: on Linux a child started from a large parent reports the parent's
    peak there (it survives fork and exec), which made a 200 MB sweep read 5 GB."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def worker(n: int, sample_path: str | None, budget: int | None, precision: str = "float64") -> dict:
    """Run one sweep in this process in ``precision`` (``"float64"`` or ``"float32"``);
    return its figures (JSON-ready)."""
    import time

    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", precision == "float64")
    import jaxheli
    from jaxheli.sweeps import DEFAULT_MEMORY_BUDGET, sweep

    rss0 = peak_rss_bytes()
    heli = jaxheli.presets.load(PRESET)
    k, v = grid(n)
    budget = DEFAULT_MEMORY_BUDGET if budget is None else budget
    t0 = time.perf_counter()
    res = sweep(
        longitudinal_roots_only,
        heli,
        {"rotor.hub_stiffness": k},
        speeds=v,
        memory_budget_bytes=budget,
        progress=False,
    )
    wall = time.perf_counter() - t0
    peak = peak_rss_bytes()
    info = res.info
    if sample_path:
        flat = res["roots"].reshape(-1, 4)[:SAMPLE]
        np.save(sample_path, flat)
    return {
        "n_points": res.n_points,
        "precision": precision,
        "grid": list(res.shape),
        "devices": info["n_devices"],
        "device_kind": jax.devices()[0].device_kind,
        "chunk_size": info["chunk_size"],
        "n_chunks": info["n_chunks"],
        "compile_s": info["compile_s"],
        "run_s": info["run_s"],
        "wall_s": wall,
        "points_per_s": info["points_per_s"],
        "us_per_point": 1e6 * info["run_s"] / res.n_points,
        "invalid_points": res.n_invalid,
        "memory_budget_bytes": budget,
        "sweep_estimate_bytes": info["result_bytes"] + info["chunk_bytes"],
        "temp_bytes_per_point": info["temp_bytes_per_point"],
        "peak_rss_bytes": peak,
        "rss_after_import_bytes": rss0,
    }


def run_config(
    n: int,
    devices: int,
    sample_path: str | None,
    timeout: float = 3600,
    precision: str = "float64",
) -> dict:
    """:func:`worker` in a fresh process with ``devices`` forced host devices."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu")
    flags = env.get("XLA_FLAGS", "")
    flags = " ".join(f for f in flags.split() if "xla_force_host_platform_device_count" not in f)
    env["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={devices}".strip()
    code = textwrap.dedent(
        f"""
        import json, sys
        from benchmarks.sweep import worker
        print("RESULT " + json.dumps(worker({n}, {sample_path!r}, None, {precision!r})))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"worker ({n} points, {devices} devices) failed:\n{proc.stderr[-3000:]}")
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT ") :])


def machine() -> dict:
    import jax

    jax.config.update("jax_enable_x64", True)  # as in the workers
    try:
        from benchmarks.pipeline import machine_info

        info = machine_info()
    except Exception:  # noqa: BLE001 - informative only
        import platform

        info = {"platform": platform.platform(), "cpu_count": os.cpu_count()}
    info["devices"] = "per run: 1 or 4 forced host devices (see runs)"
    return info


def _load() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def format_results(res: dict) -> str:
    lines = [
        f"sweep benchmark: {res['helicopter']}, {res['function']}",
        f"{'points':>10} {'precision':>9} {'dev':>4} {'chunk':>7} {'chunks':>6} {'compile':>8} "
        f"{'run':>8} {'points/s':>10} {'us/pt':>7} {'peak RSS':>9} {'estimate':>9} "
        f"{'invalid':>7} {'load (1 min, before/after)':>26}",
    ]
    for r in res["runs"]:
        lines.append(
            f"{r['n_points']:>10,} {r.get('precision', 'float64'):>9} {r['devices']:>4} "
            f"{r['chunk_size']:>7} {r['n_chunks']:>6} "
            f"{r['compile_s']:>7.1f}s {r['run_s']:>7.1f}s {r['points_per_s']:>10,.0f} "
            f"{r['us_per_point']:>7.1f} {r['peak_rss_bytes'] / 2**20:>7.0f}MB "
            f"{r['sweep_estimate_bytes'] / 2**20:>7.0f}MB {r['invalid_points']:>7} "
            f"{_fmt_load(r.get('load_average_before'))}/{_fmt_load(r.get('load_average_after'))}"
        )
    for c in res["comparisons"]:
        lines.append(
            f"{c['n_points']:,} points, {c.get('precision', 'float64')}, {c['devices']} devices "
            f"vs 1: max |difference| of the first {c['compared']} points' roots = "
            f"{c['max_abs_diff']:.3g}"
        )
    for c in res.get("precision_comparisons", []):
        lines.append(
            f"{c['n_points']:,} points, float32 vs float64 (1 device): max |difference| / "
            f"max(|root|, 0.05 1/s) of the first {c['compared']} points' sorted roots = "
            f"{c['max_rel_diff']:.3g}"
        )
    return "\n".join(lines)


def _fmt_load(load) -> str:
    return f"{load[0]:.1f}" if load else "?"


def main(
    quick: bool = False,
    out: str | Path | None = DEFAULT_OUT,
    sizes=None,
    precisions: tuple[str, ...] = ("float64",),
) -> dict:
    """Run the benchmark (``quick``: 4096 points) in each of ``precisions``, print a table,
    write JSON to ``out`` (None: do not write) atomically; return the results."""
    import numpy as np

    sizes = (QUICK_SIZES if quick else SIZES) if sizes is None else tuple(int(s) for s in sizes)
    results = {
        "benchmark": "sweep",
        "description": __doc__.splitlines()[0],
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "helicopter": PRESET,
        "function": "roots(longitudinal(heli, flight).A, 'closed') + trim.converged",
        "grid": "rotor.hub_stiffness x speed",
        "runs": [],
        "comparisons": [],
        "precision_comparisons": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            samples = {}
            for precision in precisions:
                for d in DEVICE_COUNTS:
                    path = str(Path(tmp) / f"roots_{n}_{precision}_{d}.npy")
                    load_before = _load()
                    row = run_config(n, d, path, precision=precision)
                    row["load_average_before"], row["load_average_after"] = load_before, _load()
                    results["runs"].append(row)
                    samples[precision, d] = np.load(path)
                    print(
                        f"  sweep {n:>10,} points, {precision}, on {d} device(s): "
                        f"{row['points_per_s']:,.0f} points/s, "
                        f"peak RSS {row['peak_rss_bytes'] / 2**20:.0f} MB",
                        file=sys.stderr,
                    )
                one = samples[precision, DEVICE_COUNTS[0]]
                for d in DEVICE_COUNTS[1:]:
                    diff = np.abs(samples[precision, d] - one)
                    results["comparisons"].append(
                        {
                            "n_points": n,
                            "precision": precision,
                            "devices": d,
                            "compared": int(len(diff)),
                            "max_abs_diff": float(np.nanmax(diff)) if diff.size else 0.0,
                        }
                    )
            if {"float32", "float64"} <= set(precisions):
                r64 = np.sort(samples["float64", DEVICE_COUNTS[0]], axis=-1)
                r32 = np.sort(samples["float32", DEVICE_COUNTS[0]].astype(r64.dtype), axis=-1)
                rel = np.abs(r32 - r64) / np.maximum(np.abs(r64), 0.05)
                results["precision_comparisons"].append(
                    {
                        "n_points": n,
                        "compared": int(len(rel)),
                        "max_rel_diff": float(np.nanmax(rel)) if rel.size else 0.0,
                    }
                )
    print(format_results(results))
    if out is not None:
        from jaxheli.io import atomic_write_text

        atomic_write_text(Path(out), json.dumps(results, indent=2) + "\n")
    return results


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.sweep", description=__doc__.split("\n")[0]
    )
    p.add_argument("--quick", action="store_true", help="4096 points (a smoke test)")
    p.add_argument("--out", type=Path, default=None, help=OUT_HELP)
    p.add_argument(
        "--sizes", type=lambda s: [int(float(x)) for x in s.split(",")], default=None,
        help="comma list of sweep sizes, e.g. 1e6,1e7 (default 1e6; --quick 4096)",
    )  # fmt: skip
    p.add_argument(
        "--precision", choices=("float64", "float32", "both"), default="float64",
        help="float64 (default), float32, or both (float32 roots compared with float64's)",
    )  # fmt: skip
    args = p.parse_args(argv)
    precisions = ("float64", "float32") if args.precision == "both" else (args.precision,)
    out = args.out or default_out(DEFAULT_OUT, args.quick)
    main(quick=args.quick, out=out, sizes=args.sizes, precisions=precisions)
    return 0


if __name__ == "__main__":
    sys.exit(cli())
