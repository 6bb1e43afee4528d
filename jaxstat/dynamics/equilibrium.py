"""The settled state of the chapter-5 model in a steady wind (Newton on the full right-hand
side), and its first guess: a straight tether at the statics' trim."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import optimistix as optx

from ..cache import loop_emitters_jit
from ..numerics import pivoted_inverse
from ..operating import operating_point
from .model import DynamicsModel, body_to_earth
from .winds import ConstantWind


@loop_emitters_jit
def equilibrium_state(model: DynamicsModel, wind_velocity, *, guess=None, rtol=1e-10, atol=1e-8, max_steps=100):
    """The state at rest in a constant wind (3,) (m/s, earth axes): every velocity and rate
    zero, and the Euler angles, the CM position and the node positions such that every
    acceleration vanishes. Newton's method from ``guess`` (default: ``straight_tether_guess``).

    Differentiable (forward and reverse mode, first derivatives) by the implicit function
    theorem: the root z* is found without derivatives, and the state returned is one more Newton
    step from it, z* - J^-1 F(z*), with J = dF/dz at z* held constant; its derivative is
    -J^-1 dF/dp, the theorem's, and its value z* improved by a step below the tolerance. Not
    through optimistix's implicit adjoint: its derivative rule traces Newton's and lineax's error
    checks as host callbacks, which kept every program that differentiates a settled state (the
    gust objective's gradient) out of JAX's persistent compilation cache.

    Returns (state, result): result is optimistix's ``optx.RESULTS`` item
    (``optx.RESULTS.successful`` when converged; ``singular`` where the Jacobian at the root is
    singular, so the final step is not finite).
    """
    n_moving = model.nodes - 1
    if guess is None:
        guess = straight_tether_guess(model, wind_velocity)
    _, pos0, env0 = model.split(guess)

    def unpack(z):
        angles = z[0:3]
        cm = z[3:6]
        nodes = z[6:].reshape(n_moving, 3)
        env = jnp.concatenate([jnp.zeros(6), angles, cm])
        return model.join(jnp.zeros((n_moving, 3)), nodes, env)

    def residual(m, w, z):
        dy = m.rhs(0.0, unpack(z), ConstantWind(velocity=w))
        acc, _, env_dot = m.split(dy)
        # Scale the accelerations to forces so that Newton's tolerance is in Newtons.
        mass = m.envelope_mass + m.vehicle.mass.apparent_mass
        inertia = m.inertia_matrix()
        return jnp.concatenate([env_dot[0:3] * mass, inertia @ env_dot[3:6] / m.vehicle.envelope.reference_length,
                                (acc * m.segment_mass).reshape(-1)])

    # The root, without derivatives (frozen inputs: optimistix's own derivative rule is never traced).
    frozen, w_frozen = jax.lax.stop_gradient((model, wind_velocity))
    z0 = jax.lax.stop_gradient(jnp.concatenate([env0[6:9], env0[9:12], pos0.reshape(-1)]))
    sol = optx.root_find(lambda z, args: residual(frozen, w_frozen, z), optx.Newton(rtol=rtol, atol=atol), z0,
                         max_steps=max_steps, throw=False)
    root = sol.value
    # One Newton step from the root with the Jacobian held constant: the implicit function
    # theorem's derivative, -J^-1 dF/dp (the docstring).
    J = jax.jacfwd(lambda z: residual(frozen, w_frozen, z))(root)
    z = root - pivoted_inverse(J) @ residual(model, wind_velocity, root)
    # a singular Jacobian at the root makes the step non-finite: a failed solve, not a state
    result = optx.RESULTS.where(jnp.all(jnp.isfinite(z)), sol.result, optx.RESULTS.singular)
    return unpack(z), result


def straight_tether_guess(model: DynamicsModel, wind_velocity):
    """A state at rest with a straight tether at the operating point's tension angle gamma1
    (``jaxstat.operating.operating_point``: the statics' trim at the model's density) and the
    envelope at its angle of attack, facing the horizontal wind ``wind_velocity`` (3,). Where
    the vehicle has no trim, the operating point's substitute state (alpha 0, gamma1 45 deg)."""
    wind_velocity = jnp.asarray(wind_velocity, float)
    speed = jnp.linalg.norm(wind_velocity[:2])
    chi = jnp.arctan2(wind_velocity[1], wind_velocity[0])
    op = operating_point(model.vehicle, speed, rho=model.rho, elements=1, throw=False)
    L = model.vehicle.tether.length
    N = model.nodes
    s = jnp.arange(1, N + 1, dtype=float) / N * L
    horiz = s * jnp.cos(op.gamma1)
    nodes = jnp.stack([horiz * jnp.cos(chi), horiz * jnp.sin(chi), -s * jnp.sin(op.gamma1)], axis=1)
    yaw = chi + math.pi
    r_cp, _ = model.arms()
    R = body_to_earth(yaw, op.alpha, 0.0)
    cm = nodes[-1] - R @ r_cp
    env = jnp.concatenate([jnp.zeros(6), jnp.stack([yaw, op.alpha, 0.0]), cm])
    return model.join(jnp.zeros((N - 1, 3)), nodes[:-1], env)


__all__ = ["equilibrium_state", "straight_tether_guess"]
