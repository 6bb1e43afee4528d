"""Array conventions shared by every Module."""

import jax.numpy as jnp


def as_float(x):
    """Converter for physical fields: a float64 array, not weakly typed, so that swapping in
    another float64 array of the same shape never retraces a jitted function."""
    return jnp.asarray(x, dtype=float)


def is_concrete(*values) -> bool:
    """True where no leaf of ``values`` is a JAX tracer: the values are known on the host and an
    input check can raise there (inside jit/vmap the check becomes a result code instead)."""
    import jax

    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(values))


def first_bad(values, ok):
    """The first entry of the numpy array ``values`` where the bool array ``ok`` is False, as a
    float (None when every entry is ok): the value an input error quotes."""
    import numpy as np

    bad = np.flatnonzero(~np.asarray(ok).reshape(-1))
    return None if bad.size == 0 else float(np.asarray(values).reshape(-1)[bad[0]])
