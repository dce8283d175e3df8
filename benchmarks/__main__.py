"""``python -m benchmarks``: run the project's benchmarks in one go and summarise them.

Parts, each writing its own JSON under ``benchmarks/results/`` and a table on stdout:

* ``latency`` (:mod:`benchmarks.latency`): time to first answer of what a user types, each in
  a fresh process, cold and warm;
* ``baselines`` (:mod:`benchmarks.baselines`): the library against a NumPy per-point loop and
  vectorised NumPy (same physics), gradients against finite differences, scaling with the
  batch size to 10^6 points, memory, compile times, work per point against the measured peak;
* ``pipeline`` (:mod:`benchmarks.pipeline`): trim / derivatives / roots breakdown;
* ``optim`` (:mod:`benchmarks.optim`): root placement, time to convergence;
* ``roots`` (:mod:`benchmarks.roots`): the eigenvalue backends;
* ``sweep`` (:mod:`benchmarks.sweep`): :func:`jaxheli.sweep` on 1 and 4 host devices, in
  fresh processes (only with ``--all``: 10^6 points twice take minutes).

The default run (baselines, pipeline at 10^4, the optimiser's ``lon`` case, roots at small
sizes) takes several minutes on a 2-core CPU, most of it XLA compilation; ``--quick`` runs the
baselines and the pipeline at small sizes (``--quick --all``: every part at small sizes);
``--all`` runs every part at its own full size (the optimiser's three cases, the sweep);
``--big`` adds a 10^7-point sweep to ``baselines``; ``--only a,b`` picks parts.
Parts run below their own full size write ``<part>_quick.json`` / ``<part>_reduced.json``
(never overwriting a full run's ``<part>.json``). A combined ``summary.json``
(``summary_quick.json`` for ``--quick``) gathers the headline figures, the machine
(CPU model and count, JAX version and backend) and the load average (the machine may be
shared: rerun on a quiet machine for figures to publish).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
PARTS = ("latency", "baselines", "pipeline", "optim", "roots", "sweep")


def _loadavg():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        return None


#: Parts that the default run (neither --quick nor --all) runs below their own full size.
REDUCED_BY_DEFAULT = ("pipeline", "optim", "roots")


def _out_path(name: str, quick: bool, full: bool, out_dir: Path) -> Path:
    """``<part>.json`` for a part at its own full size; ``<part>_quick.json`` (``--quick``) or
    ``<part>_reduced.json`` (the default run's smaller sizes) otherwise, so that a smaller run
    never overwrites the results of a full one."""
    if quick:
        from benchmarks.pipeline import default_out

        return default_out(out_dir / f"{name}.json", quick=True)
    if not full and name in REDUCED_BY_DEFAULT:
        return out_dir / f"{name}_reduced.json"
    return out_dir / f"{name}.json"


def _run_part(name: str, quick: bool, full: bool, big: bool, out_dir: Path) -> dict | None:
    out = _out_path(name, quick, full, out_dir)
    if name == "baselines":
        from benchmarks import baselines

        return baselines.main(quick=quick, out=out, big=big)
    if name == "pipeline":
        from benchmarks import pipeline

        argv = ["--out", str(out)]
        if quick:
            argv.append("--quick")
        elif not full:
            argv += ["--batch", "10000"]
        pipeline.main(argv)
        return json.loads(out.read_text())
    if name == "optim":
        from benchmarks import optim

        return optim.main(quick=quick, out=out, cases=None if (full or quick) else ["lon"])
    if name == "roots":
        from benchmarks import roots

        return roots.main(quick=quick or not full, out=out)
    if name == "latency":
        from benchmarks import latency

        argv = ["--out", str(out)] + (["--quick"] if quick else [])
        latency.main(argv)
        return json.loads(out.read_text())
    if name == "sweep":
        from benchmarks import sweep

        return sweep.main(quick=quick, out=out)
    raise ValueError(name)


def summary(results: dict) -> dict:
    """Headline figures of the parts that ran (ratios are measured in this one run)."""
    s: dict = {}
    b = results.get("baselines")
    if b:
        s["longitudinal"] = {
            "library_best_us_per_point": b["ratios"]["library_best_us_per_point"],
            "library_best_batch": b["ratios"]["library_batch_of_best"],
            "numpy_loop_us_per_point": b["numpy_loop"]["s_per_point"] * 1e6,
            "numpy_vectorised_us_per_point": min(v["s_per_point"] for v in b["numpy_vectorised"])
            * 1e6,
            "speedup_vs_numpy_loop": b["ratios"]["vs_numpy_loop"],
            "speedup_vs_numpy_loop_with_control_damp": b["ratios"][
                "vs_numpy_loop_with_control_damp"
            ],
            "speedup_vs_numpy_vectorised": b["ratios"]["vs_numpy_vectorised"],
            "agreement": b["agreement"]["worst"],
        }
        if b.get("coupled"):
            s["coupled"] = {
                "library_us_per_point": b["coupled"][0]["us_per_point"],
                "speedup_vs_numpy_loop": b["ratios"]["coupled_vs_numpy_loop"],
                "speedup_vs_numpy_vectorised": b["ratios"]["coupled_vs_numpy_vectorised"],
                "agreement_A_rel": b["coupled_agreement"]["worst_A_rel_diff"],
            }
        g = b["gradient"]
        s["gradient"] = {
            k: g.get(k)
            for k in (
                "forward_s",
                "grad_s",
                "grad_over_forward",
                "jacfwd_s",
                "jacfwd_over_forward",
                "fd_forward_n+1_s",
                "fd_central_2n_s",
                "fd_forward_batched_s",
                "fd_central_over_grad",
            )
        }
        s["scaling"] = [
            {k: r.get(k) for k in ("batch", "us_per_point", "compile_s", "temp_bytes_per_point")}
            for r in b["library"]
        ]
        s["flattening"] = b["flattening"]
        f = b["flops"]
        s["physical_limit"] = {
            "flops_per_point_jaxpr": f["jaxpr_flops_per_point"]["total"],
            "flops_per_point_xla": f["xla_cost_analysis_flops_per_point"],
            "measured_peak_gflop_s": f["peak"]["peak_flop_per_s"] / 1e9,
            "limit_us_per_point": f["limit_us_per_point"],
            "fraction_of_peak": f["fraction_of_peak"],
        }
        s["peak_rss_bytes_baselines"] = b["peak_rss_bytes"]
    o = results.get("optim")
    if o and o.get("cases"):
        rows = []
        for c in o["cases"]:
            fr = c["first_run"]
            row = {
                "case": c["case"],
                "steps": fr["steps"],
                "starts": c["starts"],
                "first_run_s_incl_compile": fr["wall_s"],
                "second_run_s": c["second_run"]["wall_s"],
                "feasible": fr["feasible"],
            }
            if b and c.get("model") == "longitudinal":
                # Not run: what the same optimisation would cost with finite-difference
                # gradients (n + 1 evaluations of every start's 8 speeds per step) at the
                # NumPy baselines' measured cost per point.
                n_vars = len(c["params"]) + len(c["gains"])
                points = fr["steps"] * c["starts"] * (n_vars + 1) * len(c["speeds_kt"])
                loop = points * b["numpy_loop"]["s_per_point"]
                vec = points * min(v["s_per_point"] for v in b["numpy_vectorised"])
                row["estimated_numpy_fd_points"] = points
                row["estimated_numpy_loop_s"] = loop
                row["estimated_numpy_vectorised_s"] = vec
                row["estimated_speedup_vs_numpy_loop"] = loop / c["second_run"]["wall_s"]
                row["estimated_speedup_vs_numpy_loop_incl_compile"] = loop / fr["wall_s"]
            rows.append(row)
        s["optimisation"] = rows
    p = results.get("pipeline")
    if p and p.get("pipeline"):
        s["pipeline_compile_s"] = [
            {"batch": r["batch"], "first_call_s": r["first_call_s"]} for r in p["pipeline"]
        ]
    return s


def format_summary(s: dict) -> str:
    lines = ["", "=== summary ==="]
    lo = s.get("longitudinal")
    if lo:
        lines.append(
            f"longitudinal end to end: library {lo['library_best_us_per_point']:.1f} us/point; "
            f"{lo['speedup_vs_numpy_loop']:.0f}x the NumPy loop, "
            f"{lo['speedup_vs_numpy_vectorised']:.2f}x vectorised NumPy"
        )
    c = s.get("coupled")
    if c:
        lines.append(
            f"coupled: library {c['library_us_per_point']:.1f} us/point; "
            f"{c['speedup_vs_numpy_loop']:.0f}x the NumPy loop, "
            f"{c['speedup_vs_numpy_vectorised']:.2f}x vectorised NumPy"
        )
    g = s.get("gradient")
    if g:
        lines.append(
            f"gradient / forward: {g['grad_over_forward']:.2f} reverse mode, "
            f"{g.get('jacfwd_over_forward', float('nan')):.2f} forward mode (FD central "
            f"{g['fd_central_over_grad']:.2f}x the AD gradient's time)"
        )
    pl = s.get("physical_limit")
    if pl:
        lines.append(
            f"work {pl['flops_per_point_jaxpr']:,.0f} flops/point, peak "
            f"{pl['measured_peak_gflop_s']:.1f} GFLOP/s: limit {pl['limit_us_per_point']:.2f} "
            f"us/point, we reach {100 * pl['fraction_of_peak']:.1f}% of it"
        )
    for o in s.get("optimisation", []):
        extra = ""
        if "estimated_numpy_loop_s" in o:
            extra = (
                f"; a NumPy FD optimiser would need ~{o['estimated_numpy_loop_s']:.0f} s (loop) /"
                f" ~{o['estimated_numpy_vectorised_s']:.1f} s (vectorised), estimated"
            )
        lines.append(
            f"optim {o['case']}: {o['steps']} steps x {o['starts']} starts in "
            f"{o['first_run_s_incl_compile']:.1f} s incl. compile, {o['second_run_s']:.2f} s "
            f"compiled{extra}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke test of each part")
    p.add_argument("--all", action="store_true", help="every part at its full size (long)")
    p.add_argument("--big", action="store_true", help="add a 10^7-point sweep to baselines")
    p.add_argument("--only", default=None, help=f"comma list of parts among {','.join(PARTS)}")
    p.add_argument("--out-dir", type=Path, default=RESULTS, help="JSON folder (%(default)s)")
    a = p.parse_args(argv)
    if a.only:
        parts = [x.strip() for x in a.only.split(",") if x.strip()]
        bad = sorted(set(parts) - set(PARTS))
        if bad:
            p.error(f"unknown part(s) {bad}; choose among {PARTS}")
    elif a.all:
        parts = list(PARTS)
    elif a.quick:
        parts = ["baselines", "pipeline"]
    else:
        parts = [x for x in PARTS if x != "sweep"]
    import jax

    jax.config.update("jax_enable_x64", True)
    from benchmarks.pipeline import machine_info

    t0 = time.perf_counter()
    info = {
        "benchmark": "summary",
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "load_average_start": _loadavg(),
        "quick": a.quick,
        "all": a.all,
        "parts": parts,
        "part_wall_s": {},
    }
    results = {}
    for name in parts:
        print(f"\n=== {name} ===", flush=True)
        t = time.perf_counter()
        results[name] = _run_part(name, a.quick, a.all, a.big, a.out_dir)
        info["part_wall_s"][name] = time.perf_counter() - t
    info["summary"] = summary(results)
    info["load_average_end"] = _loadavg()
    info["wall_s"] = time.perf_counter() - t0
    print(format_summary(info["summary"]))
    from jaxheli.io import atomic_write_text

    path = a.out_dir / ("summary_quick.json" if a.quick else "summary.json")
    atomic_write_text(path, json.dumps(info, indent=2, default=float) + "\n")
    print(f"\nwrote {path} (all parts {info['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
