"""Array conventions shared by every Module."""

import jax.numpy as jnp


def as_float(x):
    """Converter for physical fields: a float64 array, not weakly typed, so that swapping in
    another float64 array of the same shape never retraces a jitted function."""
    return jnp.asarray(x, dtype=float)
