"""Bordered block-tridiagonal linear systems: the generic block factorisation and solve, and
a lineax solver that extracts the blocks from an operator.

The matrix is

    A = [[T, R], [S, E]]

with T block tridiagonal (n diagonal blocks of size m x m: ``diag[k]`` = T[k, k],
``lower[k]`` = T[k, k - 1], ``upper[k]`` = T[k, k + 1]) and a border of size p that couples
only to the last block: ``right`` (m, p) = A[last block, border], ``bottom`` (p, m) =
A[border, last block], ``corner`` (p, p) = A[border, border]. ``factor_bordered`` runs the block
Thomas algorithm (block Gaussian elimination without pivoting between blocks: for block
diagonally dominant T) and inverts the p x p Schur complement of the border; O(n) work and
memory instead of O((n m)^3). The block inverse and the small products are arguments, so a
caller may pass elementwise forms that XLA fuses into the scans (``smallmat.inv3``, ``mm``,
``mv``); the defaults are ``jnp.linalg.inv`` (partial pivoting) and ``jnp.matmul``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
from jax import lax

from ..errors import InputError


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
                           schur_inv=jnp.linalg.inv(schur))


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


class BlockTridiagonal(lx.AbstractLinearSolver):
    """A lineax linear solver for bordered block-tridiagonal operators (module docstring):
    ``blocks`` diagonal blocks of size ``block_size``, then a border of size ``border``
    coupled to the last block only; the vectors are flat, block by block, the border last.

    ``init`` extracts the blocks with 3 block_size + border matrix-vector products whatever
    the number of blocks is (the block columns coloured by k mod 3, plus the border's
    columns) instead of materialising the dense matrix, and factorises by
    ``factor_bordered`` (the pivots and the Schur complement inverted with partial
    pivoting).
    """

    blocks: int = eqx.field(static=True)
    block_size: int = eqx.field(static=True)
    border: int = eqx.field(static=True)

    def _blocks(self, operator):
        n, m, p = self.blocks, self.block_size, self.border
        size = m * n + p
        eye = jnp.eye(m)
        seeds = []
        for c in range(3):
            mask = (jnp.arange(n) % 3 == c).astype(float)
            for i in range(m):
                node_part = (mask[:, None] * eye[i][None, :]).reshape(-1)
                seeds.append(jnp.concatenate([node_part, jnp.zeros(p)]))
        for i in range(p):
            seeds.append(jnp.zeros(size).at[m * n + i].set(1.0))
        seeds = jnp.stack(seeds)
        cols = jax.vmap(operator.mv)(seeds)  # (3 m + p, size): A @ seed
        block_cols = cols[:3 * m].reshape(3, m, size)  # [colour, component, row]
        border_cols = cols[3 * m:]  # [border component, row]
        rows = block_cols[:, :, :m * n].reshape(3, m, n, m)
        # block[k, j] = A[rows of block k, cols of block j] for j of colour j % 3: rows[j % 3, :, k, :].T
        k = jnp.arange(n)
        diag = jnp.transpose(rows[k % 3, :, k, :], (0, 2, 1))  # (n, m, m)
        lower = jnp.transpose(rows[(k[1:] - 1) % 3, :, k[1:], :], (0, 2, 1))  # A[k, k-1], k = 1..n-1
        upper = jnp.transpose(rows[(k[:-1] + 1) % 3, :, k[:-1], :], (0, 2, 1))  # A[k, k+1], k = 0..n-2
        last = (n - 1) % 3
        bottom = block_cols[last, :, m * n:].T  # (p, m) A[border, last block]
        right = border_cols[:, m * (n - 1):m * n].T  # (m, p) A[last block, border]
        corner = border_cols[:, m * n:].T  # (p, p)
        return diag, lower, upper, right, bottom, corner

    @staticmethod
    def _factor(blocks):
        diag, lower, upper, right, bottom, corner = blocks
        pad = jnp.zeros((1,) + diag.shape[1:], diag.dtype)
        return factor_bordered(diag, jnp.concatenate([pad, lower]), jnp.concatenate([upper, pad]), right, bottom,
                               corner)

    def init(self, operator, options):
        del options
        if self.blocks < 1:
            raise InputError("blocks", f"must be >= 1, got {self.blocks}")
        blocks = self._blocks(operator)
        return blocks, self._factor(blocks)

    def compute(self, state, vector, options):
        del options
        _, factors = state
        n, m = self.blocks, self.block_size
        xs, x_border = solve_bordered(factors, vector[:m * n].reshape(n, m), vector[m * n:])
        solution = jnp.concatenate([xs.reshape(-1), x_border])
        ok = jnp.all(jnp.isfinite(solution))
        return solution, lx.RESULTS.where(ok, lx.RESULTS.successful, lx.RESULTS.singular), {}

    def transpose(self, state, options):
        (diag, lower, upper, right, bottom, corner), _ = state
        t = lambda a: jnp.swapaxes(a, -1, -2)  # noqa: E731
        blocks = (t(diag), t(upper), t(lower), t(bottom), t(right), t(corner))
        return (blocks, self._factor(blocks)), options

    def conj(self, state, options):
        return state, options

    def assume_full_rank(self):
        return True


__all__ = ["BlockTridiagonal", "BorderedFactors", "factor_bordered", "solve_bordered"]
