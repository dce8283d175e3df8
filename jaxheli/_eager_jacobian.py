"""Derivatives of a self-compiling function under an eager ``jvp``, ``grad`` or ``vjp``: one
compiled Jacobian program and a small contraction, instead of the programs JAX would make.

Left to itself, an eager ``jax.grad`` of a jitted function linearises it: JAX compiles a forward
program that returns the value and every intermediate the derivative needs (thousands of arrays
for the trim and derivative model), and a second, transposed program that takes them back. Here
the function carries a ``jax.custom_jvp`` rule instead. The rule runs one compiled program, the
value and the Jacobian of every floating-point output with respect to the inputs whose tangent
is not zero (``jax.jacfwd``; one program per set of such inputs, which ``symbolic_zeros`` tells
the rule), then multiplies the tangents by that Jacobian in a small jitted contraction, which a
reverse-mode derivative transposes. The derivative is the same (automatic differentiation of the
same function; equal to rounding), NaN where the function's own derivative is NaN (a trim that
did not converge), and any order of derivative works (a derivative of the rule differentiates
the Jacobian program).

It serves only eager transformations, where each program JAX makes is compiled and run at once;
inside a staged program (the user's ``jit``, ``linearize``) the function is differentiated as it
is, with the outer program (:mod:`jaxheli._compile`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_derivatives import SymbolicZero

# Every Jacobian and contraction program made so far (what compilation_count adds).
PROGRAMS: list = []


def _inexact(x: Any) -> bool:
    return bool(jnp.issubdtype(jnp.result_type(x), jnp.inexact))


def _is_zero(t: Any) -> bool:
    return isinstance(t, SymbolicZero)


class JacobianDerivative:
    """``fn`` for eager transformations: its value from ``primal`` (a jitted ``fn``), its
    derivative from one Jacobian program per static arguments and differentiated inputs.

    Args:
      fn: the function (pytrees in, a pytree out).
      primal: the jitted ``fn`` whose value an eager call without a derivative runs (under
        ``vmap``); it takes ``static_argnames`` as keywords.
      static_argnames: keyword arguments that select another program; hashable.
      compiler_options: XLA options of the Jacobian programs.
    """

    def __init__(
        self,
        fn: Callable,
        primal: Callable,
        static_argnames: tuple[str, ...],
        compiler_options: dict | None,
    ) -> None:
        self.fn, self.primal = fn, primal
        self.static_argnames, self.compiler_options = static_argnames, compiler_options
        self._by_static: dict = {}
        self._programs: dict = {}

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        static = tuple(sorted((k, kwargs.pop(k)) for k in self.static_argnames if k in kwargs))
        if static not in self._by_static:
            self._by_static[static] = self._differentiable(static)
        return self._by_static[static]((args, kwargs))

    def _differentiable(self, static: tuple) -> Callable:
        primal, keywords = self.primal, dict(static)

        @jax.custom_jvp
        def call(tree):
            args, kwargs = tree
            return primal(*args, **kwargs, **keywords)

        def rule(primals, tangents):
            (tree,), (dtree,) = primals, tangents
            leaves = jax.tree_util.tree_leaves(tree)
            dleaves = jax.tree_util.tree_leaves(dtree, is_leaf=_is_zero)
            moving = tuple(
                _inexact(x) and not _is_zero(t) for x, t in zip(leaves, dleaves, strict=True)
            )
            # (some input moves: JAX calls the function itself, not its rule, where every
            # tangent is a symbolic zero)
            jacobian, contract = self._pair(static, moving)
            out, J = jacobian(tree)
            douts = iter(contract(J, [t for t, m in zip(dleaves, moving, strict=True) if m]))
            out_leaves, out_tree = jax.tree_util.tree_flatten(out)
            dout = [
                next(douts) if _inexact(o) else np.zeros(np.shape(o), jax.dtypes.float0)
                for o in out_leaves
            ]
            return out, jax.tree_util.tree_unflatten(out_tree, dout)

        call.defjvp(rule, symbolic_zeros=True)
        return call

    def _pair(self, static: tuple, moving: tuple[bool, ...]) -> tuple[Callable, Callable]:
        """The Jacobian program (value, and d(each float output)/d(each moving input)) and
        the contraction with the moving inputs' tangents, for ``static`` and ``moving``."""
        key = (static, moving)
        if key not in self._programs:
            fn, keywords = self.fn, dict(static)
            picked = [i for i, m in enumerate(moving) if m]

            def jacobian(tree):
                leaves, in_tree = jax.tree_util.tree_flatten(tree)

                def of_moving(*xs):
                    full = list(leaves)
                    for i, x in zip(picked, xs, strict=True):
                        full[i] = x
                    args, kwargs = jax.tree_util.tree_unflatten(in_tree, full)
                    out = fn(*args, **kwargs, **keywords)
                    return [o for o in jax.tree_util.tree_leaves(out) if _inexact(o)], out

                argnums = tuple(range(len(picked)))
                J, out = jax.jacfwd(of_moving, argnums=argnums, has_aux=True)(
                    *[leaves[i] for i in picked]
                )
                return out, J

            def contract(J, ts):
                # J[k][j]: output k's derivative by input j, of shape output + input
                return [
                    sum(
                        jnp.tensordot(Jkj, t, axes=jnp.ndim(t))
                        for Jkj, t in zip(row, ts, strict=True)
                    )
                    for row in J
                ]

            pair = (jax.jit(jacobian, compiler_options=self.compiler_options), jax.jit(contract))
            PROGRAMS.extend(pair)
            self._programs[key] = pair
        return self._programs[key]
