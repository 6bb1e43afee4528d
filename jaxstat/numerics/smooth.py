"""Smooth replacements of non-smooth reductions, for gradients of peak values and margins."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def smooth_max(x, width):
    """A smooth maximum of the samples ``x``: width * logsumexp(x / width).

    It lies above max(x) by at most width * log(len(x)) and is differentiable everywhere
    (its gradient is the softmax of x / width). ``width`` has the units of ``x``. Entries of
    -inf are left out (they get zero weight).
    """
    return width * jax.nn.logsumexp(jnp.asarray(x) / width)
