"""Small-matrix linear algebra written elementwise, so that XLA fuses it into the surrounding
kernel (inside scans and the right-hand side a LAPACK call or a dot per 3 x 3 block costs more
than the arithmetic). ``mm`` and ``mv`` keep a small reduction, cheaper inside the node scans and
in reverse mode; ``dot`` and ``mv_unrolled`` write it out as products and adds, cheaper in the
vmapped batch outside the scans (measured; docs/benchmarks/dynamics.md)."""

import jax.numpy as jnp


def inv3(a):
    """Inverse of (..., 3, 3) matrices by cofactors (no pivoting; for well-conditioned
    blocks). Written elementwise, like ``mm`` and ``mv``, so that XLA fuses each scan
    step of the factorisation into one kernel (measured 2x faster on CPU than matmul and
    ``jnp.linalg.inv`` inside the scan)."""
    a00, a01, a02 = a[..., 0, 0], a[..., 0, 1], a[..., 0, 2]
    a10, a11, a12 = a[..., 1, 0], a[..., 1, 1], a[..., 1, 2]
    a20, a21, a22 = a[..., 2, 0], a[..., 2, 1], a[..., 2, 2]
    c00, c01, c02 = a11 * a22 - a12 * a21, a02 * a21 - a01 * a22, a01 * a12 - a02 * a11
    c10, c11, c12 = a12 * a20 - a10 * a22, a00 * a22 - a02 * a20, a02 * a10 - a00 * a12
    c20, c21, c22 = a10 * a21 - a11 * a20, a01 * a20 - a00 * a21, a00 * a11 - a01 * a10
    det = a00 * c00 + a01 * c10 + a02 * c20
    rows = [jnp.stack(r, axis=-1) for r in ((c00, c01, c02), (c10, c11, c12), (c20, c21, c22))]
    return jnp.stack(rows, axis=-2) / det[..., None, None]


def mm(a, b):
    """a @ b over the last two axes, as a broadcast product and a reduction."""
    return jnp.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)


def mv(a, x):
    """a @ x over the last axes, as a broadcast product and a reduction."""
    return jnp.sum(a * x[..., None, :], axis=-1)


def dot(a, b):
    """Sum over the last axis of a * b (row-wise dot products) as a sum of k products, not a
    reduction. Outside the node scans of a vmapped batch, XLA's CPU backend hands each small
    reduction to a library kernel of its own (a quarter of a batch step's kernel time,
    measured); written as products and adds it fuses with its neighbours."""
    return sum(a[..., j] * b[..., j] for j in range(a.shape[-1]))


def mv_unrolled(a, x):
    """``mv`` written out as ``dot`` (for the vmapped batch outside the node scans)."""
    return dot(a, x[..., None, :])


__all__ = ["dot", "inv3", "mm", "mv", "mv_unrolled"]
