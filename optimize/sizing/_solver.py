"""An augmented-Lagrangian solver (Powell-Hestenes-Rockafellar) for

    minimise f(x) / f_ref  subject to  g(x) >= 0,  lower <= x <= upper,

with x scaled to the unit box u and every constraint of ``SizingProblem.constraint_vector``
already of order one. The augmented Lagrangian

    L_A(u; lam, mu) = f / f_ref + sum_i (max(0, lam_i - mu g_i)^2 - lam_i^2) / (2 mu)

is minimised over the box by a projected Newton method whose Hessian is the Gauss-Newton
matrix of the penalty, mu J_A^T J_A over the entries with lam_i - mu g_i > 0, plus a damped
BFGS estimate of the Lagrangian's own curvature (Powell's damping), with an Armijo search
along the projected path; then lam <- max(0, lam - mu g), and mu grows tenfold (up to MU_MAX)
while the violation is above the tolerance and did not fall by 4.

Chosen by measurement (the issue's "choose by measurement"): projected L-BFGS on L_A
(``optax.scale_by_lbfgs`` directions, the first version of this module) did not converge on the
eight-variable sizing of the test aerostat: after 320 inner steps the Lagrangian's projected
gradient was still ~1 (in units of the scaled objective per unit box), because L_A is only
C^1 where an entry crosses lam_i = mu g_i and its curvature pairs mix the penalty's stiff
directions with the objective's flat ones. The Gauss-Newton Hessian gives the stiff part
exactly, so the inner problem converges in a few steps.

Derivatives are forward mode (``jax.jacfwd`` of (f, g): eight design variables against
dozens of constraint entries, each through an implicit trim). Values, the Jacobian and every
measure of the report come from ONE compiled function (``_evaluate``), traced once per
problem structure; the line search, the multiplier updates, the KKT test and the final
report all reuse it.

Convergence (``converged``), checked at the returned design: the largest violation
max(-g) <= ``feas_tol``, the projected gradient of the Lagrangian f/f_ref - lam . g with the
updated multipliers <= ``gtol``, and complementarity max(lam_i g_i) <= ``feas_tol``.
Otherwise ``converged`` is False and the caller must not present the design as sized.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxstat.cache import LOOP_EMITTERS, cached
from jaxstat.errors import InputError

from ._problem import SizingProblem, flatten

MU_MAX = 1e6
"""The largest penalty (the Gauss-Newton Hessian keeps the inner problem well conditioned)."""


def _values(problem: SizingProblem, u):
    measured = problem.measures(problem.from_unit(u))
    f = measured[0]["objective"]
    g = flatten(problem.constraints_of(measured[0]))
    return (f, g), measured


@eqx.debug.assert_max_traces(max_traces=None)  # counts the traces; no limit
def _evaluate_body(problem: SizingProblem, u):
    """(f, g, df/du, dg/du, measures) at the unit-box design u, in one compiled call."""
    (df, dg), ((f, g), measured) = jax.jacfwd(lambda w: (lambda r: (r[0], r))(_values(problem, w)),
                                              has_aux=True)(u)
    return f, g, df, dg, measured


# forward-mode derivatives through implicit trims: nothing is recomputed (jaxstat.cache.LOOP_EMITTERS);
# a stored entry, so that a warm run loads it instead of tracing it again
_evaluate = cached(_evaluate_body, name="sizing_evaluation", notice="the sizing evaluation",
                   compiler_options=LOOP_EMITTERS)


def step_trace_count():
    """How many times the solver's compiled evaluation has been traced in this process."""
    return eqx.debug.get_num_traces(_evaluate_body)


class _Point:
    """One evaluated design (host arrays) and its augmented Lagrangian."""

    def __init__(self, problem, u, f_ref):
        f, g, df, dg, measured = jax.device_get(_evaluate(problem, jnp.asarray(u)))
        self.u, self.f, self.g, self.df, self.J, self.measured = u, float(f), np.asarray(g), np.asarray(df), \
            np.asarray(dg), measured
        self.f_ref = f_ref

    def augmented(self, lam, mu):
        """(L_A, its gradient, the effective multipliers max(0, lam - mu g))."""
        eff = np.maximum(0.0, lam - mu * self.g)
        value = self.f / self.f_ref + float(np.sum(eff**2 - lam**2)) / (2.0 * mu)
        grad = self.df / self.f_ref - self.J.T @ eff
        return value, grad, eff

    def lagrangian_gradient(self, lam):
        return self.df / self.f_ref - self.J.T @ lam


def _projected_gradient_norm(u, grad):
    return float(np.linalg.norm(np.clip(u - grad, 0.0, 1.0) - u))


def _minimise(problem, p: _Point, lam, mu, B, *, max_inner, gtol):
    """Projected Gauss-Newton/BFGS on L_A(.; lam, mu) from p; returns (point, B, steps)."""
    steps = 0
    for _ in range(max_inner):
        value, grad, eff = p.augmented(lam, mu)
        if _projected_gradient_norm(p.u, grad) <= gtol:
            break
        free = ~(((p.u <= 0.0) & (grad > 0.0)) | ((p.u >= 1.0) & (grad < 0.0)))
        JA = p.J[eff > 0.0]
        H = B + mu * JA.T @ JA
        d = np.zeros_like(p.u)
        if np.any(free):
            Hf = H[np.ix_(free, free)]
            try:
                d[free] = -np.linalg.solve(Hf, grad[free])
            except np.linalg.LinAlgError:
                d[free] = -grad[free]
        if not float(grad @ d) < 0.0:
            d = -np.where(free, grad, 0.0)
        t, new = 1.0, None
        for _ in range(40):
            trial = np.clip(p.u + t * d, 0.0, 1.0)
            q = _Point(problem, trial, p.f_ref)
            v_t = q.augmented(lam, mu)[0]
            if np.isfinite(v_t) and v_t <= value + 1e-4 * float(grad @ (trial - p.u)):
                new = q
                break
            t *= 0.5
        if new is None:
            break
        # damped BFGS (Powell) on the Lagrangian's curvature at the effective multipliers
        s = new.u - p.u
        y = new.lagrangian_gradient(eff) - p.lagrangian_gradient(eff)
        Bs = B @ s
        sBs = float(s @ Bs)
        if sBs > 1e-16:
            sy = float(s @ y)
            theta = 1.0 if sy >= 0.2 * sBs else 0.8 * sBs / (sBs - sy)
            r = theta * y + (1.0 - theta) * Bs
            B = B - np.outer(Bs, Bs) / sBs + np.outer(r, r) / float(s @ r)
        p = new
        steps += 1
    return p, B, steps


@dataclasses.dataclass
class SizingSolution:
    """The result of ``size``. x, x0: final and starting designs (physical units, in the
    order of ``names``); objective: its value there (m^3, kg or m^2); multipliers: one per
    entry of ``constraint_vector`` (>= 0; positive on an active constraint), for the scaled
    objective f / f_ref; f_ref: the objective's scale (its value at the start); constraints:
    the scaled g there; max_violation: max(-g, 0); kkt: the projected-gradient norm of the
    Lagrangian; converged: see the module docstring; iterations: inner Newton steps in all;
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


def size(problem: SizingProblem, x0=None, *, max_outer=30, max_inner=30, gtol=1e-5, feas_tol=1e-5, mu0=10.0,
         curvature=1e-2) -> SizingSolution:
    """Solve the sizing problem from x0 (physical units; default the design's values,
    projected into the bounds) by the augmented Lagrangian of the module docstring.
    curvature: the BFGS estimate's starting scale (identity times it)."""
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    x0 = problem.start() if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != lo.shape or not np.all(np.isfinite(x0)):
        raise InputError("x0", f"need {lo.size} finite values ({', '.join(problem.names)}), got {x0.tolist()}")
    x0 = np.clip(x0, lo, hi)
    for name, value in (("max_outer", max_outer), ("max_inner", max_inner)):
        if not (isinstance(value, int) and value >= 1):
            raise InputError(name, f"{value!r}: need an integer >= 1")
    p = _Point(problem, (x0 - lo) / (hi - lo), 1.0)
    p.f_ref = abs(p.f)
    lam, mu = np.zeros(p.g.size), float(mu0)
    B = curvature * np.eye(lo.size)
    history, iterations, converged, kkt = [], 0, False, np.inf
    prev_violation = np.inf
    outer = 0
    for outer in range(1, max_outer + 1):
        p, B, steps = _minimise(problem, p, lam, mu, B, max_inner=max_inner, gtol=gtol)
        iterations += steps
        lam = np.maximum(0.0, lam - mu * p.g)
        violation = float(np.max(np.maximum(-p.g, 0.0)))
        complementarity = float(np.max(lam * np.maximum(p.g, 0.0)))
        kkt = _projected_gradient_norm(p.u, p.lagrangian_gradient(lam))
        history.append({"objective": p.f, "max_violation": violation, "kkt": kkt,
                        "complementarity": complementarity, "mu": mu, "inner_steps": steps})
        if violation <= feas_tol and complementarity <= feas_tol and kkt <= gtol:
            converged = True
            break
        if violation > feas_tol and violation > 0.25 * prev_violation:
            mu = min(mu * 10.0, MU_MAX)
        prev_violation = violation
    return SizingSolution(names=problem.names, x=np.asarray(problem.from_unit(jnp.asarray(p.u))), x0=x0,
                          objective=p.f, multipliers=lam, f_ref=p.f_ref, constraints=p.g,
                          max_violation=float(np.max(np.maximum(-p.g, 0.0))), kkt=kkt, converged=converged,
                          iterations=iterations, outer=outer, history=history, measured=p.measured)
