"""Bounded gradient-based solvers on optax: Adam with a box projection, and L-BFGS.

The solvers work in the unit box u in [0, 1]^n (u = (x - low) / (high - low)), so one
learning rate and one tolerance fit variables of any unit. One ``eqx.filter_jit`` step does
the gradient (exact, through the implicit trim), the optax update and the projection onto
the box (``optax.projections.projection_box``); a Python loop calls it and keeps the
history. A new design, target or weight does not recompile it: ``step_trace_count`` reads
equinox's trace counter of the step (``eqx.debug.assert_max_traces``).

Convergence: the norm of the projected gradient, ||P(u - g) - u|| with P the projection
onto the box, is below ``gtol`` (objective units per unit of the normalised variables);
it is the gradient norm in the interior and ignores the components that push against an
active bound.

L-BFGS (``optax.lbfgs``, zoom line search) is the default for these small smooth problems.
At an active bound it is given the reduced gradient (zero in the components pushing out of
the box) and its line search sees the objective extended flat outside the box, f(clip(u)),
so its steps stay meaningful when they are cut by the projection.
"""

from __future__ import annotations

import dataclasses
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxstat.cache import FUSION_EMITTERS, LOOP_EMITTERS, cached
from jaxstat.errors import InputError

from .problem import DesignProblem

METHODS = ("lbfgs", "adam")

def step_trace_count():
    """How many times the jitted step has been traced (compiled) in this process
    (``eqx.debug.get_num_traces``)."""
    return eqx.debug.get_num_traces(_step_body)


class Optimizer(eqx.Module):
    """The optax transformation of ``method`` and ``memory_size`` (``init``, ``update``), named
    by them: a pytree without leaves whose repr is stable across processes, so the step that
    takes it can be exported and kept (``jaxstat.cache``)."""

    method: str = eqx.field(static=True)
    memory_size: int = eqx.field(static=True)

    def init(self, params):
        return _optimizer(self.method, self.memory_size).init(params)

    def update(self, *args, **kwargs):
        return _optimizer(self.method, self.memory_size).update(*args, **kwargs)


def optimizer(method: str, memory_size: int = 10) -> Optimizer:
    """The optax transformation for ``method`` (equal arguments, equal objects: the same
    compiled step). Adam's learning rate lives in its state (``inject_hyperparams``)."""
    _optimizer(str(method), int(memory_size))  # an unknown method: InputError here
    return Optimizer(str(method), int(memory_size))


@functools.lru_cache(maxsize=None)
def _optimizer(method, memory_size):
    if method == "lbfgs":
        return optax.lbfgs(memory_size=memory_size,
                           linesearch=optax.scale_by_zoom_linesearch(
                               max_linesearch_steps=30, initial_guess_strategy="one"))
    if method == "adam":
        return optax.inject_hyperparams(optax.adam)(learning_rate=0.02)
    raise InputError("method", f"{method!r}: choose from {', '.join(METHODS)}")


def init_state(opt, u):
    """opt.init(u) with strong dtypes: optax's initial state holds weakly typed scalars that
    the first update turns strong, which would trace the step a second time."""
    state = opt.init(u)
    return jax.tree.map(lambda x: jnp.array(x, dtype=x.dtype) if isinstance(x, jax.Array) else x, state)


_init_state = cached(init_state, name="optimizer_init", compiler_options=LOOP_EMITTERS)  # on the host: one program, from the cache when warm


def _clip_box(u):
    # gradient 1 on the closed box, 0 outside (jnp.clip would give 1/2 on the boundary)
    return jnp.where(u < 0.0, 0.0, jnp.where(u > 1.0, 1.0, u))


def projected_gradient(u, g):
    """P(u - g) - u for the unit box."""
    return optax.projections.projection_box(u - g, 0.0, 1.0) - u


@eqx.debug.assert_max_traces(max_traces=None)  # counts the traces; no limit
def _step_body(problem: DesignProblem, opt, method, u, state):
    """One iteration at u (inside the box): value, gradient, projected-gradient norm and
    the next iterate, projected. method is static (a Python string)."""
    value, g = jax.value_and_grad(problem.unit_value)(u)
    pg = projected_gradient(u, g)
    pg_norm = jnp.sqrt(jnp.sum(pg**2))
    if method == "lbfgs":
        active = ((u <= 0.0) & (g > 0.0)) | ((u >= 1.0) & (g < 0.0))
        g_red = jnp.where(active, 0.0, g)
        updates, state = opt.update(g_red, state, u, value=value, grad=g_red,
                                    value_fn=lambda w: problem.unit_value(_clip_box(w)))
    else:
        updates, state = opt.update(g, state, u)
    u_next = optax.projections.projection_box(optax.apply_updates(u, updates), 0.0, 1.0)
    return u_next, state, value, g, pg_norm


# Two compilations of the one step. An objective whose reverse-mode gradient recomputes part of
# its forward pass (a user's term, unless it says otherwise) compiles with XLA:CPU's fusion
# emitters (jaxstat.cache.FUSION_EMITTERS: XLA's defaults, named so that a process's XLA_FLAGS
# cannot change them), whose recomputation rounds like the forward pass (docs/findings.md); the
# others (trim, stability, blow-by, the gust run with every step checkpointed: Newton solves
# differentiated implicitly, scans, eigenvalues) compile with jaxstat.cache.LOOP_EMITTERS, faster.
# {objective recomputes: (entry, its compiler options)}: the one place the choice is made
_STEPS = {
    True: (cached(_step_body, name="optimizer_step", notice="the optimiser step", compiler_options=FUSION_EMITTERS),
           FUSION_EMITTERS),
    False: (cached(_step_body, name="optimizer_step_loop_emitters", notice="the optimiser step",
                   compiler_options=LOOP_EMITTERS), LOOP_EMITTERS),
}


def step_compiler_options(problem: DesignProblem) -> dict:
    """The XLA options the optimiser's step for ``problem`` compiles with: FUSION_EMITTERS
    where its objective recomputes in reverse mode (``AbstractTerm.recomputes``), else
    LOOP_EMITTERS."""
    return dict(_STEPS[bool(problem.objective.recomputes)][1])


def _step(problem: DesignProblem, opt, method, u, state):
    """One iteration (``_step_body``), by the entry compiled with ``step_compiler_options``."""
    entry, _ = _STEPS[bool(problem.objective.recomputes)]
    return entry(problem, opt, method, u, state)


@dataclasses.dataclass
class Solution:
    """The result of ``solve``. x, x0: final and starting designs (physical units);
    value, initial_value: the objective there; iterations: updates applied; converged:
    projected-gradient norm below gtol; history: per iterate (start included) the design
    ``x`` (k+1, n), ``objective`` (k+1,) and ``projected_gradient_norm`` (k+1,)."""

    names: tuple
    x: np.ndarray
    x0: np.ndarray
    value: float
    initial_value: float
    iterations: int
    converged: bool
    projected_gradient_norm: float
    history: dict

    def as_dict(self):
        return {n: float(self.x[i]) for i, n in enumerate(self.names)}


def solve(problem: DesignProblem, x0, *, method="lbfgs", learning_rate=0.02, max_steps=200, gtol=1e-6,
          memory_size=10) -> Solution:
    """Minimise ``problem`` over its box from x0 (physical units, inside the bounds; see
    ``optimize.problem.project_start``).

    method: "lbfgs" (default) or "adam" (``learning_rate`` in unit-box units per step);
    max_steps: updates at most; gtol: projected-gradient norm for convergence.
    """
    if method not in METHODS:
        raise InputError("method", f"{method!r}: choose from {', '.join(METHODS)}")
    x0 = np.asarray(x0, dtype=float)
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    if np.any(x0 < lo) or np.any(x0 > hi):
        raise InputError("x0", "outside the bounds: project it first (optimize.problem.project_start)")
    opt = optimizer(method, memory_size)
    u = jax.device_put((x0 - lo) / (hi - lo))  # a numpy start, moved without a compiled copy
    state = _init_state(opt, u)
    if method == "adam":
        state.hyperparams["learning_rate"] = jnp.asarray(learning_rate, dtype=float)
    xs, values, pgs = [], [], []
    converged = False
    for k in range(max_steps + 1):
        u_next, state, value, _, pg_norm = _step(problem, opt, method, u, state)
        value, pg_norm = float(value), float(pg_norm)
        xs.append(np.asarray(problem.from_unit(u)))
        values.append(value)
        pgs.append(pg_norm)
        if pg_norm <= gtol:
            converged = True
            break
        if k == max_steps or not np.isfinite(value):
            break
        u = u_next
    history = {"x": np.array(xs), "objective": np.array(values), "projected_gradient_norm": np.array(pgs)}
    return Solution(names=problem.names, x=xs[-1], x0=x0, value=values[-1], initial_value=values[0],
                    iterations=len(values) - 1, converged=converged, projected_gradient_norm=pgs[-1],
                    history=history)
