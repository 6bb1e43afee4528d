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
(``pad_sweep``), so that sweeps of other lengths share one compiled program: the program
store (``jaxstat.cache``) keys a program by the shapes of its inputs. A sweep of 2 to 64
points costs the same 64 (microseconds for a trim); a long one at most 63 points more."""


def sweep_length(n: int) -> int:
    """The padded length of a concrete sweep of ``n`` points: ``n`` itself for one point, else
    the next multiple of SWEEP_BLOCK."""
    return n if n <= 1 else -(-n // SWEEP_BLOCK) * SWEEP_BLOCK


def pad_sweep(values, *inputs):
    """(``values`` padded with their last entry to ``sweep_length`` points, as float64 host
    numbers, and their length), or (``values``, None) where nothing is padded: where
    ``values`` or any of the sweep's other ``inputs`` is traced (the caller's trace keeps its
    shapes and its work), values that are not 1-D or empty (they reach vmap as before), and a
    length that needs no padding. The padding repeats a point of the caller's, so it is as valid
    as theirs; ``unpad_sweep`` cuts it off."""
    if not is_concrete(values, *inputs):
        return values, None
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0 or sweep_length(v.size) == v.size:
        return values, None
    return np.concatenate([v, np.full(sweep_length(v.size) - v.size, v[-1])]), v.size


def unpad_sweep(tree, *lengths):
    """``tree`` (a program's output) with every leaf cut to ``lengths`` along its leading axes
    (None: that axis as it is), dropping the points ``pad_sweep`` added. A concrete leaf is cut
    on the host and put back where it was, so the cut dispatches no JAX operation (each new
    shape would compile in a fresh process); a traced leaf (a sweep of constants inside the
    caller's jit) is cut in the trace."""
    import jax

    if all(n is None for n in lengths):
        return tree
    index = tuple(slice(None) if n is None else slice(0, n) for n in lengths)

    def cut(a):
        if isinstance(a, jax.core.Tracer):
            return a[index]
        return jax.device_put(np.asarray(a)[index], a.sharding if getattr(a, "committed", False) else None)

    return jax.tree.map(cut, tree)
