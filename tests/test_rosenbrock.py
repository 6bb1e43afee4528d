"""The default solver of the nonlinear model: Rodas4 (jaxstat.numerics.rosenbrock) with the
O(N) structured stage solve (jaxstat.dynamics.stage_solve.TetherStageSolve).

Checked against mathematics, not against the thesis: the order of the method and of its
dense output on an ODE with a known solution; L-stability on a stiff linear problem; the
structured Jacobian blocks and the structured solve against jax.jacfwd of the right-hand
side and a dense solve (to rounding). The thesis's numbers with this solver are checked in
test_dynamics.py (it is the default); a failing batch member and the gradients through a
Rodas4 solve against central finite differences in test_dynamics_batch.py.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstat import dynamics as dyn
from jaxstat.dynamics import TetherStageSolve
from jaxstat.numerics import DenseStageSolve, Rodas4


def _riccati(t, y, args):
    return -t * y * y  # y(0) = 1: y = 2 / (2 + t^2)


def _errors(n):
    """Global error at t = 2 and the dense-output error inside a step, n constant steps."""
    t_mid = 1.0 + 1.0 / (3 * n)
    sol = diffrax.diffeqsolve(diffrax.ODETerm(_riccati), Rodas4(), 0.0, 2.0, 2.0 / n, jnp.array([1.0]),
                              stepsize_controller=diffrax.ConstantStepSize(),
                              saveat=diffrax.SaveAt(ts=jnp.array([t_mid, 2.0])), throw=False)
    assert sol.result == diffrax.RESULTS.successful  # checked here: throw=True is a host callback, never cached
    exact = 2.0 / (2.0 + np.array([t_mid, 2.0]) ** 2)
    err = np.abs(np.asarray(sol.ys[:, 0]) - exact)
    return err[1], err[0]


def test_rodas4_order_4_and_dense_output():
    """Halving the step divides the global error by ~16 (order 4) and the dense-output error
    by at least 8 (its local order is 3; here it converges like the step's error)."""
    e = [_errors(n) for n in (20, 40, 80)]
    for (g1, d1), (g2, d2) in zip(e, e[1:]):
        assert 12.0 < g1 / g2 < 20.0, (g1, g2)
        assert d1 / d2 > 8.0, (d1, d2)


def test_rodas4_stiff_linear_problem_is_l_stable():
    """y' = -1e6 (y - cos t) with h = 0.1 (h lambda = -1e5): no blow-up, the solution tracks
    cos t to the method's stiff accuracy (an explicit method would explode)."""
    f = lambda t, y, args: -1e6 * (y - jnp.cos(t))  # noqa: E731
    sol = diffrax.diffeqsolve(diffrax.ODETerm(f), Rodas4(), 0.0, 2.0, 0.1, jnp.array([1.0]),
                              stepsize_controller=diffrax.ConstantStepSize(), saveat=diffrax.SaveAt(t1=True))
    assert abs(float(sol.ys[0, 0]) - np.cos(2.0)) < 1e-5


@pytest.fixture(scope="module")
def gust_state(test_aerostat):
    """(model, wind, state) at N = 5 in the middle of a 10 m/s gust, perturbed so that no
    block is degenerate."""
    model = dyn.make_model(test_aerostat, nodes=5)
    wind = dyn.thesis_wind("thesis-sim4", 10.0)
    traj = dyn.simulate(model, wind, duration=190.0, save_every=10.0, rtol=1e-6, atol=1e-6)
    y = traj.ys[-1] + 0.01 * jax.random.normal(jax.random.PRNGKey(0), traj.ys[-1].shape)
    return model, wind, y


@pytest.mark.parametrize("batched", [False, True])
def test_structured_jacobian_blocks_equal_jacfwd_of_the_rhs(gust_state, batched):
    model, wind, y = gust_state
    t = 190.0
    J = np.asarray(eqx.filter_jit(lambda m, z: jax.jacfwd(lambda q: m.rhs(t, q, wind))(z))(model, y))
    blocks = eqx.filter_jit(lambda m, z: TetherStageSolve(m, batched=batched).jacobian_blocks(t, z, wind))(model, y)
    Jx, Jv, J_ee, J_ex, J_ev, J_ve = jax.tree.map(np.asarray, blocks)
    n = model.nodes - 1
    tol = 1e-9 * np.abs(J).max()
    rebuilt = np.zeros_like(J)
    for k in range(n):
        rebuilt[6 * k + 3:6 * k + 6, 6 * k:6 * k + 3] = np.eye(3)  # position rate = velocity
        for j, other in enumerate((k - 1, k, k + 1)):
            if 0 <= other < n:
                rebuilt[6 * k:6 * k + 3, 6 * other + 3:6 * other + 6] = Jx[j, k]
                rebuilt[6 * k:6 * k + 3, 6 * other:6 * other + 3] = Jv[j, k]
    top = 6 * (n - 1)
    rebuilt[top:top + 3, 6 * n:] = J_ve
    rebuilt[6 * n:, 6 * n:] = J_ee
    rebuilt[6 * n:, top + 3:top + 6] = J_ex
    rebuilt[6 * n:, top:top + 3] = J_ev
    np.testing.assert_allclose(rebuilt, J, rtol=0, atol=tol)  # every other entry of J is zero


@pytest.mark.parametrize("nodes", [2, 3, 6])
def test_structured_solve_equals_dense_solve(test_aerostat, nodes):
    model = dyn.make_model(test_aerostat, nodes=nodes)
    y = dyn.initial_state(model) + 0.05 * jax.random.normal(jax.random.PRNGKey(nodes), (dyn.state_size(nodes),))
    wind = dyn.thesis_wind("thesis-sim1")
    b = jax.random.normal(jax.random.PRNGKey(1), y.shape)

    @eqx.filter_jit
    def both(m, c):
        vf = lambda t, z, args: m.rhs(t, z, args)  # noqa: E731
        ds = DenseStageSolve()
        dense = ds.solve(ds.factor(vf, 20.0, y, wind, c), b)
        variants = (TetherStageSolve(m),) + ((TetherStageSolve(m, batched=True),) if nodes == 3 else ())
        structured = [ts.solve(ts.factor(vf, 20.0, y, wind, c), b) for ts in variants]
        return structured, dense

    for c in (0.01, 0.5, 3.0):
        xs, x_d = both(model, jnp.asarray(c))
        for x_s in xs:  # one run's way (and at N = 3 a batch's)
            assert float(jnp.max(jnp.abs(x_s - x_d)) / jnp.max(jnp.abs(x_d))) < 1e-12
