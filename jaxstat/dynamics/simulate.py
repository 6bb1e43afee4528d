"""Integration of the chapter-5 model with diffrax, initial states and outputs.

``simulate(model, wind, duration=..., save_every=...)`` integrates adaptively (a PID step
controller, stepping onto the wind's breakpoints) with an implicit ESDIRK solver by default
(the tether is stiff: see docs/benchmarks/dynamics.md for the measurement that chose it) and
returns a ``Trajectory`` sampled every ``save_every`` seconds. The whole solve is one
``eqx.filter_jit`` call: differentiable (reverse mode with recursive checkpointing) and
vmappable (``throw=False`` in batches: read ``Trajectory.result``).
"""

from __future__ import annotations

import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ..errors import InputError
from .model import DynamicsModel, body_to_earth
from .winds import ConstantWind

SOLVERS = {
    "kvaerno3": diffrax.Kvaerno3,
    "kvaerno4": diffrax.Kvaerno4,
    "kvaerno5": diffrax.Kvaerno5,
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
}
DEFAULT_SOLVER = "kvaerno5"
IMPLICIT = ("kvaerno3", "kvaerno4", "kvaerno5")

OUTPUT_KEYS = ("t_s", "x_m", "y_m", "height_m", "U_ms", "V_ms", "W_ms", "P_degs", "Q_degs", "R_degs",
               "roll_deg", "pitch_deg", "yaw_deg", "tension_N")


class Trajectory(eqx.Module):
    """A solved run. ts (n,) s; ys (n, state) the states; outputs: a dict of (n,) arrays
    with OUTPUT_KEYS (CM position relative to the anchor, height up, body-axis velocities
    m/s and rates deg/s, Euler angles deg in the thesis convention, yaw not wrapped, tension
    at the confluence point N); result: diffrax's RESULTS code (0 = successful); stats:
    number of steps and rejected steps."""

    ts: jnp.ndarray
    ys: jnp.ndarray
    outputs: dict
    result: jnp.ndarray
    num_steps: jnp.ndarray
    num_rejected: jnp.ndarray

    @property
    def ok(self):
        return self.result == 0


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


def state_outputs(model: DynamicsModel, t, y, wind):
    """The CLI's output quantities at one (t, y) (a dict of scalars, OUTPUT_KEYS)."""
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


def _solver(name, rtol, atol):
    if name not in SOLVERS:
        raise InputError(f"--solver {name}: must be one of {', '.join(SOLVERS)}")
    cls = SOLVERS[name]
    if name in IMPLICIT:
        return cls(root_finder=diffrax.VeryChord(rtol=rtol, atol=atol))
    return cls()


def save_times(duration, save_every):
    duration = float(duration)
    save_every = float(save_every)
    if not (duration > 0 and math.isfinite(duration)):
        raise InputError(f"--duration {duration}: must be a positive number of seconds")
    if not (save_every > 0 and math.isfinite(save_every)):
        raise InputError(f"--save-every {save_every}: must be a positive number of seconds")
    n = int(math.floor(duration / save_every + 1e-9))
    ts = save_every * np.arange(n + 1)
    if ts[-1] < duration - 1e-9:
        ts = np.append(ts, duration)
    return ts


@eqx.filter_jit
def _solve(model, wind, y0, ts, solver_name, rtol, atol, max_steps, throw, dt0, adjoint):
    term = diffrax.ODETerm(lambda t, y, args: model.rhs(t, y, args))
    solver = _solver(solver_name, rtol, atol)
    jumps = wind.breakpoints()
    jumps = jnp.where((jumps > ts[0]) & (jumps < ts[-1]), jumps, ts[-1])
    controller = diffrax.ClipStepSizeController(
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.3, icoeff=0.4), jump_ts=jumps)
    sol = diffrax.diffeqsolve(
        term, solver, t0=ts[0], t1=ts[-1], dt0=dt0, y0=y0, args=wind,
        saveat=diffrax.SaveAt(ts=ts), stepsize_controller=controller, max_steps=max_steps,
        throw=throw, adjoint=adjoint,
    )
    outputs = jax.vmap(lambda t, y: state_outputs(model, t, y, wind))(sol.ts, sol.ys)
    return Trajectory(ts=sol.ts, ys=sol.ys, outputs=outputs, result=sol.result._value,
                      num_steps=sol.stats["num_steps"], num_rejected=sol.stats["num_rejected_steps"])


def simulate(model: DynamicsModel, wind, *, duration=350.0, save_every=0.5, y0=None, solver=DEFAULT_SOLVER,
             rtol=1e-6, atol=1e-6, max_steps=None, throw=True, dt0=0.01, checkpoints=None) -> Trajectory:
    """Integrate the chapter-5 model from ``y0`` (default: the thesis's initial state) for
    ``duration`` s in ``wind``, sampled every ``save_every`` s.

    solver: one of SOLVERS (default kvaerno5, implicit). rtol, atol: the PID controller's
    tolerances (also the Newton tolerances of the implicit solvers). max_steps: default
    20 000 for implicit solvers, 500 000 for explicit ones. throw: raise if the solve fails
    (use False under vmap and read ``Trajectory.result``). checkpoints: the number of
    checkpoints of reverse-mode differentiation (diffrax's RecursiveCheckpointAdjoint).
    """
    ts = jnp.asarray(save_times(duration, save_every))
    if y0 is None:
        y0 = initial_state(model)
    if max_steps is None:
        max_steps = 20_000 if solver in IMPLICIT else 500_000
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    return _solve(model, wind, y0, ts, solver, jnp.asarray(rtol, float), jnp.asarray(atol, float), int(max_steps),
                  bool(throw), jnp.asarray(dt0, float), adjoint)


# ----------------------------------------------------------------------------------------
# Steady equilibrium at a constant wind
# ----------------------------------------------------------------------------------------

@eqx.filter_jit
def equilibrium_state(model: DynamicsModel, wind_velocity, *, guess=None, rtol=1e-10, atol=1e-8, max_steps=100):
    """The state at rest in a constant wind (3,) (m/s, earth axes): every velocity and rate
    zero, and the Euler angles, the CM position and the node positions such that every
    acceleration vanishes. Newton's method from ``guess`` (default: a straight tether along
    the static trim's tension angle gamma1); differentiable by the implicit function theorem.

    Returns (state, result) with result 0 when converged.
    """
    wind = ConstantWind(velocity=wind_velocity)
    N = model.nodes
    n_moving = N - 1
    if guess is None:
        guess = _straight_tether_guess(model, wind_velocity)
    _, pos0, env0 = model.split(guess)

    def unpack(z):
        angles = z[0:3]
        cm = z[3:6]
        nodes = z[6:].reshape(n_moving, 3)
        env = jnp.concatenate([jnp.zeros(6), angles, cm])
        return model.join(jnp.zeros((n_moving, 3)), nodes, env)

    def residual(z, args):
        y = unpack(z)
        dy = model.rhs(0.0, y, wind)
        acc, _, env_dot = model.split(dy)
        # Scale the accelerations to forces so that Newton's tolerance is in Newtons.
        m = model.envelope_mass + model.vehicle.mass.apparent_mass
        J = model.inertia_matrix()
        return jnp.concatenate([env_dot[0:3] * m, J @ env_dot[3:6] / model.vehicle.envelope.reference_length,
                                (acc * model.segment_mass).reshape(-1)])

    z0 = jnp.concatenate([env0[6:9], env0[9:12], pos0.reshape(-1)])
    sol = optx.root_find(residual, optx.Newton(rtol=rtol, atol=atol), z0, max_steps=max_steps, throw=False)
    return unpack(sol.value), sol.result._value


def _straight_tether_guess(model: DynamicsModel, wind_velocity):
    """A straight tether at the statics' trim tension angle, the envelope at trim."""
    from ..statics import trim

    wind_velocity = jnp.asarray(wind_velocity, float)
    speed = jnp.linalg.norm(wind_velocity[:2])
    chi = jnp.arctan2(wind_velocity[1], wind_velocity[0])
    tr = trim(model.vehicle, speed, rho=model.rho, throw=False)
    L = model.vehicle.tether.length
    N = model.nodes
    s = jnp.arange(1, N + 1, dtype=float) / N * L
    horiz = s * jnp.cos(tr.gamma1)
    nodes = jnp.stack([horiz * jnp.cos(chi), horiz * jnp.sin(chi), -s * jnp.sin(tr.gamma1)], axis=1)
    yaw = chi + math.pi
    r_cp, _ = model.arms()
    R = body_to_earth(yaw, tr.alpha, 0.0)
    cm = nodes[-1] - R @ r_cp
    env = jnp.concatenate([jnp.zeros(6), jnp.stack([yaw, tr.alpha, 0.0]), cm])
    return model.join(jnp.zeros((N - 1, 3)), nodes[:-1], env)


# ----------------------------------------------------------------------------------------
# Batches and smooth response measures
# ----------------------------------------------------------------------------------------

def smooth_max(x, width):
    """A smooth maximum of the samples x: width * logsumexp(x / width) (within
    width * log(len(x)) above max(x)); differentiable, for gradients of peak values."""
    return width * jax.nn.logsumexp(x / width)


def simulate_batch(model: DynamicsModel, winds, *, duration=350.0, save_every=0.5, y0=None, solver=DEFAULT_SOLVER,
                   rtol=1e-6, atol=1e-6, max_steps=None, dt0=0.01):
    """``simulate`` over a batch of winds (a wind Module whose leaves carry a leading batch
    axis, e.g. ``jax.vmap(lambda a: thesis_wind('thesis-sim4', a))(amplitudes)``), in one
    vmapped solve. A member that fails (a rejected solve or a non-finite output) does not stop
    the others: ``failed`` (bool per member) says which, with ``Trajectory.result``."""
    ts = jnp.asarray(save_times(duration, save_every))
    y0 = initial_state(model) if y0 is None else y0
    max_steps = (20_000 if solver in IMPLICIT else 500_000) if max_steps is None else int(max_steps)
    adjoint = diffrax.RecursiveCheckpointAdjoint()
    rtol, atol, dt0 = jnp.asarray(rtol, float), jnp.asarray(atol, float), jnp.asarray(dt0, float)

    def one(w):
        return _solve(model, w, y0, ts, solver, rtol, atol, max_steps, False, dt0, adjoint)

    traj = eqx.filter_vmap(one)(winds)
    finite = jnp.all(jnp.isfinite(traj.outputs["tension_N"]), axis=-1) & jnp.all(jnp.isfinite(traj.ys), axis=(-2, -1))
    failed = (traj.result != 0) | ~finite
    return traj, failed
