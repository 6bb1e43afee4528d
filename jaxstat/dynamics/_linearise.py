"""Linearisation of the chapter-5 model about a steady equilibrium, and its modal analysis
(consistency with the linear model of chapter 4). The modal analysis runs on the host
(numpy eigen-decompositions of a concrete Jacobian)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..cache import loop_emitters_jit
from ..errors import raise_if_failed
from .equilibrium import equilibrium_state
from .model import DynamicsModel
from .winds import ConstantWind

# Envelope states of the two symmetric families in the state's envelope block
# (U V W P Q R Psi Theta Phi x y z): longitudinal (U, W, Q, Theta, x, z) and lateral
# (V, P, R, Psi, Phi, y). About an equilibrium in a wind along earth x with the envelope in
# the x-z plane the Jacobian decouples exactly into the two families (tether node x, z and
# u, w components go with the longitudinal one, y and v with the lateral one).
LONGITUDINAL_ENVELOPE = (0, 2, 4, 7, 9, 11)
LATERAL_ENVELOPE = (1, 3, 5, 6, 8, 10)


@loop_emitters_jit
def _rhs_jacobian(model, state, wind):
    """d(rhs)/dy at (0, state) in ``wind`` (forward mode; one program, traced once per model structure)."""
    return jax.jacfwd(lambda z: model.rhs(0.0, z, wind))(state)


def linearise(model: DynamicsModel, wind_velocity, state=None):
    """(J, state): the Jacobian d(rhs)/dy (jax.jacfwd, state_size x state_size) about the
    steady equilibrium in the constant wind ``wind_velocity`` (3,) (``equilibrium_state``
    unless ``state`` is given). Raises ``jaxstat.errors.SolveError`` if the equilibrium did
    not converge."""
    wind_velocity = jnp.asarray(wind_velocity, float)
    if state is None:
        state, result = equilibrium_state(model, wind_velocity)
        raise_if_failed(result, "equilibrium")
    wind = ConstantWind(velocity=wind_velocity)
    J = _rhs_jacobian(model, state, wind)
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


__all__ = ["LATERAL_ENVELOPE", "LONGITUDINAL_ENVELOPE", "envelope_dominated_modes", "family_eigenvalues",
           "linearise", "quasi_static_envelope_matrix"]
