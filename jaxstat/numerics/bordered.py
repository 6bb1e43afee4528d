"""Bordered block-tridiagonal linear systems: the generic block factorisation and solve.

The matrix is

    A = [[T, R], [S, E]]

with T block tridiagonal (n diagonal blocks of size m x m: ``diag[k]`` = T[k, k],
``lower[k]`` = T[k, k - 1], ``upper[k]`` = T[k, k + 1]) and a border of size p that couples
only to the last block: ``right`` (m, p) = A[last block, border], ``bottom`` (p, m) =
A[border, last block], ``corner`` (p, p) = A[border, border]. ``factor_bordered`` runs the block
Thomas algorithm (block Gaussian elimination without pivoting between blocks: for block
diagonally dominant T) and inverts the p x p Schur complement of the border with partial
pivoting (``pivoted_inverse``); O(n) work and memory instead of O((n m)^3). The block inverse
and the small products are arguments, so a caller may pass elementwise forms that XLA fuses
into the scans (``smallmat.inv3``, ``mm``, ``mv``); the defaults are ``jnp.linalg.inv`` and
``jnp.matmul``.

Only jax and equinox are needed here (``block_tridiagonal.BlockTridiagonal``, the lineax solver
built on these functions, loads lineax).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax


@jax.custom_jvp
def pivoted_inverse(a):
    """The inverse of a small square matrix a (p, p) by Gauss-Jordan elimination with partial
    pivoting, in plain XLA operations.

    ``jnp.linalg.inv`` is a LAPACK call on CPU (getrf, trsm): an executable that contains one
    needs JAX's LAPACK kernels registered before it runs, which costs a process 0.1-0.25 s
    (scipy.linalg's import) on every warm start of a cached program (issue 14). A singular
    matrix gives non-finite entries, as LU does. Differentiated by its own rule
    (d(A^-1) = -A^-1 dA A^-1), not through the elimination."""
    p = a.shape[-1]
    rows = jnp.arange(p)
    aug = jnp.concatenate([a, jnp.eye(p, dtype=a.dtype)], axis=-1)

    def eliminate(k, aug):
        column = jnp.where(rows >= k, jnp.abs(aug[:, k]), -1.0)
        pivot = jnp.argmax(column)
        swapped = aug.at[k].set(aug[pivot]).at[pivot].set(aug[k])
        row = swapped[k] / swapped[k, k]
        reduced = swapped - swapped[:, k][:, None] * row[None, :]
        return reduced.at[k].set(row)

    return lax.fori_loop(0, p, eliminate, aug)[:, p:]


@pivoted_inverse.defjvp
def _pivoted_inverse_jvp(primals, tangents):
    (a,), (da,) = primals, tangents
    inv = pivoted_inverse(a)
    return inv, -inv @ da @ inv


class BorderedFactors(eqx.Module):
    """The factors of a bordered block-tridiagonal matrix (``factor_bordered``): dinvs (n, m, m)
    the inverted pivots, cs (n, m, m) dinv_k upper_k (cs[-1] is zero), lower (n, m, m) (lower[0]
    zero), c_last (m, p) dinv_last right, bottom (p, m), schur_inv (p, p) the inverse of
    corner - bottom c_last."""

    dinvs: jnp.ndarray
    cs: jnp.ndarray
    lower: jnp.ndarray
    c_last: jnp.ndarray
    bottom: jnp.ndarray
    schur_inv: jnp.ndarray


def factor_bordered(diag, lower, upper, right, bottom, corner, *, inv=jnp.linalg.inv, mm=jnp.matmul, unroll=1):
    """Factorise the bordered block-tridiagonal matrix (module docstring). diag, lower, upper:
    (n, m, m); lower[0] and upper[n - 1] are not part of the matrix and are ignored. right
    (m, p), bottom (p, m), corner (p, p). inv: the m x m block inverse; mm: the m x m product
    (also of a block and ``right``); unroll: of the scan over the blocks."""
    m = diag.shape[-1]
    lower = lower.at[0].set(0.0)
    upper = upper.at[-1].set(0.0)

    def fwd(c_prev, x):
        d, lo, up = x
        dinv = inv(d - mm(lo, c_prev))
        ck = mm(dinv, up)
        return ck, (dinv, ck)

    _, (dinvs, cs) = lax.scan(fwd, jnp.zeros((m, m), diag.dtype), (diag, lower, upper), unroll=unroll)
    c_last = mm(dinvs[-1], right)
    schur = corner - bottom @ c_last
    return BorderedFactors(dinvs=dinvs, cs=cs, lower=lower, c_last=c_last, bottom=bottom,
                           schur_inv=pivoted_inverse(schur))


def solve_bordered(factors: BorderedFactors, b, b_border, *, mv=jnp.matmul, border_mv=jnp.matmul, unroll=1):
    """(x (n, m), x_border (p,)) solving A [x; x_border] = [b; b_border] with the factors of A.
    mv: the m x m block times a vector (in the scans); border_mv: the products with the
    border's blocks (outside the scans)."""
    f = factors
    m = b.shape[-1]

    def fwd(g_prev, x):
        dinv, lo, rk = x
        g = mv(dinv, rk - mv(lo, g_prev))
        return g, g

    _, g = lax.scan(fwd, jnp.zeros(m, b.dtype), (f.dinvs, f.lower, b), unroll=unroll)
    x_border = border_mv(f.schur_inv, b_border - border_mv(f.bottom, g[-1]))
    x_last = g[-1] - border_mv(f.c_last, x_border)

    def bwd(x_next, x):
        gk, ck = x
        xk = gk - mv(ck, x_next)
        return xk, xk

    _, xs = lax.scan(bwd, x_last, (g[:-1], f.cs[:-1]), reverse=True, unroll=unroll)
    return jnp.concatenate([xs, x_last[None]]), x_border


__all__ = ["BorderedFactors", "factor_bordered", "pivoted_inverse", "solve_bordered"]
