"""Implicit differentiation of a scalar (or elementwise) root without a linear solve.

``optimistix.ImplicitAdjoint`` differentiates a root through ``lineax.linear_solve`` with
``throw=True``, whose ``equinox.error_if`` puts a host callback in every executable that takes
a derivative through the root (such an executable is never written to JAX's persistent
compilation cache and cannot be exported). For a root y of F(y, args) = 0 whose residual is
scalar, or elementwise in y, the implicit function theorem needs no solve:

    dy = -(dF/dargs . dargs) / (dF/dy)

``implicit_root`` attaches exactly that first derivative to a root found without gradient
(``optimistix.root_find`` on ``no_gradient(args)``); its value is the root as found.
"""

from __future__ import annotations

import functools as ft

import equinox as eqx
import jax
import jax.numpy as jnp


def no_gradient(tree):
    """``tree`` with the gradient stopped on every JAX array leaf (other leaves, e.g. the Python
    bools and strings of a static option, pass as they are): the ``args`` to hand the root
    solve, so that no derivative is taken through its iterations."""
    return jax.tree.map(lambda x: jax.lax.stop_gradient(x) if isinstance(x, jax.Array) else x, tree)


def implicit_root(residual, root, args):
    """``root`` (a root of ``residual(y, args) = 0``, scalar or elementwise in y), carrying the
    derivative of the implicit function theorem with respect to ``args``.

    The value is ``root`` unchanged, and nothing more is evaluated unless a derivative is taken
    (a ``jax.custom_jvp``); forward and reverse mode give dy = -F_args dargs / F_y with F_y
    evaluated at the root. Where F_y is zero or not finite (a failed solve: its result code
    says so), the derivative is zero, not NaN.
    """
    dynamic, static = eqx.partition(args, eqx.is_array)
    return _implicit(residual, static, jax.lax.stop_gradient(root), dynamic)


@ft.partial(jax.custom_jvp, nondiff_argnums=(0, 1))
def _implicit(residual, static, root, dynamic):
    return root


@_implicit.defjvp
def _implicit_jvp(residual, static, primals, tangents):
    root, dynamic = primals
    _, t_dynamic = tangents

    def F(y, d):
        return residual(y, eqx.combine(d, static))

    F_y = jax.jvp(lambda y: F(y, dynamic), (root,), (jnp.ones_like(root),))[1]
    F_t = jax.jvp(lambda d: F(root, d), (dynamic,), (t_dynamic,))[1]
    ok = jnp.isfinite(F_y) & (F_y != 0.0)
    return root, jnp.where(ok, -F_t / jnp.where(ok, F_y, 1.0), 0.0)
