"""An augmented-Lagrangian solver (Powell-Hestenes-Rockafellar) on optax for

    minimise f(x) / f_ref  subject to  g(x) >= 0,  lower <= x <= upper,

with x scaled to the unit box and every constraint of ``SizingProblem.constraint_vector``
already of order one. The augmented Lagrangian

    L_A(u; lam, mu) = f + sum_i (max(0, lam_i - mu g_i)^2 - lam_i^2) / (2 mu)

is minimised over the box by projected L-BFGS: optax's L-BFGS direction
(``optax.scale_by_lbfgs``) from the reduced gradient (zero in the components pushing against an
active bound), an Armijo backtracking search along the projected path on the host; then
lam <- max(0, lam - mu g), and mu grows tenfold (up to MU_MAX) while the violation is above
the tolerance and did not fall by 4.

Gradients are forward mode (``jax.jacfwd``: a handful of design variables against dozens of
constraint entries, each through an implicit trim). Value, gradient and every measure of the
report come from ONE compiled function (``_evaluate``), traced once per problem structure: the
line search, the multiplier updates and the final report reuse it (lam, mu are array leaves),
so the cost of compiling the pipeline is paid once.

Convergence (``converged``), checked honestly at the returned design: the largest violation
max(-g) <= ``feas_tol``, the projected gradient of the Lagrangian with the updated multipliers
(the inner stationarity at the last inner iterate) <= ``gtol``, and complementarity
max(lam_i g_i) over satisfied constraints <= ``feas_tol``. Otherwise ``converged`` is False and the
caller must not present the design as sized.
"""

from __future__ import annotations

import dataclasses
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxstat.errors import InputError

from ._problem import SizingProblem, flatten


class _Augmented(eqx.Module):
    problem: SizingProblem
    lam: jnp.ndarray
    mu: jnp.ndarray
    f_ref: jnp.ndarray

    def value(self, u):
        """(L_A(u), (objective, scaled constraints, measures)) at the unit-box design u."""
        measured = self.problem.measures(self.problem.from_unit(u))
        f = measured[0]["objective"]
        g = flatten(self.problem.constraints_of(measured[0]))
        psi = jnp.sum(jnp.maximum(0.0, self.lam - self.mu * g) ** 2 - self.lam**2) / (2.0 * self.mu)
        return f / self.f_ref + psi, (f, g, measured)


@eqx.debug.assert_max_traces(max_traces=None)  # counts the traces; no limit
def _evaluate_body(aug: _Augmented, u):
    """Value, forward-mode gradient and what the report needs, in one compiled call (the line
    search, the multiplier update and the report all reuse it)."""
    grad, (value, aux) = jax.jacfwd(lambda w: (lambda r: (r[0], r))(aug.value(w)), has_aux=True)(u)
    return value, grad, aux[2]


_evaluate = eqx.filter_jit(_evaluate_body)


@functools.lru_cache(maxsize=None)
def _lbfgs(memory_size):
    return optax.scale_by_lbfgs(memory_size=memory_size)


@eqx.filter_jit
def _direction(opt, state, g, u):
    return opt.update(g, state, u)


def _init_state(opt, u):
    # strong dtypes: optax's initial weak scalars would trace the step a second time
    state = opt.init(u)
    return jax.tree.map(lambda a: jnp.array(a, dtype=a.dtype) if isinstance(a, jax.Array) else a, state)


def _projected_gradient_norm(u, g):
    return float(np.linalg.norm(np.clip(u - g, 0.0, 1.0) - u))


def step_trace_count():
    """How many times the solver's compiled evaluation has been traced in this process."""
    return eqx.debug.get_num_traces(_evaluate_body)


def _minimise(aug, u, value, grad, aux, *, max_inner, gtol, memory_size):
    """Projected L-BFGS on the box (optax's L-BFGS direction from the reduced gradient, an
    Armijo backtracking search along the projected path, on the host); returns
    (u, value, grad, aux, steps). Every evaluation is the one compiled ``_evaluate``."""
    opt = _lbfgs(memory_size)
    state = _init_state(opt, jnp.asarray(u))
    steps = 0
    for _ in range(max_inner):
        g = np.asarray(grad)
        if _projected_gradient_norm(u, g) <= gtol:
            break
        active = ((u <= 0.0) & (g > 0.0)) | ((u >= 1.0) & (g < 0.0))
        g_red = np.where(active, 0.0, g)
        d, state = _direction(opt, state, jnp.asarray(g_red), jnp.asarray(u))
        d = np.where(active, 0.0, np.asarray(d))
        if not float(g_red @ d) > 0.0:  # not a descent direction: restart from steepest descent
            state = _init_state(opt, jnp.asarray(u))
            d = g_red
        t, accepted = 1.0, False
        for _ in range(30):
            trial = np.clip(u - t * d, 0.0, 1.0)
            v_t, grad_t, aux_t = _evaluate(aug, jnp.asarray(trial))
            if np.isfinite(float(v_t)) and float(v_t) <= float(value) + 1e-4 * float(g @ (trial - u)):
                accepted = True
                break
            t *= 0.5
        if not accepted:
            break
        u, value, grad, aux = trial, v_t, grad_t, aux_t
        steps += 1
    return u, value, grad, aux, steps


@dataclasses.dataclass
class SizingSolution:
    """The result of ``size``. x, x0: final and starting designs (physical units, in the
    order of ``names``); objective: its value there (m^3, kg or m^2); multipliers: one per
    entry of ``constraint_vector`` (>= 0; positive on an active constraint), for the scaled
    objective f / f_ref; f_ref: the objective's scale (its value at the start); constraints:
    the scaled g there; max_violation: max(-g, 0); kkt: the projected-gradient norm of the
    Lagrangian; converged: see the module docstring; iterations: inner L-BFGS steps in all;
    outer: multiplier updates; history: per outer iteration {objective, max_violation, kkt,
    complementarity, mu, inner_steps}; measured: ``SizingProblem.measures`` at x (for the report)."""

    names: tuple
    x: np.ndarray
    x0: np.ndarray
    objective: float
    multipliers: np.ndarray
    f_ref: float
    constraints: np.ndarray
    max_violation: float
    kkt: float
    converged: bool
    iterations: int
    outer: int
    history: list
    measured: tuple = None

    def as_dict(self):
        return {n: float(self.x[i]) for i, n in enumerate(self.names)}


MU_MAX = 1e4
"""The largest penalty: a larger one kills the multipliers of the active constraints (their g is
a rounding error above zero) and makes the inner problem ill-conditioned."""


def size(problem: SizingProblem, x0=None, *, max_outer=25, max_inner=40, gtol=1e-4, feas_tol=1e-4, mu0=10.0,
         memory_size=8) -> SizingSolution:
    """Solve the sizing problem from x0 (physical units; default the design's values,
    projected into the bounds) by the augmented Lagrangian of the module docstring."""
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    x0 = problem.start() if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != lo.shape or not np.all(np.isfinite(x0)):
        raise InputError("x0", f"need {lo.size} finite values ({', '.join(problem.names)}), got {x0.tolist()}")
    x0 = np.clip(x0, lo, hi)
    for name, value in (("max_outer", max_outer), ("max_inner", max_inner)):
        if not (isinstance(value, int) and value >= 1):
            raise InputError(name, f"{value!r}: need an integer >= 1")
    u = (x0 - lo) / (hi - lo)
    n_g = int(jax.eval_shape(lambda: problem.constraint_vector(problem.from_unit(jnp.asarray(u)))).shape[0])
    lam, mu = np.zeros(n_g), float(mu0)
    aug = _Augmented(problem=problem, lam=jnp.asarray(lam), mu=jnp.asarray(mu), f_ref=jnp.asarray(1.0))
    _, _, aux = _evaluate(aug, jnp.asarray(u))
    f_ref = abs(float(aux[0]["objective"]))
    history, iterations, converged, kkt = [], 0, False, np.inf
    prev_violation = np.inf
    outer = 0
    for outer in range(1, max_outer + 1):
        aug = _Augmented(problem=problem, lam=jnp.asarray(lam), mu=jnp.asarray(mu), f_ref=jnp.asarray(f_ref))
        value, grad, aux = _evaluate(aug, jnp.asarray(u))
        u, value, grad, aux, steps = _minimise(aug, u, value, grad, aux, max_inner=max_inner, gtol=gtol,
                                               memory_size=memory_size)
        iterations += steps
        g = np.asarray(flatten(problem.constraints_of(aux[0])))
        lam_before = lam
        lam = np.maximum(0.0, lam - mu * g)
        violation = float(np.max(np.maximum(-g, 0.0)))
        complementarity = float(np.max(lam * np.maximum(g, 0.0)))
        # stationarity of the Lagrangian with the updated multipliers: the next inner problem's gradient
        aug = _Augmented(problem=problem, lam=jnp.asarray(lam), mu=jnp.asarray(mu), f_ref=jnp.asarray(f_ref))
        _, grad, aux = _evaluate(aug, jnp.asarray(u))
        kkt = _projected_gradient_norm(u, np.asarray(grad))
        history.append({"objective": float(aux[0]["objective"]), "max_violation": violation, "kkt": kkt,
                        "complementarity": complementarity, "mu": mu, "inner_steps": steps})
        if violation <= feas_tol and complementarity <= feas_tol and kkt <= gtol:
            converged = True
            break
        if steps == 0 and violation <= prev_violation and np.allclose(lam, lam_before):
            break  # stalled: no descent step and nothing changed
        if violation > feas_tol and violation > 0.25 * prev_violation:
            mu = min(mu * 10.0, MU_MAX)
        prev_violation = violation
    g = np.asarray(flatten(problem.constraints_of(aux[0])))
    return SizingSolution(names=problem.names, x=np.asarray(problem.from_unit(jnp.asarray(u))), x0=x0,
                          objective=float(aux[0]["objective"]), multipliers=lam, f_ref=f_ref, constraints=g,
                          max_violation=float(np.max(np.maximum(-g, 0.0))), kkt=kkt, converged=converged,
                          iterations=iterations, outer=outer, history=history, measured=jax.device_get(aux))
