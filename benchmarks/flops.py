"""Floating-point work of one point, and the machine's measured peak (the physical limit).

Two counts of the operations one evaluation needs:

* :func:`jaxpr_flops` executes the program's jaxpr primitive by primitive and counts one
  operation per element of every arithmetic primitive it runs (``add``, ``mul``, ``div``,
  ``sqrt``...; ``2 m n k`` for a ``dot_general``; the input size for reductions); loops run
  with the actual values, so the Newton solves of the trim and the inflow, which stop per
  point once converged, count as many iterations as they take (run on one point at a time,
  the work that point needs; on a batch, what the batch executes, each loop as long as its
  slowest point). Integer work (loop counters, indices), comparisons, selects, copies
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


def _count(eqn, counts: dict, mult: int = 1) -> None:
    name = eqn.primitive.name
    out = sum(_size(v.aval) for v in eqn.outvars)
    if not any(_inexact(v.aval) for v in eqn.outvars):
        return  # integer and boolean work (loop counters, indices) is not floating point
    if name in ARITHMETIC:
        counts["arithmetic"] += mult * out
    elif name in TRANSCENDENTAL:
        counts["transcendental"] += mult * out
    elif name in REDUCTIONS:
        counts["arithmetic"] += mult * sum(_size(v.aval) for v in eqn.invars)
    elif name == "dot_general":
        (lc, _), _ = eqn.params["dimension_numbers"]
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


def _static(jaxpr, counts: dict, mult: int) -> None:
    """Count ``jaxpr``'s primitives ``mult`` times without running it (a ``scan`` body; any
    loop inside it counted by its own length, a ``while`` once)."""
    for eqn in jaxpr.eqns:
        sub_mult = mult * int(eqn.params["length"]) if eqn.primitive.name == "scan" else mult
        subs = [eqn.params.get(k) for k in ("jaxpr", "call_jaxpr", "body_jaxpr", "fun_jaxpr")]
        subs = [getattr(j, "jaxpr", j) for j in subs if j is not None]
        if eqn.primitive.name == "cond":
            subs.append(eqn.params["branches"][-1].jaxpr)
        if not subs:
            _count(eqn, counts, mult)
        for j in subs:
            _static(j, counts, sub_mult)


def _eval(jaxpr, consts, args, counts: dict) -> list:
    """Evaluate ``jaxpr`` primitive by primitive, counting each executed one; control flow
    (``while``, ``scan``, ``cond``) runs with the actual values, so a loop's body is counted
    as many times as it runs."""
    import jax.numpy as jnp
    from jax._src import core

    env = {}

    def read(v):
        return v.val if isinstance(v, core.Literal) else env[v]

    for v, x in zip(jaxpr.constvars, consts, strict=True):
        env[v] = x
    for v, x in zip(jaxpr.invars, args, strict=True):
        env[v] = x
    for eqn in jaxpr.eqns:
        vals = [read(v) for v in eqn.invars]
        name, params = eqn.primitive.name, eqn.params
        if name == "while":
            nc, nb = params["cond_nconsts"], params["body_nconsts"]
            cj, bj = params["cond_jaxpr"], params["body_jaxpr"]
            cc, bc, carry = vals[:nc], vals[nc : nc + nb], vals[nc + nb :]
            while True:
                pred = _eval(cj.jaxpr, cj.consts, cc + carry, counts)[0]
                if not bool(jnp.any(pred)):
                    break
                new = _eval(bj.jaxpr, bj.consts, bc + carry, counts)
                counts["while_trips"] += 1
                # a batched predicate (vmap of a while): the whole batch runs the body, the
                # points whose predicate is false keep their carry
                carry = [
                    jnp.where(jnp.reshape(pred, pred.shape + (1,) * (x.ndim - pred.ndim)), y, x)
                    for x, y in zip(carry, new, strict=True)
                ]
            outs = carry
        elif name == "scan":
            # a fixed trip count: the body counted statically, the values by XLA
            _static(params["jaxpr"].jaxpr, counts, int(params["length"]))
            outs = eqn.primitive.bind(*vals, **params)
        elif name == "cond":
            br = params["branches"][int(vals[0])]
            outs = _eval(br.jaxpr, br.consts, vals[1:], counts)
        elif name in ("pjit", "jit", "closed_call"):
            sub = params.get("jaxpr") or params.get("call_jaxpr")
            outs = _eval(sub.jaxpr, sub.consts, vals, counts)
        elif name in ("custom_jvp_call", "custom_vjp_call", "custom_vjp_call_jaxpr"):
            sub = params.get("call_jaxpr") or params.get("fun_jaxpr")
            outs = _eval(sub.jaxpr, sub.consts, vals, counts)
        else:
            _count(eqn, counts)
            outs = eqn.primitive.bind(*vals, **params)
            if not eqn.primitive.multiple_results:
                outs = [outs]
        for v, x in zip(eqn.outvars, outs, strict=True):
            env[v] = x
    return [read(v) for v in jaxpr.outvars]


def jaxpr_flops(fn, *args) -> dict:
    """Count the operations ``fn(*args)`` executes, primitive by primitive from its jaxpr
    (see the module docstring); ``while_trips`` is the number of loop-body executions."""
    import jax

    closed = jax.make_jaxpr(fn)(*args)
    counts = {
        "arithmetic": 0,
        "transcendental": 0,
        "linalg_calls": 0,
        "eig_estimate": 0,
        "while_trips": 0,
    }
    _eval(closed.jaxpr, closed.consts, jax.tree_util.tree_leaves(args), counts)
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
