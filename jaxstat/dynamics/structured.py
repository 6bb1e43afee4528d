"""Linear solves that exploit the structure of the chapter-5 Jacobian.

The state is ordered node by node (velocity then position, 6 states each, for the N - 1
moving nodes) with the envelope's 12 states last. Node k's acceleration depends only on
nodes k - 1, k, k + 1 (the two segments it joins) and the top node's on the envelope through
the confluence point; a node's position rate is its velocity. So J is block tridiagonal
with a bordered 12 x 12 envelope block, and (I - c J) can be factorised in O(N).

``TetherStageSolve`` (for ``rosenbrock.Rodas4``) builds the blocks directly from the SAME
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
through a 12 x 12 Schur complement (inverted with partial pivoting).

``BlockTridiagonal`` is the lineax counterpart for diffrax's Kvaerno solvers, which pass a
generic operator: it extracts the 6 x 6 blocks with 30 Jacobian-vector products.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
from jax import lax

from . import tether as tether_mod
from .model import ENVELOPE_STATES, NODE_STATES, DynamicsModel
from .rosenbrock import AbstractStageSolve
from .smallmat import inv3, mm as _mm, mv as _mv, mv_unrolled as _mvu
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
            raise ValueError("TetherStageSolve needs nodes >= 2 (one moving tether node); use DenseStageSolve")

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
        Jx, Jv, J_ee, J_ex, J_ev, J_ve = self.jacobian_blocks(t, y, args)
        Tw = -c * Jv - (c * c) * Jx
        D = jnp.eye(3) + Tw[1]
        L = Tw[0]  # L[0] couples to the anchor: multiplied by zero below
        U = Tw[2].at[-1].set(0.0)  # the top node's upper neighbour is the envelope (bordered)

        def fwd(c_prev, x):
            d, lo, up = x
            dinv = inv3(d - _mm(lo, c_prev))
            ck = _mm(dinv, up)
            return ck, (dinv, ck)

        _, (Dinv, Cs) = lax.scan(fwd, jnp.zeros((3, 3)), (D, L, U), unroll=self.unroll)
        # The envelope enters the top node's rows through P = c J_ve: after forward
        # elimination the top unknown is g_top + Z_top de with Z_top = Dinv_top P.
        z_top = _mm(Dinv[-1], c * J_ve)
        Q = c * J_ev + (c * c) * J_ex
        schur = jnp.eye(ENVELOPE_STATES) - c * J_ee - Q @ z_top
        return c, Jx, L, Dinv, Cs, z_top, Q, J_ex, jnp.linalg.inv(schur)

    def solve(self, state, b):
        c, Jx, L, Dinv, Cs, z_top, Q, J_ex, schur_inv = state
        n = self.model.nodes - 1
        bn = b[:NODE_STATES * n].reshape(n, NODE_STATES)
        b1, b2 = bn[:, 0:3], bn[:, 3:6]
        f = b[NODE_STATES * n:]
        zero = jnp.zeros((1, 3))
        b2_lo = jnp.concatenate([zero, b2[:-1]])
        b2_hi = jnp.concatenate([b2[1:], zero])
        mv = _mvu if self.batched else _mv
        r = b1 + c * (mv(Jx[0], b2_lo) + mv(Jx[1], b2) + mv(Jx[2], b2_hi))

        def fwd(g_prev, x):
            dinv, lo, rk = x
            g = _mv(dinv, rk - _mv(lo, g_prev))
            return g, g

        _, g = lax.scan(fwd, jnp.zeros(3), (Dinv, L, r), unroll=self.unroll)
        de = mv(schur_inv, f + c * mv(J_ex, b2[-1]) + mv(Q, g[-1]))
        dv_top = g[-1] + mv(z_top, de)

        def bwd(v_next, x):
            gk, ck = x
            vk = gk - _mv(ck, v_next)
            return vk, vk

        _, dv = lax.scan(bwd, dv_top, (g[:-1], Cs[:-1]), reverse=True, unroll=self.unroll)
        dv = jnp.concatenate([dv, dv_top[None]])
        dx = b2 + c * dv
        return jnp.concatenate([jnp.concatenate([dv, dx], axis=1).reshape(-1), de])


class BlockTridiagonal(lx.AbstractLinearSolver):
    """A lineax linear solver for the chapter-5 model's Newton matrices (I - h gamma J).

    The state is ordered node by node (6 states each for the N - 1 moving nodes) with the
    envelope's 12 states last; node k couples only to nodes k - 1 and k + 1 and the envelope
    only to the top node, so J is block tridiagonal with a 12 x 12 last block. ``init``
    extracts the blocks with 30 Jacobian-vector products whatever N is (the node columns
    coloured by k mod 3, plus the 12 envelope columns) instead of materialising the dense
    matrix (6 (N - 1) + 12 products), and factorises by block Gaussian elimination (block
    Thomas algorithm; the 6 x 6 and 12 x 12 pivots inverted with partial pivoting): O(N)
    work and memory instead of O(N^3). The vectors are the flat state arrays.
    """

    nodes: int = eqx.field(static=True)

    def _blocks(self, operator):
        n = self.nodes - 1
        size = NODE_STATES * n + ENVELOPE_STATES
        eye6 = jnp.eye(NODE_STATES)
        seeds = []
        for c in range(3):
            mask = (jnp.arange(n) % 3 == c).astype(float)
            for i in range(NODE_STATES):
                node_part = (mask[:, None] * eye6[i][None, :]).reshape(-1)
                seeds.append(jnp.concatenate([node_part, jnp.zeros(ENVELOPE_STATES)]))
        for i in range(ENVELOPE_STATES):
            seeds.append(jnp.zeros(size).at[NODE_STATES * n + i].set(1.0))
        seeds = jnp.stack(seeds)
        cols = jax.vmap(operator.mv)(seeds)  # (30, size): A @ seed
        node_cols = cols[:18].reshape(3, NODE_STATES, size)  # [colour, component, row]
        env_cols = cols[18:]  # [env component, row]
        rows_nodes = node_cols[:, :, :NODE_STATES * n].reshape(3, NODE_STATES, n, NODE_STATES)
        # block[k, j] = A[rows of node k, cols of node j] for j of colour j % 3: rows_nodes[j % 3, :, k, :].T
        k = jnp.arange(n)
        diag = jnp.transpose(rows_nodes[k % 3, :, k, :], (0, 2, 1))  # (n, 6, 6)
        lower = jnp.transpose(rows_nodes[(k[1:] - 1) % 3, :, k[1:], :], (0, 2, 1))  # A[k, k-1], k = 1..n-1
        upper = jnp.transpose(rows_nodes[(k[:-1] + 1) % 3, :, k[:-1], :], (0, 2, 1))  # A[k, k+1], k = 0..n-2
        top = (n - 1) % 3
        a_et = node_cols[top, :, NODE_STATES * n:].T  # (12, 6) A[env, top node]
        a_te = env_cols[:, NODE_STATES * (n - 1):NODE_STATES * n].T  # (6, 12) A[top node, env]
        a_ee = env_cols[:, NODE_STATES * n:].T  # (12, 12)
        return diag, lower, upper, a_te, a_et, a_ee

    @staticmethod
    def _factor(blocks):
        diag, lower, upper, a_te, a_et, a_ee = blocks
        n = diag.shape[0]
        inv0 = jnp.linalg.inv(diag[0])
        if n > 1:
            def fwd(carry, x):
                c_prev = carry
                d, lo, up = x
                dinv = jnp.linalg.inv(d - lo @ c_prev)
                return dinv @ up, (dinv, dinv @ up)

            # nodes 1..n-2 have a node above them; the top node's upper block is a_te.
            c0 = inv0 @ upper[0]
            if n > 2:
                _, (dinvs, cs) = lax.scan(fwd, c0, (diag[1:n - 1], lower[:n - 2], upper[1:]))
                dinvs = jnp.concatenate([inv0[None], dinvs])
                cs = jnp.concatenate([c0[None], cs])
            else:
                dinvs, cs = inv0[None], c0[None]
            dinv_top = jnp.linalg.inv(diag[n - 1] - lower[n - 2] @ cs[-1])
            dinvs = jnp.concatenate([dinvs, dinv_top[None]])
        else:
            dinv_top = inv0
            dinvs, cs = inv0[None], jnp.zeros((0, NODE_STATES, NODE_STATES))
        c_top = dinv_top @ a_te  # (6, 12)
        env_inv = jnp.linalg.inv(a_ee - a_et @ c_top)
        return dinvs, cs, c_top, env_inv

    def init(self, operator, options):
        del options
        if self.nodes < 2:
            raise ValueError("BlockTridiagonal needs nodes >= 2 (one moving tether node)")
        blocks = self._blocks(operator)
        return blocks, self._factor(blocks)

    def compute(self, state, vector, options):
        del options
        (diag, lower, upper, a_te, a_et, a_ee), (dinvs, cs, c_top, env_inv) = state
        n = self.nodes - 1
        b = vector[:NODE_STATES * n].reshape(n, NODE_STATES)
        b_env = vector[NODE_STATES * n:]
        g0 = dinvs[0] @ b[0]
        if n > 1:
            def fwd(g_prev, x):
                dinv, lo, bk = x
                g = dinv @ (bk - lo @ g_prev)
                return g, g

            _, gs = lax.scan(fwd, g0, (dinvs[1:], lower, b[1:]))
            gs = jnp.concatenate([g0[None], gs])
        else:
            gs = g0[None]
        x_env = env_inv @ (b_env - a_et @ gs[-1])
        x_top = gs[-1] - c_top @ x_env
        if n > 1:
            def bwd(x_next, x):
                g, c = x
                xk = g - c @ x_next
                return xk, xk

            _, xs = lax.scan(bwd, x_top, (gs[:-1], cs), reverse=True)
            xs = jnp.concatenate([xs, x_top[None]])
        else:
            xs = x_top[None]
        solution = jnp.concatenate([xs.reshape(-1), x_env])
        ok = jnp.all(jnp.isfinite(solution))
        return solution, lx.RESULTS.where(ok, lx.RESULTS.successful, lx.RESULTS.singular), {}

    def transpose(self, state, options):
        (diag, lower, upper, a_te, a_et, a_ee), _ = state
        t = lambda a: jnp.swapaxes(a, -1, -2)  # noqa: E731
        blocks = (t(diag), t(upper), t(lower), t(a_et), t(a_te), t(a_ee))
        return (blocks, self._factor(blocks)), options

    def conj(self, state, options):
        return state, options

    def assume_full_rank(self):
        return True


