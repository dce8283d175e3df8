"""Public functions that compile themselves, once per model structure.

Called eagerly from Python, a function such as :func:`jaxheli.longitudinal` would otherwise run
op by op: every Newton iteration of the trim, every inner inflow solve and every closed form is
dispatched separately, which is seconds a call. :func:`self_compiling` wraps it so that an eager
call runs a jitted program instead, compiled once per *structure* of its arguments (the pytree
shapes, dtypes and static fields such as blade count, rotation direction and which parts exist)
and reused for every helicopter and flight condition of that structure: every float leaf is a
runtime argument, never a constant baked into the program.

Inside a transformation (the user's own ``jit``, ``vmap``, ``grad``) the function composes as any
JAX function does. Under an eager ``grad`` or ``vmap`` (called from Python, not staged) the
program JAX makes of it is compiled and cached once per structure too (an eager ``jax.grad`` of
a design objective would otherwise differentiate op by op). Inside a staged program (the user's
``jit``) it is traced in place, as its own code: a part of the outer program like any other,
traced each time it is called there.

An eager call's program is traced as a *single point* (:func:`tracing_single_point`): one
point, run once, so the model may lay it out for compilation time rather than throughput (the
trim and the derivatives in one Newton loop, :mod:`jaxheli.linear._trimmed`); inside the user's
transformations the function is traced as it is, for any batch and any derivative. Such an
eager program may also be compiled with XLA options of its own (:data:`FOR_TIME_TO_ANSWER`),
which JAX accepts only on an outermost ``jit``: inside a staged program (the user's ``jit``,
even of constants) the function is part of the outer program, compiled with that program's
options, while the programs that an eager ``grad`` or ``vmap`` makes of it are run as they
come, and take the eager call's options. A function with such options, under an eager
``jvp``, ``grad`` or ``vjp``, takes its derivative from one compiled Jacobian program
(:mod:`jaxheli._eager_jacobian`) rather than from the forward and transposed programs that
JAX would make of it.

A helicopter's ``name`` is static metadata that no result depends on; it is blanked before the
call so that two helicopters that differ only in name (a user TOML of the same layout as a
preset) share a program.

Every compiled program stays in memory for the life of the process, and on a CPU each one also
maps many memory regions, of which a process may hold only ``vm.max_map_count``: a process
that compiles many different large programs (structures, batch shapes, static options) should
call ``jax.clear_caches()`` from time to time.

**Across processes.** :func:`enable_compilation_cache` turns on JAX's persistent cache (XLA's
compiled code on disk) and, beside it, keeps each self-compiling function's *lowered* program
(``jax.export``, one file per structure): JAX's cache still traces and lowers the Python code
on every run, which for the trim and derivative programs is seconds, while a stored program is
read back in milliseconds. A stored program is keyed by everything it depends on: the function,
its static arguments, the structure and dtypes of its arguments, the JAX version, the backend,
the float64 flag and a hash of jaxheli's own source files, so an edited or upgraded jaxheli never
reads an old program. On a CPU the compiled executable of each stored program is kept as well
(keyed also by the processor, jaxlib, the devices and ``XLA_FLAGS``), so that a warm call loads
machine code instead of lowering the program again. An entry that cannot be read (damaged, or
written by another version or machine) is rebuilt with a one-line note on stderr.
"""

from __future__ import annotations

import contextvars
import functools
import hashlib
import os
import pickle
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np

from jaxheli import _eager_jacobian, pytree
from jaxheli._eager_jacobian import JacobianDerivative

__all__ = [
    "FOR_TIME_TO_ANSWER",
    "announce_compilations",
    "compilation_count",
    "default_cache_dir",
    "disable_program_store",
    "enable_compilation_cache",
    "recording_a_program",
    "self_compiling",
    "source_hash",
    "stored_program",
    "tracing_single_point",
]

# Every self-compiling function, by its qualified name (what compilation_count reads).
_REGISTRY: dict[str, Any] = {}
_ANNOUNCE = False
# Folder of the stored lowered programs; None until enable_compilation_cache.
_PROGRAMS: Path | None = None
_FORMAT = 1  # of a stored program's file


def _unnamed(value: Any) -> Any:
    # Imported here: the eigenvalue layer uses this module and must not load the model with it.
    from jaxheli.model import Helicopter

    if isinstance(value, Helicopter) and value.name != "":
        return pytree.replace(value, name="")
    return value


def _aval(x: Any) -> tuple:
    dtype = x.dtype if hasattr(x, "dtype") else np.result_type(x)
    # as JAX will hold it: a Python float is float32 unless float64 is on
    return np.shape(x), np.dtype(jax.dtypes.canonicalize_dtype(dtype)).str


def announce_compilations(on: bool) -> None:
    """Say on stderr when a self-compiling function compiles a new program (the CLI's choice).

    Args:
      on: announce from now on (True) or stay silent (False).
    """
    global _ANNOUNCE
    _ANNOUNCE = bool(on)


@functools.cache
def source_hash(folder: str | Path) -> str:
    """A hash of the Python source under ``folder`` (every ``*.py``, by path and bytes): what
    a library built on jaxheli puts in a :func:`stored_program` name, so that an edit of its
    own code makes its stored programs another key.

    Args:
      folder: the package folder (e.g. ``Path(mypackage.__file__).parent``).

    Returns:
      16 hexadecimal digits; computed once per folder and process.
    """
    root = Path(folder).resolve()
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


@functools.cache
def _source_hash() -> str:
    # The stored programs are lowered from this source: any edit makes them another key.
    # Cached without arguments: every stored-program lookup (each eager call) reads it.
    return source_hash(Path(__file__).resolve().parent)


def _note(text: str) -> None:
    print(f"jaxheli: note: {text}", file=sys.stderr)


def _program_key(name: tuple, in_tree, leaves: list) -> str:
    parts = (
        _FORMAT, name, pickle.dumps(in_tree), [_aval(x) for x in leaves], jax.__version__,
        jax.default_backend(), bool(jax.config.jax_enable_x64), _source_hash(),
    )  # fmt: skip
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:32]


def stored_program(
    name: tuple,
    fn: Callable,
    args: tuple,
    label: str,
    memo: dict | None = None,
    compiler_options: dict | None = None,
) -> Callable | None:
    """A function that runs ``fn(*args)`` (same result pytree) from its stored lowered program,
    written on first use, or ``None`` while no program store is enabled, inside a trace (an
    argument is a tracer: the user's ``jit``, ``vmap`` or ``grad``, which a stored program does
    not differentiate) or where ``fn`` cannot be exported (the caller then jits ``fn`` itself).

    ``name`` identifies the program beside the structure and dtypes of ``args``: it must name
    everything else the program depends on (the function, static options, treedefs it closes
    over). Only jaxheli's own source is hashed into the key: code outside jaxheli (a library
    built on it) puts a hash of its own source (:func:`source_hash`) in ``name``. ``memo``
    (the caller's dict) keeps what was read or written by key, None where ``fn`` could not be
    exported; without it the store is read on every call.

    Args:
      name: what identifies the program beside its arguments (hashable, with a stable
        ``repr`` across processes).
      fn: the function (not itself a ``jax.jit`` with compiler options); traced once, when the
        program is first written.
      args: its arguments (pytrees of arrays; their structure and dtypes are in the key).
      label: what the compilation note calls the program.
      memo: the caller's dict of programs already read or written.
      compiler_options: XLA compiler options of the program read back.

    Returns:
      A function of ``*args`` with ``fn``'s results, or ``None``.
    """
    folder = _PROGRAMS
    if folder is None or _has_tracer(args):
        return None
    leaves, in_tree = jax.tree_util.tree_flatten(args)
    key = _program_key(name, in_tree, leaves)
    memo = {} if memo is None else memo
    if key not in memo:
        specs = [jax.ShapeDtypeStruct(*_aval(x)) for x in leaves]
        memo[key] = _Stored(
            folder / f"{key}.jaxexport", fn, in_tree, specs, label, compiler_options, key
        ).open()
    runner = memo[key]
    if runner is None:
        return None
    return lambda *xs: runner(jax.tree_util.tree_leaves(xs))


def stored_shapes(name: tuple, fn: Callable, args: tuple) -> Any:
    """``jax.eval_shape(fn, *args)``, kept in the program store beside the programs (tracing
    a model only for the shapes of its results costs as much as tracing it for a program).
    ``name`` and ``fn`` as for :func:`stored_program`."""
    folder = _PROGRAMS
    if folder is None:
        return jax.eval_shape(fn, *args)
    leaves, in_tree = jax.tree_util.tree_flatten(args)
    path = folder / f"{_program_key(('shapes', *name), in_tree, leaves)}.shapes"
    if path.exists():
        try:
            doc = pickle.loads(path.read_bytes())
            if doc.get("format") != _FORMAT:
                raise ValueError("written by another version")
            specs = [jax.ShapeDtypeStruct(tuple(sh), np.dtype(dt)) for sh, dt in doc["leaves"]]
            return jax.tree_util.tree_unflatten(doc["tree"], specs)
        except Exception as exc:  # noqa: BLE001 - any damage means: rebuild it
            _note(f"stored shapes {path.name} unreadable ({type(exc).__name__}): rebuilt")
            path.unlink(missing_ok=True)
    out = jax.eval_shape(fn, *args)
    out_leaves, tree = jax.tree_util.tree_flatten(out)
    doc = {"format": _FORMAT, "tree": tree, "leaves": [_aval(x) for x in out_leaves]}
    try:
        from jaxheli.io import atomic_write_bytes

        atomic_write_bytes(path, pickle.dumps(doc))
    except OSError:
        pass  # the shapes are recomputed next time; the program's own write says why
    return out


def _load(path: Path) -> tuple[Any, Any] | None:
    """``(exported, result treedef)`` read from ``path``, or None (missing or unreadable)."""
    if not path.exists():
        return None
    try:
        doc = pickle.loads(path.read_bytes())
        if doc.get("format") != _FORMAT or doc.get("jax") != jax.__version__:
            raise ValueError("written by another version")
        return jax.export.deserialize(bytearray(doc["exported"])), doc["out_tree"]
    except Exception as exc:  # noqa: BLE001 - any damage means: rebuild it
        _note(f"stored program {path.name} unreadable ({type(exc).__name__}): rebuilt")
        path.unlink(missing_ok=True)
        return None


def _export(path: Path, fn: Callable, in_tree, specs: list, label: str) -> tuple | None:
    """Trace and export ``fn`` for ``specs``, write it to ``path``; ``(exported, result
    treedef)`` as :func:`_load` reads them back, or None where ``fn`` cannot be exported."""
    out_tree = []

    # Flat in and out: jax.export serialises only standard containers, and the results are
    # jaxheli's own dataclasses; their treedef is pickled beside the program instead.
    def flat(*xs):
        out_leaves, tree = jax.tree_util.tree_flatten(
            fn(*jax.tree_util.tree_unflatten(in_tree, xs))
        )
        out_tree.append(tree)
        return out_leaves

    if _ANNOUNCE:
        print(f"jaxheli: compiling {label} for this structure, once...", file=sys.stderr)
    try:
        exported = jax.export.export(jax.jit(flat))(*specs)
        blob = bytes(exported.serialize())
    except Exception:  # noqa: BLE001 - not exportable (or no flatbuffers): plain jit instead
        return None
    doc = {"format": _FORMAT, "jax": jax.__version__, "exported": blob, "out_tree": out_tree[0]}
    try:
        from jaxheli.io import atomic_write_bytes

        atomic_write_bytes(path, pickle.dumps(doc))
    except OSError as exc:
        _note(f"could not store a compiled program in {path.parent} ({exc.strerror or exc})")
    # Run what a later process reads back, not the freshly exported object: the two then
    # compile to the same executable (and share the persistent cache's entry).
    return jax.export.deserialize(bytearray(blob)), out_tree[0]


# --------------------------------------------------------------- compiled executables
# Reading a lowered program back still costs its lowering (the deserialised StableHLO is
# lowered again into the jitted call) and the persistent cache's key (a hash of the whole
# module). On a CPU the compiled executable itself is kept too, and read back in place of
# both (benchmarks/latency.py measures the warm commands). Executables are machine
# code: they are keyed also by the CPU (model and instruction-set flags), jaxlib, the devices
# and XLA_FLAGS, and kept only where every external call they make is one that this module
# prepares before loading (LAPACK); anything else (a host callback, another backend) keeps
# to the lowered program.


@functools.cache
def _machine() -> str:
    import platform

    import jaxlib

    cpu = platform.processor()
    try:
        info = Path("/proc/cpuinfo").read_text(errors="replace").splitlines()
        cpu = "|".join(
            next((ln for ln in info if ln.startswith(k)), "") for k in ("model name", "flags")
        )
    except OSError:
        pass
    parts = (
        platform.machine(), platform.system(), cpu, jaxlib.__version__, jax.device_count(),
        os.environ.get("XLA_FLAGS", ""),
    )  # fmt: skip
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:32]


def _prepare_external_calls() -> bool:
    """Make the LAPACK kernels callable (JAX does it while lowering a LAPACK call, which a
    read-back executable skips); False where this JAX offers no way to (then no executable
    is kept or read)."""
    try:
        from jax._src.lax import linalg

        linalg.initialize_lapack()
    except Exception:  # noqa: BLE001 - another JAX: keep to the lowered programs
        return False
    return True


def _executables_supported() -> bool:
    return jax.default_backend() == "cpu"


_CUSTOM_CALL = re.compile(r'custom_call_target="([^"]+)"')

# An executable that JAX read back from its persistent cache serialises incompletely (its
# kernels are missing when it is loaded again: "Function ... not found"), so only a fresh
# compilation is kept; the cache's reads are counted to tell the two apart.
_CACHE_HITS = [0]


def _count_cache_hit(event: str, **kwargs: Any) -> None:
    if event == "/jax/compilation_cache/cache_hits":
        _CACHE_HITS[0] += 1


jax.monitoring.register_event_listener(_count_cache_hit)


def _store_executable(path: Path, compiled, out_tree) -> None:
    from jax.experimental import serialize_executable

    targets = sorted(set(_CUSTOM_CALL.findall(compiled.as_text() or "")))
    if any(not t.startswith("lapack_") for t in targets):
        return  # an external call this module does not prepare: not kept
    if targets and not _prepare_external_calls():
        return
    try:
        blob, flat_in, flat_out = serialize_executable.serialize(compiled)
    except Exception:  # noqa: BLE001 - not serialisable here: the lowered program serves
        return
    doc = {
        "format": _FORMAT, "jax": jax.__version__, "machine": _machine(),
        "sha256": hashlib.sha256(blob).hexdigest(), "blob": blob, "flat_in": flat_in,
        "flat_out": flat_out, "out_tree": out_tree, "lapack": bool(targets),
    }  # fmt: skip
    try:
        from jaxheli.io import atomic_write_bytes

        atomic_write_bytes(path, pickle.dumps(doc))
    except OSError:
        pass  # read back from the lowered program next time; its own write says why


def _load_executable(path: Path) -> tuple[Any, Any] | None:
    """``(compiled, result treedef)`` from ``path``, or None (missing or unreadable)."""
    if not path.exists() or not _executables_supported():
        return None
    try:
        doc = pickle.loads(path.read_bytes())
        if doc.get("format") != _FORMAT or doc.get("jax") != jax.__version__:
            raise ValueError("written by another version")
        if doc.get("machine") != _machine():
            raise ValueError("written on another machine")
        # checked before the bytes reach XLA's loader, which trusts them
        if hashlib.sha256(doc["blob"]).hexdigest() != doc["sha256"]:
            raise ValueError("damaged")
        # (preparing LAPACK imports SciPy's, which takes a while: only where it is called)
        if doc["lapack"] and not _prepare_external_calls():
            raise ValueError("LAPACK cannot be prepared in this JAX")
        from jax.experimental import serialize_executable

        compiled = serialize_executable.deserialize_and_load(
            doc["blob"], doc["flat_in"], doc["flat_out"]
        )
        return compiled, doc["out_tree"]
    except Exception as exc:  # noqa: BLE001 - any damage means: rebuild it
        _note(f"stored executable {path.name} unreadable ({type(exc).__name__}): rebuilt")
        path.unlink(missing_ok=True)
        return None


def _strong(x: Any) -> Any:
    # The program was exported for strongly typed arguments: a weakly typed one (a Python
    # float, or a result of jnp.asarray(0.5)) as one of its dtype.
    if getattr(x, "weak_type", False):
        return x.astype(x.dtype)
    return x if isinstance(x, jax.Array | np.ndarray) else np.asarray(x)


class _Stored:
    """One stored program of one key: run eagerly from its compiled executable (read back,
    or compiled from the lowered program once and then kept), and inside a trace (a sweep's
    program calls it) from the lowered program, read when first needed."""

    def __init__(self, path: Path, fn, in_tree, specs, label, compiler_options, key: str):
        self.path, self.fn, self.in_tree, self.specs = path, fn, in_tree, specs
        self.label, self.compiler_options = label, compiler_options
        self.exe_path = path.with_name(
            hashlib.sha256(repr((key, sorted((compiler_options or {}).items()))).encode())
            .hexdigest()[:32] + ".jaxexe"
        )  # fmt: skip
        self.exported = self.out_tree = self.call = self.compiled = None
        self.checked = True  # (False: an executable read back, not yet run)

    def open(self) -> _Stored | None:
        """Read what is stored (the executable, else the lowered program, else export it
        now); None where ``fn`` cannot be exported."""
        read = _load_executable(self.exe_path)
        if read is not None:
            self.compiled, self.out_tree = read
            self.checked = False
            return self
        return self if self._lowered() else None

    def _lowered(self) -> bool:
        if self.exported is None:
            read = _load(self.path) or _export(
                self.path, self.fn, self.in_tree, self.specs, self.label
            )
            if read is None:
                return False
            self.exported, self.out_tree = read
            self.call = jax.jit(self.exported.call, compiler_options=self.compiler_options)
        return True

    def __call__(self, leaves: list) -> Any:
        if _has_tracer(leaves):
            if not self._lowered():
                raise RuntimeError(f"the stored program {self.path.name} cannot be rebuilt")
            return jax.tree_util.tree_unflatten(self.out_tree, self.call(*leaves))
        if self.compiled is None:
            # One signature: compiled once for it, so that arguments that differ only in
            # placement (a first call's uncommitted arrays, then the committed results of
            # the previous call) do not make jit compile the whole program a second time.
            self._lowered()
            specs = [jax.ShapeDtypeStruct(a.shape, a.dtype) for a in self.exported.in_avals]
            hits = _CACHE_HITS[0]
            self.compiled = self.call.lower(*specs).compile()
            if _executables_supported() and _CACHE_HITS[0] == hits:
                _store_executable(self.exe_path, self.compiled, self.out_tree)
            return self._run(leaves)
        if not self.checked:
            # An executable read back runs once under watch: should it fail (it is machine
            # code from another process), the lowered program takes over, and it is rebuilt.
            try:
                return jax.block_until_ready(self._run(leaves))
            except jax.errors.JaxRuntimeError as exc:
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                _note(f"stored executable {self.exe_path.name} failed ({first}): rebuilt")
                self.exe_path.unlink(missing_ok=True)
                self.compiled = None
                return self(leaves)
            finally:
                self.checked = True
        return self._run(leaves)

    def _run(self, leaves: list) -> Any:
        try:
            out = self.compiled(*leaves)
        except TypeError:
            # (the executable takes weak types and Python floats of its dtypes as they are;
            # converting every argument of every call would add to every step of an
            # optimiser's loop)
            out = self.compiled(*[_strong(x) for x in leaves])
        return jax.tree_util.tree_unflatten(self.out_tree, out)


def _has_tracer(tree: Any) -> bool:
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(tree))


def _staging(tree: Any) -> bool:
    """Whether a ``jit`` called now, on the arguments ``tree``, would be part of a program
    being staged (the user's ``jit``, ``make_jaxpr``, ``eval_shape``, ``linearize``,
    ``checkpoint``, a ``lax`` loop's body), even where those arguments are all concrete
    (constants closed over): JAX refuses compiler options there. Not staged: a call from
    Python, or under eager ``vmap``, ``jvp``, ``grad``, ``vjp`` and their compositions, whose
    programs JAX compiles and runs as they come (options allowed).
    """
    # JAX has no public test for this. Its trace stack is walked from the current trace down
    # to the evaluation at the bottom, and any trace other than those known not to stage
    # counts as staging (a ``linearize`` stages its tangent program with the jit's own
    # parameters; a ``vjp`` stages a node of another kind, which takes options). Where JAX's
    # internals have moved, a call with tracers among its arguments counts as staged (a jit
    # of constants closed over then fails as JAX would have it).
    try:
        from jax._src import core
        from jax._src.interpreters import ad, batching

        trace = core.unsafe_get_current_trace()
        while not isinstance(trace, core.EvalTrace):
            if isinstance(trace, ad.LinearizeTrace) and not trace.is_vjp:
                return True
            if not isinstance(trace, (batching.BatchTrace, ad.JVPTrace, ad.LinearizeTrace)):
                return True
            trace = trace.parent_trace
        return False
    except (ImportError, AttributeError):
        return _has_tracer(tree)


def recording_a_program() -> bool:
    """Whether the operations of a call made now are recorded into a program being traced
    (the user's ``jit``, ``make_jaxpr``, a loop's body, an eager call's own program), rather
    than each evaluated as it comes (Python, an eager ``vmap`` or ``grad``, the value of an eager
    ``linearize``).

    Returns:
      True where a JAX function called now would be traced in place into that program.
    """
    # As in _staging: JAX's trace stack, from the current trace down. Where its internals have
    # moved, False: the caller then keeps its own jit, which is always correct.
    try:
        from jax._src import core
        from jax._src.interpreters import partial_eval as pe

        trace = core.unsafe_get_current_trace()
        while trace is not None and not isinstance(trace, core.EvalTrace):
            if isinstance(trace, pe.DynamicJaxprTrace):
                return True
            trace = getattr(trace, "parent_trace", None)
        return False
    except (ImportError, AttributeError):
        return False


# True while a self-compiling function traces the program of an eager call: one point, not
# batched and not differentiated, whose program the model may build for compilation time
# rather than for throughput (jaxheli.linear._trimmed).
_SINGLE_POINT = contextvars.ContextVar("jaxheli_single_point", default=False)


def tracing_single_point() -> bool:
    """Whether the program being traced is that of an eager call of a self-compiling function
    (a single point, run once: compiled for time to answer, not for throughput).

    Returns:
      True inside that trace; False in any other (the user's ``jit``, ``vmap``, ``grad``).
    """
    return _SINGLE_POINT.get()


def _as_single_point(fn: Callable) -> Callable:
    @functools.wraps(fn)
    def one_point(*args: Any, **kwargs: Any) -> Any:
        token = _SINGLE_POINT.set(True)
        try:
            return fn(*args, **kwargs)
        finally:
            _SINGLE_POINT.reset(token)

    return one_point


#: XLA options for a program run once, where compilation is most of the time to answer: the
#: eager programs of the model functions (whose one Newton loop already makes their results
#: agree with the user's ``jit`` to rounding, not bit for bit), their programs under an eager
#: ``vmap``, their Jacobian programs under an eager ``jvp`` or ``grad``, and the command
#: line's. Level 0
#: skips most of LLVM's optimisation of the machine code, a large part of XLA's time on a
#: CPU; the HLO program is the same, and the results agree with the default level's to
#: rounding.
FOR_TIME_TO_ANSWER = {"xla_backend_optimization_level": 0}


class _WithOptions:
    """A jitted function that compiles with ``compiler_options`` outside a staged program;
    inside one (another jit, ``make_jaxpr``...), where JAX accepts no options of a nested
    jit, it is ``jitted`` as it is, compiled with the outer program."""

    def __init__(self, fn: Callable, static_argnames: tuple[str, ...], compiler_options: dict):
        self._traced = jax.jit(fn, static_argnames=static_argnames)
        self._eager = jax.jit(
            fn, static_argnames=static_argnames, compiler_options=compiler_options
        )
        functools.update_wrapper(self, fn)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        f = self._traced if _staging((args, kwargs)) else self._eager
        return f(*args, **kwargs)

    def lower(self, *args: Any, **kwargs: Any) -> Any:
        return self._eager.lower(*args, **kwargs)

    def _cache_size(self) -> int:
        return self._eager._cache_size() + self._traced._cache_size()


def self_compiling[F: Callable[..., Any]](
    fn: F,
    *,
    static_argnames: tuple[str, ...] = (),
    label: str | None = None,
    compiler_options: dict | None = None,
) -> F:
    """``fn`` that runs as one cached jitted program when called on concrete arrays.

    Args:
      fn: a pure function of pytrees (helicopter, flight condition, trim, arrays).
      static_argnames: keyword arguments that select a different program (``lateral=``,
        ``heading=``, ``method=``...); they must be hashable.
      label: what the compilation note calls the program (default ``fn``'s name).
      compiler_options: XLA options of the eager call's program (e.g.
        :data:`FOR_TIME_TO_ANSWER`), of its program under an eager ``vmap`` and of the
        Jacobian program of an eager ``jvp`` or ``grad`` (which replaces JAX's own pair of
        derivative programs, :mod:`jaxheli._eager_jacobian`); inside the user's ``jit`` the
        outer program's options hold.

    Returns:
      A function with ``fn``'s signature, docstring and results; ``.plain`` is ``fn`` itself,
      ``.jitted`` the jitted program an eager call runs (traced as a single point,
      :func:`tracing_single_point`; compiled with ``compiler_options`` outside a staged
      program, and part of the outer program inside one).
    """
    # Two programs: an eager call's (traced as a single point) and, under the user's
    # transformations, the function's as it is; two jits, so neither's cache holds the other.
    # An eager vmap or grad runs the programs it makes of the second once each, as an eager
    # call does its own: they take the eager call's options (JAX accepts them there).
    one_point = _as_single_point(fn)
    if compiler_options is None:
        jitted = jax.jit(one_point, static_argnames=static_argnames)
    else:
        jitted = _WithOptions(one_point, static_argnames, compiler_options)
    in_traces = jax.jit(fn, static_argnames=static_argnames)
    in_eager_traces = (
        in_traces
        if compiler_options is None
        else jax.jit(fn, static_argnames=static_argnames, compiler_options=compiler_options)
    )
    # An eager jvp or grad of a function compiled for time to answer takes its derivative from
    # one Jacobian program (jaxheli._eager_jacobian): one program to trace and compile, not
    # JAX's forward and transposed pair, and a further call hands over no intermediates.
    in_eager_transformations = (
        in_eager_traces
        if compiler_options is None
        else JacobianDerivative(fn, in_eager_traces, static_argnames, compiler_options)
    )
    name = f"{fn.__module__}.{fn.__qualname__}"
    label = label or fn.__name__
    seen: set = set()
    loaded: dict = {}  # this wrapper's stored programs, by key

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        args = tuple(_unnamed(a) for a in args)
        kwargs = {k: _unnamed(v) for k, v in kwargs.items()}
        if _staging((args, kwargs)):
            if recording_a_program():
                # Part of a program being traced (the user's jit, an eager call's own): traced
                # in place. A nested jit would cost more than it saves: JAX transforms a
                # nested jit by rebuilding its whole program once per transformation around
                # it (vmap, the jvp and transpose of grad, vmap over starts), for the
                # optimiser's step much of its tracing time.
                return fn(*args, **kwargs)
            # an eager linearize: its value is computed as it comes, so one compiled program
            return in_traces(*args, **kwargs)
        if _has_tracer((args, kwargs)):
            return in_eager_transformations(*args, **kwargs)
        if _PROGRAMS is not None:
            static = {k: kwargs.pop(k) for k in static_argnames if k in kwargs}
            run = stored_program(
                (name, "single point", sorted(static.items())),
                lambda a, kw: one_point(*a, **kw, **static),
                (args, kwargs),
                label,
                loaded,
                compiler_options,
            )
            if run is not None:
                return run(args, kwargs)
            kwargs.update(static)
        if _ANNOUNCE:
            leaves, tree = jax.tree_util.tree_flatten((args, kwargs))
            key = (tree, tuple(_aval(x) for x in leaves))
            if key not in seen:
                seen.add(key)
                print(f"jaxheli: compiling {label} for this structure, once...", file=sys.stderr)
        return jitted(*args, **kwargs)

    wrapper.jitted = jitted  # type: ignore[attr-defined]
    wrapper.plain = fn  # type: ignore[attr-defined]
    _REGISTRY[name] = (jitted, in_traces) + (
        () if in_eager_traces is in_traces else (in_eager_traces,)
    )
    return wrapper  # type: ignore[return-value]


def compilation_count() -> int:
    """Programs compiled so far by the jitted forms of every self-compiling function of jaxheli
    (an eager call's, the one inside the user's transformations, and the Jacobian and
    contraction programs of eager derivatives; one per structure, static arguments and input
    shapes).

    Returns:
      The count, over every self-compiling function, in this process.
    """
    jitted = [j for pair in _REGISTRY.values() for j in pair] + _eager_jacobian.PROGRAMS
    return sum(j._cache_size() for j in jitted)


def default_cache_dir() -> Path:
    """Where :func:`enable_compilation_cache` keeps compiled programs by default:
    ``$JAXHELI_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/jaxheli`` (``~/.cache/jaxheli``).

    Returns:
      The folder (not created here).
    """
    env = os.environ.get("JAXHELI_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "jaxheli"


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path:
    """Keep compiled programs on disk, so that a later process with the same programs skips
    tracing, lowering and XLA's compilation.

    Two stores in one folder: JAX's persistent compilation cache (XLA's compiled code; JAX keys
    every entry by its version, the backend, the compiler flags and the program) and, in
    ``programs/``, the lowered programs of jaxheli's self-compiling functions (keyed also by a
    hash of jaxheli's source, so an edited jaxheli never reads an old one). jaxheli never turns
    this on by itself on import; the ``jaxheli`` command does (``--no-cache`` or
    ``JAXHELI_CACHE=off`` turns it off).

    Args:
      path: the cache directory (created if missing); default :func:`default_cache_dir`.

    Returns:
      The directory in use.

    Raises:
      OSError: the directory cannot be created.
    """
    global _PROGRAMS
    folder = Path(path).expanduser() if path is not None else default_cache_dir()
    (folder / "programs").mkdir(parents=True, exist_ok=True)
    from jax.experimental.compilation_cache import compilation_cache

    if jax.config.jax_compilation_cache_dir != str(folder):
        compilation_cache.reset_cache()  # JAX opens its cache once: let it open this folder
    jax.config.update("jax_compilation_cache_dir", str(folder))
    # Every program, however small: a command runs dozens of small ones (the host-side steps
    # around the model) whose compilations add up to seconds, while reading one back takes a
    # millisecond (benchmarks/latency.py measures the warm runs).
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    _PROGRAMS = folder / "programs"
    return folder


def disable_program_store() -> None:
    """Stop reading and writing stored lowered programs (JAX's own cache is left as it is)."""
    global _PROGRAMS
    _PROGRAMS = None
