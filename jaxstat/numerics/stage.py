"""The linear solve of a Rosenbrock stage, as a protocol (``jaxstat.numerics.Rodas4`` calls it).

It is defined apart from the solver so that a problem's own stage solve (the chapter-5 model's
``jaxstat.dynamics.TetherStageSolve``) can be imported without diffrax.
"""

from __future__ import annotations

import equinox as eqx


class AbstractStageSolve(eqx.Module):
    """Factorise (I - c J) with J = df/dy at (t, y) once per step; solve with it per stage.

    ``factor(vf, t, y, args, c)`` returns a state for the matrix (I - c J(t, y)) of the vector
    field ``vf``; ``solve(state, b)`` applies its inverse to b."""

    def factor(self, vf, t, y, args, c):
        raise NotImplementedError

    def solve(self, state, b):
        raise NotImplementedError


__all__ = ["AbstractStageSolve"]
