"""Integration of the chapter-5 model with diffrax: the solver registry, the save times, the
output quantities and ``simulate``.

``simulate(model, wind, duration=..., save_every=...)`` integrates adaptively (a PID step
controller, stepping onto the wind's breakpoints) with a linearly implicit Rosenbrock solver by
default (``jaxstat.numerics.Rodas4`` with the O(N) ``stage_solve.TetherStageSolve``: the tether
is stiff; docs/benchmarks/dynamics.md has the measurement that chose it) and returns a
``Trajectory`` sampled every ``save_every`` seconds. The whole solve is one ``eqx.filter_jit``
call (``solve``): differentiable (reverse mode with recursive checkpointing) and vmappable
(``throw=False`` in batches, ``jaxstat.batch``: read ``Trajectory.result``).
"""

from __future__ import annotations

import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np

from ..arrays import as_float
from ..errors import InputError
from ..numerics import BlockTridiagonal, DenseStageSolve, Rodas4
from .model import ENVELOPE_STATES, NODE_STATES, DynamicsModel, body_to_earth
from .stage_solve import TetherStageSolve

SOLVERS = {
    "rodas4": Rodas4,
    "kvaerno3": diffrax.Kvaerno3,
    "kvaerno4": diffrax.Kvaerno4,
    "kvaerno5": diffrax.Kvaerno5,
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
}
DEFAULT_SOLVER = "rodas4"
IMPLICIT = ("rodas4", "kvaerno3", "kvaerno4", "kvaerno5")
LINEAR_SOLVERS = ("block", "dense")

DT_MIN = 1e-8  # s: far below the steps of any converging solve of this model

OUTPUT_KEYS = ("t_s", "x_m", "y_m", "height_m", "U_ms", "V_ms", "W_ms", "P_degs", "Q_degs", "R_degs",
               "roll_deg", "pitch_deg", "yaw_deg", "tension_N")


class Trajectory(eqx.Module):
    """A solved run. ts (n,) s; ys (n, state) the states (None from a batch run without
    ``save_states``); outputs: a dict of (n,) arrays
    with OUTPUT_KEYS (CM position relative to the anchor, height up, body-axis velocities
    m/s and rates deg/s, Euler angles deg in the thesis convention, yaw not wrapped, tension
    at the confluence point N); result: the ``diffrax.RESULTS`` item of the solve (``ok``:
    it is ``successful``); stats: number of steps and rejected steps."""

    ts: jnp.ndarray
    ys: jnp.ndarray | None
    outputs: dict
    result: diffrax.RESULTS
    num_steps: jnp.ndarray
    num_rejected: jnp.ndarray

    @property
    def ok(self):
        return self.result == diffrax.RESULTS.successful


def initial_state(model: DynamicsModel, *, height=None, yaw=math.pi):
    """The thesis's initial state (§5.7): at rest, tether vertical with each segment at its
    rest length (and pretension, ERRATA), the confluence point at ``height`` (default the
    tether length, 1000 m) above the anchor, Psi = pi, Theta = Phi = 0, the CM at
    x_c - T_B^E r_cp (eq 5.19; (7, 0, -1009.1) m for the test aerostat)."""
    N = model.nodes
    l0 = model.rest_length
    L = model.vehicle.tether.length if height is None else jnp.asarray(height, float)
    j = jnp.arange(1, N, dtype=float)  # nodes 2..N sit (j) l0 above the anchor
    node_pos = jnp.stack([0.0 * j, 0.0 * j, -j * l0 * (L / model.vehicle.tether.length)], axis=1)
    node_vel = jnp.zeros((N - 1, 3))
    r_cp, _ = model.arms()
    R = body_to_earth(jnp.asarray(yaw, float), 0.0, 0.0)
    xc = jnp.stack([0.0 * L, 0.0 * L, -L])
    cm = xc - R @ r_cp
    env = jnp.concatenate([jnp.zeros(6), jnp.stack([jnp.asarray(yaw, float), 0.0, 0.0]), cm])
    return model.join(node_vel, node_pos, env)


_initial_state_jit = eqx.filter_jit(initial_state)


def state_outputs(model: DynamicsModel, t, y, wind):
    """The output quantities at one (t, y) in display units (a dict of scalars, OUTPUT_KEYS)."""
    _, _, env = model.split(y)
    deg = 180.0 / math.pi
    T = model.confluence_tension(t, y, wind)
    return {
        "t_s": t,
        "x_m": env[9],
        "y_m": env[10],
        "height_m": -env[11],
        "U_ms": env[0],
        "V_ms": env[1],
        "W_ms": env[2],
        "P_degs": env[3] * deg,
        "Q_degs": env[4] * deg,
        "R_degs": env[5] * deg,
        "roll_deg": env[8] * deg,
        "pitch_deg": env[7] * deg,
        "yaw_deg": env[6] * deg,
        "tension_N": T,
    }


def save_times(duration, save_every):
    """The sample times (s, numpy): 0, save_every, 2 save_every, ... and ``duration``."""
    duration = float(duration)
    save_every = float(save_every)
    if not (duration > 0 and math.isfinite(duration)):
        raise InputError("duration", f"must be a positive number of seconds, got {duration:g}")
    if not (save_every > 0 and math.isfinite(save_every)):
        raise InputError("save_every", f"must be a positive number of seconds, got {save_every:g}")
    n = int(math.floor(duration / save_every + 1e-9))
    ts = save_every * np.arange(n + 1)
    if ts[-1] < duration - 1e-9:
        ts = np.append(ts, duration)
    return ts


def _floats(values):
    return None if values is None else tuple(float(c) for c in values)


class SolveConfig(eqx.Module):
    """How one run is solved: the step controller's tolerances and first step (arrays) and
    the static choices (the solver, its linear solve, what is saved). Built by ``simulate``
    and ``jaxstat.batch.simulate_batch``; validated here, once.

    rtol, atol: the PID controller's tolerances. dt0: the first step (s). solver: one of
    SOLVERS. max_steps: None for the default (``steps``). linear_solver: one of
    LINEAR_SOLVERS. pid: (pcoeff, icoeff, dcoeff). newton: None or (rtol, atol, kappa) of the
    Kvaerno solvers' Newton iteration. throw: raise on a failed solve. save_states: keep the
    states (else only the outputs). outputs: the OUTPUT_KEYS to save. batched: tune the stage
    solve for a vmapped batch. checkpoints: reverse-mode checkpoints (None: diffrax's default).
    """

    rtol: jnp.ndarray = eqx.field(converter=as_float, default=1e-6)
    atol: jnp.ndarray = eqx.field(converter=as_float, default=1e-6)
    dt0: jnp.ndarray = eqx.field(converter=as_float, default=0.01)
    solver: str = eqx.field(static=True, default=DEFAULT_SOLVER)
    max_steps: int | None = eqx.field(static=True, default=None,
                                      converter=lambda n: None if n is None else int(n))
    linear_solver: str = eqx.field(static=True, default="block")
    pid: tuple = eqx.field(static=True, default=(0.3, 0.4, 0.0), converter=_floats)
    newton: tuple | None = eqx.field(static=True, default=None, converter=_floats)
    throw: bool = eqx.field(static=True, default=True, converter=bool)
    save_states: bool = eqx.field(static=True, default=True, converter=bool)
    outputs: tuple = eqx.field(static=True, default=OUTPUT_KEYS, converter=tuple)
    batched: bool = eqx.field(static=True, default=False, converter=bool)
    checkpoints: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        if self.solver not in SOLVERS:
            raise InputError("solver", f"must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise InputError("linear_solver",
                             f"must be one of {', '.join(LINEAR_SOLVERS)}, got {self.linear_solver!r}")
        unknown = [k for k in self.outputs if k not in OUTPUT_KEYS]
        if unknown or not self.outputs:
            raise InputError("outputs", f"choose from {', '.join(OUTPUT_KEYS)}, got {unknown or list(self.outputs)}")

    @property
    def steps(self):
        """max_steps, or its default: 20 000 for implicit solvers, 500 000 for explicit ones."""
        if self.max_steps is not None:
            return self.max_steps
        return 20_000 if self.solver in IMPLICIT else 500_000

    def make_solver(self, model: DynamicsModel):
        """The diffrax solver for ``model``."""
        structured = self.linear_solver == "block" and model.nodes >= 2
        if self.solver == "rodas4":
            stage_solve = TetherStageSolve(model, batched=self.batched) if structured else DenseStageSolve()
            return Rodas4(stage_solve=stage_solve)
        cls = SOLVERS[self.solver]
        if self.solver in IMPLICIT:
            if structured:
                lin = BlockTridiagonal(blocks=model.nodes - 1, block_size=NODE_STATES, border=ENVELOPE_STATES)
            else:
                lin = lx.AutoLinearSolver(well_posed=None)
            n_rtol, n_atol, kappa = (self.rtol, self.atol, 1e-2) if self.newton is None else self.newton
            root = diffrax.VeryChord(rtol=n_rtol, atol=n_atol, kappa=kappa, linear_solver=lin)
            return cls(root_finder=root)
        return cls()


@eqx.filter_jit
def solve(model: DynamicsModel, wind, y0, ts, config: SolveConfig) -> Trajectory:
    """Integrate ``model`` from ``y0`` over the save times ``ts`` in ``wind`` as ``config``
    says (one compiled function; ``simulate`` and ``jaxstat.batch`` call it)."""
    term = diffrax.ODETerm(lambda t, y, args: model.rhs(t, y, args))
    solver = config.make_solver(model)
    jumps = wind.breakpoints()
    jumps = jnp.where((jumps > ts[0]) & (jumps < ts[-1]), jumps, ts[-1])
    # dtmin: a member whose steps keep failing (a non-finite state: the solvers return an
    # infinite error estimate) stops with dt_min_reached after a few rejections instead of
    # running to max_steps, which under vmap the whole batch would wait for.
    pid = config.pid
    controller = diffrax.ClipStepSizeController(
        diffrax.PIDController(rtol=config.rtol, atol=config.atol, pcoeff=pid[0], icoeff=pid[1], dcoeff=pid[2],
                              dtmin=DT_MIN, force_dtmin=False), jump_ts=jumps)
    outputs = config.outputs

    # Without the states only the outputs are saved (SaveAt fn): in a vmapped batch, writing
    # every member's full state at every sample costs more than a fifth of the solve.
    def outputs_at(t, y, args):
        values = state_outputs(model, t, y, args)
        return {k: values[k] for k in outputs}

    saveat = diffrax.SaveAt(ts=ts) if config.save_states else diffrax.SaveAt(ts=ts, fn=outputs_at)
    sol = diffrax.diffeqsolve(
        term, solver, t0=ts[0], t1=ts[-1], dt0=config.dt0, y0=y0, args=wind,
        saveat=saveat, stepsize_controller=controller, max_steps=config.steps,
        throw=config.throw, adjoint=diffrax.RecursiveCheckpointAdjoint(checkpoints=config.checkpoints),
    )
    if config.save_states:
        ys, saved = sol.ys, jax.vmap(lambda t, y: outputs_at(t, y, wind))(sol.ts, sol.ys)
    else:
        ys, saved = None, sol.ys
    return Trajectory(ts=sol.ts, ys=ys, outputs=saved, result=sol.result,
                      num_steps=sol.stats["num_steps"], num_rejected=sol.stats["num_rejected_steps"])


def simulate(model: DynamicsModel, wind, *, duration=350.0, save_every=0.5, y0=None, solver=DEFAULT_SOLVER,
             rtol=1e-6, atol=1e-6, max_steps=None, throw=True, dt0=0.01, checkpoints=None, linear_solver="block",
             pid=(0.3, 0.4, 0.0), newton=None) -> Trajectory:
    """Integrate the chapter-5 model from ``y0`` (default: the thesis's initial state) for
    ``duration`` s in ``wind``, sampled every ``save_every`` s.

    solver: one of SOLVERS (default rodas4, linearly implicit; kvaerno3/4/5 implicit ESDIRK;
    tsit5, dopri5 explicit). rtol, atol: the PID controller's tolerances (also the Newton
    tolerances of the ESDIRK solvers). max_steps: default 20 000 for implicit solvers,
    500 000 for explicit ones. throw: raise if the solve fails (use False under vmap and read
    ``Trajectory.result``). checkpoints: the number of checkpoints of reverse-mode
    differentiation (diffrax's RecursiveCheckpointAdjoint). linear_solver: the implicit
    solvers' linear solve: "block" (default; O(N): ``TetherStageSolve`` for rodas4,
    ``jaxstat.numerics.BlockTridiagonal`` for the Kvaerno solvers) or "dense" (the
    materialised Jacobian, LU).
    pid: the PID controller's (pcoeff, icoeff, dcoeff). newton: for the Kvaerno solvers, None
    (the Newton iteration's rtol, atol = the step tolerances, kappa 1e-2) or (rtol, atol,
    kappa) of diffrax's VeryChord: at a tight atol their step size is held back by Newton
    failures (rejected steps), not by the error estimate (docs/benchmarks/dynamics.md).
    """
    ts = jnp.asarray(save_times(duration, save_every))
    config = SolveConfig(rtol=rtol, atol=atol, dt0=dt0, solver=solver, max_steps=max_steps,
                         linear_solver=linear_solver, pid=pid, newton=newton, throw=throw, checkpoints=checkpoints)
    if y0 is None:
        y0 = _initial_state_jit(model)
    return solve(model, wind, y0, ts, config)


__all__ = ["DEFAULT_SOLVER", "IMPLICIT", "LINEAR_SOLVERS", "OUTPUT_KEYS", "SOLVERS", "SolveConfig", "Trajectory",
           "initial_state", "save_times", "simulate", "solve", "state_outputs"]
