"""Self-compiling public functions (one program per model structure) and the on-disk cache."""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxheli
from jaxheli import _compile, _eager_jacobian, pytree
from jaxheli._solvers import newton_solve
from jaxheli.cli import _common

FLIGHT = jaxheli.Flight(speed=40.0)


@pytest.fixture(scope="module")
def heli():
    return jaxheli.presets.load("generic_hingeless")


def test_same_structure_shares_one_program(heli):
    lon = jaxheli.longitudinal
    lon(heli, FLIGHT)
    before = lon.jitted._cache_size()
    other = jaxheli.with_params(heli, {"rotor.hub_stiffness": 1.7e5, "mass.mass": 4000.0})
    other = pytree.replace(other, name="my_own_toml")
    a = lon(other, jaxheli.Flight(speed=55.0, density=1.1))
    assert lon.jitted._cache_size() == before
    assert np.all(np.isfinite(np.asarray(a.A)))
    # ... and the numbers are the other helicopter's, not a cached result
    assert not np.allclose(a.A, lon(heli, jaxheli.Flight(speed=55.0, density=1.1)).A)


def test_a_static_difference_is_another_program(heli):
    lat = jaxheli.lateral
    lat(heli, FLIGHT)
    before = lat.jitted._cache_size()
    m4 = lat(heli, FLIGHT, heading=False)
    assert lat.jitted._cache_size() == before + 1
    assert m4.A.shape == (4, 4)


def test_eager_call_equals_the_jitted_plain_function(heli):
    eager = jaxheli.longitudinal(heli, FLIGHT)
    # the eager call runs its own compiled program, exactly
    own = jaxheli.longitudinal.jitted(heli, FLIGHT)
    np.testing.assert_array_equal(eager.A, own.A)
    np.testing.assert_array_equal(eager.B, own.B)
    # which is laid out as a single point (trim and derivatives in one Newton loop,
    # jaxheli.linear._trimmed): the user's jit of the function, laid out for any batch and
    # derivative, gives the same numbers to rounding
    jitted = jax.jit(jaxheli.longitudinal.plain)(heli, FLIGHT)
    for a, b in ((eager.A, jitted.A), (eager.B, jitted.B)):
        b = np.asarray(b)
        np.testing.assert_allclose(np.asarray(a), b, rtol=1e-13, atol=1e-13 * np.abs(b).max())
    t = jaxheli.trim(heli, FLIGHT, lateral=False)
    plain = jax.jit(jaxheli.trim.plain, static_argnames="lateral")
    np.testing.assert_array_equal(t.controls, plain(heli, FLIGHT, lateral=False).controls)


def _options(lowered) -> dict:
    # (JAX keeps a jit's compiler options on its lowering; no public accessor)
    return dict(lowered._lowering._compiler_options_kvs)


def test_eager_model_programs_compile_for_time_to_answer_and_the_trim_keeps_xlas_defaults(heli):
    for fn in (jaxheli.longitudinal, jaxheli.coupled, jaxheli.body_derivatives):
        assert _options(fn.jitted.lower(heli, FLIGHT)) == _compile.FOR_TIME_TO_ANSWER
    # the trim's eager program is the user's jit's, bit for bit: same options
    assert _options(jaxheli.trim.jitted.lower(heli, FLIGHT, lateral=False)) == {}
    # inside a trace the options are the outer program's (JAX takes none of a nested jit)
    inner = jax.make_jaxpr(lambda h: jaxheli.longitudinal.jitted(h, FLIGHT).A)(heli)
    assert "while[" in str(inner)


def test_composes_with_vmap_jit_and_grad(heli):
    speeds = jnp.array([20.0, 40.0])
    batched = jax.vmap(lambda v: jaxheli.longitudinal(heli, jaxheli.Flight(speed=v)).A)(speeds)
    np.testing.assert_allclose(batched[1], jaxheli.longitudinal(heli, FLIGHT).A, rtol=1e-12)

    def mq(k):
        h = jaxheli.with_params(heli, {"rotor.hub_stiffness": k})
        return jaxheli.longitudinal(h, FLIGHT).A[2, 2]

    k0 = float(heli.rotor.hub_stiffness)
    g = jax.grad(mq)(k0)
    h = 1e-4 * k0
    fd = (mq(k0 + h) - mq(k0 - h)) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-6)
    np.testing.assert_allclose(jax.jit(mq)(k0), mq(k0), rtol=1e-13)
    assert float(g) < 0.0  # a stiffer hub damps pitch more


def test_a_function_with_options_composes_everywhere_even_on_constants():
    def cube(x):
        return x**3

    fn = _compile.self_compiling(cube, compiler_options=_compile.FOR_TIME_TO_ANSWER)
    x = jnp.array([1.0, 2.0])
    np.testing.assert_array_equal(fn(x), x**3)
    # the user's jit of a closure whose arguments are all constants: staged, not eager
    np.testing.assert_array_equal(jax.jit(lambda y: fn(x) + y)(0.0), x**3)
    assert "integer_pow" in str(jax.make_jaxpr(lambda: fn(x))())
    # inside a staged program the function is traced in place, not as a nested jit
    assert [e.primitive.name for e in jax.make_jaxpr(fn)(x).eqns] == ["integer_pow"]
    _, in_traces, in_eager_traces = _compile._REGISTRY[f"{__name__}.{cube.__qualname__}"]
    # an eager grad or vmap runs the programs it makes as they come: with the eager call's
    # options (JAX accepts them there)
    np.testing.assert_allclose(jax.grad(lambda y: fn(y).sum())(x), 3 * x**2, rtol=1e-14)
    np.testing.assert_array_equal(jax.vmap(fn)(x), x**3)
    assert _options(in_eager_traces.lower(x)) == _compile.FOR_TIME_TO_ANSWER
    assert _options(in_traces.lower(x)) == {}
    # and inside the user's jit of a grad, the nested program takes no options
    np.testing.assert_allclose(jax.jit(jax.grad(lambda y: fn(y).sum()))(x), 3 * x**2, rtol=1e-14)
    # nor in the other transformations that stage a program (linearize stages its tangent
    # program with the jit's own parameters; checkpoint, eval_shape and loops stage theirs)
    ones = jnp.ones(2)
    np.testing.assert_allclose(jax.linearize(fn, x)[1](ones), 3 * x**2, rtol=1e-14)
    np.testing.assert_allclose(jax.jvp(fn, (x,), (ones,))[1], 3 * x**2, rtol=1e-14)
    np.testing.assert_allclose(jax.jacrev(fn)(x), np.diag(3 * x**2), rtol=1e-14)
    np.testing.assert_allclose(jax.hessian(lambda y: fn(y).sum())(x), np.diag(6 * x), rtol=1e-14)
    np.testing.assert_allclose(
        jax.grad(lambda y: jax.checkpoint(fn)(y).sum())(x), 3 * x**2, rtol=1e-14
    )
    assert jax.eval_shape(fn, x).shape == (2,)
    np.testing.assert_array_equal(
        jax.lax.scan(lambda c, _: (fn(c), None), x, None, length=2)[0], x**9
    )


def test_recording_a_program_only_where_operations_go_into_a_program_being_traced():
    seen = []

    def probe(x):
        seen.append(_compile.recording_a_program())
        return jnp.sin(x)

    x = jnp.array([0.5, 1.0])
    probe(x)
    jax.jit(probe)(x)
    jax.vmap(probe)(x)
    jax.grad(lambda y: probe(y).sum())(x)
    jax.linearize(probe, x)  # eager: its value is computed as it comes
    jax.make_jaxpr(jax.vmap(jax.grad(lambda y: probe(y).sum())))(x[None])
    jax.jit(lambda y: jax.lax.fori_loop(0, 2, lambda i, c: probe(c), y))(x)
    assert seen == [False, True, False, False, False, True, True]


_LOWERINGS: list = []
_COMPILATIONS: list = []


def _count_lowerings(event, secs, **kw):
    if event == "/jax/core/compile/jaxpr_to_mlir_module_duration":
        _LOWERINGS.append(secs)
    if event == "/jax/core/compile/backend_compile_duration":
        _COMPILATIONS.append(secs)


jax.monitoring.register_event_duration_secs_listener(_count_lowerings)


def _square_root(p, q, iterations):
    # sqrt(p) by Newton from 1 (NaN derivative where not converged) times q, and a flag
    def residual(x, p):
        return x**2 - p

    x = newton_solve(residual, jnp.ones(1), p, iterations, tolerance=1e-12)[0]
    return {"x": x * q, "positive": x > 0.0}


def test_eager_derivatives_come_from_one_jacobian_program_per_differentiated_input():
    fn = _compile.self_compiling(
        _square_root, static_argnames=("iterations",), compiler_options=_compile.FOR_TIME_TO_ANSWER
    )
    p, q = 4.0, 3.0

    def x_of(p, q, iterations=30):
        return fn(p, q, iterations=iterations)["x"]

    programs = len(_eager_jacobian.PROGRAMS)
    np.testing.assert_allclose(jax.grad(x_of)(p, q), q / (2 * np.sqrt(p)), rtol=1e-14)
    assert len(_eager_jacobian.PROGRAMS) == programs + 2  # its Jacobian and contraction
    np.testing.assert_allclose(jax.grad(x_of, argnums=1)(p, q), np.sqrt(p), rtol=1e-14)
    assert len(_eager_jacobian.PROGRAMS) == programs + 4  # another input moves: another pair
    compiled = len(_COMPILATIONS)
    np.testing.assert_allclose(jax.grad(x_of)(9.0, 2.0), 2.0 / 6.0, rtol=1e-14)
    assert len(_COMPILATIONS) == compiled  # the same inputs move: nothing new
    # forward mode, both inputs, the flag's tangent (float0), second order
    out, dout = jax.jvp(lambda p, q: fn(p, q, iterations=30), (p, q), (1.0, 1.0))
    np.testing.assert_allclose(dout["x"], q / (2 * np.sqrt(p)) + np.sqrt(p), rtol=1e-14)
    assert bool(out["positive"]) and dout["positive"].dtype == jax.dtypes.float0
    np.testing.assert_allclose(jax.grad(jax.grad(x_of))(p, q), -q / (4 * p**1.5), rtol=1e-12)
    # under vmap without a derivative: the function's own program, batched
    ps = jnp.array([1.0, 4.0, 9.0])
    np.testing.assert_allclose(jax.vmap(x_of, in_axes=(0, None))(ps, q), q * np.sqrt(ps))
    np.testing.assert_allclose(
        jax.vmap(jax.grad(x_of), in_axes=(0, None))(ps, q), q / (2 * np.sqrt(ps)), rtol=1e-14
    )
    # one Newton step from 1 does not reach sqrt(4): the derivative is NaN in both modes,
    # the value what the step reached
    assert float(x_of(p, q, iterations=1)) == q * 2.5
    assert np.isnan(jax.grad(x_of)(p, q, 1))
    assert np.isnan(jax.jvp(lambda p: x_of(p, q, 1), (p,), (1.0,))[1])


def test_enable_compilation_cache_writes_entries(tmp_path):
    previous = jax.config.jax_compilation_cache_dir
    threshold = jax.config.jax_persistent_cache_min_compile_time_secs
    try:
        folder = jaxheli.enable_compilation_cache(tmp_path / "cache")
        assert folder == tmp_path / "cache" and folder.is_dir()
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.jit(lambda x: jnp.sin(x) * 3.25 + jnp.cos(2.0 * x))(jnp.arange(7.0)).block_until_ready()
        assert any(folder.iterdir())
    finally:
        jaxheli.enable_compilation_cache(previous)
        _compile.disable_program_store()
        jax.config.update("jax_persistent_cache_min_compile_time_secs", threshold)


def test_default_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("JAXHELI_CACHE_DIR", str(tmp_path / "x"))
    assert _compile.default_cache_dir() == tmp_path / "x"
    monkeypatch.delenv("JAXHELI_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert _compile.default_cache_dir() == tmp_path / "jaxheli"


@pytest.mark.parametrize(
    ("no_cache", "env", "jax_dir", "enabled"),
    [(False, "", "", True), (True, "", "", False), (False, "off", "", False),
     (False, "", "/somewhere/else", False)],
)  # fmt: skip
def test_cli_cache_switch(monkeypatch, no_cache, env, jax_dir, enabled):
    calls = []
    monkeypatch.setattr(_compile, "enable_compilation_cache", lambda: calls.append(1))
    monkeypatch.setattr(_compile, "_ANNOUNCE", False)
    monkeypatch.setenv("JAXHELI_CACHE", env)
    previous = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", jax_dir)
    try:
        _common.use_compilation_cache(no_cache)
    finally:
        jax.config.update("jax_compilation_cache_dir", previous)
    assert bool(calls) == enabled


def test_cli_run_fills_the_cache_and_no_cache_writes_nothing(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION")}
    cmd = [sys.executable, "-m", "jaxheli", "roots", "generic_hingeless", "--speed", "40",
           "--summary"]  # fmt: skip
    off = subprocess.run(
        [*cmd, "--no-cache"], env={**env, "JAXHELI_CACHE_DIR": str(tmp_path / "off")},
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert off.returncode == 0, off.stderr
    assert not (tmp_path / "off").exists()
    on = subprocess.run(cmd, env={**env, "JAXHELI_CACHE_DIR": str(tmp_path / "on")},
                        capture_output=True, text=True, timeout=600)  # fmt: skip
    assert on.returncode == 0, on.stderr
    assert "compiling the longitudinal model" in on.stderr
    assert any((tmp_path / "on").iterdir())
    assert on.stdout == off.stdout
    assert any((tmp_path / "on" / "programs").glob("*.jaxexport"))
    if jax.default_backend() == "cpu":
        # a third process loads the compiled program as it is: nothing of it is lowered
        assert any((tmp_path / "on" / "programs").glob("*.jaxexe"))
        again = subprocess.run(
            cmd, env={**env, "JAXHELI_CACHE_DIR": str(tmp_path / "on"), "JAX_LOG_COMPILES": "1"},
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert again.returncode == 0, again.stderr
        assert again.stdout == off.stdout
        lowered = [ln for ln in again.stderr.splitlines() if "MLIR module conversion" in ln]
        assert lowered and not [ln for ln in lowered if "jit(call)" in ln or "jit(flat)" in ln]


def _bodies_run():
    # A cheap self-compiling function whose body records every trace of it.
    runs = []

    def kinetic_energy_like(heli, flight):
        runs.append(1)
        return 0.5 * heli.mass.mass * flight.speed**2 + heli.rotor.radius

    return runs, kinetic_energy_like


@pytest.fixture
def program_store(tmp_path):
    previous = jax.config.jax_compilation_cache_dir
    threshold = jax.config.jax_persistent_cache_min_compile_time_secs
    folder = jaxheli.enable_compilation_cache(tmp_path / "store")
    try:
        yield folder / "programs"
    finally:
        jaxheli.enable_compilation_cache(previous)
        _compile.disable_program_store()
        jax.config.update("jax_persistent_cache_min_compile_time_secs", threshold)


def test_a_stored_program_is_read_back_without_tracing(program_store, heli):
    runs, body = _bodies_run()
    first = _compile.self_compiling(body)(heli, FLIGHT)
    assert len(runs) == 1 and len(list(program_store.glob("*.jaxexport"))) == 1
    # a new wrapper of the same function is what a new process holds: it reads, not traces
    other = jaxheli.with_params(heli, {"mass.mass": 3000.0})
    again = _compile.self_compiling(body)(other, jaxheli.Flight(speed=20.0))
    assert len(runs) == 1
    np.testing.assert_allclose(float(again), 0.5 * 3000.0 * 20.0**2 + float(heli.rotor.radius),
                               rtol=1e-15)  # fmt: skip
    np.testing.assert_allclose(float(first), 0.5 * float(heli.mass.mass) * 40.0**2
                               + float(heli.rotor.radius), rtol=1e-15)  # fmt: skip


needs_cpu = pytest.mark.skipif(
    jax.default_backend() != "cpu", reason="compiled executables are kept on a CPU only"
)


@needs_cpu
def test_a_stored_executable_is_read_back_without_lowering(program_store, heli):
    runs, body = _bodies_run()
    _compile.self_compiling(body)(heli, FLIGHT)
    assert len(list(program_store.glob("*.jaxexe"))) == 1
    (program,) = program_store.glob("*.jaxexport")
    program.unlink()  # not needed to run eagerly from the executable
    other = jaxheli.with_params(heli, {"mass.mass": 3000.0})
    _LOWERINGS.clear()
    again = _compile.self_compiling(body)(other, jaxheli.Flight(speed=20.0))
    assert _LOWERINGS == [] and len(runs) == 1
    np.testing.assert_allclose(float(again), 0.5 * 3000.0 * 20.0**2 + float(heli.rotor.radius),
                               rtol=1e-15)  # fmt: skip
    # inside a trace the lowered program is what composes: rebuilt when missing
    stored = _compile.stored_program(
        (f"{body.__module__}.{body.__qualname__}", "single point", []), lambda a, kw: body(*a),
        ((pytree.replace(heli, name=""), FLIGHT), {}), "probe",
    )  # fmt: skip
    assert stored is not None
    traced = jax.jit(lambda m: stored((jaxheli.with_params(other, {"mass.mass": m}), FLIGHT),
                                      {}))(2000.0)  # fmt: skip
    np.testing.assert_allclose(float(traced), 0.5 * 2000.0 * 40.0**2 + float(heli.rotor.radius),
                               rtol=1e-15)  # fmt: skip
    assert program.exists() and len(runs) == 2  # exported anew for the trace


@needs_cpu
@pytest.mark.parametrize("damage", ["garbage", "flipped_byte", "other_machine"])
def test_a_damaged_or_foreign_executable_is_rebuilt(program_store, heli, capsys, damage):
    import pickle

    runs, body = _bodies_run()
    _compile.self_compiling(body)(heli, FLIGHT)
    (path,) = program_store.glob("*.jaxexe")
    doc = pickle.loads(path.read_bytes())
    if damage == "garbage":
        path.write_bytes(b"not an executable")
    elif damage == "flipped_byte":
        blob = bytearray(doc["blob"])
        blob[len(blob) // 2] ^= 0xFF
        path.write_bytes(pickle.dumps({**doc, "blob": bytes(blob)}))
    else:
        path.write_bytes(pickle.dumps({**doc, "machine": "another"}))
    capsys.readouterr()
    out = _compile.self_compiling(body)(heli, FLIGHT)
    err = capsys.readouterr().err
    assert "executable" in err and "unreadable" in err and err.count("\n") == 1
    assert len(runs) == 1  # the lowered program was still good: read, not traced
    expected = 0.5 * float(heli.mass.mass) * 40.0**2 + float(heli.rotor.radius)
    np.testing.assert_allclose(float(out), expected, rtol=1e-15)
    # compiled again, JAX's persistent cache answered: such an executable is not kept
    assert not path.exists()


def _small_model(heli, flight):
    # a few kernels and a loop, as a model's program has
    x = heli.mass.mass * flight.speed

    def step(c):
        return c[0] + 1, jnp.sin(c[1]) * 1.1 + jnp.cos(c[1] * x)

    y = jax.lax.while_loop(lambda c: c[0] < 5, step, (0, x))[1]
    return {"a": y * jnp.exp(-flight.density), "b": jnp.cumsum(jnp.arange(5.0) * x)}


_REREAD = """
import sys, jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
import jaxheli
from jaxheli import _compile, pytree
sys.path.insert(0, sys.argv[2])
from test_compile import _small_model
jaxheli.enable_compilation_cache(sys.argv[1])
heli = pytree.replace(jaxheli.presets.load("generic_hingeless"), name="")
args = (heli, jaxheli.Flight(speed=40.0))
out = _compile.stored_program(("a test's model",), _small_model, args, "probe")(*args)
want = _small_model(*args)
assert all(np.array_equal(out[k], want[k]) for k in want), (out, want)
print("OK")
"""


@needs_cpu
def test_an_executable_from_jax_cache_is_never_kept_and_a_failing_one_is_replaced(
    program_store, heli
):
    args = (pytree.replace(heli, name=""), FLIGHT)
    name = ("a test's model",)
    first = _compile.stored_program(name, _small_model, args, "probe")(*args)
    (exe,) = program_store.glob("*.jaxexe")
    exe.unlink()
    memo: dict = {}
    again = _compile.stored_program(name, _small_model, args, "probe", memo)(*args)
    assert not exe.exists()  # compiled again, JAX's persistent cache answered
    assert jax.tree.all(jax.tree.map(np.array_equal, again, first))
    # Keep that executable anyway: a new process fails to run it, says so and rebuilds it.
    (stored,) = memo.values()
    _compile._store_executable(exe, stored.compiled, stored.out_tree)
    assert exe.exists()
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION")}
    run = subprocess.run(
        [sys.executable, "-c", _REREAD, str(program_store.parent), os.path.dirname(__file__)],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0 and run.stdout.strip() == "OK", run.stderr
    assert "stored executable" in run.stderr and "failed" in run.stderr, run.stderr
    assert "rebuilt" in run.stderr


def test_stored_program_stays_out_of_traces(program_store, heli):
    # Inside the user's jit or grad a stored program (which is not differentiated) is not
    # used: the caller traces its function as usual, and nothing is written.
    runs, body = _bodies_run()
    seen = []

    def probe(mass):
        h = jaxheli.with_params(heli, {"mass.mass": mass})
        seen.append(_compile.stored_program(("probe",), body, (h, FLIGHT), "probe"))
        return body(h, FLIGHT)

    grad = jax.grad(probe)(2000.0)
    assert seen == [None] and not list(program_store.glob("*.jaxexport"))
    np.testing.assert_allclose(float(grad), 0.5 * 40.0**2, rtol=1e-15)
    assert _compile.stored_program(("probe",), body, (heli, FLIGHT), "probe") is not None


def test_source_hash_follows_the_source(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    before = _compile.source_hash.__wrapped__(tmp_path)
    assert before == _compile.source_hash.__wrapped__(tmp_path) and len(before) == 16
    (tmp_path / "a.py").write_text("x = 2\n")
    assert _compile.source_hash.__wrapped__(tmp_path) != before


@pytest.mark.parametrize("damage", ["garbage", "other_version"])
def test_a_damaged_or_foreign_stored_program_is_rebuilt(program_store, heli, capsys, damage):
    import pickle

    runs, body = _bodies_run()
    _compile.self_compiling(body)(heli, FLIGHT)
    (path,) = program_store.glob("*.jaxexport")
    for exe in program_store.glob("*.jaxexe"):
        exe.unlink()  # else the executable is read, and the lowered program not needed
    if damage == "garbage":
        path.write_bytes(b"not a program")
    else:
        doc = pickle.loads(path.read_bytes())
        path.write_bytes(pickle.dumps({**doc, "jax": "0.0.1"}))
    capsys.readouterr()
    out = _compile.self_compiling(body)(heli, FLIGHT)
    err = capsys.readouterr().err
    assert "unreadable" in err and "rebuilt" in err and err.count("\n") == 1
    assert len(runs) == 2  # traced again
    expected = 0.5 * float(heli.mass.mass) * 40.0**2 + float(heli.rotor.radius)
    np.testing.assert_allclose(float(out), expected, rtol=1e-15)
    assert pickle.loads(path.read_bytes())["jax"] == jax.__version__  # stored anew


def test_a_sweep_of_a_jaxheli_pipeline_is_stored_and_read_back(program_store, heli, monkeypatch):
    from jaxheli.sweeps import _program

    speeds = np.array([10.0, 40.0, 70.0])
    roots = jaxheli.pipelines.longitudinal_roots
    first = jaxheli.sweeps.sweep(roots, heli, speeds=speeds, progress=False)
    n_stored = len(list(program_store.glob("*.jaxexport")))
    assert n_stored >= 1
    # a new process: no compiled sweep in memory; the stored program is read, never traced
    jaxheli.sweeps.clear_cache()
    traced = []
    monkeypatch.setattr(_program, "point_code", lambda *a: traced.append(1) or 1 / 0)
    other = jaxheli.with_params(heli, {"mass.mass": 3000.0})
    again = jaxheli.sweeps.sweep(roots, other, speeds=speeds, progress=False)
    assert traced == [] and len(list(program_store.glob("*.jaxexport"))) == n_stored
    model = jaxheli.longitudinal.jitted(other, jaxheli.Flight(speed=40.0))
    want = np.sort_complex(np.linalg.eigvals(np.asarray(model.A)))
    np.testing.assert_allclose(np.sort_complex(again.values["roots"][1]), want, rtol=1e-9)
    assert not np.allclose(again.values["roots"], first.values["roots"])
    # a function outside jaxheli (its source is not in the key) is never stored
    jaxheli.sweeps.clear_cache()
    monkeypatch.undo()
    jaxheli.sweeps.sweep(lambda h, f: {"v": f.speed * h.mass.mass}, heli, speeds=speeds,
                         progress=False)  # fmt: skip
    assert len(list(program_store.glob("*.jaxexport"))) == n_stored


def test_the_optimisers_step_is_stored_and_read_back(program_store, heli, monkeypatch):
    import optim
    from optim import solver

    space = optim.DesignSpace(gains=optim.Gains({"B1": ("theta", "q")}))
    goal = optim.Goal.from_knots([60.0], zeta_min=0.35, sigma_min=0.05)
    first = optim.place_roots(heli, space, goal, steps=5, progress=False)
    n_stored = len(list(program_store.glob("*.jaxexport")))
    assert n_stored >= 1
    # a new process: nothing compiled in memory; the step is read back, never traced
    solver._STORED.clear()
    solver._compiled.cache_clear()
    monkeypatch.setattr(solver, "design_costs", lambda *a: 1 / 0)
    again = optim.place_roots(heli, space, goal, steps=5, progress=False)
    assert len(list(program_store.glob("*.jaxexport"))) == n_stored
    np.testing.assert_array_equal(again.history["value"], first.history["value"])
    # a user's objective function cannot be keyed across processes: compiled as usual
    monkeypatch.undo()
    solver._STORED.clear()
    own = optim.Goal.from_knots([60.0], zeta_min=0.35, sigma_min=0.05,
                                objective=lambda lam, v: 0.0 * jnp.sum(lam.real))  # fmt: skip
    optim.place_roots(heli, space, own, steps=2, progress=False)
    assert len(list(program_store.glob("*.jaxexport"))) == n_stored
