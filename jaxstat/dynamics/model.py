"""The 6-DOF envelope on an N-segment lumped-mass tether: the right-hand side of chapter 5.

State (a flat float64 vector of length 6 (N - 1) + 12), ordered so that the Jacobian is
banded (each node couples to its neighbours; the envelope to the top node only):

    [u_2 v_2 w_2 x_2 y_2 z_2, ..., u_N ... z_N,  U V W P Q R Psi Theta Phi x_e y_e z_e]

node j = 2..N of the tether (node 1 is the fixed anchor): earth-axes velocity and position
(eq 5.27); then the envelope (§5.5): body-axis velocity (m/s) and rates (rad/s), the Euler
angles (rad; yaw Psi, pitch Theta, roll Phi: rotations about k, j, i) and the earth-axes
position of the centre of mass. Earth axes: origin at the anchor, x along the 0-deg wind,
z DOWN. Body axes: x forward (towards the nose), z down, origin at the combined CM.

Forces on the envelope (eqs 5.4-5.22): buoyancy at the centre of buoyancy, gravity at the
CM, aerodynamics from the SAME static coefficients as the statics (``vehicle.aero``),
apparent-mass forces and moments with wind (eqs 5.13-5.14 as printed), and the tether's
top segment at the confluence point. Readings (ERRATA, chapter 5): the pitching moment about
the CM is Cmn transferred exactly from the nose; eq 5.9 keeps only CYbeta, Clbeta, Clp,
Cmq, Cnbeta and Cnr; the rate terms are written 1/4 rho S c^2 V_A C rate (finite at zero
air speed) and alpha = atan2(w_A, u_A); eq 5.15 row 2 is (r_z, 0, -r_x); in eq 5.20 both
terms are transformed to earth axes.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..arrays import as_float
from ..cache import LOOP_EMITTERS, cached
from ..aero import transfer_to_cm
from ..constants import G
from ..errors import InputError
from ..numerics import inv3, mv
from ..statics import dynamic_pressure
from ..vehicle import Aerostat
from . import tether as tether_mod
from .tether import safe_norm
from .winds import wind_and_rate

ENVELOPE_STATES = 12
NODE_STATES = 6
ENVELOPE_NAMES = ("U", "V", "W", "P", "Q", "R", "Psi", "Theta", "Phi", "x", "y", "z")

def _optional_array(x):
    return None if x is None else as_float(x)


def state_size(nodes):
    return NODE_STATES * (nodes - 1) + ENVELOPE_STATES


class DynamicsModel(eqx.Module):
    """The aerostat and the discretisation of its tether.

    vehicle: the Aerostat (every number a differentiable leaf). rho: air density (kg/m^3),
    constant over the envelope and the whole tether (the thesis's reading; default: the
    vehicle's operating condition). nodes: N, the number of tether segments (static).
    slack_width: the rounding (N) of the no-compression clamp of the segment tension.
    tether_unit_mass: the tether's mass per length (kg/m) lumped into the nodes; None (the
    default) takes the vehicle's ``tether.lumped_unit_mass``. The thesis's runs use Table 5.1's
    mt = 29.4 kg per 100 m segment (0.294 kg/m), not Table 3.4's 0.3 kg/m (30 kg; 29.4 is
    wc l0 / 10); the test-aerostat file states 0.294 (docs/validation.md).
    """

    vehicle: Aerostat
    rho: jnp.ndarray = eqx.field(converter=as_float)
    nodes: int = eqx.field(static=True, default=10)
    slack_width: jnp.ndarray = eqx.field(converter=as_float, default=1.0)
    tether_unit_mass: jnp.ndarray | None = eqx.field(converter=_optional_array, default=None)

    def __check_init__(self):
        if not isinstance(self.nodes, int) or self.nodes < 1:
            raise InputError("nodes", f"must be an integer number of tether segments >= 1, got {self.nodes!r}")

    # --- derived parameters -----------------------------------------------------------
    @property
    def rest_length(self):
        """l0 = l / N (m)."""
        return self.vehicle.tether.length / self.nodes

    @property
    def segment_mass(self):
        """mt = (mass per length) l0 (kg)."""
        unit = self.vehicle.tether.lumped_unit_mass if self.tether_unit_mass is None else self.tether_unit_mass
        return unit * self.rest_length

    @property
    def stiffness(self):
        """Ks = EA / l0 (N/m), Table 5.1."""
        return self.vehicle.tether.axial_stiffness / self.rest_length

    @property
    def damping(self):
        """Cv = (c l) / l0 (N s/m), Table 5.1."""
        return self.vehicle.tether.axial_damping / self.rest_length

    @property
    def envelope_mass(self):
        """mb = ms + mg (kg): structure and gas."""
        return self.vehicle.total_mass(self.rho)

    @property
    def free_lift(self):
        """FT0 = B - mb g (N): the tension at the confluence point with no wind (§5.7)."""
        return self.vehicle.buoyancy(self.rho) - self.envelope_mass * G

    @property
    def pretension(self):
        """T0_j (N,) of segments 1..N (anchor up): FT0 - (N - j) mt g (ERRATA)."""
        return tether_mod.pretensions(self.free_lift, self.segment_mass * G, self.nodes)

    def arms(self):
        """(r_cp, r_cb): body-axis vectors (m) from the CM to the confluence point and to the
        centre of buoyancy (eqs 5.23-5.24)."""
        v = self.vehicle
        XG, ZG = v.centre_of_mass(self.rho)
        r_cp = jnp.stack([XG - v.XC, 0.0 * XG, v.ZC - ZG])
        r_cb = jnp.stack([XG - v.mass.XB, 0.0 * XG, v.mass.ZB - ZG])
        return r_cp, r_cb

    def inertia_matrix(self):
        """I_B + I_AI (kg m^2): Table 4.1's body-axis inertia plus diag(0, Iat, Iat) (eq 5.22)."""
        Ixx, Iyy, Izz, Ixz = self.vehicle.mass.inertia
        Iat = self.vehicle.mass.apparent_pitch_inertia
        z = 0.0 * Ixx
        return jnp.array([[Ixx, z, -Ixz], [z, Iyy + Iat, z], [-Ixz, z, Izz + Iat]])

    # --- state --------------------------------------------------------------------------
    def split(self, y):
        """(node velocities (N-1, 3), node positions (N-1, 3), envelope state (12,))."""
        n = self.nodes - 1
        tet = y[: NODE_STATES * n].reshape(n, NODE_STATES)
        return tet[:, 0:3], tet[:, 3:6], y[NODE_STATES * n:]

    def join(self, node_vel, node_pos, envelope):
        tet = jnp.concatenate([node_vel, node_pos], axis=1).reshape(-1)
        return jnp.concatenate([tet, envelope])

    # --- right-hand side ----------------------------------------------------------------
    def tether_parameters(self):
        """The keyword parameters of ``tether.chain_accelerations`` for this tether."""
        v = self.vehicle
        return dict(rho=self.rho, rest_length=self.rest_length, stiffness=self.stiffness, damping=self.damping,
                    pretension=self.pretension, segment_mass=self.segment_mass, diameter=v.tether.diameter,
                    drag_coefficient=v.tether.drag_coefficient, slack_width=self.slack_width)

    def confluence_point(self, env):
        """Earth-axes position and velocity (3,), (3,) of the confluence point (eqs 5.19-5.20)
        from the envelope state (12,)."""
        Vb, Om = env[0:3], env[3:6]
        R = body_to_earth(env[6], env[7], env[8])  # T_B^E, eq 5.1
        r_cp, _ = self.arms()
        return env[9:12] + R @ r_cp, R @ (Vb + jnp.cross(Om, r_cp))

    def envelope_rates(self, t, env, F_T, wind):
        """d(envelope state)/dt (12,) given the top segment's force F_T (3,; earth axes, from
        the top node up to the confluence point: the envelope is pulled by -F_T), with the
        aerodynamic angles alpha, beta (rad) and the air speed VA (m/s)."""
        v = self.vehicle
        rho = self.rho
        Vb, Om = env[0:3], env[3:6]
        psi, theta, phi = env[6], env[7], env[8]
        R = body_to_earth(psi, theta, phi)  # T_B^E, eq 5.1
        Rt = R.T  # T_E^B, eq 5.2
        w, wdot = wind_and_rate(wind, t)
        r_cp, r_cb = self.arms()
        F_T_body = Rt @ F_T

        # Buoyancy and gravity (eqs 5.4-5.5).
        B = v.buoyancy(rho)
        mb = self.envelope_mass
        F_B = Rt @ jnp.stack([0.0 * B, 0.0 * B, -B])
        F_W = Rt @ jnp.stack([0.0 * B, 0.0 * B, mb * G])

        # Aerodynamics (eqs 5.6-5.12).
        wb = Rt @ w
        VA_vec = Vb - wb
        F_A, M_A, alpha, beta, VA = aerodynamic_loads(self, VA_vec, Om)

        # Apparent mass (eqs 5.13, 5.21): I_AM = diag(mx, my, mz).
        I_AM = v.mass.apparent_mass
        m_tot = mb + I_AM
        lin = (F_A + F_W + F_B - F_T_body
               - jnp.cross(Om, m_tot * Vb)
               + I_AM * (Rt @ wdot)
               + jnp.cross(Om, I_AM * wb) - I_AM * jnp.cross(Om, wb))
        Vb_dot = lin / m_tot

        # Rotation (eq 5.22).
        J = self.inertia_matrix()
        rot = M_A + jnp.cross(r_cb, F_B) - jnp.cross(r_cp, F_T_body) - jnp.cross(Om, J @ Om)
        Om_dot = mv(inv3(J), rot)

        euler_dot = euler_rates(psi, theta, phi, Om)  # (psi, theta, phi) dots, eq 5.3
        pos_dot = R @ Vb  # eq 5.1
        return jnp.concatenate([Vb_dot, Om_dot, euler_dot, pos_dot]), (alpha, beta, VA)

    def forces(self, t, y, wind):
        """Everything the RHS computes: a dict with 'dy' (the state derivative), 'tensions'
        (N,) and the aerodynamic angles 'alpha', 'beta' (rad) and air speed 'VA' (m/s)."""
        node_vel, node_pos, env = self.split(y)
        w, _ = wind_and_rate(wind, t)
        # Confluence point (eqs 5.19-5.20) and the tether (eqs 5.16-5.18, 5.26-5.27).
        xc, vc = self.confluence_point(env)
        acc, tensions, F_T = tether_mod.node_accelerations(node_pos, node_vel, xc, vc, w,
                                                           **self.tether_parameters())
        env_dot, (alpha, beta, VA) = self.envelope_rates(t, env, F_T, wind)
        dy = self.join(acc, node_vel, env_dot)
        return dict(dy=dy, tensions=tensions, alpha=alpha, beta=beta, VA=VA)

    def rhs(self, t, y, wind):
        """dy/dt (eqs 5.1, 5.3, 5.21, 5.22, 5.26, 5.27)."""
        return self.forces(t, y, wind)["dy"]

    def confluence_tension(self, t, y, wind):
        """Tension (N) of the top segment, at the confluence point: ``forces(t, y, wind)``'s last
        tension, from that segment alone (its ends: the top node, or the anchor, and the
        confluence point), so a saved sample does not trace the whole right-hand side again."""
        del t, wind  # a segment's tension depends on its ends only
        node_vel, node_pos, env = self.split(y)
        xc, vc = self.confluence_point(env)
        anchor = jnp.zeros((1, 3))
        ends = jnp.concatenate([anchor, node_pos, xc[None]])[-2:]
        rates = jnp.concatenate([anchor, node_vel, vc[None]])[-2:]
        p = self.tether_parameters()
        tension, _ = tether_mod.segment_tensions(ends, rates, rest_length=p["rest_length"], stiffness=p["stiffness"],
                                                 damping=p["damping"], pretension=p["pretension"][-1:],
                                                 slack_width=p["slack_width"])
        return tension[0]


def aerodynamic_loads(model: DynamicsModel, VA_vec, Om):
    """Body-axis aerodynamic force F_A (N) and moment M_A about the CM (N m), with alpha,
    beta (rad) and the air speed V_A (m/s), from the air-relative velocity VA_vec = Vb - wind
    (eq 5.10) and the rates Om (rad/s). Finite, with finite derivatives, at V_A = 0."""
    v = model.vehicle
    rho = model.rho
    S = v.envelope.reference_area
    c = v.envelope.reference_length
    uA, vA, wA = VA_vec[0], VA_vec[1], VA_vec[2]
    VA = safe_norm(VA_vec)
    long_sq = uA * uA + wA * wA
    has_long = long_sq > 0.0
    # alpha = atan2(wA, uA) (eq 5.11), beta = asin(vA / VA) = atan2(vA, |(uA, wA)|) (eq 5.12),
    # both with a double-where so the derivative at zero air speed is finite.
    alpha = jnp.where(has_long, jnp.arctan2(jnp.where(has_long, wA, 0.0), jnp.where(has_long, uA, 1.0)), 0.0)
    long_speed = jnp.where(has_long, jnp.sqrt(jnp.where(has_long, long_sq, 1.0)), 0.0)
    has_air = VA > 0.0
    beta = jnp.where(has_air, jnp.arctan2(jnp.where(has_air, vA, 0.0), jnp.where(has_air, long_speed, 1.0)), 0.0)

    CL, CD, Cmn = v.aero.coefficients(alpha)
    d = v.aero.derivatives
    qS = dynamic_pressure(rho, VA) * S
    ca, sa = jnp.cos(alpha), jnp.sin(alpha)
    CX = CL * sa - CD * ca  # eq 5.8a
    CZ = -(CL * ca + CD * sa)  # eq 5.8b
    CY = d.CYbeta * beta  # eq 5.9a
    F_A = qS * jnp.stack([CX, CY, CZ])
    # Moments about the CM. Pitch: Cmn at the nose, transferred exactly to the CM by the one
    # shared transfer (= Mn - ZG FX - XG FZ); roll and yaw: Table 4.2's derivatives about the CM.
    XG, ZG = v.centre_of_mass(rho)
    rate = 0.25 * rho * S * c * c * VA  # q0 S c (c / 2 VA)
    M_l = qS * c * d.Clbeta * beta + rate * d.Clp * Om[0]
    M_m = qS * c * transfer_to_cm(CL, CD, Cmn, alpha, XG, ZG, c) + rate * d.Cmq * Om[1]
    M_n = qS * c * d.Cnbeta * beta + rate * d.Cnr * Om[2]
    return F_A, jnp.stack([M_l, M_m, M_n]), alpha, beta, VA


def body_to_earth(psi, theta, phi):
    """T_B^E (eq 5.1) for yaw psi, pitch theta, roll phi (rad)."""
    cps, sps = jnp.cos(psi), jnp.sin(psi)
    cth, sth = jnp.cos(theta), jnp.sin(theta)
    cph, sph = jnp.cos(phi), jnp.sin(phi)
    return jnp.array([
        [cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
        [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
        [-sth, sph * cth, cph * cth],
    ])


def euler_rates(psi, theta, phi, Om):
    """(dPsi, dTheta, dPhi)/dt (rad/s) from the body rates (P, Q, R), eq 5.3."""
    P, Q, R = Om[0], Om[1], Om[2]
    cph, sph = jnp.cos(phi), jnp.sin(phi)
    cth, tth = jnp.cos(theta), jnp.tan(theta)
    phi_dot = P + (sph * Q + cph * R) * tth
    theta_dot = cph * Q - sph * R
    psi_dot = (sph * Q + cph * R) / cth
    return jnp.stack([psi_dot, theta_dot, phi_dot])


def _positive_finite(argument, value, what):
    """Concrete ``value``: every entry finite and > 0, else InputError(argument)."""
    if value is None or isinstance(value, jax.core.Tracer):
        return
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(argument, f"{what} must be a positive number, got {value!r}") from None
    if not np.all(np.isfinite(x) & (x > 0)):
        raise InputError(argument, f"{what} must be a positive finite number, got {value}")


_EXTENT_STATIONS = 401  # stations along the hull at which check_centre_of_mass finds its largest radius


def _centre_of_mass_and_extent(vehicle: Aerostat, rho):
    """(XG, ZG, hull length, largest radius): what ``check_centre_of_mass`` compares."""
    XG, ZG = vehicle.centre_of_mass(rho)
    hull = vehicle.envelope.hull
    xs = jnp.linspace(0.0, 1.0, _EXTENT_STATIONS) * hull.length
    return XG, ZG, hull.length, jnp.max(jnp.sqrt(jnp.maximum(hull.radius_squared(xs), 0.0)))


_extent_program = cached(_centre_of_mass_and_extent, name="centre_of_mass_extent", compiler_options=LOOP_EMITTERS)


def check_centre_of_mass(vehicle: Aerostat, rho):
    """Refuse (InputError) a vehicle whose combined CM (XG, ZG) at air density rho lies outside
    the hull's bounding box: 0 <= XG <= the hull's length and |ZG| <= its largest radius
    (concrete values only). A CM outside the envelope is a typing error, not a design: the
    equations of chapter 5 (apparent mass, inertia about the CM) assume it inside."""
    leaves = jax.tree.leaves((vehicle, rho))
    if any(isinstance(x, jax.core.Tracer) for x in leaves):
        return
    if all(np.ndim(x) == 0 for x in (vehicle.mass.XS, vehicle.mass.ZS, rho)):  # one vehicle: one cached program
        XG, ZG, length, radius = (np.asarray(v) for v in _extent_program(vehicle, np.asarray(rho, dtype=float)))
    else:  # a stack of vehicles: checked member by member
        XG, ZG = (np.asarray(v, dtype=float).reshape(-1) for v in vehicle.centre_of_mass(rho))
        hull = vehicle.envelope.hull
        try:
            length = np.asarray(hull.length, dtype=float)
            xs = np.linspace(0.0, 1.0, _EXTENT_STATIONS) * (length.reshape(-1)[:, None] if length.ndim else length)
            radius = np.max(np.sqrt(np.maximum(np.asarray(hull.radius_squared(jnp.asarray(xs))), 0.0)), axis=-1)
        except Exception:  # a stacked or unusual hull: skip the radius, keep the length  # noqa: BLE001
            radius = np.inf
    if not np.all(np.isfinite(XG) & np.isfinite(ZG)):
        raise InputError("mass.XS_m", f"the centre of mass (XG, ZG) = ({XG}, {ZG}) m must be finite")
    if np.any((XG < 0) | (XG > length)):
        raise InputError("mass.XS_m", f"the centre of mass XG = {_fmt(XG)} m from the nose lies outside the hull "
                                      f"(0 to {_fmt(length)} m long)")
    if np.any(np.abs(ZG) > radius):
        raise InputError("mass.ZS_m", f"the centre of mass ZG = {_fmt(ZG)} m lies outside the hull (its largest "
                                      f"radius is {_fmt(radius)} m)")


def _fmt(x):
    x = np.asarray(x, dtype=float)
    return f"{float(x):g}" if x.size == 1 else np.array2string(x, precision=4)


def make_model(vehicle: Aerostat, *, nodes=10, rho=None, slack_width=1.0, tether_unit_mass=None) -> DynamicsModel:
    """A DynamicsModel at the vehicle's operating density (or ``rho``); tether_unit_mass
    (kg/m) overrides the vehicle's tether mass per length (see DynamicsModel).

    Refused (InputError, concrete values): nodes not an integer >= 1; rho, slack_width or
    tether_unit_mass not positive and finite; the vehicle's combined CM outside the hull
    (``check_centre_of_mass``: "mass.XS_m" for XG, "mass.ZS_m" for ZG)."""
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)):
        raise InputError("nodes", f"must be an integer number of tether segments >= 1, got {nodes!r}")
    if nodes < 1:
        raise InputError("nodes", f"must be an integer number of tether segments >= 1, got {nodes}")
    _positive_finite("tether_unit_mass", tether_unit_mass, "the tether mass per length (kg/m)")
    _positive_finite("rho", rho, "the air density (kg/m^3)")
    _positive_finite("slack_width", slack_width, "the slack clamp's rounding (N)")
    rho = vehicle.air_density() if rho is None else rho
    check_centre_of_mass(vehicle, rho)
    return DynamicsModel(vehicle=vehicle, rho=rho, nodes=int(nodes), slack_width=slack_width,
                         tether_unit_mass=tether_unit_mass)
