"""Rodas4: a linearly implicit (Rosenbrock) solver for diffrax, with a pluggable linear solve.

For stiff systems (the tethered aerostat's, chapter 5), an ESDIRK solver (diffrax's Kvaerno family) solves
a nonlinear system at every stage by Newton iterations; under ``vmap`` its per-stage
``cond``s (converged? recompute the Jacobian?) become ``select``s that every batch member
pays for. A Rosenbrock method needs no iteration: one Jacobian J and one factorisation of
(I - h gamma J) per step, then one linear solve per stage. Its work per step is fixed, which
suits ``jit``, ``vmap`` and reverse-mode differentiation alike.

The method is RODAS (Rodas4) of Hairer & Wanner, *Solving Ordinary Differential Equations
II*, 2nd ed. (1996), section IV.7, in the transformed variables of their code ``rodas.f``:
6 stages, order 4, an embedded order-3 solution for the error estimate, stiffly accurate and
L-stable, with a dense output of order 3. For non-autonomous f the stages carry h d_i df/dt
(one forward-mode derivative in t per step). Stage i solves

    (I / (h gamma) - J) k_i = f(t0 + c_i h, y0 + sum_j a_ij k_j) + sum_j (C_ij / h) k_j + h d_i f_t,

y1 = y0 + sum_j a_6j k_j + k_6 and the error estimate is k_6. Stage 1 uses f(t0, y0) from the
derivative in t; stages 2-6 run in one ``lax.fori_loop`` over the rows of the tableau, so the
right-hand side and the stage solve appear once in the compiled step, not five times (issue 14:
a sixth of the stage code to trace and compile; the same numbers to rounding,
tests/test_dynamics_compile.py).

The linear solve is a small protocol (``AbstractStageSolve``): ``factor(vf, t, y, args, c)``
returns a state for the matrix (I - c J(t, y)), ``solve(state, b)`` applies its inverse.
``DenseStageSolve`` materialises J with ``jax.jacfwd``; a problem may bring its own structured
solve (the chapter-5 model's is ``jaxstat.dynamics.TetherStageSolve``).
"""

from __future__ import annotations

from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .stage import AbstractStageSolve

# Hairer & Wanner's RODAS coefficients (rodas.f, METH = 1), transformed form.
GAMMA = 0.25
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0],
    [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0],
])
_C = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
    [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616, 0.0],
    [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054],
])
_c = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
_d = np.array([0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0])
# Dense output: y(s) = (1 - s) y0 + s (y1 + (1 - s) (h1 + s h2)), h_i = sum_j H_ij k_j.
_H = np.array([
    [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662, 0.0],
    [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872, 0.0],
])


_A_FULL = np.concatenate([_A, np.zeros((6, 1))], axis=1)  # (6, 6): stage i's row, zero from column i
_C_FULL = np.concatenate([_C, np.zeros((6, 1))], axis=1)


def _combine(coeffs, ks):
    """sum_j coeffs[j] ks[j] (coeffs (6,) numpy, ks (6, n)): one fused product and reduction."""
    return jnp.sum(jnp.asarray(coeffs)[:, None] * ks, axis=0)


class DenseStageSolve(AbstractStageSolve):
    """J materialised by ``jax.jacfwd`` and LU-factorised: O(n^3), for any vector field."""

    def factor(self, vf, t, y, args, c):
        J = jax.jacfwd(lambda z: vf(t, z, args))(y)
        return jax.scipy.linalg.lu_factor(jnp.eye(y.size) - c * J)

    def solve(self, state, b):
        return jax.scipy.linalg.lu_solve(state, b)


class RodasInterpolation(diffrax.AbstractLocalInterpolation):
    """Rodas4's order-3 dense output over one step [t0, t1]."""

    t0: jnp.ndarray
    t1: jnp.ndarray
    y0: jnp.ndarray
    y1: jnp.ndarray
    h1: jnp.ndarray
    h2: jnp.ndarray

    def evaluate(self, t0, t1=None, left=True):
        del left
        if t1 is not None:
            return self.evaluate(t1) - self.evaluate(t0)
        s = (t0 - self.t0) / (self.t1 - self.t0)
        return (1 - s) * self.y0 + s * (self.y1 + (1 - s) * (self.h1 + s * self.h2))


class Rodas4(diffrax.AbstractAdaptiveSolver):
    """Hairer & Wanner's RODAS (order 4(3), L-stable) for ODEs y' = f(t, y) given as one
    ``diffrax.ODETerm``. stage_solve: the linear solve of (I - h gamma J) (default
    ``DenseStageSolve``). Use with ``diffrax.PIDController``."""

    stage_solve: AbstractStageSolve = eqx.field(default_factory=DenseStageSolve)

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar = RodasInterpolation

    def order(self, terms):
        return 4

    def error_order(self, terms):
        return 4  # the embedded solution is order 3: its local error is O(h^4)

    def init(self, terms, t0, t1, y0, args):
        return None

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        del solver_state, made_jump
        y1, y_error, dense_info = _step(self.stage_solve, terms, t0, t1, y0, args)
        return y1, y_error, dense_info, None, diffrax.RESULTS.successful


@eqx.filter_jit
def _step(stage_solve, terms, t0, t1, y0, args):
    """One Rodas4 step: (y1, error estimate, dense-output coefficients). Its own jitted function:
    diffrax traces a solver's step three times while it builds its loop (twice to learn the
    shapes of its state, once for the loop body), and a reverse-mode gradient transforms the
    loop body again; every trace with the same shapes reuses this one traced step."""
    h = t1 - t0
    c = GAMMA * h
    vf = terms.vf
    f0, f_t = jax.jvp(lambda t: vf(t, y0, args), (t0,), (jnp.ones_like(t0),))
    lin = stage_solve.factor(vf, t0, y0, args, c)
    A, C, cs, ds = (jnp.asarray(x) for x in (_A_FULL, _C_FULL, _c, _d))

    # (I / c - J) k_i = rhs_i  <=>  (I - c J) k_i = c rhs_i. Stages 1..5 run in one loop over
    # the tableau (their right-hand side, coupling and stage solve appear once in the
    # program: a sixth of the code of the unrolled stages to trace and compile).
    ks = jnp.zeros((6,) + y0.shape, y0.dtype).at[0].set(stage_solve.solve(lin, c * (f0 + (_d[0] * h) * f_t)))

    def stage(i, ks):
        fi = vf(t0 + cs[i] * h, y0 + _combine(A[i], ks), args)
        rhs = fi + _combine(C[i], ks) / h + (ds[i] * h) * f_t
        return ks.at[i].set(stage_solve.solve(lin, c * rhs))

    ks = jax.lax.fori_loop(1, 6, stage, ks)
    y1 = y0 + _combine(_A_FULL[5], ks) + ks[5]
    dense_info = dict(y0=y0, y1=y1, h1=_combine(_H[0], ks), h2=_combine(_H[1], ks))
    # A non-finite step (a singular matrix, an overflow) is rejected like a failed Newton
    # iteration of the implicit RK solvers: an infinite error estimate shrinks the step.
    y_error = jnp.where(jnp.all(jnp.isfinite(y1)), ks[5], jnp.inf)
    return y1, y_error, dense_info


__all__ = ["AbstractStageSolve", "DenseStageSolve", "Rodas4", "RodasInterpolation"]
