"""Chapter 5, part 2: consistency of the linearised nonlinear model with chapter 4's linear
model, batches (vmap, failed members, sharding over host devices), the Monte Carlo CLI and
gradients through the response (jaxstat.dynamics.simulate, jaxstat.batch)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest

import jaxstat
from jaxstat import batch
from jaxstat import dynamics as dyn
from jaxstat import linear
from jaxstat.cache import FUSION_EMITTERS, cached
from jaxstat.constants import G
from jaxstat.errors import InputError
from jaxstat.numerics import smooth_max

from .helpers import entry_name, subprocess_xla_flags

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _close(a, b, rtol):
    a, b, rtol = np.asarray(a), np.asarray(b), np.broadcast_to(np.asarray(rtol, float), np.shape(a))
    rel = np.abs(a - b) / np.abs(b)
    assert np.all(rel <= rtol), f"{a} vs {b}: relative differences {rel} > {rtol}"


def _pairs(lam):
    """The eigenvalues with Im > 0, by |Im| descending (the oscillatory modes)."""
    lam = np.asarray(lam)
    up = lam[lam.imag > 1e-9]
    return up[np.argsort(-up.imag)]


# --- consistency with the linear model (issue item 7) ----------------------------------

def _common_envelope(v):
    """The envelope physics the two chapters share. Chapter 5's eq 5.9 keeps only CYbeta,
    Clbeta, Clp, Cmq, Cnbeta, Cnr (ERRATA): CLq, CYp, CYr, Clr, Cnp -> 0 for both models.
    Chapter 4's mass matrix has no apparent pitch/yaw inertia Iat (eq 5.22 adds it) -> 0.
    Chapter 5's apparent-mass terms with wind (eq 5.13) add a force (mx - mz) |w| Q (and
    (my - mx) |w| R) that chapter 4 does not have -> isotropic apparent mass makes it vanish."""
    d = v.aero.derivatives
    zero = 0.0 * d.CLq
    v = eqx.tree_at(lambda q: (q.aero.derivatives.CLq, q.aero.derivatives.CYp, q.aero.derivatives.CYr,
                               q.aero.derivatives.Clr, q.aero.derivatives.Cnp, q.mass.apparent_pitch_inertia),
                    v, (zero, zero, zero, zero, zero, 0.0 * v.mass.apparent_pitch_inertia))
    return eqx.tree_at(lambda q: q.mass.apparent_mass, v, jnp.full(3, v.mass.apparent_mass[1]))


def test_linearised_modes_match_linear_model(test_aerostat):
    """jax.jacfwd of the nonlinear RHS about the settled state at 10 m/s, its tether
    condensed quasi-statically (massless, as chapter 4's), against AG and AT at 10 m/s.

    Made to overlap: the shared envelope physics (``_common_envelope``), the tether's weight
    per length wc of the statics (mt g = wc l0), Cv = 0 and EA x 100 (chapter 4's cable is
    inextensible; strain 5e-5 here). What still differs: 10 straight segments in uniform
    air (ERRATA: constant rho along the tether) vs PA-2 with 100 elements and the ISA
    density by altitude; its vertical stiffness kzz (the heave-pitch pair) is most
    affected (10-20% here, 6.6% in frequency at N = 20). Measured at N = 10:
    lateral roll-sway -0.6180+1.7658j vs -0.6220+1.7663j, yaw-sway -0.4973+0.7872j vs
    -0.4937+0.7839j, sway pendulum -0.00524+0.04781j vs -0.00522+0.04650j; longitudinal
    fast pitch -0.0108+0.7865j vs -0.0034+0.7510j, pitch-heave -0.3965+0.6690j vs
    -0.4035+0.6087j, surge pendulum -0.00862+0.04418j vs -0.00902+0.04312j."""
    vc = _common_envelope(test_aerostat)
    vn = eqx.tree_at(lambda q: (q.tether.axial_damping, q.tether.axial_stiffness), vc,
                     (0.0 * vc.tether.axial_damping, 100.0 * vc.tether.axial_stiffness))
    model = dyn.make_model(vn, nodes=10, tether_unit_mass=vc.tether.unit_weight / G)
    state, result = dyn.equilibrium_state(model, jnp.array([10.0, 0.0, 0.0]), rtol=1e-8, atol=1e-5, max_steps=300)
    assert bool(result == optx.RESULTS.successful)
    J, _ = dyn.linearise(model, jnp.array([10.0, 0.0, 0.0]), state=state)
    # The families decouple exactly about this symmetric state.
    fam = dyn.family_eigenvalues(dyn.quasi_static_envelope_matrix(model, J))
    lin = linear.modes(vc, 10.0)
    nl_lat, li_lat = _pairs(fam["lateral"]), _pairs(lin["lateral"].eigenvalues)
    nl_lon, li_lon = _pairs(fam["longitudinal"]), _pairs(lin["longitudinal"].eigenvalues)
    assert nl_lat.size == li_lat.size == 3 and nl_lon.size == li_lon.size == 3
    # Lateral (roll-sway, yaw-sway, sway pendulum): set by the envelope and the cable's
    # horizontal stiffness kyy, which 10 segments reproduce well.
    _close(nl_lat.imag, li_lat.imag, [0.01, 0.01, 0.04])
    _close(nl_lat.real, li_lat.real, 0.015)
    # Longitudinal (fast pitch, pitch-heave, surge pendulum): kzz, kxz differ (see above).
    _close(nl_lon.imag, li_lon.imag, [0.06, 0.12, 0.04])
    _close(nl_lon.real[1:], li_lon.real[1:], 0.06)
    assert abs(nl_lon.real[0] - li_lon.real[0]) < 0.01  # a lightly damped mode: |Re| < 0.011 1/s in both
    # The full (massive, elastic, damped) tether: the envelope-dominated modes of the
    # 66 x 66 Jacobian include both pendulum modes near the linear model's.
    full = dyn.envelope_dominated_modes(model, J)
    lat_full = [lam for lam, _, f in full if f == "lateral" and abs(lam.imag) < 0.1]
    assert lat_full and min(abs(lam - li_lat[2]) for lam in lat_full) < 0.01


# --- batches (issue item 5) --------------------------------------------------------------

BATCH = dict(duration=15.0, save_every=0.5, solver="tsit5", rtol=1e-5, atol=1e-5, max_steps=20_000)


@pytest.fixture(scope="module")
def small_model(test_aerostat):
    return dyn.make_model(test_aerostat, nodes=3)


def test_batch_gusts_with_a_failing_member(small_model):
    """Ramps to 5, NaN and 10 m/s with the default solver (Rodas4): the NaN member is
    reported as failed (dt_min_reached after a few rejected steps, not a batch run to
    max_steps), the others equal their single runs (one vmapped solve, per-member adaptive
    steps)."""
    finals = jnp.array([5.0, jnp.nan, 10.0])
    winds = jax.vmap(lambda a: dyn.ramp(0.0, 10.0, 0.0, 1.0) + dyn.StepWind(time=2.0, velocity=jnp.stack(
        [a - 1.0, 0.0 * a, 0.0 * a])))(finals)
    kw = dict(BATCH, solver=dyn.DEFAULT_SOLVER)
    traj, failed = batch.simulate_batch(small_model, winds, pad_to=4, **kw)
    assert traj.ys is None and traj.outputs["tension_N"].shape[0] == 3
    assert list(np.asarray(failed)) == [False, True, False]
    assert bool((traj.result == dyn.SolverResults.dt_min_reached)[1]) and int(traj.num_steps[1]) < 50
    for i in (0, 2):
        w = dyn.ramp(0.0, 10.0, 0.0, 1.0) + dyn.StepWind(time=2.0, velocity=jnp.array([float(finals[i]) - 1.0, 0, 0]))
        one = dyn.simulate(small_model, w, throw=False, **kw)
        assert bool(one.ok)
        np.testing.assert_allclose(np.asarray(traj.outputs["tension_N"][i]), np.asarray(one.outputs["tension_N"]),
                                   rtol=1e-4)  # within the solver tolerance (rtol 1e-5): roundoff can change step choices


def test_batch_turbulence_seeds_and_stacked_vehicles(small_model, test_aerostat):
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    winds = jax.vmap(lambda k: dyn.ramp(0.0, 10.0, 0.0, 10.0) + dyn.DrydenTurbulence.from_seed(k))(keys)
    traj, failed = batch.simulate_batch(small_model, winds, **BATCH)
    assert not np.any(np.asarray(failed))
    T = np.asarray(traj.outputs["tension_N"])
    assert np.abs(T[0] - T[1]).max() > 1.0  # different seeds, different runs
    # Two vehicles (the confluence point 1 m apart) in one steady wind.
    models = batch.stack_models([small_model, eqx.tree_at(lambda m: m.vehicle.XC, small_model,
                                                        small_model.vehicle.XC + 1.0)])
    wind = dyn.ramp(0.0, 10.0, 0.0, 10.0)
    traj, failed = batch.simulate_batch(models, wind, batch_model=True, batch_wind=False, outputs=("pitch_deg",),
                                      **BATCH)
    assert not np.any(np.asarray(failed)) and list(traj.outputs) == ["pitch_deg"]  # only what was asked for
    with pytest.raises(jaxstat.InputError, match="tension"):
        batch.simulate_batch(models, wind, batch_model=True, batch_wind=False, outputs=("tension",), **BATCH)
    second = dyn.simulate(eqx.tree_at(lambda m: m.vehicle.XC, small_model, small_model.vehicle.XC + 1.0), wind,
                          throw=False, **BATCH)
    np.testing.assert_allclose(np.asarray(traj.outputs["pitch_deg"][1]), np.asarray(second.outputs["pitch_deg"]),
                               rtol=1e-4, atol=1e-6)


SHARDED = textwrap.dedent("""
    import contextlib, io, json, jax, jax.numpy as jnp, numpy as np
    import jaxstat
    from jaxstat import cli, dynamics as dyn
    from jaxstat import batch
    from jaxstat.study import SAVE_EVERY_S, MonteCarlo
    # The CLI's --devices splits the CPU into JAX devices before its first computation.
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = cli.main(["montecarlo", "--vehicle", "test-aerostat", "--scenario", "gust", "--runs", "3", "--chunk", "3",
                       "--seed", "0", "--gust-amplitude", "10", "--mean-wind", "10", "--duration", "6", "--nodes", "3",
                       "--solver", "tsit5", "--rtol", "1e-5", "--atol", "1e-5", "--devices", "2", "--json"])
    assert rc == 0
    mc = json.loads(out.getvalue())
    assert jax.device_count() == 2, jax.devices()
    # the same study's batch: sharded, it is the montecarlo's own program (loaded, not compiled
    # again); then on one device
    study = MonteCarlo(model=dyn.make_model(jaxstat.load_vehicle("test-aerostat"), nodes=3), scenario="gust", runs=3,
                       seed=0, duration=6.0, mean_speed=10.0, max_gust_amplitude=10.0, chunk=3, solver="tsit5",
                       rtol=1e-5, atol=1e-5)
    winds = study.winds(study.keys(0, 3))
    kw = dict(duration=6.0, save_every=SAVE_EVERY_S, solver="tsit5", rtol=1e-5, atol=1e-5, pad_to=3,
              outputs=("tension_N",))
    traj, failed = batch.simulate_batch(study.model, winds, **kw)
    ref, _ = batch.simulate_batch(study.model, winds, mesh=None, **kw)
    peaks = np.max(np.asarray(traj.outputs["tension_N"]), axis=-1)
    print(json.dumps({"n": int(traj.outputs["tension_N"].shape[0]), "failed": [bool(f) for f in failed],
                      "diff": float(jnp.max(jnp.abs(traj.outputs["tension_N"] - ref.outputs["tension_N"]))),
                      "mesh": batch.batch_mesh().devices.size, "mc_failed": mc["failed_runs"],
                      "peak_diff": abs(float(peaks.max()) - mc["peak_tension_N"]["max"])}))
""")


def test_batch_sharded_over_two_host_devices():
    """In a fresh process whose CLI asked for two CPU devices (montecarlo --devices 2): the
    Monte Carlo runs, and its batch (3, padded to 4) is sharded over a 1-D mesh, gives the
    single-device answer and the study's largest peak tension."""
    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=subprocess_xla_flags())
    r = subprocess.run([sys.executable, "-c", SHARDED], capture_output=True, text=True, env=env, cwd=ROOT,
                       timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out == {"n": 3, "failed": [False, False, False], "diff": out["diff"], "mesh": 2, "mc_failed": 0,
                   "peak_diff": out["peak_diff"]}
    assert out["diff"] < 1e-6 and out["peak_diff"] < 1e-6  # N


def test_cli_montecarlo_json_keys_and_progress(capsys):
    from jaxstat import cli

    rc = cli.main(["montecarlo", "--scenario", "turbulence", "--runs", "3", "--chunk", "2", "--seed", "0",
                   "--duration", "15", "--nodes", "3", "--solver", "tsit5", "--json", "--progress"])
    assert rc == 0
    captured = capsys.readouterr()
    payload = json.loads(captured.out)
    assert list(payload)[:4] == ["runs", "peak_tension_N", "failed_runs", "failed_run_indices"]
    assert list(payload["peak_tension_N"]) == ["mean", "p50", "p95", "p99", "max"]
    assert payload["runs"] == 3 and payload["failed_runs"] == 0 and payload["failed_run_indices"] == []
    s = payload["peak_tension_N"]
    assert s["p50"] <= s["p95"] <= s["p99"] <= s["max"] and s["mean"] <= s["max"]
    assert "3/3 runs" in captured.err


# --- gradients through the response (issue item 6) ---------------------------------------
# The gradients' programs are jaxstat.cache.cached entries named by a hash of this file (the
# key covers jaxstat's source, not a test's), so that a warm suite loads them instead of
# tracing them again (the reverse-mode program's trace alone is about 14 s).
def _reverse_responses(model, p):
    """(smooth peak tension, final CM blow-by x, smooth peak |pitch rate|) through the 20 s
    ramp to 10 m/s with (XC, ZC, XG, Ks, Cv, tether diameter) = p: the default solver (Rodas4),
    recursive checkpointing."""
    from jaxstat.vehicle import with_combined_cg

    l0 = model.rest_length
    _, ZG0 = model.vehicle.centre_of_mass(model.rho)
    v = with_combined_cg(model.vehicle, p[2], ZG0, rho=model.rho)
    v = eqx.tree_at(lambda q: (q.XC, q.ZC, q.tether.axial_stiffness, q.tether.axial_damping, q.tether.diameter),
                    v, (p[0], p[1], p[3] * l0, p[4] * l0, p[5]))
    m = eqx.tree_at(lambda q: q.vehicle, model, v)
    tr = dyn.simulate(m, dyn.ramp(0.0, 10.0, 0.0, 10.0), duration=20.0, save_every=0.5, rtol=1e-10, atol=1e-10,
                      throw=False, max_steps=50_000, checkpoints=64)
    o = tr.outputs
    q = o["Q_degs"]
    return jnp.stack([smooth_max(o["tension_N"], 5.0), o["x_m"][-1], smooth_max(jnp.concatenate([q, -q]), 0.05)])


# one row of the Jacobian per call (jax.jacrev would vmap the backward pass: the same numbers,
# a larger program to compile); XLA's default options, as recursive checkpointing needs, by name
# (FUSION_EMITTERS: the suite's XLA_FLAGS turn the loop emitters on, tests/helpers.py)
def _reverse_row(model, p, ct):
    return jax.vjp(lambda q: _reverse_responses(model, q), p)[1](ct)[0]


reverse_row = cached(_reverse_row, name=entry_name("test_reverse_row", __file__),
                     compiler_options=FUSION_EMITTERS)


def test_gradients_of_responses_vs_central_fd(small_model):
    """d(smooth peak tension, final CM blow-by x, smooth peak |pitch rate|) / d(XC, ZC, XG,
    Ks, Cv, tether diameter): reverse mode (jax.vjp) through a 20 s ramp to 10 m/s with
    the default solver (Rodas4 and its structured linear solve; N = 3, recursive
    checkpointing) against central finite differences at tolerances 1e-10 (Tsit5 with every
    step checkpointed passes the same kind of check in test_dynamics_every_step.py and, through
    the gust-peak-tension objective, in test_optimize.py)."""
    model = small_model
    XG0, _ = model.vehicle.centre_of_mass(model.rho)
    p0 = jnp.array([model.vehicle.XC, model.vehicle.ZC, XG0, model.stiffness, model.damping,
                    model.vehicle.tether.diameter])
    jac = np.stack([np.asarray(reverse_row(model, p0, ct)) for ct in jnp.eye(3)])
    # unjitted: the run is simulate's own cached program (compiled faster, by its options)
    steps = np.array([1e-3, 1e-3, 1e-3, 1e-4 * float(p0[3]), 1e-3 * float(p0[4]), 1e-4 * float(p0[5])])
    for k in range(6):
        e = jnp.zeros(6).at[k].set(steps[k])
        fd = (np.asarray(_reverse_responses(model, p0 + e)) - np.asarray(_reverse_responses(model, p0 - e))) / (
            2 * steps[k])
        scale = np.abs(fd) + np.abs(jac[:, k]).max() * 1e-6 + 1e-9
        assert np.all(np.abs(jac[:, k] - fd) <= 2e-4 * scale + 1e-7), (k, jac[:, k], fd)
    assert np.abs(jac[0, 0]) > 1.0 and np.abs(jac[2, 4]) > 0  # real sensitivities (N/m; deg/s per N s/m)


def _forward_responses(model, p, adjoint="forward"):
    """(smooth peak tension, final CM blow-by x) through the ramp of _reverse_responses with
    (XC, Ks, tether diameter) = p, in forward mode (diffrax's ForwardMode; "jacobian": its
    Jacobian, for reverse mode too)."""
    v = eqx.tree_at(lambda q: (q.XC, q.tether.axial_stiffness, q.tether.diameter), model.vehicle,
                    (p[0], p[1] * model.rest_length, p[2]))
    m = eqx.tree_at(lambda q: q.vehicle, model, v)
    o = dyn.simulate(m, dyn.ramp(0.0, 10.0, 0.0, 10.0), duration=20.0, save_every=0.5, rtol=1e-10, atol=1e-10,
                     throw=False, max_steps=50_000, adjoint=adjoint).outputs
    return jnp.stack([smooth_max(o["tension_N"], 5.0), o["x_m"][-1]])


def _forward_jvp(model, p, dp):
    """The values (for the differences) and the derivative along dp, from one program."""
    return jax.jvp(lambda q: _forward_responses(model, q), (p,), (dp,))


forward_jvp = cached(_forward_jvp, name=entry_name("test_forward_jvp", __file__),
                     compiler_options=dyn.SOLVE_COMPILER_OPTIONS)


@pytest.fixture(scope="module")
def ramp_central_differences(small_model):
    """(p0 = (XC, Ks, tether diameter), central differences of the forward-mode test's
    responses at p0, one column per input (their values from ``forward_jvp``)): shared by the
    forward-mode and "jacobian" tests, which check their derivatives against them."""
    model = small_model
    p0 = jnp.array([model.vehicle.XC, model.stiffness, model.vehicle.tether.diameter])
    steps = np.array([1e-3, 1e-4 * float(p0[1]), 1e-4 * float(p0[2])])
    columns = []
    for k in range(3):
        e = jnp.zeros(3).at[k].set(steps[k])
        columns.append((np.asarray(forward_jvp(model, p0 + e, e)[0]) - np.asarray(forward_jvp(model, p0 - e, e)[0]))
                       / (2 * steps[k]))
    return p0, np.stack(columns, axis=1)


def _assert_matches_central_differences(jac, fd):
    """jac (responses x inputs) against the central differences fd, at the reverse-mode test's
    bound."""
    for k in range(fd.shape[1]):
        scale = np.abs(fd[:, k]) + np.abs(jac[:, k]).max() * 1e-6 + 1e-9
        assert np.all(np.abs(jac[:, k] - fd[:, k]) <= 2e-4 * scale + 1e-7), (k, jac[:, k], fd[:, k])


def test_forward_mode_gradients_of_responses_vs_central_fd(small_model, ramp_central_differences):
    """simulate(adjoint="forward"): d(smooth peak tension, final CM blow-by x) / d(XC, Ks,
    tether diameter) by forward mode (jax.jvp, diffrax's ForwardMode) through the 20 s ramp
    of the reverse-mode test above, against central finite differences (the same bound); the
    solve's own compiler options (SOLVE_COMPILER_OPTIONS) apply to this program, which
    recomputes nothing. Reverse mode through a forward-mode run is refused by JAX."""
    model = small_model
    wind = dyn.ramp(0.0, 10.0, 0.0, 10.0)
    p0, fd = ramp_central_differences
    jac = np.stack([np.asarray(forward_jvp(model, p0, e)[1]) for e in jnp.eye(3)], axis=1)
    _assert_matches_central_differences(jac, fd)
    assert np.abs(jac[0, 0]) > 1.0  # a real sensitivity (N/m)
    # refused while the gradient is traced: jitted, nothing compiles (an eager jax.grad first
    # compiles and runs the solve's primal part, 20-30 s cold, before the transpose refuses)
    with pytest.raises(ValueError, match="[Rr]everse-mode"):
        jax.jit(jax.grad(lambda p: _forward_responses(model, p)[0]))(p0)
    with pytest.raises(InputError, match="adjoint"):
        dyn.simulate(model, wind, duration=1.0, adjoint="backward")


def _jacobian_rows(model, p):
    """The values and, by reverse mode (a vjp per response), the Jacobian of the forward-mode
    test's responses, with adjoint="jacobian"."""
    values, pullback = jax.vjp(lambda q: _forward_responses(model, q, adjoint="jacobian"), p)
    return values, jax.vmap(pullback)(jnp.eye(values.shape[0]))[0]


jacobian_rows = cached(_jacobian_rows, name=entry_name("test_jacobian_rows", __file__),
                       compiler_options=dyn.SOLVE_COMPILER_OPTIONS)


def test_jacobian_adjoint_answers_reverse_mode_from_forward_mode(small_model, test_aerostat,
                                                                 ramp_central_differences):
    """simulate(adjoint="jacobian"): reverse mode (jax.jacrev) through the 20 s ramp of the
    forward-mode test, answered from forward mode's Jacobian w.r.t. the perturbed inputs,
    against central finite differences (the same bound) and against forward mode's own
    derivatives (1e-9 relative: the same derivative of the same discrete run, summed in
    another order), and the values beside it against forward mode's (1e-12). More than
    MAX_JACOBIAN_INPUTS perturbed numbers (here an initial state of 36) are refused while the
    derivative is traced, before anything compiles."""
    model = small_model
    p0, fd = ramp_central_differences
    values, jac = (np.asarray(a) for a in jacobian_rows(model, p0))
    forward = [forward_jvp(model, p0, e) for e in jnp.eye(3)]
    fwd = np.stack([np.asarray(d) for _, d in forward], axis=1)
    np.testing.assert_allclose(jac, fwd, rtol=1e-9, atol=1e-12 * np.abs(fwd).max())
    np.testing.assert_allclose(values, np.asarray(forward[0][0]), rtol=1e-12)
    _assert_matches_central_differences(jac, fd)
    big = dyn.make_model(test_aerostat, nodes=5)
    assert dyn.state_size(5) > dyn.MAX_JACOBIAN_INPUTS

    def final_x(y0):
        return dyn.simulate(big, dyn.ramp(0.0, 10.0, 0.0, 10.0), y0=y0, duration=1.0, throw=False,
                            adjoint="jacobian").outputs["x_m"][-1]

    with pytest.raises(InputError, match="adjoint.*36 are perturbed"):
        jax.eval_shape(jax.grad(final_x), dyn.initial_state(big))
