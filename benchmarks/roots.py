"""Eigenvalue backends of :func:`jaxheli.roots`: per-matrix time of the roots and of the gradient
of a smooth objective, beside ``numpy.linalg.eigvals`` in the same run.

For each size ``n`` (4, 8, 12) and batch (1e3, 1e5 matrices; see :data:`REDUCED` for the
batches cut to keep the run short on a 2-core CPU) and each backend (``lapack``, ``aberth``,
``closed`` for n <= 4), on random Gaussian matrices in float64:

* forward: ``jit(vmap(roots))``;
* gradient: ``jit(grad(sum_i smooth_spectral_abscissa(roots(A_i), 0.05)))`` (one gradient per
  matrix);
* ``numpy.linalg.eigvals`` on the whole stack (its batched gufunc), same matrices;
* the accuracy of each backend against NumPy on the first 1000 matrices: the max over
  matrices of ``max_i |lambda_i - lambda_i^numpy| / ||A||_F``, the roots matched by
  :func:`jaxheli.modes.assignment`.

Times are the best of a few calls after compilation (compile time reported apart), in
microseconds per matrix, wall clock; beside them the ratios that the targets are stated in:
``np/fwd`` = numpy time / forward time (target for 4x4: >= 5) and ``g/f`` = gradient time /
forward time (target <= 4). NumPy is timed again after the backends of each (n, batch) and the
faster of its two timings is used, so that a change of machine load during the run does not
favour the backends. The machine is shared: ``os.getloadavg()`` is recorded at the start and
at the end of the run (and per row), with the machine, JAX version and CPU count.
``python -m benchmarks.roots [--quick] [--sizes N ...] [--batches B ...] [--out PATH]``;
``--quick`` runs n = 4 at batches of 1000 and 1e4 (about half a minute, mostly compilation);
``--sizes``/``--batches`` run only those. Results go to ``benchmarks/results/roots.json``.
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

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "roots.json"
SIZES = (4, 8, 12)
BATCHES = (1_000, 100_000)
#: ``(n, batch) -> batch actually run``: the 1e5 batches of the larger sizes are cut so that the
#: whole run stays under about three minutes on a 2-core CPU (the per-matrix time hardly
#: depends on the batch beyond 1e4 there).
REDUCED = {(8, 100_000): 30_000, (12, 100_000): 20_000}
QUICK_SIZES = (4,)
QUICK_BATCHES = (1_000, 10_000)
#: The targets of the issue: 4x4 forward at least this much faster than numpy ...
TARGET_NUMPY_OVER_FORWARD = 5.0
#: ... and a gradient at most this many times the forward cost.
TARGET_GRADIENT_OVER_FORWARD = 4.0
TEMPERATURE = 0.05
#: Small batches are repeated until about this much time is spent.
MIN_TIMED_S = 0.5
MAX_REPEATS = 20


def machine_info() -> dict:
    """:func:`benchmarks.pipeline.machine_info` with the load average at the call."""
    from benchmarks.pipeline import machine_info as base

    return {**base(), "load_average": _load()}


def _load() -> list[float] | None:
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None


def _best(fn, *args, repeats: int = 3) -> tuple[float, float]:
    """Best wall-clock time and best process CPU time (s) of ``fn(*args)`` over the calls (on
    a loaded machine the CPU time, all threads, is the steadier of the two)."""
    import jax

    times: list[float] = []
    cpu: list[float] = []
    while len(times) < repeats or (sum(times) < MIN_TIMED_S and len(times) < MAX_REPEATS):
        t0, c0 = time.perf_counter(), time.process_time()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(times), min(cpu)


def _compiled(fn, *args):
    t0 = time.perf_counter()
    compiled = fn.lower(*args).compile()
    return compiled, time.perf_counter() - t0


def _accuracy(lam, As) -> float:
    import numpy as np

    from jaxheli.modes import assignment

    ref = np.linalg.eigvals(As)
    worst = 0.0
    for a, b, A in zip(lam, ref, As, strict=True):
        C = np.abs(a[:, None] - b[None, :])
        r, c = assignment(C)
        worst = max(worst, float(C[r, c].max() / np.linalg.norm(A)))
    return worst


def run(sizes=SIZES, batches=BATCHES, repeats: int = 3, seed: int = 0) -> dict:
    """Run the benchmark; return the results as a JSON-ready dict."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np
    from jaxheli.roots import METHODS

    import jaxheli
    from jaxheli.objectives import smooth_spectral_abscissa

    rng = np.random.default_rng(seed)
    rows: list[dict] = []
    t_start = time.perf_counter()
    machine = machine_info()  # the load average at the start
    for n in sizes:
        methods = [m for m in METHODS if m != "closed" or n <= 4]
        for batch in batches:
            size = REDUCED.get((n, batch), batch)
            As = rng.standard_normal((size, n, n))
            x = jnp.asarray(As)
            t_np, c_np = _best(np.linalg.eigvals, As, repeats=repeats)
            np_row = {"n": n, "batch": batch, "run_batch": size, "method": "numpy.linalg.eigvals"}
            rows.append(np_row)
            backend_rows = []
            for method in methods:
                fwd = jax.jit(jax.vmap(lambda A, m=method: jaxheli.roots(A, m)))

                def total(As, m=method):
                    lam = jax.vmap(lambda A: jaxheli.roots(A, m))(As)
                    return jnp.sum(smooth_spectral_abscissa(lam, TEMPERATURE))

                grad = jax.jit(jax.grad(total))
                cf, tcf = _compiled(fwd, x)
                cg, tcg = _compiled(grad, x)
                t_f, c_f = _best(cf, x, repeats=repeats)
                t_g, c_g = _best(cg, x, repeats=repeats)
                row = {
                    "n": n,
                    "batch": batch,
                    "run_batch": size,
                    "method": method,
                    "forward_us": t_f / size * 1e6,
                    "gradient_us": t_g / size * 1e6,
                    "gradient_over_forward": t_g / t_f,
                    "forward_cpu_us": c_f / size * 1e6,
                    "gradient_cpu_us": c_g / size * 1e6,
                    "compile_forward_s": tcf,
                    "compile_gradient_s": tcg,
                    "load_average": _load(),
                }
                if batch == batches[0]:
                    k = min(size, 1000)
                    row["max_error_rel_norm"] = _accuracy(np.asarray(cf(x))[:k], As[:k])
                rows.append(row)
                backend_rows.append(row)
            # NumPy again after the backends: the faster of the two (load changes during a run)
            t_np2, c_np2 = _best(np.linalg.eigvals, As, repeats=repeats)
            t_np, c_np = min(t_np, t_np2), min(c_np, c_np2)
            np_row["forward_us"] = t_np / size * 1e6
            np_row["forward_cpu_us"] = c_np / size * 1e6
            np_row["load_average"] = _load()
            print(_format_row(np_row), flush=True)
            for row in backend_rows:
                row["numpy_over_forward"] = t_np / size * 1e6 / row["forward_us"]
                row["numpy_over_forward_cpu"] = c_np / size * 1e6 / row["forward_cpu_us"]
                row["gradient_over_forward_cpu"] = row["gradient_cpu_us"] / row["forward_cpu_us"]
                print(_format_row(row), flush=True)
    return {
        "benchmark": "roots",
        "description": (
            "per-matrix time (us) of jit(vmap(roots)) and of the gradient of "
            f"sum smooth_spectral_abscissa(roots(A), {TEMPERATURE}) per backend, beside "
            "numpy.linalg.eigvals on the same stack; Gaussian random matrices, float64"
        ),
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine,
        "load_average_end": _load(),
        "targets": {
            "numpy_over_forward_4x4_min": TARGET_NUMPY_OVER_FORWARD,
            "gradient_over_forward_max": TARGET_GRADIENT_OVER_FORWARD,
        },
        "reduced_batches": {f"{n}x{n} batch {b}": r for (n, b), r in REDUCED.items()},
        "repeats": repeats,
        "results": rows,
        "wall_s": time.perf_counter() - t_start,
    }


def _format_row(r: dict) -> str:
    size = f"{r['n']}x{r['n']}"
    batch = str(r["batch"]) + ("" if r["run_batch"] == r["batch"] else f" (ran {r['run_batch']})")
    txt = f"{size:>6} {batch:>17} {r['method']:>20} {r['forward_us']:>9.3f}"
    if "gradient_us" in r:
        txt += f" {r['gradient_us']:>9.3f} {r['gradient_over_forward']:>7.2f}x"
        txt += f" {r['numpy_over_forward']:>8.2f}x"
        txt += f" {r['max_error_rel_norm']:>9.1e}" if "max_error_rel_norm" in r else f"{'':>10}"
        if "numpy_over_forward_cpu" in r:
            txt += f" {r['numpy_over_forward_cpu']:>8.2f}x {r['gradient_over_forward_cpu']:>7.2f}x"
    else:
        txt += f" {'':>9} {'':>8} {'':>9} {'':>9} {'':>9} {'':>8}"
    if r.get("load_average"):
        txt += f" {r['load_average'][0]:>5.1f}"
    return txt


HEADER = (
    f"{'size':>6} {'batch':>17} {'method':>20} {'fwd us':>9} {'grad us':>9} {'g/f':>8}"
    f" {'np/fwd':>9} {'max err':>9} {'np/f cpu':>9} {'g/f cpu':>8} {'load':>5}"
)


def format_results(res: dict) -> str:
    lines = [HEADER] + [_format_row(r) for r in res["results"]]
    m = res["machine"]
    la0, la1 = m.get("load_average"), res.get("load_average_end")
    load = "" if not la0 else f"; load average {la0[0]:.2f} at start, {la1[0]:.2f} at end"
    lines.append(
        f"({m['cpu_model']}, {m['cpu_count']} CPUs, jax {m['jax']}, backend {m['backend']};"
        f" {res['wall_s']:.0f} s{load})"
    )
    lines.append(
        f"np/fwd: numpy.linalg.eigvals time / forward time (target >= "
        f"{TARGET_NUMPY_OVER_FORWARD:g} at 4x4); g/f: gradient / forward (target <= "
        f"{TARGET_GRADIENT_OVER_FORWARD:g}); wall clock; the 'cpu' columns: the same ratios of "
        "process CPU time (steadier on a loaded machine); load: 1-min load average"
    )
    lines.extend(_target_summary(res["results"]))
    return "\n".join(lines)


def _target_summary(rows: list[dict]) -> list[str]:
    """One line per target: which (n, batch, backend) meet it."""
    out = []
    fwd = [r for r in rows if r["n"] == 4 and "numpy_over_forward" in r]
    if fwd:
        best = max(fwd, key=lambda r: r["numpy_over_forward"])
        ok = [
            f"{r['method']}@{r['batch']}"
            for r in fwd
            if r["numpy_over_forward"] >= TARGET_NUMPY_OVER_FORWARD
        ]
        out.append(
            f"4x4 forward >= {TARGET_NUMPY_OVER_FORWARD:g}x numpy: "
            f"{'met by ' + ', '.join(ok) if ok else 'not met'}"
            f" (best {best['numpy_over_forward']:.2f}x, {best['method']}, batch {best['batch']})"
        )
    grads = [r for r in rows if "gradient_over_forward" in r]
    bad = [
        f"{r['n']}x{r['n']} {r['method']}@{r['batch']} {r['gradient_over_forward']:.1f}x"
        for r in grads
        if r["gradient_over_forward"] > TARGET_GRADIENT_OVER_FORWARD
    ]
    if grads:
        out.append(
            f"gradient <= {TARGET_GRADIENT_OVER_FORWARD:g}x forward: "
            + ("met everywhere" if not bad else "not met for " + ", ".join(bad))
        )
    return out


def main(
    quick: bool = False,
    out: Path | str | None = DEFAULT_OUT,
    sizes: tuple[int, ...] | None = None,
    batches: tuple[int, ...] | None = None,
) -> dict:
    """Run (``quick``: n = 4 only, batches 1e3 and 1e4; ``sizes``, ``batches``: those only,
    the defaults otherwise), print a table, write JSON to ``out``.

    Called by ``benchmarks/__main__.py`` as ``main(quick=...)``."""
    print(HEADER, flush=True)
    sizes = sizes or (QUICK_SIZES if quick else SIZES)
    batches = batches or (QUICK_BATCHES if quick else BATCHES)
    res = run(tuple(sizes), tuple(batches))
    res["quick"] = bool(quick)
    print()
    print(format_results(res))
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(out.suffix + ".tmp")
        tmp.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
        os.chmod(tmp, 0o644)
        tmp.replace(out)
        print(f"\nwrote {out}")
    return res


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.roots", description=__doc__.splitlines()[0]
    )
    p.add_argument("--quick", action="store_true", help="n = 4 only (batches 1e3, 1e4)")
    p.add_argument("--out", type=Path, default=None, help=OUT_HELP)
    p.add_argument("--sizes", type=int, nargs="+", help="matrix sizes n to run (default 4 8 12)")
    p.add_argument(
        "--batches",
        type=int,
        nargs="+",
        help="batches to run (default 1000 100000; the large ones cut as REDUCED says)",
    )
    args = p.parse_args(argv)
    out = args.out or default_out(DEFAULT_OUT, args.quick)
    main(quick=args.quick, out=out, sizes=args.sizes, batches=args.batches)
    return 0


if __name__ == "__main__":
    sys.exit(cli())
