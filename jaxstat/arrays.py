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



SWEEP_BLOCK = 64
"""A concrete sweep of more than one point is padded to a multiple of this many points
(``pad_sweep``), so that sweeps of different lengths share one compiled program: the
program store (``jaxstat.cache``) keys a program by the shapes of its inputs."""


def sweep_length(n: int) -> int:
    """The padded length of a concrete sweep of ``n`` points (speeds): ``n`` itself for one
    point, else the next multiple of SWEEP_BLOCK."""
    return n if n <= 1 else -(-n // SWEEP_BLOCK) * SWEEP_BLOCK


def short_sweep_length(n: int) -> int:
    """The padded length of a concrete short sweep (temperatures, a few points, crossed with a
    sweep of speeds): the next power of two."""
    return 1 if n <= 1 else 1 << (n - 1).bit_length()


def pad_sweep(values, length=sweep_length):
    """(the concrete 1-D ``values`` as float64 host numbers, padded with their last entry to
    ``length(len(values))`` points, their length), or (``values``, None) where they are traced
    or not 1-D: a traced sweep keeps its caller's shape, and what is not 1-D reaches vmap as
    before. The padding repeats a point of the caller's, so it is as valid as theirs."""
    if not is_concrete(values):
        return values, None
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0:
        return values, None
    return np.concatenate([v, np.full(length(v.size) - v.size, v[-1])]), v.size


def unpad_sweep(tree, *lengths):
    """The concrete ``tree`` (a program's output) with every leaf cut to ``lengths`` along its leading axes (None: that axis as it
    is), dropping the points ``pad_sweep`` added. The cut is made on the host and put back on
    the device, so it dispatches no JAX operation (each new shape would compile in a fresh
    process)."""
    import jax

    if all(n is None for n in lengths):
        return tree
    index = tuple(slice(None) if n is None else slice(0, n) for n in lengths)
    return jax.tree.map(lambda a: jax.device_put(np.asarray(a)[index]), tree)
