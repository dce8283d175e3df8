"""Floating-point work of one point, and the machine's measured peak (the physical limit).

Two counts of the operations one evaluation needs:

* :func:`jaxpr_flops` walks the program's jaxpr (after ``vmap`` over a batch of 1) and counts
  one operation per element of every arithmetic primitive (``add``, ``mul``, ``div``,
  ``sqrt``...; ``2 m n k`` for a ``dot_general``; the input size for reductions), multiplying
  the bodies of ``scan`` loops (the fixed-iteration Newton solves of the trim and the inflow)
  by their trip count. Integer work (loop counters, indices), comparisons, selects, copies
  and reshapes are not counted. A transcendental (``sin``, ``exp``...) counts as one
  operation here although it costs 10-40 on the CPU: :func:`jaxpr_flops` returns them
  separately. Multiplications by structural zeros (the model writes ``0.0 * x`` to broadcast,
  forward-mode tangents of constant entries) are counted as the program executes them.
* :func:`xla_flops`: XLA's own ``compiled.cost_analysis()['flops']`` of the optimised HLO, after
  fusion and common-subexpression elimination; XLA counts a ``while`` body once whatever its
  trip count, and nothing for a LAPACK custom call (the eigenvalues), so it is a lower bound.

The eigenvalues of a real 4x4 matrix by LAPACK's ``dgeev`` (Hessenberg reduction and the
double-shift QR iteration, values only) cost about ``10 n^3 = 640`` operations
(Golub & Van Loan, *Matrix Computations*, 7.5.6); that estimate is added to the physics.

The machine's peak is measured, not looked up: the best rate of a large float64 matrix product
(:func:`measured_peak`), the most a CPU does with its vector FMA units (the per-point work
here is element-wise, so it is the upper limit: no code runs this arithmetic faster).
"""

from __future__ import annotations

import time

#: Element-wise primitives counted as one operation per output element.
ARITHMETIC = {
    "add", "sub", "mul", "div", "neg", "max", "min", "abs", "sign", "rem", "square",
    "integer_pow", "pow", "add_any", "nextafter",
}  # fmt: skip
TRANSCENDENTAL = {
    "sqrt", "rsqrt", "cbrt", "exp", "exp2", "log", "log1p", "expm1", "sin", "cos", "tan",
    "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "logistic", "erf",
}  # fmt: skip
REDUCTIONS = {"reduce_sum", "reduce_max", "reduce_min", "reduce_prod", "cumsum"}
#: Estimated operations of the eigenvalues of a real n x n matrix (values only).
EIG_FLOPS_PER_N3 = 10


def _size(aval) -> int:
    n = 1
    for d in getattr(aval, "shape", ()):
        n *= int(d)
    return n


def _inexact(aval) -> bool:
    import numpy as np

    dt = getattr(aval, "dtype", None)
    return dt is not None and np.issubdtype(dt, np.inexact)


def _walk(jaxpr, counts: dict, mult: int) -> None:
    for eqn in jaxpr.eqns:
        name = eqn.primitive.name
        params = eqn.params
        out = sum(_size(v.aval) for v in eqn.outvars)
        if not any(_inexact(v.aval) for v in eqn.outvars) and name not in ("scan", "while"):
            pass  # integer and boolean work (loop counters, indices) is not floating point
        elif name in ARITHMETIC:
            counts["arithmetic"] += mult * out
        elif name in TRANSCENDENTAL:
            counts["transcendental"] += mult * out
        elif name in REDUCTIONS:
            counts["arithmetic"] += mult * sum(_size(v.aval) for v in eqn.invars)
        elif name == "dot_general":
            (lc, _), _ = params["dimension_numbers"]
            k = 1
            for d in lc:
                k *= int(eqn.invars[0].aval.shape[d])
            counts["arithmetic"] += mult * 2 * out * k
        elif name in ("eig", "eigh", "lu", "qr", "svd", "triangular_solve", "cholesky"):
            counts["linalg_calls"] += mult
            if name == "eig":
                n = int(eqn.invars[0].aval.shape[-1])
                batch = _size(eqn.invars[0].aval) // (n * n)
                counts["eig_estimate"] += mult * batch * EIG_FLOPS_PER_N3 * n**3
        sub_mult = mult
        if name == "scan":
            sub_mult = mult * int(params["length"])
        elif name == "while":
            counts["while_loops"] += mult  # trip count unknown: body counted once
        for key in ("jaxpr", "call_jaxpr", "body_jaxpr", "fun_jaxpr"):
            sub = params.get(key)
            if sub is not None:
                _walk(getattr(sub, "jaxpr", sub), counts, sub_mult)
        if name == "cond":
            # the costliest branch
            best = None
            for br in params["branches"]:
                c = {k: 0 for k in counts}
                _walk(br.jaxpr, c, sub_mult)
                if best is None or c["arithmetic"] > best["arithmetic"]:
                    best = c
            for k in counts:
                counts[k] += best[k] if best else 0


def jaxpr_flops(fn, *args) -> dict:
    """Count the operations of ``fn(*args)`` from its jaxpr (see the module docstring)."""
    import jax

    closed = jax.make_jaxpr(fn)(*args)
    counts = {
        "arithmetic": 0,
        "transcendental": 0,
        "linalg_calls": 0,
        "eig_estimate": 0,
        "while_loops": 0,
    }
    _walk(closed.jaxpr, counts, 1)
    counts["total"] = counts["arithmetic"] + counts["transcendental"] + counts["eig_estimate"]
    return counts


def xla_flops(compiled) -> float | None:
    """``flops`` of XLA's cost analysis of a compiled function (None if unavailable)."""
    try:
        ca = compiled.cost_analysis()
    except Exception:  # noqa: BLE001 - backends without cost analysis
        return None
    if isinstance(ca, list):
        ca = ca[0] if ca else {}
    v = (ca or {}).get("flops")
    return float(v) if v is not None else None


def measured_peak(n: int = 2048, repeats: int = 5) -> dict:
    """Best float64 rate (flop/s) of an ``n x n`` matrix product, by JAX (XLA's Eigen GEMM)
    and by NumPy (its BLAS); the larger is the machine's measured peak."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    rng = np.random.default_rng(0)
    a = rng.standard_normal((n, n))
    b = rng.standard_normal((n, n))
    work = 2.0 * n**3
    res = {"n": n, "flop_per_product": work}
    mm = jax.jit(jnp.matmul)
    ja, jb = jnp.asarray(a, dtype=jnp.float64), jnp.asarray(b, dtype=jnp.float64)
    jax.block_until_ready(mm(ja, jb))
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(mm(ja, jb))
        best = min(best, time.perf_counter() - t)
    res["jax_flop_per_s"] = work / best
    np.matmul(a, b)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        np.matmul(a, b)
        best = min(best, time.perf_counter() - t)
    res["numpy_flop_per_s"] = work / best
    res["peak_flop_per_s"] = max(res["jax_flop_per_s"], res["numpy_flop_per_s"])
    return res
