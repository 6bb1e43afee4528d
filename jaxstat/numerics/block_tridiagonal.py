"""A lineax solver for bordered block-tridiagonal operators: it extracts the blocks from an
operator and factorises with ``jaxstat.numerics.bordered`` (where the matrix's layout is
described).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx

from ..errors import InputError
from .bordered import factor_bordered, solve_bordered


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


__all__ = ["BlockTridiagonal"]
