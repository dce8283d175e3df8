"""Time to first answer: what a user types, each in a fresh process, cold and warm.

Every row is one new Python process, timed from its start to its exit (the wall time a user
sees), with JAX's own compilation events summed inside it: tracing, lowering to StableHLO and
XLA's compilation (``jax.monitoring``), and how many programs were compiled or read back from
the persistent cache. *Cold* runs start from an empty compilation cache; *warm* runs repeat the
command with the cache the cold run filled (the ``jaxheli`` command keeps one by default). The
floor is ``python -c "import jaxheli"`` in the same run.

The rows: ``jaxheli roots bo105 --speed 0:120:20``; a user TOML of bo105's structure with other
numbers right after it; coupled roots of ``uh60a`` at one speed; ``jaxheli locus``; ``jaxheli
optimise --gains lat``; ``jaxheli demo`` (not with ``--quick``); and the library used eagerly as
the README shows (``jaxheli.longitudinal`` first and further calls, ``jax.grad`` of the abscissa,
a 1000-speed ``jit(vmap)``). Then the size of each stage's program (StableHLO and optimised HLO
operations), where compilation time goes: the rotor's inflow solve and its implicit-function
derivative, one evaluation of the loads, the trims, the derivatives, the models, the roots, the
reverse-mode gradient of the README's abscissa and the forward-mode design Jacobian that the
demo's objective differentiates.

``python -m benchmarks.latency [--quick] [--out PATH]`` prints the table and writes JSON (with the
machine and JAX version) to ``benchmarks/results/latency.json`` (``latency_quick.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_OUT = RESULTS / "latency.json"

# Run inside each measured process: JAX's compile-stage durations, summed, written at exit.
_PROBE = r"""
import atexit, json, os, sys, time
t0 = time.perf_counter()
import jax
from jax import monitoring
stats = {"trace_s": 0.0, "lower_s": 0.0, "xla_s": 0.0, "xla_compiles": 0, "cache_hits": 0}
names = {"/jax/core/compile/jaxpr_trace_duration": "trace_s",
         "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
         "/jax/core/compile/backend_compile_duration": "xla_s"}
def on_duration(event, secs, **kw):
    key = names.get(event)
    if key:
        stats[key] += secs
        if key == "xla_s":
            stats["xla_compiles"] += 1
def on_event(event, **kw):
    if event == "/jax/compilation_cache/cache_hits":
        stats["cache_hits"] += 1
monitoring.register_event_duration_secs_listener(on_duration)
monitoring.register_event_listener(on_event)
def dump():
    stats["in_process_s"] = time.perf_counter() - t0
    with open(os.environ["LATENCY_PROBE_OUT"], "w") as fh:
        json.dump(stats, fh)
atexit.register(dump)
"""

_GC_TIMER = r"""
import gc
import time

# Time in Python's full (generation 2) garbage collections during the further calls: the
# objects of the first call's tracing and compilation are scanned once, in whichever later
# call the collector chooses, and that call is slower by this much.
_gc = {"s": 0.0}
def _gc_timer(phase, info, _t=[0.0]):
    if info["generation"] != 2:
        return
    if phase == "start":
        _t[0] = time.perf_counter()
    else:
        _gc["s"] += time.perf_counter() - _t[0]
gc.callbacks.append(_gc_timer)
"""

_EAGER = (
    _GC_TIMER
    + r"""
import jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
import jaxheli
heli = jaxheli.presets.load("generic_hingeless")
other = jaxheli.with_params(heli, {"rotor.hub_stiffness": 2e5})
out = {}
t = time.perf_counter()
jaxheli.longitudinal(heli, jaxheli.Flight(speed=40.0)).A.block_until_ready()
out["first_s"] = time.perf_counter() - t
further = []
_gc['s'] = 0.0
for h, v in [(heli, 50.0), (other, 60.0), (heli, 10.0), (other, 0.0)]:
    t = time.perf_counter(); jaxheli.longitudinal(h, jaxheli.Flight(speed=v)).A.block_until_ready()
    further.append(time.perf_counter() - t)
out["further_s"] = max(further)
out["further_median_s"] = sorted(further)[len(further) // 2]
out["further_gc_s"] = _gc["s"]
print("RESULT", json.dumps(out))
"""
)

_GRAD = (
    _GC_TIMER
    + r"""
import jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
import jaxheli
heli = jaxheli.presets.load("generic_hingeless")
flight = jaxheli.Flight(speed=40.0)
def abscissa(k):
    h = jaxheli.with_params(heli, {"rotor.hub_stiffness": k})
    return jnp.max(jaxheli.roots(jaxheli.longitudinal(h, flight).A).real)
k = heli.rotor.hub_stiffness
out = {}
t = time.perf_counter()
jax.block_until_ready(jax.grad(abscissa)(k))
out["first_s"] = time.perf_counter() - t
further = []
_gc['s'] = 0.0
for f in (1.1, 0.9, 1.3):
    t = time.perf_counter(); jax.block_until_ready(jax.grad(abscissa)(k * f))
    further.append(time.perf_counter() - t)
out["further_s"] = max(further)
out["further_median_s"] = sorted(further)[len(further) // 2]
out["further_gc_s"] = _gc["s"]
print("RESULT", json.dumps(out))
"""
)

_SWEEP = r"""
import time
import jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
import jaxheli
heli = jaxheli.presets.load("generic_hingeless")
speeds = jnp.linspace(0.0, 80.0, 1000)
pipeline = lambda v: jaxheli.roots(jaxheli.longitudinal(heli, jaxheli.Flight(speed=v)).A)
sweep = jax.jit(jax.vmap(pipeline))
t = time.perf_counter(); sweep(speeds).block_until_ready(); first = time.perf_counter() - t
t = time.perf_counter(); sweep(speeds + 1.0).block_until_ready(); again = time.perf_counter() - t
print("RESULT", json.dumps({"first_s": first, "further_s": again}))
"""

_COUPLED = r"""
import time
import jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
import jaxheli
heli = jaxheli.presets.load("uh60a")
speeds = jnp.arange(0.0, 61.0, 10.0)
fn = jax.jit(jax.vmap(lambda v: jaxheli.roots(jaxheli.coupled(heli, jaxheli.Flight(speed=v)).A)))
t = time.perf_counter(); fn(speeds).block_until_ready(); first = time.perf_counter() - t
print("RESULT", json.dumps({"first_s": first}))
"""


def _other_toml(folder: Path) -> Path:
    """bo105's structure with other numbers and another name: what a user's own file is."""
    import jaxheli

    heli = jaxheli.with_params(
        jaxheli.presets.load("bo105"),
        {"rotor.hub_stiffness": 1.2e5, "mass.mass": 2300.0, "tailplane.volume_ratio": 0.08},
    )
    path = folder / "my_helicopter.toml"
    heli.to_toml(path)
    return path


def _run(code_or_argv, cache: Path | None, timeout: int = 1800) -> dict:
    """One fresh process: the probe, then a ``jaxheli`` command (a list) or a snippet (a
    string); its wall time, compile stages and any ``RESULT`` line it printed."""
    with tempfile.TemporaryDirectory() as tmp:
        probe_out = Path(tmp) / "probe.json"
        env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")}
        env["LATENCY_PROBE_OUT"] = str(probe_out)
        if cache is None:
            env["JAXHELI_CACHE"] = "off"
        else:
            env["JAXHELI_CACHE_DIR"] = str(cache)
        if isinstance(code_or_argv, list):
            body = f"import sys\nfrom jaxheli.cli import main\nsys.exit(main({code_or_argv!r}))\n"
        else:
            body = "import json\n" + code_or_argv
        t = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE + body],
            env=env, capture_output=True, text=True, timeout=timeout, cwd=tmp,
        )  # fmt: skip
        wall = time.perf_counter() - t
        row = {"wall_s": round(wall, 3), "exit": proc.returncode}
        if probe_out.exists():
            row.update({k: round(v, 3) if isinstance(v, float) else v
                        for k, v in json.loads(probe_out.read_text()).items()})  # fmt: skip
        for line in proc.stdout.splitlines():
            if line.startswith("RESULT "):
                row["result"] = {k: round(v, 4) for k, v in json.loads(line[7:]).items()}
        if proc.returncode not in (0, 1):
            row["stderr_tail"] = proc.stderr[-500:]
        return row


def stage_sizes() -> list[dict]:
    """Operation counts of each stage's program, lowered (StableHLO) and optimised (HLO), and
    its compile times, in this process."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import jaxheli
    from jaxheli.model import body_loads
    from jaxheli.model._inflow import solve_inflow

    heli = jaxheli.presets.load("generic_hingeless")
    flight = jaxheli.Flight(speed=40.0)
    t_sym = jaxheli.trim(heli, flight, lateral=False)
    t_full = jaxheli.trim(heli, flight)
    import jax.numpy as jnp

    def loads(h, f):
        return body_loads(h, f.density, jnp.zeros(3), jnp.zeros(3), jnp.zeros(4))

    def inflow(c):
        # the main rotor's momentum solve alone: C_T = c0 + c1 lambda at mu 0.2
        return solve_inflow(c[0], c[1], 0.04 + 0.0 * c[0], c[2])

    def abscissa(k):
        # the README's usage: reverse mode through trim, derivatives and roots
        h = jaxheli.with_params(heli, {"rotor.hub_stiffness": k})
        return jnp.max(jaxheli.roots(jaxheli.longitudinal(h, flight).A).real)

    def design_jacobian(p, speeds):
        # what the demo's objective differentiates: closed-loop roots at each speed with
        # respect to hub stiffness, tailplane area and two pitch gains (forward mode)
        def roots_of(p, v):
            h = jaxheli.with_params(heli, {"rotor.hub_stiffness": p[0], "tailplane.area": p[1]})
            m = jaxheli.longitudinal(h, jaxheli.Flight(speed=v))
            K = jnp.zeros((2, 4)).at[0, 2].set(p[2]).at[0, 3].set(p[3])
            return jaxheli.roots(m.A + m.B @ K, "closed")

        return jax.vmap(jax.jacfwd(roots_of), in_axes=(None, 0))(p, speeds)

    k0 = jnp.asarray(float(heli.rotor.hub_stiffness))
    p0 = jnp.array([float(heli.rotor.hub_stiffness), float(heli.tailplane.area), 0.1, 0.1])
    speeds = jnp.linspace(0.0, 72.0, 8)
    c0 = jnp.array([0.006, -0.05, 0.01])

    stages = {
        "inflow solve (momentum, one rotor)": (inflow, (c0,)),
        "its derivative (implicit function)": (jax.jacfwd(inflow), (c0,)),
        "body loads (one evaluation)": (loads, (heli, flight)),
        "symmetric trim": (lambda h, f: jaxheli.trim.plain(h, f, lateral=False), (heli, flight)),
        "full trim": (lambda h, f: jaxheli.trim.plain(h, f), (heli, flight)),
        "longitudinal derivatives (given the trim)": (
            lambda h, f, t: jaxheli.derivatives.plain(h, f, t), (heli, flight, t_sym)),
        "longitudinal model (trim + derivatives + A)": (jaxheli.longitudinal.plain, (heli, flight)),
        "coupled derivatives (given the trim)": (
            lambda h, f, t: jaxheli.body_derivatives.plain(h, f, t), (heli, flight, t_full)),
        "coupled model": (jaxheli.coupled.plain, (heli, flight)),
        "4x4 roots, closed": (lambda a: jaxheli.roots(a, "closed"), (jnp.eye(4),)),
        "8x8 roots, LAPACK": (jaxheli.roots, (jnp.eye(8),)),
        "grad of the abscissa (README usage)": (jax.grad(abscissa), (k0,)),
        "design Jacobian of the roots, 8 speeds (demo)": (design_jacobian, (p0, speeds)),
    }  # fmt: skip
    rows = []
    for name, (fn, args) in stages.items():
        t = time.perf_counter()
        lowered = jax.jit(fn).lower(*args)
        t_lower = time.perf_counter() - t
        t = time.perf_counter()
        compiled = lowered.compile()
        t_xla = time.perf_counter() - t
        stablehlo = sum(1 for line in lowered.as_text().splitlines() if " = " in line)
        hlo = sum(1 for line in compiled.as_text().splitlines() if " = " in line)
        rows.append({"stage": name, "stablehlo_ops": stablehlo, "hlo_ops": hlo,
                     "trace_lower_s": round(t_lower, 3), "xla_s": round(t_xla, 3)})  # fmt: skip
    return rows


def run(quick: bool = False) -> dict:
    from benchmarks.pipeline import machine_info

    rows: list[dict] = []

    def add(name: str, what: str, label: str, cache: Path | None, argv_or_code) -> dict:
        row = {"name": name, "what": what, "cache": label, **_run(argv_or_code, cache)}
        rows.append(row)
        print(f"  {name:<34} {row['wall_s']:8.2f} s", flush=True)
        return row

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        toml = _other_toml(folder)
        add("floor", "python -c 'import jaxheli'", "-", None, "import jaxheli\n")
        commands = [
            ("roots bo105", ["roots", "bo105", "--speed", "0:120:20"]),
            ("roots uh60a coupled", ["roots", "uh60a", "--model", "coupled", "--speed", "80"]),
            ("locus", ["locus", "generic_hingeless", "--speed", "20:120:10", "-o",
                       str(folder / "locus.png")]),
            ("optimise --gains lat", ["optimise", "generic_hingeless", "--gains", "lat",
                                      "--speed", "0:120:40", "--zeta-min", "0.3",
                                      "--steps", "100", "--starts", "2", "--quiet"]),
        ]  # fmt: skip
        if not quick:
            commands.append(("demo", ["demo", "--quiet"]))
        for name, argv in commands:
            cache = folder / f"cache-{name.split()[0]}-{len(rows)}"
            add(name, "jaxheli " + " ".join(argv), "cold", cache, argv)
            add(name, "jaxheli " + " ".join(argv), "warm", cache, argv)
            if name == "roots bo105":
                add("roots, other TOML same structure", "after bo105", "warm", cache,
                    ["roots", str(toml), "--speed", "0:120:20"])  # fmt: skip
        for name, code in [("eager longitudinal", _EAGER), ("eager grad of abscissa", _GRAD),
                           ("1000-speed jit(vmap)", _SWEEP),
                           ("coupled 7 speeds jit(vmap)", _COUPLED)]:  # fmt: skip
            add(name, "library, no cache", "none", None, code)
    floor = rows[0]["wall_s"]
    for row in rows:
        row["above_floor_s"] = round(row["wall_s"] - floor, 3)
    return {
        "benchmark": "latency",
        "quick": quick,
        "machine": machine_info(),
        "loadavg_before_after": None,
        "rows": rows,
        "stages": stage_sizes(),
    }


def format_results(res: dict) -> str:
    m = res["machine"]
    lines = [
        f"time to first answer ({m['cpu_model'] or m['machine']}, {m['cpu_count']} CPUs, "
        f"jax {m['jax']}); wall time of a fresh process",
        f"{'what':<36}{'cache':>6}{'wall s':>9}{'-floor':>8}{'trace':>7}{'lower':>7}"
        f"{'XLA':>7}{'progs':>6}{'hits':>5}  in-process",
    ]
    for r in res["rows"]:
        extra = ""
        if "result" in r:
            extra = ", ".join(f"{k} {v:g}" for k, v in r["result"].items())
        lines.append(
            f"{r['name']:<36}{r['cache']:>6}{r['wall_s']:9.2f}{r['above_floor_s']:8.2f}"
            f"{r.get('trace_s', 0):7.2f}{r.get('lower_s', 0):7.2f}{r.get('xla_s', 0):7.2f}"
            f"{r.get('xla_compiles', 0):6d}{r.get('cache_hits', 0):5d}  {extra}"
        )
    lines.append("")
    lines.append(
        f"{'program of the stage':<46}{'StableHLO':>10}{'HLO':>8}{'lower s':>9}{'XLA s':>8}"
    )
    for s in res["stages"]:
        lines.append(f"{s['stage']:<46}{s['stablehlo_ops']:>10}{s['hlo_ops']:>8}"
                     f"{s['trace_lower_s']:9.2f}{s['xla_s']:8.2f}")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.latency", description=__doc__)
    p.add_argument("--quick", action="store_true", help="leave out the demo")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    out = args.out or (RESULTS / "latency_quick.json" if args.quick else DEFAULT_OUT)
    load0 = os.getloadavg()
    res = run(quick=args.quick)
    res["loadavg_before_after"] = [round(x, 2) for x in (*load0, *os.getloadavg())]
    print(format_results(res))
    from jaxheli.io import atomic_write_text

    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(res, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
