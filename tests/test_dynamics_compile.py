"""What the nonlinear solve compiles to (issue 14): no host callback in the executable (so JAX's
persistent compilation cache and ``jax.export`` can keep it), the right-hand side traced once
per solve, and the restructured Rodas4 (stages 1-5 in one loop, the right-hand side and the
tether factorisation as jitted functions) computing the same numbers as the unrolled method.

Checked against the method, not the thesis: one Rodas4 step against the unrolled stages of
Hairer & Wanner's RODAS written out here, and a short run of simulation 1 against the same
solve with that unrolled solver and a plain (unjitted) right-hand side.
"""

from __future__ import annotations

import collections

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest

import jaxstat
from jaxstat import dynamics as dyn
from jaxstat.dynamics import integrate, stage_solve
from jaxstat.dynamics import model as model_mod
from jaxstat.numerics import Rodas4, rosenbrock

NODES = 3
DURATION = 20.0  # s: the wind's ramp (0-10 s) and the first swing after it


@pytest.fixture(scope="module")
def case():
    vehicle = jaxstat.load_vehicle("test-aerostat")
    model = dyn.make_model(vehicle, nodes=NODES, tether_unit_mass=0.294)
    wind = dyn.scenario_wind("thesis-sim1")
    ts = jnp.asarray(integrate.save_times(DURATION, 0.5))
    return model, wind, dyn.initial_state(model), ts


_LOWERED = {}


def _lowered_text(case, **config):
    """The solve's lowered StableHLO for ``config`` (one lowering per configuration and
    module: several tests read the same one)."""
    key = tuple(sorted(config.items()))
    if key not in _LOWERED:
        model, wind, y0, ts = case
        _LOWERED[key] = integrate.solve.lower(model, wind, y0, ts, integrate.SolveConfig(**config)).as_text()
    return _LOWERED[key]


def _solver_cases():
    for solver in integrate.SOLVERS:
        yield solver, "block"
        if solver == integrate.DEFAULT_SOLVER:
            yield solver, "dense"


@pytest.mark.parametrize("solver,linear_solver", list(_solver_cases()))
def test_solve_has_no_host_callback(case, solver, linear_solver):
    """The compiled solve of every registered solver (throw=False: simulate's own concrete
    path, the CLI's and the batch's) holds no host callback (equinox's error_if lowers to
    one); its failures come out as result codes."""
    text = _lowered_text(case, solver=solver, linear_solver=linear_solver, rtol=1e-5, atol=1e-5, throw=False)
    assert "callback" not in text


def test_error_if_outside_the_solve_still_raises(case):
    """Tracing a solve leaves equinox's error_if as it was: a check of the same shape as
    diffrax's (increasing save times) outside the solve still raises at run time."""
    from equinox import _errors

    before = _errors.branched_error_if_impl_jit
    _lowered_text(case, rtol=1e-5, atol=1e-5, throw=False)
    assert _errors.branched_error_if_impl_jit is before
    _, _, _, ts = case
    check = jax.jit(lambda t: eqx.error_if(t, t[1:] < t[:-1], "saveat.ts must be increasing or decreasing."))
    with pytest.raises(Exception, match="increasing"):
        jax.block_until_ready(check(ts[::-1]))


def test_the_clip_floor_of_t1_is_traced_as_one_step(case):
    """diffrax's loop steps t1 down 100 ULPs one ``equinox.internal.prevbefore`` at a time, each
    a ``next_after`` (about 25 operations once legalised: 2,600 of the 8,900 in the cold solve).
    The solve traces that chain as one step (``integrate._clip_floor_in_one_step``), and puts
    diffrax's ``equinox.internal`` back afterwards. Written for the diffrax that has the chain
    (``diffrax._integrate.eqxi``): a diffrax without it fails the first assertion here."""
    from diffrax import _integrate

    assert hasattr(_integrate, "eqxi") and hasattr(_integrate.eqxi, "prevbefore")
    before = _integrate.eqxi
    text = _lowered_text(case, rtol=1e-5, atol=1e-5, throw=False)
    assert _integrate.eqxi is before
    # the chain as diffrax writes it: 100, plus the step-size controller's few per step
    assert text.count("next_after") < 20


@pytest.mark.parametrize("t1", [1.0, 2.0, 7.3, 1e-310])
def test_the_chained_prevbefore_gives_diffrax_own_floor(t1):
    """The ``equinox.internal`` that diffrax's loop sees while a solve is traced, applied 100
    times as the loop applies it, gives the floor of 100 of equinox's ``prevbefore``s bit for
    bit (t1 = 2.0: the floor crosses an exponent; 1e-310: a subnormal, the loop's path), in a
    program with one ``next_after`` (the loop's) instead of 100."""
    import equinox.internal as eqxi

    def floor(t, module):
        for _ in range(100):
            t = module.prevbefore(t)
        return t

    ours = jax.jit(lambda t: floor(t, integrate._ChainedPrevbefore(eqxi)))
    theirs = jax.jit(lambda t: floor(t, eqxi))
    assert np.asarray(ours(t1)).view(np.int64) == np.asarray(theirs(t1)).view(np.int64)
    assert ours.lower(t1).as_text().count("next_after") == 1
    assert theirs.lower(t1).as_text().count("next_after") == 100


@pytest.mark.parametrize("t1", [1.0, 2.0, 7.3])
def test_the_clip_floor_in_one_step_changes_no_number(t1):
    """A solve traced with the chain in one step gives the same numbers, bit for bit, as the
    same solve traced with diffrax's 100 calls (the floor itself is compared above)."""
    import contextlib

    term = diffrax.ODETerm(lambda t, y, args: -y + jnp.sin(3.0 * t) * y**2)
    controller = diffrax.PIDController(rtol=1e-7, atol=1e-7)

    def run(t1, one_step):
        with integrate._clip_floor_in_one_step() if one_step else contextlib.nullcontext():
            sol = diffrax.diffeqsolve(term, diffrax.Tsit5(), 0.0, t1, 0.05, jnp.array([0.5, -1.0]),
                                      saveat=diffrax.SaveAt(ts=jnp.linspace(0.0, t1, 7)),
                                      stepsize_controller=controller, throw=False)
        return sol.ts, sol.ys, sol.stats["num_steps"]

    ours = jax.jit(lambda t1: run(t1, True))(t1)
    diffrax_own = jax.jit(lambda t1: run(t1, False))(t1)
    for a, b in zip(ours, diffrax_own):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_solves_traced_in_two_threads_take_the_patches_in_turn():
    """The solve's trace patches (equinox's error_if, diffrax's ``equinox.internal``) are held by
    one thread at a time: a second thread waits until the first has restored them, and both
    are the originals afterwards (made and restored out of order, the second would put the
    first's replacement back for good)."""
    import threading
    import time

    from diffrax import _integrate
    from equinox import _errors

    originals = (_errors.branched_error_if_impl_jit, _integrate.eqxi)
    inside, release, order = threading.Event(), threading.Event(), []

    def first():
        with integrate._patched_for_the_solve_trace():
            assert _integrate.eqxi is not originals[1]
            inside.set()
            release.wait(10)
            order.append("first")

    def second():
        inside.wait(10)
        with integrate._patched_for_the_solve_trace():
            order.append("second")

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    inside.wait(10)
    time.sleep(0.2)
    assert order == []  # the second thread waits for the first
    release.set()
    for t in threads:
        t.join(10)
    assert order == ["first", "second"]
    assert _errors.branched_error_if_impl_jit is originals[0] and _integrate.eqxi is originals[1]


_EDGES = np.array([1.0, 350.0, 2.0, 1024.0, 0.5, 3.3e12, 1e-300, np.finfo(float).tiny,
                   np.finfo(float).tiny * (1 + 50 * np.finfo(float).eps), 5e-324, 0.0, -0.0, -1.0, -2.0,
                   -np.finfo(float).tiny, np.inf, -np.inf, np.nan, np.finfo(float).max])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("k", [1, 2, 100])
def test_before_is_k_prevbefores_bit_for_bit(k, dtype):
    """``numerics.ulp.before(x, k, prevbefore)`` equals ``k`` applications of equinox's
    ``prevbefore``, bit for bit, over normal, subnormal, zero, negative, infinite and NaN inputs
    and a chain that reaches the subnormals (jitted and vmapped)."""
    import equinox.internal as eqxi

    from jaxstat.numerics.ulp import before

    def chain(x):
        for _ in range(k):
            x = eqxi.prevbefore(x)
        return x

    with np.errstate(over="ignore"):
        xs = _EDGES.astype(dtype)
    bits = np.int64 if dtype == np.float64 else np.int32
    expected = np.asarray(jax.jit(chain)(xs)).view(bits)
    np.testing.assert_array_equal(np.asarray(jax.jit(lambda x: before(x, k, eqxi.prevbefore))(xs)).view(bits),
                                  expected)
    np.testing.assert_array_equal(
        np.asarray(jax.jit(jax.vmap(lambda x: before(x, k, eqxi.prevbefore)))(xs)).view(bits), expected)


def test_before_gradient_vs_central_fd():
    """The derivative of ``before`` is the identity (as ``prevbefore``'s), and matches central
    differences (h = 1e-3 at x = 3.7: 100 ULPs are 9e-14 there)."""
    import equinox.internal as eqxi

    from jaxstat.numerics.ulp import before

    f = lambda x: before(x, 100, eqxi.prevbefore) ** 2  # noqa: E731
    x, h = 3.7, 1e-3
    fd = (f(x + h) - f(x - h)) / (2 * h)
    np.testing.assert_allclose(jax.grad(f)(x), fd, rtol=1e-9)
    assert jax.jvp(lambda x: before(x, 100, eqxi.prevbefore), (x,), (1.0,))[1] == 1.0


def test_user_traced_simulate_and_equilibrium_have_no_host_callback(case):
    """simulate(throw=False) under the caller's jit, and the equilibrium solve with its
    derivatives in both modes (its own implicit-function step, not optimistix's derivative rule,
    whose error checks are host callbacks)."""
    model, wind, _, _ = case
    text = jax.jit(lambda m: dyn.simulate(m, wind, duration=DURATION, throw=False).outputs["tension_N"]).lower(
        model).as_text()
    assert "callback" not in text
    steady = jnp.array([10.0, 0.0, 0.0])
    text = jax.jit(dyn.equilibrium_state).lower(model, steady).as_text()
    assert "callback" not in text

    def settled(u):
        return dyn.equilibrium_state(model, steady * u)[0]

    for derivative in (jax.jacfwd(settled), jax.jacrev(settled)):
        assert "callback" not in jax.jit(derivative).lower(1.0).as_text()


def test_right_hand_side_traced_once_per_solve(case, monkeypatch):
    """Lowering a fresh rodas4 solve traces the right-hand side once (it was 19 times: each of
    Rodas4's 6 stage evaluations in each of diffrax's 3 traces of a step, and once to check
    the term), ``forces`` once (the right-hand side: the saved outputs' tension is the top
    segment's alone; it was 20, then 2) and the tether's Jacobian blocks once (it was 3)."""
    counts = collections.Counter()

    def counting(name, fn):
        def wrapper(*args, **kwargs):
            counts[name] += 1
            return fn(*args, **kwargs)
        return wrapper

    monkeypatch.setattr(model_mod.DynamicsModel, "rhs", counting("rhs", model_mod.DynamicsModel.rhs))
    monkeypatch.setattr(model_mod.DynamicsModel, "forces", counting("forces", model_mod.DynamicsModel.forces))
    monkeypatch.setattr(stage_solve.TetherStageSolve, "jacobian_blocks",
                        counting("jacobian", stage_solve.TetherStageSolve.jacobian_blocks))
    jax.clear_caches()
    _lowered_text(case, rtol=1e-5, atol=1e-5, throw=False, max_steps=1234)  # a configuration of its own
    assert counts["rhs"] == 1
    assert counts["forces"] == 1
    assert counts["jacobian"] == 1


class UnrolledRodas4(Rodas4):
    """Rodas4 with its six stages written out one by one (the form before the stage loop)."""

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        del solver_state, made_jump

        def combine(coeffs, ks):
            out = None
            for a, k in zip(coeffs, ks):
                if a != 0.0:
                    out = a * k if out is None else out + a * k
            return out

        A, C, c_, d, H = rosenbrock._A, rosenbrock._C, rosenbrock._c, rosenbrock._d, rosenbrock._H
        h = t1 - t0
        c = rosenbrock.GAMMA * h
        vf = terms.vf
        f0, f_t = jax.jvp(lambda t: vf(t, y0, args), (t0,), (jnp.ones_like(t0),))
        lin = self.stage_solve.factor(vf, t0, y0, args, c)
        ks = []
        for i in range(6):
            rhs = f0 if i == 0 else vf(t0 + c_[i] * h, y0 + combine(A[i, :i], ks), args)
            coupling = combine(C[i, :i], ks)
            if coupling is not None:
                rhs = rhs + coupling / h
            if d[i] != 0.0:
                rhs = rhs + (d[i] * h) * f_t
            ks.append(self.stage_solve.solve(lin, c * rhs))
        y1 = y0 + combine(A[5], ks) + ks[5]
        dense_info = dict(y0=y0, y1=y1, h1=combine(H[0], ks), h2=combine(H[1], ks))
        y_error = jnp.where(jnp.all(jnp.isfinite(y1)), ks[5], jnp.inf)
        return y1, y_error, dense_info, None, diffrax.RESULTS.successful


def test_stage_loop_step_matches_unrolled_stages(case):
    """One Rodas4 step of simulation 1 in the ramp (t = 5 s: the wind's rate enters through
    d_i h f_t) with the tether's stage solve: the state, the error estimate and the dense
    output equal the unrolled method's to rounding."""
    model, wind, y0, _ = case
    term = diffrax.ODETerm(integrate.ModelField(model))
    solve = dyn.TetherStageSolve(model)
    y = y0 + 1e-3 * jnp.sin(jnp.arange(y0.size, dtype=float))  # off the initial equilibrium

    def step(solver):
        return jax.jit(lambda y: solver.step(term, 5.0, 5.05, y, wind, None, False)[:3])(y)

    new, ref = step(Rodas4(stage_solve=solve)), step(UnrolledRodas4(stage_solve=solve))
    scale = float(np.max(np.abs(np.asarray(y))))  # rounding of the state (the error estimate is a difference)
    for a, b in zip(jax.tree.leaves(new), jax.tree.leaves(ref)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-14 * scale)


def test_simulation_1_same_numbers_as_unrolled_solve(case, monkeypatch):
    """20 s of simulation 1 by simulate (the default rodas4, the eager path) against the same
    solve with the unrolled Rodas4 and the right-hand side called as a plain function: the
    same steps and the same outputs to rounding (1e-8 relative, 1e-7 absolute); and the eager path's executable has no callback."""
    model, wind, _, ts = case
    lowered = []
    real_solve = integrate.solve

    def recording_solve(*args):
        lowered.append(real_solve.lower(*args).as_text())
        return real_solve(*args)

    monkeypatch.setattr(integrate, "solve", recording_solve)
    new = dyn.simulate(model, wind, duration=DURATION, save_every=0.5, rtol=1e-5, atol=1e-5)
    monkeypatch.setattr(integrate, "solve", real_solve)
    assert lowered and "callback" not in lowered[0]

    def unrolled(self, m):
        return UnrolledRodas4(stage_solve=dyn.TetherStageSolve(m))

    monkeypatch.setenv("JAXSTAT_CACHE", "off")  # a patched solver must not reach the program store
    monkeypatch.setattr(integrate.SolveConfig, "make_solver", unrolled)
    monkeypatch.setattr(integrate, "_model_rhs", lambda m, t, y, w: m.rhs(t, y, w))
    # checkpoints only matter in reverse mode; a value of its own makes this a fresh trace
    config = integrate.SolveConfig(rtol=1e-5, atol=1e-5, checkpoints=17, throw=False)
    ref = integrate.solve(model, wind, dyn.initial_state(model), ts, config)
    assert int(new.num_steps) == int(ref.num_steps)
    # the stage loop sums in another order: rounding, which the step controller carries along
    # (measured: 8e-8 m in the states, 5e-9 m/s in W, 2e-5 N of 7.7 kN in the tension); the
    # outputs to 1e-8 relative or 1e-7 in their units (m, m/s, deg/s, deg, N)
    close = dict(rtol=1e-8, atol=1e-9 * float(np.max(np.abs(np.asarray(ref.ys)))))
    np.testing.assert_allclose(np.asarray(new.ys), np.asarray(ref.ys), **close)
    for key in integrate.OUTPUT_KEYS:
        b = np.asarray(ref.outputs[key])
        np.testing.assert_allclose(np.asarray(new.outputs[key]), b, rtol=1e-8, atol=1e-7, err_msg=key)


def test_equilibrium_derivatives_match_central_differences(case):
    """d(settled state)/d(XC, ZC, wind speed): forward and reverse mode (the implicit-function
    step of ``equilibrium_state``) against central differences of the Newton solve (rtol 1e-10:
    the differences' own truncation and the solve's tolerance leave about 1e-8 of the largest
    entry)."""
    model, _, _, _ = case
    steady = jnp.array([10.0, 0.0, 0.0])

    def settled(p):
        m = eqx.tree_at(lambda q: (q.vehicle.XC, q.vehicle.ZC), model, (p[0], p[1]))
        return dyn.equilibrium_state(m, steady * p[2])[0]

    p0 = jnp.array([model.vehicle.XC, model.vehicle.ZC, 1.0])
    both = jax.jit(lambda p: (settled(p), jax.jacfwd(settled)(p)))  # one program: the values and forward mode
    forward, reverse = both(p0)[1], jax.jit(jax.jacrev(settled))(p0)
    f = lambda p: both(p)[0]  # noqa: E731
    steps = (1e-4, 1e-4, 1e-5)
    fd = jnp.stack([(f(p0 + h * e) - f(p0 - h * e)) / (2 * h) for e, h in zip(jnp.eye(3), steps)], axis=1)
    scale = float(jnp.max(jnp.abs(fd)))
    assert float(jnp.max(jnp.abs(forward - fd))) < 1e-8 * scale
    assert float(jnp.max(jnp.abs(reverse - forward))) < 1e-12 * scale


def test_equilibrium_with_a_singular_jacobian_is_a_failed_solve(case, monkeypatch):
    """Where the final implicit-function step is not finite (a singular Jacobian at the root),
    the settled state is reported as a failed solve, never as a successful one."""
    from jaxstat.dynamics import equilibrium

    model, _, _, _ = case
    monkeypatch.setattr(equilibrium, "pivoted_inverse", lambda a: jnp.full_like(a, jnp.nan))
    # a new function, so a fresh trace that sees the patch (a jit of ``__wrapped__`` itself would
    # reuse the trace JAX keeps for that function); jitted, not run op by op (300 programs cold)
    settle = eqx.filter_jit(lambda m, w: equilibrium.equilibrium_state.__wrapped__(m, w))
    _, result = settle(model, jnp.array([10.0, 0.0, 0.0]))
    assert result == optx.RESULTS.singular
