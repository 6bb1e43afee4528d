"""Integration of the chapter-5 model with diffrax, initial states and outputs.

``simulate(model, wind, duration=..., save_every=...)`` integrates adaptively (a PID step
controller, stepping onto the wind's breakpoints) with a linearly implicit Rosenbrock solver by
default (``rosenbrock.Rodas4`` with the O(N) ``structured.TetherStageSolve``: the tether is
stiff; docs/benchmarks/dynamics.md has the measurement that chose it) and
returns a ``Trajectory`` sampled every ``save_every`` seconds. The whole solve is one
``eqx.filter_jit`` call: differentiable (reverse mode with recursive checkpointing) and
vmappable (``throw=False`` in batches: read ``Trajectory.result``).
"""

from __future__ import annotations

import math
import os

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import lineax as lx
import optimistix as optx

from ..errors import InputError
from .model import DynamicsModel, body_to_earth
from .rosenbrock import DenseStageSolve, Rodas4
from .structured import BlockTridiagonal, TetherStageSolve
from .winds import ConstantWind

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


DT_MIN = 1e-8  # s: far below the steps of any converging solve of this model

OUTPUT_KEYS = ("t_s", "x_m", "y_m", "height_m", "U_ms", "V_ms", "W_ms", "P_degs", "Q_degs", "R_degs",
               "roll_deg", "pitch_deg", "yaw_deg", "tension_N")


class Trajectory(eqx.Module):
    """A solved run. ts (n,) s; ys (n, state) the states (None from a batch run without
    ``save_states``); outputs: a dict of (n,) arrays
    with OUTPUT_KEYS (CM position relative to the anchor, height up, body-axis velocities
    m/s and rates deg/s, Euler angles deg in the thesis convention, yaw not wrapped, tension
    at the confluence point N); result: diffrax's RESULTS code (0 = successful); stats:
    number of steps and rejected steps."""

    ts: jnp.ndarray
    ys: jnp.ndarray | None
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


_initial_state_jit = eqx.filter_jit(initial_state)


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


LINEAR_SOLVERS = ("block", "dense")


def _solver(name, rtol, atol, model, linear_solver="block", newton=None, batched=False):
    if name not in SOLVERS:
        raise InputError(f"--solver {name}: must be one of {', '.join(SOLVERS)}")
    if linear_solver not in LINEAR_SOLVERS:
        raise InputError(f"linear_solver {linear_solver}: must be one of {', '.join(LINEAR_SOLVERS)}")
    structured = linear_solver == "block" and model.nodes >= 2
    if name == "rodas4":
        stage_solve = TetherStageSolve(model, batched=batched) if structured else DenseStageSolve()
        return Rodas4(stage_solve=stage_solve)
    cls = SOLVERS[name]
    if name in IMPLICIT:
        lin = BlockTridiagonal(nodes=model.nodes) if structured else lx.AutoLinearSolver(well_posed=None)
        n_rtol, n_atol, kappa = (rtol, atol, 1e-2) if newton is None else newton
        root = diffrax.VeryChord(rtol=n_rtol, atol=n_atol, kappa=kappa, linear_solver=lin)
        return cls(root_finder=root)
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
def _solve(model, wind, y0, ts, solver_name, rtol, atol, max_steps, throw, dt0, adjoint, linear_solver="block",
           pid=(0.3, 0.4, 0.0), newton=None, save_states=True, outputs=OUTPUT_KEYS, batched=False):
    term = diffrax.ODETerm(lambda t, y, args: model.rhs(t, y, args))
    solver = _solver(solver_name, rtol, atol, model, linear_solver, newton, batched)
    jumps = wind.breakpoints()
    jumps = jnp.where((jumps > ts[0]) & (jumps < ts[-1]), jumps, ts[-1])
    # dtmin: a member whose steps keep failing (a non-finite state: the solvers return an
    # infinite error estimate) stops with dt_min_reached after a few rejections instead of
    # running to max_steps, which under vmap the whole batch would wait for.
    controller = diffrax.ClipStepSizeController(
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=pid[0], icoeff=pid[1], dcoeff=pid[2], dtmin=DT_MIN,
                              force_dtmin=False), jump_ts=jumps)
    # Without the states only the outputs are saved (SaveAt fn): in a vmapped batch, writing
    # every member's full state at every sample costs more than a fifth of the solve.
    def outputs_at(t, y, args):
        values = state_outputs(model, t, y, args)
        return {k: values[k] for k in outputs}

    saveat = diffrax.SaveAt(ts=ts) if save_states else diffrax.SaveAt(ts=ts, fn=outputs_at)
    sol = diffrax.diffeqsolve(
        term, solver, t0=ts[0], t1=ts[-1], dt0=dt0, y0=y0, args=wind,
        saveat=saveat, stepsize_controller=controller, max_steps=max_steps,
        throw=throw, adjoint=adjoint,
    )
    if save_states:
        ys, saved = sol.ys, jax.vmap(lambda t, y: outputs_at(t, y, wind))(sol.ts, sol.ys)
    else:
        ys, saved = None, sol.ys
    return Trajectory(ts=sol.ts, ys=ys, outputs=saved, result=sol.result._value,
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
    ``BlockTridiagonal`` for the Kvaerno solvers) or "dense" (the materialised Jacobian, LU).
    pid: the PID controller's (pcoeff, icoeff, dcoeff). newton: for the Kvaerno solvers, None
    (the Newton iteration's rtol, atol = the step tolerances, kappa 1e-2) or (rtol, atol,
    kappa) of diffrax's VeryChord: at a tight atol their step size is held back by Newton
    failures (rejected steps), not by the error estimate (docs/benchmarks/dynamics.md).
    """
    ts = jnp.asarray(save_times(duration, save_every))
    if y0 is None:
        y0 = _initial_state_jit(model)
    if max_steps is None:
        max_steps = 20_000 if solver in IMPLICIT else 500_000
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    return _solve(model, wind, y0, ts, solver, jnp.asarray(rtol, float), jnp.asarray(atol, float), int(max_steps),
                  bool(throw), jnp.asarray(dt0, float), adjoint, linear_solver, tuple(float(c) for c in pid),
                  None if newton is None else tuple(float(c) for c in newton))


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


def stack_models(models):
    """Stack DynamicsModels of one structure (same N) into one whose array leaves carry a
    leading batch axis: the ``models`` argument of ``simulate_batch(..., batch_model=True)``."""
    models = list(models)
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *models)


def _batch_size(tree):
    leaves = [x for x in jax.tree.leaves(eqx.filter(tree, eqx.is_array)) if jnp.ndim(x) > 0]
    if not leaves:
        raise InputError("simulate_batch: the batched argument has no array leaves with a batch axis")
    return int(leaves[0].shape[0])


def _pad_and_shard(tree, size, mesh):
    """Pad every array leaf's batch axis to ``size`` (repeating member 0) and, with a mesh,
    place it sharded along that axis (NamedSharding over the 1-D mesh 'batch')."""
    from jax.sharding import NamedSharding, PartitionSpec

    def fix(x):
        if not eqx.is_array(x) or jnp.ndim(x) == 0:
            return x
        pad = size - x.shape[0]
        if pad:
            x = jnp.concatenate([x, jnp.repeat(x[:1], pad, axis=0)], axis=0)
        if mesh is not None:
            x = jax.device_put(x, NamedSharding(mesh, PartitionSpec("batch", *([None] * (x.ndim - 1)))))
        return x

    return jax.tree.map(fix, tree)


def batch_mesh(devices=None):
    """A 1-D jax.sharding.Mesh named 'batch' over ``devices`` (default: all of them), or
    None when there is only one device."""
    devices = jax.devices() if devices is None else list(devices)
    if len(devices) < 2:
        return None
    return jax.sharding.Mesh(np.asarray(devices), ("batch",))


def available_cores():
    """The CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def use_cpu_devices(count=None):
    """Expose the host CPU as ``count`` JAX devices (default: ``available_cores()``), so that
    ``simulate_batch`` (mesh='auto') shards a batch over them.

    XLA runs one device's computation of a vmapped solve on about one core. Split into
    several devices, the shards run in parallel: on the 2-core benchmark VM, 2 devices ran
    gust batches 1.0-2.4x faster than one, varying with the VM's load (docs/benchmarks.md).
    This sets JAX's
    ``jax_num_cpu_devices``, which only takes effect before JAX starts its backends (before
    the first computation of the process). Returns True if it was set, False if the backends
    had already started (the devices then stay as they are).
    """
    count = available_cores() if count is None else int(count)
    if count < 1:
        raise InputError(f"--devices {count}: must be at least 1")
    try:
        jax.config.update("jax_num_cpu_devices", count)
    except RuntimeError:  # the backends already run
        return False
    return True


@eqx.filter_jit
def _solve_batch(models, winds, y0, ts, solver_name, rtol, atol, max_steps, dt0, batch_model, batch_wind,
                 linear_solver="block", pid=(0.3, 0.4, 0.0), newton=None, save_states=False, outputs=OUTPUT_KEYS):
    adjoint = diffrax.RecursiveCheckpointAdjoint()

    def one(m, w):
        y = initial_state(m) if y0 is None else y0
        return _solve(m, w, y, ts, solver_name, rtol, atol, max_steps, False, dt0, adjoint, linear_solver, pid, newton,
                      save_states, outputs, True)

    traj = eqx.filter_vmap(one, in_axes=(0 if batch_model else None, 0 if batch_wind else None))(models, winds)
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v), axis=-1) for v in traj.outputs.values()]), axis=0)
    if save_states:
        finite = finite & jnp.all(jnp.isfinite(traj.ys), axis=(-2, -1))
    return traj, (traj.result != 0) | ~finite


def simulate_batch(model: DynamicsModel, winds, *, batch_model=False, batch_wind=True, duration=350.0,
                   save_every=0.5, y0=None, solver=DEFAULT_SOLVER, rtol=1e-6, atol=1e-6, max_steps=None, dt0=0.01,
                   pad_to=None, mesh="auto", linear_solver="block", pid=(0.3, 0.4, 0.0), newton=None,
                   save_states=False, outputs=OUTPUT_KEYS):
    """``simulate`` over a batch, in one vmapped solve.

    winds: a wind Module whose leaves carry a leading batch axis (gust amplitudes:
    ``jax.vmap(lambda a: thesis_wind('thesis-sim4', a))(amplitudes)``; turbulence seeds:
    ``jax.vmap(DrydenTurbulence.from_seed)(keys)``), or one wind with ``batch_wind=False``.
    model: one DynamicsModel, or with ``batch_model=True`` a stack (``stack_models``) of
    vehicles. A member that fails (a failed solve: diffrax's result code, or a non-finite
    output) does not stop the others: ``failed`` (bool per member) says which, with
    ``Trajectory.result``.

    pad_to: pad the batch to this many members (repeats of member 0, dropped again) so a
    short last chunk reuses the compiled solve. mesh: 'auto' shards the batch axis across
    all JAX devices when there are several (``batch_mesh``; the batch is padded to a
    multiple of the device count); None keeps one device; or a 1-D Mesh named 'batch'.

    linear_solver, pid, newton: as in ``simulate``. save_states: keep every member's state
    history in ``Trajectory.ys`` (default False: ys is None and only the outputs are saved,
    which is cheaper). outputs: the OUTPUT_KEYS to save (default all; a Monte Carlo of peak
    tensions saves only "tension_N", which makes each sample cheaper under vmap).

    Returns (Trajectory with a leading batch axis, failed (B,) bool).
    """
    if not (batch_model or batch_wind):
        raise InputError("simulate_batch: batch over the winds, the models or both")
    ts = jnp.asarray(save_times(duration, save_every))
    outputs = tuple(outputs)
    unknown = [k for k in outputs if k not in OUTPUT_KEYS]
    if unknown or not outputs:
        raise InputError(f"simulate_batch outputs {unknown or list(outputs)}: choose from {', '.join(OUTPUT_KEYS)}")
    max_steps = (20_000 if solver in IMPLICIT else 500_000) if max_steps is None else int(max_steps)
    B = _batch_size(winds if batch_wind else model)
    if batch_model and batch_wind and _batch_size(model) != B:
        raise InputError("simulate_batch: the models and the winds must have the same batch size")
    if mesh == "auto":
        mesh = batch_mesh()
    size = max(B, int(pad_to or 0))
    if mesh is not None:
        n_dev = mesh.devices.size
        size = -(-size // n_dev) * n_dev
    if batch_wind:
        winds = _pad_and_shard(winds, size, mesh)
    if batch_model:
        model = _pad_and_shard(model, size, mesh)
    y0 = None if y0 is None else jnp.asarray(y0, float)
    traj, failed = _solve_batch(model, winds, y0, ts, solver, jnp.asarray(rtol, float), jnp.asarray(atol, float),
                                max_steps, jnp.asarray(dt0, float), bool(batch_model), bool(batch_wind), linear_solver,
                                tuple(float(c) for c in pid), None if newton is None else tuple(float(c) for c in newton),
                                bool(save_states), outputs)
    if size != B:
        traj = jax.tree.map(lambda x: x[:B] if eqx.is_array(x) and jnp.ndim(x) > 0 else x, traj)  # ys None stays
        failed = failed[:B]
    return traj, failed


# ----------------------------------------------------------------------------------------
# Linearisation about a steady equilibrium (consistency with the linear model, chapter 4)
# ----------------------------------------------------------------------------------------

# Envelope states of the two symmetric families in the state's envelope block
# (U V W P Q R Psi Theta Phi x y z): longitudinal (U, W, Q, Theta, x, z) and lateral
# (V, P, R, Psi, Phi, y). About an equilibrium in a wind along earth x with the envelope in
# the x-z plane the Jacobian decouples exactly into the two families (tether node x, z and
# u, w components go with the longitudinal one, y and v with the lateral one).
LONGITUDINAL_ENVELOPE = (0, 2, 4, 7, 9, 11)
LATERAL_ENVELOPE = (1, 3, 5, 6, 8, 10)


def linearise(model: DynamicsModel, wind_velocity, state=None):
    """(J, state): the Jacobian d(rhs)/dy (jax.jacfwd, state_size x state_size) about the
    steady equilibrium in the constant wind ``wind_velocity`` (3,) (``equilibrium_state``
    unless ``state`` is given). Raises if the equilibrium did not converge."""
    wind_velocity = jnp.asarray(wind_velocity, float)
    if state is None:
        state, result = equilibrium_state(model, wind_velocity)
        if int(result) != 0:
            raise RuntimeError(f"linearise: the equilibrium did not converge (optimistix result {int(result)})")
    wind = ConstantWind(velocity=wind_velocity)
    J = eqx.filter_jit(lambda m, y, w: jax.jacfwd(lambda z: m.rhs(0.0, z, w))(y))(model, state, wind)
    return J, state


def quasi_static_envelope_matrix(model: DynamicsModel, J):
    """The 12 x 12 envelope Jacobian with the tether condensed quasi-statically: the nodes
    carry no inertia and follow the envelope through static equilibrium (zero node
    accelerations at zero node velocity), dp = -A_pp^-1 A_pe de. This is the linear model's
    (chapter 4) reading of the tether: a massless cable whose stiffness at the confluence
    point is all it contributes. The tether's own damping (node drag, Cv) drops out except
    through the top segment's Cv term (set Cv = 0 to remove it)."""
    J = jnp.asarray(J)
    n = 6 * (model.nodes - 1)
    vel = (6 * jnp.arange(model.nodes - 1)[:, None] + jnp.arange(3)[None, :]).reshape(-1)
    pos = vel + 3
    env = n + jnp.arange(12)
    A_pp = J[vel][:, pos]
    A_pe = J[vel][:, env]
    dp = -jnp.linalg.solve(A_pp, A_pe)
    return J[env][:, env] + J[env][:, pos] @ dp


def family_eigenvalues(A12):
    """{"longitudinal": (6,), "lateral": (6,)} complex eigenvalues of a 12 x 12 envelope
    matrix (``quasi_static_envelope_matrix``), split into the symmetric families."""
    A12 = np.asarray(A12)
    out = {}
    for name, idx in (("longitudinal", LONGITUDINAL_ENVELOPE), ("lateral", LATERAL_ENVELOPE)):
        out[name] = np.linalg.eigvals(A12[np.ix_(idx, idx)])
    return out


def envelope_dominated_modes(model: DynamicsModel, J, threshold=0.5):
    """Eigenvalues of the full Jacobian (Im >= 0) whose mode shape carries more than
    ``threshold`` of its kinetic energy in the envelope (mb + I_AM translation and I_B + I_AI
    rotation) rather than in the tether's lumped masses: a list of (eigenvalue, fraction,
    family) with family "longitudinal" or "lateral"."""
    J = np.asarray(J)
    N = model.nodes
    n = 6 * (N - 1)
    lam, V = np.linalg.eig(J)
    m = np.asarray(model.envelope_mass + model.vehicle.mass.apparent_mass)
    I = np.asarray(model.inertia_matrix())
    mt = float(model.segment_mass)
    node_comp = np.tile(np.arange(6), N - 1)
    lon_mask = np.zeros(n + 12, bool)
    lon_mask[:n] = np.isin(node_comp, [0, 2, 3, 5])
    lon_mask[n + np.array(LONGITUDINAL_ENVELOPE)] = True
    out = []
    for k in range(lam.size):
        if lam[k].imag < 0:
            continue
        vec = V[:, k] / np.linalg.norm(V[:, k])
        nodes = vec[:n].reshape(N - 1, 6)[:, 0:3]
        e = vec[n:]
        ke_env = float(np.sum(m * np.abs(e[0:3]) ** 2) + np.real(np.conj(e[3:6]) @ I @ e[3:6]))
        ke_tet = mt * float(np.sum(np.abs(nodes) ** 2))
        frac = ke_env / (ke_env + ke_tet) if ke_env + ke_tet > 0 else 0.0
        if frac > threshold:
            family = "longitudinal" if np.linalg.norm(vec[lon_mask]) > np.linalg.norm(vec[~lon_mask]) else "lateral"
            out.append((complex(lam[k]), frac, family))
    return out
