"""``jaxheli.sweep``: points, chunking, memory budget, sharding, named results and files.

Most checks use a cheap function of (helicopter, flight) with an eigenvalue problem in it, which
compiles in about a second; the full longitudinal pipeline (about 20 s to compile) is compiled
once, at the sweep's smallest chunk size, and shared with ``test_plot.py``.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli

# the module: once exported, ``jaxheli.sweep`` is the function
S = jaxheli.sweeps

ROOT = Path(__file__).resolve().parents[1]
HELI = jaxheli.presets.load("generic_hingeless")


def toy(heli, flight):
    """Cheap stand-in for a model: a 3x3 eigenvalue problem in helicopter and flight leaves,
    ``converged`` False from 60 m/s, a NaN output above 70 m/s."""
    r = heli.rotor
    k = r.hub_stiffness / (r.blade_flap_inertia * r.omega**2)
    v = flight.speed
    A = jnp.array(
        [
            [-0.1 - k, v / 50.0, 0.0],
            [-1.0, -heli.volume_ratio, flight.density],
            [0.2, 0.0, 1.0 - r.lambda_beta],
        ]
    )
    lam = jaxheli.roots(A)
    return {
        "roots": lam,
        "lambda_beta": r.lambda_beta,
        "volume_ratio": heli.volume_ratio,
        "converged": v < 60.0,
        "nan_above_70": jnp.where(v > 70.0, jnp.nan, 1.0),
    }


PARAMS = {
    "rotor.hub_stiffness": np.linspace(0.0, 8e4, 5),
    "tailplane.volume_ratio": np.array([0.0, 0.07, 0.14]),
}
SPEEDS = np.linspace(0.0, 80.0, 17)  # 5 m/s steps: 60 and 65 unconverged, 75, 80 NaN


@pytest.fixture(scope="module")
def grid():
    return S.sweep(toy, HELI, PARAMS, speeds=SPEEDS)


def _one(heli, point: dict):
    h = jaxheli.with_params(heli, {k: v for k, v in point.items() if k != "speed"})
    return toy(h, jaxheli.Flight(speed=point.get("speed", 0.0)))


# ------------------------------------------------------------------------------- grid, points
def test_grid_axes_coords_and_shapes(grid):
    assert grid.axes == ("rotor.hub_stiffness", "tailplane.volume_ratio", "speed")
    assert grid.shape == (5, 3, 17) and grid.n_points == 255
    np.testing.assert_array_equal(grid.coords["speed"], SPEEDS)
    assert grid["roots"].shape == (5, 3, 17, 3)
    assert grid["lambda_beta"].shape == (5, 3, 17)
    pc = grid.point_coords()
    assert pc["speed"].shape == grid.shape
    np.testing.assert_array_equal(pc["rotor.hub_stiffness"][:, 1, 2], PARAMS["rotor.hub_stiffness"])


def test_sweep_equals_points_evaluated_one_by_one(grid):
    """Every point of the grid against an eager, unbatched call of the function."""
    pc = grid.point_coords()
    for idx in np.ndindex(*grid.shape):
        if (idx[0] + idx[1] + idx[2]) % 5:  # 51 points spread over the grid
            continue
        one = _one(HELI, {k: v[idx] for k, v in pc.items()})
        np.testing.assert_allclose(grid["roots"][idx], np.asarray(one["roots"]), rtol=1e-13)
        assert grid["volume_ratio"][idx] == pytest.approx(float(one["volume_ratio"]), rel=1e-14)


def test_derived_and_flight_parameters_are_applied():
    res = S.sweep(
        toy,
        HELI,
        {"rotor.lambda_beta": [1.0, 1.1, 1.2], "flight.density": [0.9, 1.2]},
        flight=jaxheli.Flight(speed=30.0),
    )
    np.testing.assert_allclose(res["lambda_beta"][:, 0], [1.0, 1.1, 1.2], rtol=1e-14)
    one = _one(jaxheli.with_params(HELI, {"rotor.lambda_beta": 1.1}), {"speed": 30.0})
    assert not np.allclose(res["roots"][1, 0], res["roots"][1, 1])  # density changes them
    h = jaxheli.with_params(HELI, {"rotor.lambda_beta": 1.1})
    one = toy(h, jaxheli.Flight(speed=30.0, density=1.2))
    np.testing.assert_allclose(res["roots"][1, 1], np.asarray(one["roots"]), rtol=1e-13)


def test_invalid_points_are_counted(grid):
    # converged False for v >= 60 (60, 65, 70, 75, 80), NaN for v > 70: 5 speeds of 17.
    bad = SPEEDS >= 60.0
    assert grid.n_invalid == 5 * 3 * int(bad.sum())
    np.testing.assert_array_equal(grid.valid[2, 1], ~bad)


def test_random_and_latin_hypercube_points():
    kw = {"params": {"rotor.lambda_beta": [1.0, 1.2]}, "speeds": [10.0, 50.0], "n": 40}
    lhs = S.sweep(toy, HELI, mode="lhs", seed=3, **kw)
    assert lhs.axes == ("point",) and lhs.shape == (40,)
    for name, (lo, hi) in (("rotor.lambda_beta", (1.0, 1.2)), ("speed", (10.0, 50.0))):
        u = (lhs.coords[name] - lo) / (hi - lo)
        # one point in each of the 40 strata of each axis
        np.testing.assert_array_equal(np.sort(np.floor(u * 40)), np.arange(40))
    np.testing.assert_allclose(lhs["lambda_beta"], lhs.coords["rotor.lambda_beta"], rtol=1e-14)
    again = S.sweep(toy, HELI, mode="lhs", seed=3, **kw)
    np.testing.assert_array_equal(again.coords["speed"], lhs.coords["speed"])
    rnd = S.sweep(toy, HELI, mode="random", seed=4, **kw)
    assert np.all((rnd.coords["speed"] >= 10.0) & (rnd.coords["speed"] <= 50.0))
    assert not np.array_equal(rnd.coords["speed"], lhs.coords["speed"])
    one = _one(HELI, {k: v[7] for k, v in rnd.coords.items()})
    np.testing.assert_allclose(rnd["roots"][7], np.asarray(one["roots"]), rtol=1e-13)


# ------------------------------------------------------------------------------- chunks, memory
def test_chunked_equals_unchunked(grid):
    chunked = S.sweep(toy, HELI, PARAMS, speeds=SPEEDS, chunk_size=7)
    assert chunked.info["chunk_size"] == 7 and chunked.info["n_chunks"] == 37
    assert chunked.info["padded_points"] == 37 * 7 - 255
    assert grid.info["n_chunks"] == 1
    # One chunk runs the program shared by small sweeps, several one specialised to the swept
    # leaves: the same numbers, bit for bit.
    assert not grid.info["specialised"] and chunked.info["specialised"]
    for key in ("roots", "lambda_beta", "volume_ratio", "nan_above_70"):
        np.testing.assert_array_equal(chunked[key], grid[key])
    np.testing.assert_array_equal(chunked.valid, grid.valid)


def test_compiler_options_compile_a_program_of_their_own_and_are_recorded():
    from jaxheli._compile import FOR_TIME_TO_ANSWER

    speeds = np.array([10.0, 30.0, 50.0])
    plain = jaxheli.sweep(toy, HELI, speeds=speeds)
    quick = jaxheli.sweep(toy, HELI, speeds=speeds, compiler_options=FOR_TIME_TO_ANSWER)
    assert plain.info["compiler_options"] == {}
    assert quick.info["compiler_options"] == FOR_TIME_TO_ANSWER
    assert quick.info["compile_s"] > 0.0  # not the default program read from the cache
    for name in ("roots", "lambda_beta"):
        np.testing.assert_allclose(quick[name], plain[name], rtol=1e-13)


def test_the_commands_small_sweeps_compile_for_time_to_answer(monkeypatch):
    from types import SimpleNamespace

    from jaxheli._compile import FOR_TIME_TO_ANSWER
    from jaxheli.cli import _figures

    calls = []
    monkeypatch.setattr(S._sweep, "sweep", lambda *a, **kw: calls.append(kw))
    args = SimpleNamespace(memory_budget=None, model="longitudinal")
    small = {"rotor.hub_stiffness": np.linspace(1e5, 2e5, 10)}
    _figures.run_sweep(HELI, small, np.linspace(0.0, 60.0, 7), jaxheli.Flight(speed=0.0), args)
    big = {"rotor.hub_stiffness": np.linspace(1e5, 2e5, _figures.QUICK_COMPILE_POINTS // 7 + 1)}
    _figures.run_sweep(HELI, big, np.linspace(0.0, 60.0, 7), jaxheli.Flight(speed=0.0), args)
    assert calls[0]["compiler_options"] == FOR_TIME_TO_ANSWER
    assert "compiler_options" not in calls[1]  # run time dominates: XLA's defaults


def test_choose_chunk_size():
    assert S.choose_chunk_size(10**6, 1000, 10**7) == 8192  # power of two <= 10^4
    assert S.choose_chunk_size(10, 1000, 10**9) == S.MIN_CHUNK  # small sweeps share one size
    assert S.choose_chunk_size(10**6, 1000, 10**7, n_devices=4) == 4 * 2048
    assert S.choose_chunk_size(1000, 1000, 10**9, n_devices=3) == 3 * 512
    # The CPU cap, per device: below what the budget allows, never above what it allows.
    assert S.choose_chunk_size(10**7, 1000, 10**9, max_per_device=S.CPU_MAX_CHUNK) == 8192
    assert S.choose_chunk_size(10**7, 1000, 10**9, 4, S.CPU_MAX_CHUNK) == 4 * 8192
    assert S.choose_chunk_size(10**7, 1000, 10**9, max_per_device=5000) == 4096
    assert S.choose_chunk_size(10**7, 1000, 10**6, max_per_device=S.CPU_MAX_CHUNK) == 512
    with pytest.raises(ValueError, match="too small"):
        S.choose_chunk_size(100, 1000, 999)


def test_chunk_size_chosen_from_the_budget():
    # The chunk comes from toy's measured temporaries (before any, from TEMP_BYTES_PER_POINT,
    # a guess for the models): measured here on a large chunk, which a later small sweep (a
    # larger share of fixed temporaries a point) must not replace.
    S.sweep(toy, HELI, speeds=np.linspace(0, 50, 20_000), chunk_size=4096)
    S.sweep(toy, HELI, speeds=np.linspace(0, 50, 3))
    budget = 4 * 2**20
    res = S.sweep(toy, HELI, speeds=np.linspace(0, 50, 20_000), memory_budget_bytes=budget)
    info = res.info
    per = S.chunk_bytes_per_point(
        info["input_bytes_per_point"],
        info["output_bytes_per_point"],
        info["temp_bytes_per_point"],
    )
    assert info["chunk_size"] * per <= budget - info["result_bytes"]
    assert info["chunk_size"] * per * 2 > budget - info["result_bytes"]  # the largest that fits
    assert info["n_chunks"] == -(-20_000 // info["chunk_size"]) and info["n_chunks"] > 1
    with pytest.raises(ValueError, match="results alone"):
        S.sweep(toy, HELI, speeds=np.linspace(0, 50, 20_000), memory_budget_bytes=10**5)


_MEMORY_SCRIPT = """
import gc, importlib, json, resource, sys, threading, time
import jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
import jaxheli
S = jaxheli.sweeps

def small(heli, flight):
    r = heli.rotor
    A = jnp.array([[-0.1, flight.speed / 50.0], [-1.0, -r.hub_stiffness * 1e-5]])
    return {"abscissa": jnp.max(jnp.real(jaxheli.roots(A))), "converged": flight.speed < 1e9}

def rss(key="VmRSS:"):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(key))

heli = jaxheli.presets.load("generic_hingeless")
budget = int(sys.argv[1])
chunk = None if sys.argv[2] == "auto" else int(sys.argv[2])
kw = dict(memory_budget_bytes=budget, chunk_size=chunk)
args = (small, heli, {"rotor.hub_stiffness": np.linspace(0, 1e5, 1000)})
speeds = np.linspace(0.0, 60.0, 1000)
chunks = []
for sp in (speeds[:3], speeds):  # measure the temporaries; compile at the chunk they allow
    res = S.sweep(*args, speeds=sp, **kw)
    chunks.append(res.info["chunk_size"])
    del res
gc.collect()
before = rss()
try:  # reset the peak RSS (VmHWM) of this process
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
    sampler = None
except OSError:  # no clear_refs: sample the RSS instead
    peak = [before]
    def sample():
        while not done:
            peak[0] = max(peak[0], rss())
            time.sleep(0.001)
    done = False
    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
res = S.sweep(*args, speeds=speeds, **kw)
if sampler is None:
    after = rss("VmHWM:")
else:
    done = True
    sampler.join()
    after = peak[0]
print(json.dumps({"growth": after - before, "n": res.n_points, "chunk": res.info["chunk_size"],
                  "chunks": chunks, "n_chunks": res.info["n_chunks"], "compile_s":
                  res.info["compile_s"], "result_bytes": res.info["result_bytes"],
                  "invalid": res.n_invalid}))
"""


def _python(code: str, *args, devices: int | None = None, env=None, timeout: int = 300) -> str:
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu", **(env or {}))
    if devices is not None:
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    run = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *map(str, args)],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_million_point_sweep_stays_within_the_memory_budget():
    """10^6 points with a 128 MiB budget: the process's peak RSS during the sweep grows by
    less than the budget (measured: about 80 MB; the same sweep unchunked, ``chunk_size=10**6``,
    grows it by about 460 MB)."""
    budget = 128 * 2**20
    # glibc: give freed large blocks back to the system, so that the RSS follows what is live
    env = {"MALLOC_MMAP_THRESHOLD_": "65536", "MALLOC_TRIM_THRESHOLD_": "0"}
    out = json.loads(_python(_MEMORY_SCRIPT, budget, "auto", env=env).strip().splitlines()[-1])
    assert out["n"] == 10**6 and out["invalid"] == 0
    assert out["chunk"] == out["chunks"][1] and out["compile_s"] == 0.0  # no compile measured
    assert out["n_chunks"] >= 8
    assert out["result_bytes"] < budget
    assert 0 <= out["growth"] < budget, out


# ------------------------------------------------------------------------------- devices
_SHARD_SCRIPT = """
import importlib, json, sys
import jax, numpy as np
jax.config.update("jax_enable_x64", True)
sys.path.insert(0, sys.argv[2])
import jaxheli
S = jaxheli.sweeps
from test_sweep import toy, PARAMS, SPEEDS, HELI

assert len(jax.devices()) == 4, jax.devices()
sharded = S.sweep(toy, HELI, PARAMS, speeds=SPEEDS)
chunked = S.sweep(toy, HELI, PARAMS, speeds=SPEEDS, chunk_size=6)  # -> 8: 2 per device
single = S.sweep(toy, HELI, PARAMS, speeds=SPEEDS, devices=jax.devices()[:1])
for key in ("roots", "lambda_beta", "volume_ratio", "nan_above_70"):
    np.testing.assert_array_equal(sharded[key], single[key])
    np.testing.assert_array_equal(chunked[key], single[key])
sharded.to_npz(sys.argv[1])
print(json.dumps({"devices": sharded.info["n_devices"], "chunk": sharded.info["chunk_size"],
                  "chunk6": chunked.info["chunk_size"], "single": single.info["n_devices"],
                  "invalid": sharded.n_invalid}))
"""


def test_sharded_over_four_host_devices_equals_single_device(grid, tmp_path):
    path = tmp_path / "sharded.npz"
    out = _python(_SHARD_SCRIPT, path, Path(__file__).parent, devices=4)
    info = json.loads(out.strip().splitlines()[-1])
    assert info == {"devices": 4, "chunk": 256, "chunk6": 8, "single": 1, "invalid": 75}
    other = S.SweepResult.from_npz(path)
    for key in ("roots", "lambda_beta", "volume_ratio", "nan_above_70"):
        np.testing.assert_array_equal(other[key], grid[key])
    np.testing.assert_array_equal(other.valid, grid.valid)


# ------------------------------------------------------------------------------- results, files
def test_npz_round_trip(grid, tmp_path):
    path = tmp_path / "out" / "grid.npz"
    grid.to_npz(path)
    back = S.SweepResult.from_npz(path)
    assert back.axes == grid.axes and back.mode == "grid"
    assert back.info["chunk_size"] == grid.info["chunk_size"]
    for k in grid.coords:
        np.testing.assert_array_equal(back.coords[k], grid.coords[k])
    for k in grid.values:
        np.testing.assert_array_equal(back[k], grid[k])
    np.testing.assert_array_equal(back.valid, grid.valid)
    assert not [p for p in path.parent.iterdir() if p.name != "grid.npz"]  # no temp files


def abscissa_only(heli, flight):
    return jnp.max(jnp.real(toy(heli, flight)["roots"]))


def test_single_array_output_round_trip(tmp_path):
    res = S.sweep(abscissa_only, HELI, {"rotor.lambda_beta": [1.0, 1.1]}, speeds=[10.0, 20.0])
    assert isinstance(res.values, np.ndarray) and res.values.shape == (2, 2)
    res.to_npz(tmp_path / "a.npz")
    back = S.SweepResult.from_npz(tmp_path / "a.npz")
    np.testing.assert_array_equal(back.values, res.values)
    assert list(res.columns()) == ["rotor.lambda_beta", "speed", "value", "valid", "reasons"]


def _read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert all(len(r) == len(header) for r in body), "every row has one field per column"
    with open(path, newline="") as fh:
        return header, list(csv.DictReader(fh))


def test_csv_columns(grid, tmp_path):
    path = tmp_path / "grid.csv"
    grid.to_csv(path)
    header, rows = _read_csv(path)
    assert header[:3] == list(grid.axes)
    assert "roots[0]_re" in header and "roots[2]_im" in header
    assert header[-3:] == ["valid", "reasons", "reason_names"]
    assert len(rows) == grid.n_points
    flat = grid["roots"].reshape(-1, 3)
    np.testing.assert_array_equal([float(r["roots[1]_im"]) for r in rows], flat[:, 1].imag)
    speeds = grid.point_coords()["speed"].ravel()
    np.testing.assert_array_equal([float(r["speed"]) for r in rows], speeds)
    assert sum(int(r["valid"]) for r in rows) == grid.n_points - grid.n_invalid
    assert [int(r["reasons"]) for r in rows] == grid.reasons.ravel().tolist()


def test_csv_round_trip_by_name_with_matrix_outputs_and_reasons(tmp_path):
    # names such as A[0,1] hold commas: the file must still be read right by column name
    n = 5
    rng = np.random.default_rng(3)
    values = {
        "A": rng.normal(size=(n, 2, 3)),
        "roots": rng.normal(size=(n, 2)) + 1j * rng.normal(size=(n, 2)),
        "converged": np.array([True, False, True, True, True]),
    }
    reasons = np.array([0, 1, 0, 4 | 32, 0], np.int32)
    res = S.SweepResult(
        axes=("speed",), coords={"speed": np.linspace(0, 40, n)}, values=values,
        valid=reasons == 0, reasons=reasons,
    )  # fmt: skip
    path = tmp_path / "m.csv"
    res.to_csv(path)
    header, rows = _read_csv(path)
    assert len(header) == 1 + 6 + 4 + 1 + 3
    for i, row in enumerate(rows):
        assert float(row["speed"]) == res.coords["speed"][i]
        for j in range(2):
            for k in range(3):
                assert float(row[f"A[{j},{k}]"]) == values["A"][i, j, k]
            assert float(row[f"roots[{j}]_re"]) == values["roots"][i, j].real
            assert float(row[f"roots[{j}]_im"]) == values["roots"][i, j].imag
        assert int(row["converged"]) == int(values["converged"][i])
        assert int(row["valid"]) == int(reasons[i] == 0)
        assert int(row["reasons"]) == reasons[i]
    assert [r["reason_names"] for r in rows] == [
        "", "trim_failed", "", "high_advance_ratio;parameter_out_of_range", ""
    ]  # fmt: skip
    try:
        import pandas as pd
    except ImportError:
        return
    df = pd.read_csv(path)
    np.testing.assert_array_equal(df["A[1,2]"], values["A"][:, 1, 2])
    np.testing.assert_array_equal(df["reasons"], reasons)


def test_dataframe_with_and_without_pandas(grid, monkeypatch):
    try:
        import pandas  # noqa: F401
    except ImportError:
        pass
    else:
        df = grid.to_dataframe()
        assert len(df) == grid.n_points and "roots[0]" in df.columns
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ImportError, match="needs pandas"):
        grid.to_dataframe()


def test_progress_bar_on_stderr(capsys):
    S.sweep(toy, HELI, speeds=np.linspace(0, 50, 40), chunk_size=8, progress=True)
    err = capsys.readouterr().err
    assert "sweep [" in err and "100.0%" in err and "40/40 points" in err
    S.sweep(toy, HELI, speeds=np.linspace(0, 50, 40), chunk_size=8, progress=False)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "kw, exc, match",
    [
        ({"params": {"rotor.nope": [1.0]}}, KeyError, "rotor.nope"),
        ({"params": {"flight.altitude": [1.0]}}, KeyError, "flight.altitude"),
        ({"params": {"rotor.hub_stiffness": [-1.0, 2.0]}}, ValueError, "hub_stiffness"),
        ({"speeds": [10.0, 200.0]}, ValueError, "flight.speed"),
        ({"params": {"tailplane.volume_ratio": [-0.1]}}, ValueError, "volume_ratio"),
        ({"speeds": [1.0], "params": {"flight.speed": [2.0]}}, ValueError, "not both"),
        ({"speeds": [1.0], "mode": "lhs"}, ValueError, "needs a number of points"),
        ({"speeds": [1.0], "n": 5}, ValueError, "grid"),
        ({"speeds": [1.0], "mode": "sobol", "n": 5}, ValueError, "unknown mode"),
        ({"speeds": [[1.0, 2.0]]}, ValueError, "1-D"),
        ({"speeds": [1.0, np.nan]}, ValueError, "finite"),
        ({"speeds": [1.0], "chunk_size": 0}, ValueError, "chunk_size"),
    ],
)
def test_bad_arguments(kw, exc, match):
    with pytest.raises(exc, match=match):
        S.sweep(toy, HELI, **kw)


# ------------------------------------------------------------------------------- the real model
@pytest.fixture(scope="module")
def longitudinal_grid():
    return S.sweep(
        jaxheli.pipelines.longitudinal_roots,
        HELI,
        {"rotor.lambda_beta": [1.04, 1.12], "tailplane.volume_ratio": [0.0, 0.14]},
        speeds=np.linspace(10.0, 70.0, 7),
    )


def test_longitudinal_sweep_matches_the_model_point_by_point(longitudinal_grid):
    """The pipeline swept in batch against ``jax.jit(longitudinal_roots)``, unbatched, at three
    points."""
    res = longitudinal_grid
    assert res.n_invalid == 0 and res["roots"].shape == (2, 2, 7, 4)
    one = jax.jit(jaxheli.pipelines.longitudinal_roots)
    for idx in ((0, 0, 0), (1, 1, 3), (0, 1, 6)):
        h = jaxheli.with_params(
            HELI,
            {
                "rotor.lambda_beta": res.coords["rotor.lambda_beta"][idx[0]],
                "tailplane.volume_ratio": res.coords["tailplane.volume_ratio"][idx[1]],
            },
        )
        flight = jaxheli.Flight(speed=res.coords["speed"][idx[2]])
        out = one(h, flight)
        for key in ("roots", "roots_hat"):
            np.testing.assert_allclose(res[key][idx], np.asarray(out[key]), rtol=1e-10, atol=1e-12)
        assert res["t_hat"][idx] == pytest.approx(float(out["t_hat"]), rel=1e-13)
        # roots_hat are the eigenvalues of Bramwell's A_hat, in the order of roots
        lam_hat = np.linalg.eigvals(np.asarray(jaxheli.longitudinal(h, flight).A_hat))
        for lam in res["roots_hat"][idx]:
            assert np.min(np.abs(lam_hat - lam)) <= 1e-9 * np.max(np.abs(lam_hat)), (idx, lam)
        # ... and the roots those of A, least stable first
        lam_A = np.linalg.eigvals(np.asarray(out["A"]))
        for lam in res["roots"][idx]:
            assert np.min(np.abs(lam_A - lam)) <= 1e-9 * np.max(np.abs(lam_A)), (idx, lam)
        assert np.all(np.diff(res["roots"][idx].real) <= 0.0)


def test_sweeps_of_other_sizes_share_one_padded_program_bit_for_bit():
    from jaxheli.sweeps import _program

    seven, nine = np.linspace(0.0, 60.0, 7), np.linspace(5.0, 45.0, 9)
    a = S.sweep(toy, HELI, speeds=seven)
    programs = len(_program._CACHE)
    b = S.sweep(toy, HELI, speeds=nine)
    assert len(_program._CACHE) == programs  # 7 and 9 points: one bucket, one program
    assert a.info["padded_points"] > 0 and b.info["chunk_size"] == a.info["chunk_size"]
    direct = jax.jit(jax.vmap(lambda v: toy(HELI, jaxheli.Flight(speed=v))))
    for res, speeds in ((a, seven), (b, nine)):
        exact = direct(jnp.asarray(speeds))  # unpadded, its own program
        np.testing.assert_array_equal(res["roots"], exact["roots"])
        np.testing.assert_array_equal(res["volume_ratio"], exact["volume_ratio"])
