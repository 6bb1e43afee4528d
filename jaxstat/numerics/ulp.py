"""Steps of one unit in the last place (ULP) down the floating-point numbers, several at once.

``equinox.internal.prevbefore(x)`` is the number just below ``x``. diffrax's integration loop
applies it 100 times in a row to the end time t1 (the threshold within which a step is
rounded onto t1), and each application traces about 25 operations: 2,600 of the 8,900 in
jaxstat's compiled solve, 0.5-1 s of a cold ``jaxstat simulate`` in tracing and XLA
(docs/findings.md). ``before(x, k, step)`` gives the same number as ``k`` applications of
``step`` in a handful of operations.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax


def before(x, k: int, step):
    """``step`` applied ``k`` times to the float array ``x`` (``step``: the number just below
    its argument, as ``equinox.internal.prevbefore``), bit for bit.

    Where ``x`` is finite and its ``k``-th predecessor is still a normal positive number, all
    the numbers passed are normal and positive, and for those the bit pattern read as an
    integer falls by one per ULP (across exponents too): that is the result. Anywhere else
    (zero, negative, subnormal, infinite, NaN, or a chain reaching the subnormals, where
    ``step`` has conventions of its own) it is ``step`` applied ``k`` times in a loop, which a
    compiled program keeps but does not take. Its derivative is the identity, as ``step``'s is.

    ``k`` enters the program as a value, not as its shape: calls with another ``k`` and the
    same ``x`` shape reuse one trace (diffrax's loop calls it once per link of its chain).
    """
    bits = jnp.finfo(jnp.result_type(x)).bits
    return _before_jit(x, np.asarray(k, dtype=f"int{bits}"), step)


@functools.partial(jax.custom_jvp, nondiff_argnums=(2,))
def _before(x, k, step):
    x = jnp.asarray(x)
    info = jnp.finfo(x.dtype)
    counted = lax.bitcast_convert_type(lax.bitcast_convert_type(x, k.dtype) - k, x.dtype)
    exact = jnp.isfinite(x) & (counted >= info.smallest_normal)
    stepped = lax.fori_loop(0, k, lambda _, v: step(v), x)
    return jnp.where(exact, counted, stepped)


@_before.defjvp
def _before_jvp(step, primals, tangents):
    (x, k), (tx, _) = primals, tangents
    return _before(x, k, step), tx


_before_jit = jax.jit(_before, static_argnums=(2,))


__all__ = ["before"]
