"""Array conventions shared by every Module."""

import jax.numpy as jnp
import numpy as np

_HOST_NUMBERS = (int, float, np.ndarray, np.generic)


def _is_host(x) -> bool:
    """A Python number, a numpy value, or a (nested) list or tuple of them."""
    if isinstance(x, (list, tuple)):
        return all(_is_host(v) for v in x)
    return isinstance(x, _HOST_NUMBERS) and not isinstance(x, bool)


def as_float(x):
    """Converter for physical fields: a float64 array, not weakly typed, so that swapping in
    another float64 array of the same shape never retraces a jitted function. Host numbers are
    converted by numpy (a copy) and put on the device, so that building a Module runs no JAX
    operation (each would be compiled in a fresh process)."""
    if _is_host(x):
        import jax

        return jax.device_put(np.array(x, dtype=float))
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
