"""The lumped-mass tether (thesis §5.4, eqs 5.16-5.18, 5.25-5.27).

The tether is N straight spring-damper segments between N + 1 nodes: node 1 is the anchor
(fixed at the origin), nodes 2..N are lumped masses mt = (tether mass)/N, and the top end
of segment N is the confluence point on the envelope. Segment j carries

    T_j = max(T0_j + Ks (l_j - l0) + Cv dl_j/dt, 0)                     (eqs 5.16-5.17)

with Ks = EA/l0, Cv = (c l)/l0 and a static pretension T0_j = FT0 - (N - j) mt g so that the
vertical tether at zero wind starts in equilibrium (ERRATA, chapter 5). A slack segment pulls
nothing; the max is written smoothly, 0.5 (T + sqrt(T^2 + eps^2)), so its derivative is
finite everywhere (and the implicit solvers' Newton iterations see a smooth function).

Node j also carries the normal drag of the segment above it (eq 5.26):
D_j = -1/2 rho CDc dc l0 |vn| vn, vn = the part of (v_j - wind) normal to segment j.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..constants import G
from ..numerics import dot
from ..tether import normal_drag_per_length


def safe_norm(v):
    """|v| along the last axis with a finite (zero) gradient at v = 0 (double-where)."""
    sq = dot(v, v)
    pos = sq > 0.0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def smooth_positive(x, width):
    """0.5 (x + sqrt(x^2 + width^2)): max(x, 0) rounded over |x| ~ width; smooth everywhere."""
    return 0.5 * (x + jnp.sqrt(x * x + width * width))


def pretensions(FT0, segment_weight, nodes):
    """Static pretension T0_j = FT0 - (N - j) mt g of segments j = 1..N (anchor up), N."""
    j = jnp.arange(1, nodes + 1, dtype=float)
    return FT0 - (nodes - j) * segment_weight


def segment_forces(seg, dseg, *, rest_length, stiffness, damping, pretension, slack_width):
    """The forces F_Tj = T_j u_j (N, 3) of N segments, their tensions (N,) and unit vectors
    (N, 3), from each segment's vector seg_j = x_{j+1} - x_j (N, 3) and its rate dseg_j,
    earth axes. F_Tj pulls the lower node up towards the upper one and the upper node down.
    """
    length = safe_norm(seg)
    length_safe = jnp.where(length > 0.0, length, 1.0)
    rate = dot(seg, dseg) / length_safe  # eq 5.18
    tension = smooth_positive(pretension + stiffness * (length - rest_length) + damping * rate, slack_width)
    unit = seg / length_safe[:, None]
    return tension[:, None] * unit, tension, unit


def segment_tensions(positions, velocities, **params):
    """Tension (N,) and unit vectors (N, 3) of the N segments between N + 1 nodes.

    positions, velocities: (N + 1, 3) of all nodes from the anchor (row 0) to the confluence
    point (row N), earth axes. Unit vectors point up the tether (node j -> node j + 1).
    params: those of ``segment_forces``.
    """
    _, tension, unit = segment_forces(positions[1:] - positions[:-1], velocities[1:] - velocities[:-1], **params)
    return tension, unit


def node_drag(velocities, wind, unit, *, rho, diameter, drag_coefficient, rest_length):
    """Normal drag (M, 3) on nodes with velocities (M, 3) and segment-above unit vectors (M, 3):
    n_d(|vn|) l0 along -vn, with the statics' drag per length n_d = CDc dc rho V^2 / 2 (§3.4.1)."""
    rel = velocities - wind[None, :]
    vn = rel - dot(rel, unit)[..., None] * unit
    speed = safe_norm(vn)
    per_unit_speed_sq = normal_drag_per_length(rho, 1.0, diameter, drag_coefficient)
    return -per_unit_speed_sq * rest_length * speed[:, None] * vn


def node_gravity(segment_mass):
    """The weight (3,) of one lumped node, earth axes (z down)."""
    return jnp.array([0.0, 0.0, 1.0]) * segment_mass * G


def chain_accelerations(positions, velocities, wind, *, rho, rest_length, stiffness, damping, pretension,
                        segment_mass, diameter, drag_coefficient, slack_width):
    """Accelerations (M, 3) of the M interior nodes of a chain of M + 2 nodes (eq 5.26), the
    tensions (M + 1,) and forces F_T (M + 1, 3) of its segments.

    positions, velocities: (M + 2, 3), earth axes, from the bottom end to the top end (the
    ends are held: the anchor, the confluence point); pretension: (M + 1,) of the segments.
    Node k moves under (F_T above - F_T below + drag + weight) / mt, the drag from its own
    velocity normal to the segment above it. The whole tether is one chain (M = N - 1); the
    implicit solvers' Jacobian evaluates the same function on the three-node window around
    each node (M = 1).
    """
    force, tension, unit = segment_forces(positions[1:] - positions[:-1], velocities[1:] - velocities[:-1],
                                          rest_length=rest_length, stiffness=stiffness, damping=damping,
                                          pretension=pretension, slack_width=slack_width)
    drag = node_drag(velocities[1:-1], wind, unit[1:], rho=rho, diameter=diameter, drag_coefficient=drag_coefficient,
                     rest_length=rest_length)
    net = force[1:] - force[:-1] + node_gravity(segment_mass)[None, :] + drag
    return net / segment_mass, tension, force


def node_accelerations(node_pos, node_vel, top_pos, top_vel, wind, **params):
    """Accelerations (N - 1, 3) of the moving nodes (eq 5.26), segment tensions (N,) and
    the force vector F_T (3,) that segment N exerts at its top end on the confluence point's
    side, pointing down the tether from the envelope (the envelope feels -F_T; eq 5.21).

    node_pos, node_vel: (N - 1, 3) for nodes 2..N; top_pos, top_vel: the confluence point;
    params: those of ``chain_accelerations``.
    """
    anchor = jnp.zeros((1, 3))
    positions = jnp.concatenate([anchor, node_pos, top_pos[None, :]], axis=0)
    velocities = jnp.concatenate([anchor, node_vel, top_vel[None, :]], axis=0)
    acc, tension, force = chain_accelerations(positions, velocities, wind, **params)
    return acc, tension, force[-1]
