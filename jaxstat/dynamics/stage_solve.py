"""The Rosenbrock stage solve that exploits the structure of the chapter-5 Jacobian.

The state is ordered node by node (velocity then position, 6 states each, for the N - 1
moving nodes) with the envelope's 12 states last. Node k's acceleration depends only on
nodes k - 1, k, k + 1 (the two segments it joins) and the top node's on the envelope through
the confluence point; a node's position rate is its velocity. So J is block tridiagonal
with a bordered 12 x 12 envelope block, and (I - c J) can be factorised in O(N).

``TetherStageSolve`` (for ``jaxstat.numerics.Rodas4``) builds the blocks directly from the SAME
functions as the right-hand side: ``jax.jacrev`` of ``tether.chain_accelerations`` on the
three-node window around each node (vmapped over the nodes), or in a vmapped batch, where it
runs faster, Jacobian-vector products of the segment forces and node drags that function is
made of; and ``jax.jacfwd`` of the envelope's rates (``DynamicsModel.envelope_rates``) with
respect to the envelope and the top segment's force (``tether.segment_forces``). With
dx_k = b2_k + c dv_k the node position unknowns are eliminated, leaving a block-tridiagonal
system in the node velocities with 3 x 3 blocks

    T_kj = delta_kj I - c dacc_k/dv_j - c^2 dacc_k/dx_j,

factorised by the block Thomas algorithm (no pivoting: T is I plus c times the damping and
c^2 times the stiffness of the chain, block diagonally dominant), bordered by the envelope
through a 12 x 12 Schur complement (inverted with partial pivoting): the generic
``jaxstat.numerics.factor_bordered`` / ``solve_bordered`` with elementwise 3 x 3 products.

``jaxstat.numerics.BlockTridiagonal`` is the lineax counterpart for diffrax's Kvaerno solvers,
which pass a generic operator: it extracts the 6 x 6 blocks with 30 Jacobian-vector products
and factorises with the same functions.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..errors import InputError
from ..numerics import AbstractStageSolve, factor_bordered, inv3, solve_bordered
from ..numerics import mm as _mm, mv as _mv, mv_unrolled as _mvu
from . import tether as tether_mod
from .model import ENVELOPE_STATES, NODE_STATES, DynamicsModel
from .winds import wind_and_rate


class TetherStageSolve(AbstractStageSolve):
    """The Rosenbrock stage solve (I - c J) x = b for the chapter-5 model, in O(N).

    model: the DynamicsModel whose ``rhs`` is the vector field (N >= 2). batched (static):
    tune the computation for a vmapped batch (``simulate_batch``) instead of one run; both
    compute the same blocks and the same solve, from the right-hand side's own functions:
    - one run (False): the tether's blocks by ``jax.jacrev`` of ``tether.chain_accelerations``
      on the three-node window around each node, small products as reductions;
    - a batch (True): the blocks by Jacobian-vector products of the vectorised
      ``tether.segment_forces`` and ``tether.node_drag`` (each segment's force depends on that
      segment alone, each node's drag on that node and the segment above, so 3 products per
      argument give every segment's 3 x 3 block at once), and the solve's products outside
      the node scans written out (``smallmat.mv_unrolled``).
    Each is the faster one where it is used, measured on this project's CPU (a batch step 1.3x
    faster; a single run's gradient 1.8x slower the batch's way; docs/benchmarks/dynamics.md).
    unroll: the unrolling of the node scans (static).
    """

    model: DynamicsModel
    batched: bool = eqx.field(static=True, default=False)
    unroll: int = eqx.field(static=True, default=1)

    def __check_init__(self):
        if self.model.nodes < 2:
            raise InputError("model", f"TetherStageSolve needs nodes >= 2 (one moving tether node), got "
                                      f"{self.model.nodes}; use DenseStageSolve")

    def _window_blocks(self, P, V, w, params, pretension):
        """(Jx, Jv) by reverse mode over the three-node window around each node (3 outputs,
        18 inputs), vmapped over the nodes."""
        n = self.model.nodes - 1
        window = jnp.arange(n)[:, None] + jnp.arange(3)[None, :]
        segments = jnp.arange(n)[:, None] + jnp.arange(2)[None, :]

        def middle(p3, v3, t0):
            acc, _, _ = tether_mod.chain_accelerations(p3, v3, w, pretension=t0, **params)
            return acc[0]

        Jx, Jv = jax.vmap(jax.jacrev(middle, argnums=(0, 1)))(P[window], V[window], pretension[segments])
        return jnp.transpose(Jx, (2, 0, 1, 3)), jnp.transpose(Jv, (2, 0, 1, 3))  # [window j, node k, out, in]

    def _segment_blocks(self, P, V, w, params, pretension):
        """(Jx, Jv) from the 3 x 3 derivatives of every segment's force and every node's drag.

        ``tether.chain_accelerations`` moves node k (P[k + 1]) by (F_{k+1} - F_k + D_k +
        weight) / mt, with F_j = F(s_j, ds_j) of segment j (s_j = P[j + 1] - P[j]) and
        D_k = D(v_k, s_{k+1})."""
        seg_params = {k: params[k] for k in ("rest_length", "stiffness", "damping", "slack_width")}
        drag_params = {k: params[k] for k in ("rho", "diameter", "drag_coefficient", "rest_length")}
        s, ds = P[1:] - P[:-1], V[1:] - V[:-1]

        def forces(sj, dsj):
            return tether_mod.segment_forces(sj, dsj, pretension=pretension, **seg_params)[0]

        def drag(vk, s_up):
            _, _, unit = tether_mod.segment_forces(s_up, jnp.zeros_like(s_up), pretension=pretension[1:],
                                                   **seg_params)
            return tether_mod.node_drag(vk, w, unit, **drag_params)

        def blocks(f, x, argnum):
            """d f_j / d x_j (M, 3, 3) of a function acting segment by segment (node by node)."""
            def column(e):
                tangents = [jnp.zeros_like(a) for a in x]
                tangents[argnum] = jnp.broadcast_to(e, x[argnum].shape)
                return jax.jvp(f, x, tuple(tangents))[1]
            return jnp.transpose(jax.vmap(column)(jnp.eye(3)), (1, 2, 0))  # [segment, out, in]

        dF_ds, dF_dds = blocks(forces, (s, ds), 0), blocks(forces, (s, ds), 1)  # (N, 3, 3)
        dD_dv, dD_ds = blocks(drag, (V[1:-1], s[1:]), 0), blocks(drag, (V[1:-1], s[1:]), 1)  # (N - 1, 3, 3)
        Fb_s, Fa_s, Fb_v, Fa_v = dF_ds[:-1], dF_ds[1:], dF_dds[:-1], dF_dds[1:]  # segments below, above
        inv_mass = 1.0 / params["segment_mass"]
        Jx = jnp.stack([Fb_s, -(Fa_s + Fb_s + dD_ds), Fa_s + dD_ds]) * inv_mass  # j = k-1, k, k+1
        Jv = jnp.stack([Fb_v, dD_dv - Fa_v - Fb_v, Fa_v]) * inv_mass
        return Jx, Jv

    def jacobian_blocks(self, t, y, wind):
        """(Jx, Jv, J_ee, J_ex, J_ev, J_ve): the nonzero blocks of J = d(rhs)/dy at (t, y).

        Jx, Jv: (3, N - 1, 3, 3) [window node j, node k, acceleration component, component]:
        d acc_k / d x_j and d acc_k / d v_j of the window nodes j = k - 1, k, k + 1 (j = k - 1
        is the anchor for k = 0, j = k + 1 the confluence point for the top node). J_ee
        (12, 12), J_ex, J_ev (12, 3): the envelope's rates w.r.t. the envelope and the top
        node's position and velocity; J_ve (3, 12): the top node's acceleration w.r.t. the
        envelope.
        """
        m = self.model
        node_vel, node_pos, env = m.split(y)
        w, _ = wind_and_rate(wind, t)
        params = m.tether_parameters()
        pretension = params.pop("pretension")
        seg_params = {k: params[k] for k in ("rest_length", "stiffness", "damping", "slack_width")}
        xc, vc = m.confluence_point(env)
        zero = jnp.zeros((1, 3))
        P = jnp.concatenate([zero, node_pos, xc[None]])  # (N + 1, 3): anchor, nodes, confluence point
        V = jnp.concatenate([zero, node_vel, vc[None]])
        tether_blocks = self._segment_blocks if self.batched else self._window_blocks
        Jx, Jv = tether_blocks(P, V, w, params, pretension)

        # The envelope feels the tether only through the top segment's force F_T, which
        # depends on s = x_c - x_top and its rate; its rates depend on the envelope's
        # velocities, rates and angles (the first 9 states) and on F_T, not on its position
        # (the wind is uniform): 12 tangents instead of 18.
        def top_force(s_top, ds_top):
            force, _, _ = tether_mod.segment_forces(s_top[None], ds_top[None], pretension=pretension[-1:],
                                                    **seg_params)
            return force[0]

        s_top, ds_top = xc - node_pos[-1], vc - node_vel[-1]
        F_T = top_force(s_top, ds_top)
        dF_ds, dF_dds = jax.jacrev(top_force, argnums=(0, 1))(s_top, ds_top)
        pos = env[9:12]
        dE_de, dE_dF = jax.jacfwd(lambda e9, F: m.envelope_rates(t, jnp.concatenate([e9, pos]), F, wind)[0],
                                  argnums=(0, 1))(env[0:9], F_T)
        dxc, dvc = jax.jacfwd(m.confluence_point)(env)  # (3, 12) each
        J_ee = jnp.concatenate([dE_de, jnp.zeros((ENVELOPE_STATES, 3))], axis=1) + dE_dF @ (dF_ds @ dxc + dF_dds @ dvc)
        J_ex = -dE_dF @ dF_ds
        J_ev = -dE_dF @ dF_dds
        J_ve = Jx[2, -1] @ dxc + Jv[2, -1] @ dvc
        return Jx, Jv, J_ee, J_ex, J_ev, J_ve

    def factor(self, vf, t, y, args, c):
        del vf  # the vector field is self.model.rhs (tests check the blocks against jacfwd of it)
        return _factor(self, t, y, args, c)

    def _factor(self, t, y, args, c):
        Jx, Jv, J_ee, J_ex, J_ev, J_ve = self.jacobian_blocks(t, y, args)
        Tw = -c * Jv - (c * c) * Jx
        # The system in the node velocities and the envelope, a bordered block-tridiagonal
        # matrix: diagonal blocks I + Tw[1], neighbours Tw[0] (below; Tw[0][0] couples to the
        # anchor, which does not move) and Tw[2] (above; the top node's upper neighbour is the
        # envelope, the border); the top node's rows see the envelope through -c J_ve, the
        # envelope's rows the top node's velocity through -Q.
        Q = c * J_ev + (c * c) * J_ex
        factors = factor_bordered(jnp.eye(3) + Tw[1], Tw[0], Tw[2], -(c * J_ve), -Q,
                                  jnp.eye(ENVELOPE_STATES) - c * J_ee, inv=inv3, mm=_mm, unroll=self.unroll)
        return c, Jx, J_ex, factors

    def solve(self, state, b):
        c, Jx, J_ex, factors = state
        n = self.model.nodes - 1
        bn = b[:NODE_STATES * n].reshape(n, NODE_STATES)
        b1, b2 = bn[:, 0:3], bn[:, 3:6]
        f = b[NODE_STATES * n:]
        zero = jnp.zeros((1, 3))
        b2_lo = jnp.concatenate([zero, b2[:-1]])
        b2_hi = jnp.concatenate([b2[1:], zero])
        mv = _mvu if self.batched else _mv
        r = b1 + c * (mv(Jx[0], b2_lo) + mv(Jx[1], b2) + mv(Jx[2], b2_hi))
        dv, de = solve_bordered(factors, r, f + c * mv(J_ex, b2[-1]), mv=_mv, border_mv=mv, unroll=self.unroll)
        dx = b2 + c * dv
        return jnp.concatenate([jnp.concatenate([dv, dx], axis=1).reshape(-1), de])

@eqx.filter_jit
def _factor(stage_solve: TetherStageSolve, t, y, wind, c):
    """``TetherStageSolve._factor`` as its own jitted function: diffrax traces a solver step up
    to three times, and each trace after the first reuses this one's program."""
    return stage_solve._factor(t, y, wind, c)


__all__ = ["TetherStageSolve"]
