"""Batches of nonlinear runs (thesis chapter 5) in one vmapped solve: stacking vehicles,
padding a batch to a compiled size, sharding it over the host's CPU cores as JAX devices.

``simulate_batch`` is ``jaxstat.dynamics.simulate`` over a batch of winds, of models or of
both. This module sits above ``jaxstat.dynamics``; importing it starts no JAX backend (the
device setup of ``use_cpu_devices`` only works before the first computation).
"""

from __future__ import annotations

import os

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .dynamics import (
    DEFAULT_SOLVER,
    OUTPUT_KEYS,
    SIMULATION_CODES,
    DynamicsModel,
    SimulationResults,
    SolveConfig,
    check_initial_state,
    check_stiffness,
    check_wind_covers,
    initial_state,
    save_times,
    solve,
)
from .cache import LOOP_EMITTERS, cached
from .errors import InputError


def stack_models(models):
    """Stack DynamicsModels of one structure (same N) into one whose array leaves carry a
    leading batch axis: the ``model`` argument of ``simulate_batch(..., batch_model=True)``."""
    models = list(models)
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *models)


def _batch_size(tree, argument):
    leaves = [x for x in jax.tree.leaves(eqx.filter(tree, eqx.is_array)) if jnp.ndim(x) > 0]
    if not leaves:
        raise InputError(argument, "has no array leaves with a batch axis")
    return int(leaves[0].shape[0])


def pad_and_shard(tree, size, mesh):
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
    """A 1-D jax.sharding.Mesh named 'batch' over ``devices`` (default: this process's own,
    ``jax.local_devices()``: in a multi-process study every process solves its own chunks),
    or None when there is only one device."""
    devices = jax.local_devices() if devices is None else list(devices)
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
        raise InputError("count", f"must be at least 1, got {count}")
    try:
        jax.config.update("jax_num_cpu_devices", count)
    except RuntimeError:  # the backends already run
        return False
    return True


def _solve_batch_body(models, winds, y0, ts, config, batch_model, batch_wind):
    def one(m, w):
        y = initial_state(m) if y0 is None else y0
        return solve(m, w, y, ts, config)

    traj = eqx.filter_vmap(one, in_axes=(0 if batch_model else None, 0 if batch_wind else None))(models, winds)
    # traj.check covers the solve, non-finite outputs and states, and the plausibility guards.
    return traj, ~traj.ok


# A batch of runs recomputes nothing (a derivative through it is the caller's, under its own
# jit). A cached entry: a warm Monte Carlo study, or a study's worker process, loads the compiled
# batch instead of tracing diffrax's loop again; a batch sharded over several devices is its own
# entry, exported for that many devices (``cache._layout``).
_solve_batch = cached(_solve_batch_body, name="simulate_batch", notice="simulate_batch",
                      compiler_options=LOOP_EMITTERS)


def failure_codes(traj):
    """Host-side: the ``SimulationResults`` name of each member of a batch's Trajectory
    (a numpy array of str: "successful", "solver_failed", "non_finite", "below_ground",
    "overstretched", "tension_too_high")."""
    names = np.full(np.shape(np.asarray(traj.ok)), "successful", dtype=object)
    for name in SIMULATION_CODES:
        names[np.asarray(traj.check == getattr(SimulationResults, name))] = name
    return names.reshape(-1).astype(str)


def failures(traj):
    """Host-side: the failed members of a batch's Trajectory, a list of dicts (index order)
    with "index" (int), "code" (the ``SimulationResults`` name, ``failure_codes``), "reason"
    (that code's message: the same for every member that failed the same way) and "message"
    (``Trajectory.message``: the guard and the time of its first sample, or the solver's message
    for a failed solve). Empty when every member succeeded."""
    ok = np.asarray(traj.ok).reshape(-1)
    codes = failure_codes(traj)
    out = []
    for i in np.flatnonzero(~ok):
        code = str(codes[i]) if codes[i] != "successful" else "solver_failed"
        out.append({"index": int(i), "code": code, "reason": SimulationResults[getattr(SimulationResults, code)],
                    "message": traj.message(int(i))})
    return out


def simulate_batch(model: DynamicsModel, winds, *, batch_model=False, batch_wind=True, duration=350.0,
                   save_every=0.5, y0=None, solver=DEFAULT_SOLVER, rtol=1e-6, atol=1e-6, max_steps=None, dt0=0.01,
                   pad_to=None, mesh="auto", linear_solver="block", pid=(0.3, 0.4, 0.0), newton=None,
                   save_states=False, outputs=OUTPUT_KEYS):
    """``jaxstat.dynamics.simulate`` over a batch, in one vmapped solve.

    winds: a wind Module whose leaves carry a leading batch axis (gust amplitudes:
    ``jax.vmap(lambda a: thesis_wind('thesis-sim4', a))(amplitudes)``; turbulence seeds:
    ``jax.vmap(DrydenTurbulence.from_seed)(keys)``; ``jaxstat.dynamics.montecarlo_wind``), or
    one wind with ``batch_wind=False``.
    model: one DynamicsModel, or with ``batch_model=True`` a stack (``stack_models``) of
    vehicles. A member that fails does not stop the others: ``failed`` (bool per member,
    ``~Trajectory.ok``) says which, and ``Trajectory.check`` why (``SimulationResults``: a
    failed solve, with the solver's item in ``Trajectory.result`` (``SolverResults``); a non-finite output; a
    plausibility guard: below the ground, overstretched, tension too high; the first
    failing sample's time in ``Trajectory.check_time``). ``failures(traj)`` lists the failed
    members with their codes and messages, ``failure_codes(traj)`` every member's code.
    No statistic should be taken over a failed member's outputs.

    pad_to: pad the batch to this many members (repeats of member 0, dropped again) so a
    short last chunk reuses the compiled solve. mesh: 'auto' shards the batch axis across
    this process's JAX devices when there are several (``batch_mesh``; the batch is padded to a
    multiple of the device count); None keeps one device; or a 1-D Mesh named 'batch'. The
    devices are the process's own (``jax.local_devices()``), in a multi-process study too.

    linear_solver, pid, newton: as in ``simulate``. save_states: keep every member's state
    history in ``Trajectory.ys`` (default False: ys is None and only the outputs are saved,
    which is cheaper). outputs: the OUTPUT_KEYS to save (default all; a Monte Carlo of peak
    tensions saves only "tension_N", which makes each sample cheaper under vmap).

    Returns (Trajectory with a leading batch axis, failed (B,) bool).
    """
    if not (batch_model or batch_wind):
        raise InputError("batch_wind", "batch over the winds, the models or both (batch_model and batch_wind "
                                       "are both False)")
    ts = jnp.asarray(save_times(duration, save_every))
    config = SolveConfig(rtol=rtol, atol=atol, dt0=dt0, solver=solver, max_steps=max_steps,
                         linear_solver=linear_solver, pid=pid, newton=newton, throw=False, save_states=save_states,
                         outputs=outputs, batched=True)
    check_wind_covers(winds, ts)
    check_stiffness(model, config)
    B = _batch_size(winds, "winds") if batch_wind else _batch_size(model, "model")
    if batch_model and batch_wind and _batch_size(model, "model") != B:
        raise InputError("model", f"the models and the winds must have the same batch size, got "
                                  f"{_batch_size(model, 'model')} and {B}")
    if mesh == "auto":
        mesh = batch_mesh()
    size = max(B, int(pad_to or 0))
    if mesh is not None:
        n_dev = mesh.devices.size
        size = -(-size // n_dev) * n_dev
    if batch_wind:
        winds = pad_and_shard(winds, size, mesh)
    if batch_model:
        model = pad_and_shard(model, size, mesh)
    y0 = None if y0 is None else check_initial_state(model, y0)
    traj, failed = _solve_batch(model, winds, y0, ts, config, bool(batch_model), bool(batch_wind))
    if size != B:
        traj = jax.tree.map(lambda x: x[:B] if eqx.is_array(x) and jnp.ndim(x) > 0 else x, traj)  # ys None stays
        failed = failed[:B]
    return traj, failed


__all__ = ["available_cores", "batch_mesh", "pad_and_shard", "failure_codes", "failures", "simulate_batch", "stack_models",
           "use_cpu_devices"]
