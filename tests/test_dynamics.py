"""Chapter 5: the nonlinear 6-DOF envelope on a lumped-mass tether (jaxstat.dynamics).

Reference values: thesis §5.7 (tests/data/thesis_reported_results.json, "nonlinear") and
Table 5.1 (tests/data/thesis_tables.json). The thesis's runs use Table 5.1's lumped mass
mt = 29.4 kg per 100 m segment, not Table 3.4's 0.3 kg/m: the runs here take mt from Table
5.1. The thesis integrates with MATLAB's ode45 (default rtol 1e-3); where a printed value
carries that integrator's error the tolerance says so.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest

import jaxstat
from jaxstat import dynamics as dyn
from jaxstat.dynamics import tether as tether_mod
from jaxstat.statics import tension as static_tension
from jaxstat.statics import trim

from tests.helpers import error_lines, thesis_results, thesis_tables

RTOL = 1e-5  # the CLI default: the runs below agree with rtol 1e-6 to the printed digits


@pytest.fixture(scope="module")
def table_5_1():
    return thesis_tables()["table_5_1_nonlinear"]


@pytest.fixture(scope="module")
def reported():
    return thesis_results()["nonlinear"]


@pytest.fixture(scope="module")
def model(test_aerostat, table_5_1):
    unit_mass = table_5_1["mt_kg"] / table_5_1["l0_m"]
    return dyn.make_model(test_aerostat, nodes=table_5_1["N_segments"], tether_unit_mass=unit_mass)


@pytest.fixture(scope="module")
def runs(model):
    """Simulations 1, 2 and 4 (Um = 10 m/s), 350 s each: one compiled solve serves all three
    (every thesis scenario has the same wind structure)."""
    out = {}
    for name in ("thesis-sim1", "thesis-sim2", "thesis-sim4"):
        traj = dyn.simulate(model, dyn.thesis_wind(name, 10.0), duration=350.0, save_every=0.5, rtol=RTOL, atol=RTOL,
                            throw=False)
        assert bool(traj.ok)
        out[name] = {k: np.asarray(v) for k, v in traj.outputs.items()}
    return out


# --- inputs and the initial state ------------------------------------------------------

def test_table_5_1_parameters(model, table_5_1):
    """Ks, Cv, B and l0 of Table 5.1 follow from the vehicle (EA / l0, c l / l0, Vg rho g)."""
    assert float(model.stiffness) == pytest.approx(table_5_1["Ks_Nm"], abs=0.05)
    assert float(model.damping) == pytest.approx(table_5_1["Cv_Nsm"], abs=0.005)
    assert float(model.rest_length) == pytest.approx(table_5_1["l0_m"])
    assert float(model.vehicle.buoyancy(model.rho)) == pytest.approx(table_5_1["B_N"], abs=0.5)
    assert float(model.segment_mass) == pytest.approx(table_5_1["mt_kg"], abs=0.05)


def test_initial_state(model, reported):
    """CM at (7, 0, -1009.1) m (§5.7, printed to 0.1 m); the tether vertical and at rest
    with each segment pretensioned (ERRATA): every node is in equilibrium at zero wind."""
    y0 = dyn.initial_state(model)
    _, node_pos, env = model.split(y0)
    np.testing.assert_allclose(np.asarray(env[9:12]), reported["initial_cm_earth_m"], atol=0.05)
    assert float(env[6]) == pytest.approx(math.pi)
    calm = dyn.ConstantWind(velocity=jnp.zeros(3))
    forces = eqx.filter_jit(lambda m, y, w: m.forces(0.0, y, w))(model, y0, calm)
    acc, _, env_dot = model.split(forces["dy"])
    # The smooth no-compression clamp adds 1/(4 T) ~ 4e-5 N to each tension: 1e-7 m/s^2 here.
    np.testing.assert_allclose(np.asarray(acc), 0.0, atol=2e-7)
    np.testing.assert_allclose(np.asarray(env_dot[0:3]), 0.0, atol=1e-7)  # force balance: FT0 = B - mb g
    T = np.asarray(forces["tensions"])
    np.testing.assert_allclose(np.diff(T), float(model.segment_mass) * 9.81, atol=1e-5)
    assert T[-1] == pytest.approx(float(model.free_lift), rel=1e-8)


def test_jacobian_finite_at_zero_air_speed(model):
    """At t = 0 the air speed is exactly zero: alpha, beta and the rate terms stay finite
    and so does the Jacobian the implicit solver needs."""
    y0 = dyn.initial_state(model)
    wind = dyn.thesis_wind("thesis-sim1")
    J = eqx.filter_jit(lambda m, y, w: jax.jacfwd(lambda z: m.rhs(0.0, z, w))(y))(model, y0, wind)
    assert bool(jnp.all(jnp.isfinite(J)))


def test_slack_segment_pulls_nothing_with_finite_gradient():
    pos = jnp.array([[0.0, 0.0, 0.0], [0.0, 0.0, -50.0]])  # 50 m long, rest length 100 m
    vel = jnp.zeros((2, 3))

    def top_tension(z):
        p = pos.at[1, 2].set(z)
        T, _ = tether_mod.segment_tensions(p, vel, rest_length=100.0, stiffness=14058.5, damping=79.54,
                                           pretension=100.0, slack_width=1.0)
        return T[0]

    grad = jax.jit(jax.grad(top_tension))
    assert float(jax.jit(top_tension)(-50.0)) == pytest.approx(0.0, abs=1e-3)
    g = grad(-50.0)
    assert bool(jnp.isfinite(g)) and abs(float(g)) < 1e-3
    # taut (100 N at the rest length): Ks times the clamp's slope 0.5 (1 + T / sqrt(T^2 + 1))
    assert float(grad(-100.0)) == pytest.approx(-14058.5 * 0.5 * (1 + 100 / math.sqrt(100**2 + 1)), rel=1e-12)


# --- winds -----------------------------------------------------------------------------

def test_one_minus_cosine_gust_eq_5_28():
    g = dyn.OneMinusCosineGust(start=170.0, duration=50.0, amplitude=10.0, axis=(0.0, 0.0, -1.0))
    for t, Ug in [(160.0, 0.0), (170.0, 0.0), (182.5, 5.0), (195.0, 10.0), (220.0, 0.0), (230.0, 0.0)]:
        np.testing.assert_allclose(np.asarray(g(t)), [0.0, 0.0, -Ug], atol=1e-12)


def test_winds_compose_and_scenarios():
    w4 = dyn.thesis_wind("thesis-sim4", 7.5)
    np.testing.assert_allclose(np.asarray(w4(5.0)), [5.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.asarray(w4(195.0)), [17.5, 0.0, 0.0], atol=1e-12)
    w3 = dyn.thesis_wind("thesis-sim3")
    np.testing.assert_allclose(np.asarray(w3(100.0)), 10.0 * np.array([math.cos(math.radians(15)),
                                                                        math.sin(math.radians(15)), 0.0]))
    np.testing.assert_allclose(np.asarray(w3(300.0)), 20.0 * np.array([math.cos(math.radians(15)),
                                                                        -math.sin(math.radians(15)), 0.0]))
    w5, w6 = dyn.thesis_wind("thesis-sim5", 10.0), dyn.thesis_wind("thesis-sim6", 10.0)
    np.testing.assert_allclose(np.asarray(w5(195.0)), [10.0, 0.0, -10.0], atol=1e-12)  # upward gust: -z
    np.testing.assert_allclose(np.asarray(w6(195.0)), [10.0, 10.0, 0.0], atol=1e-12)
    w = dyn.ramp(0.0, 10.0, 0.0, 10.0) + dyn.StepWind(time=50.0, velocity=(0.0, 2.0, 0.0))
    np.testing.assert_allclose(np.asarray(w(60.0)), [10.0, 2.0, 0.0])
    _, rate = dyn.wind_and_rate(w, 5.0)
    np.testing.assert_allclose(np.asarray(rate), [1.0, 0.0, 0.0])
    # vmap over gust amplitudes
    amps = jnp.array([2.5, 5.0, 7.5, 10.0])
    batch = jax.vmap(lambda a: dyn.thesis_wind("thesis-sim4", a)(195.0))(amps)
    np.testing.assert_allclose(np.asarray(batch[:, 0]), 10.0 + amps)
    with pytest.raises(jaxstat.InputError, match="thesis-sim7"):
        dyn.thesis_wind("thesis-sim7")


# --- simulation 1 (§5.7.1) --------------------------------------------------------------

def test_simulation_1(runs, reported):
    o = runs["thesis-sim1"]
    r = reported["sim1_ramp_0_to_10ms_in_10s"]
    # Pitch: the thesis prints 2.094 deg for this run and 2.095 deg for trim of the same state
    # (§5.10); at 350 s the slow pendulum mode still moves it by +-0.0002 deg (ERRATA): the
    # tolerance spans the thesis's two printed values.
    assert o["pitch_deg"][-1] == pytest.approx(r["final_pitch_deg"], abs=1e-3)
    assert o["tension_N"][-1] == pytest.approx(r["final_tension_N"], abs=0.5)  # printed to 1 N
    assert o["x_m"][-1] == pytest.approx(r["final_x_m"], abs=0.5)  # printed to 1 m
    assert o["height_m"][-1] == pytest.approx(r["final_height_m"], abs=0.5)
    assert o["x_m"].max() == pytest.approx(r["max_x_m"], abs=0.05)  # 150.7 m
    assert o["t_s"][o["x_m"].argmax()] == pytest.approx(r["t_max_x_s"], abs=0.5)  # sampled every 0.5 s
    assert o["height_m"].min() == pytest.approx(r["min_height_m"], abs=0.05)  # 996.6 m
    assert o["U_ms"].min() == pytest.approx(r["min_forward_speed_ms"], abs=0.05)  # -4.1 m/s
    assert o["t_s"][o["U_ms"].argmin()] == pytest.approx(r["t_min_forward_s"], abs=0.5)
    assert o["W_ms"].max() == pytest.approx(r["max_vertical_speed_ms"], abs=0.005)  # 0.32 m/s
    # "approximately 7716 N": ode45 at its default rtol 1e-3 moves this peak by about +-3 N
    # (measured here: 7714.4 .. 7717.6 N across solvers at rtol 1e-3; 7717.9 N converged).
    assert o["tension_N"].max() == pytest.approx(r["peak_tension_N"], abs=3.0)
    # Longitudinal wind only: the lateral motion stays zero.
    for k in ("V_ms", "P_degs", "R_degs", "roll_deg", "y_m"):
        assert np.abs(o[k]).max() < 1e-6
    np.testing.assert_allclose(o["yaw_deg"], 180.0, atol=1e-6)


def test_simulation_2(runs, reported, model):
    o = runs["thesis-sim2"]
    r = reported["sim2_then_10_to_20ms_170_to_180s"]
    assert o["pitch_deg"][-1] == pytest.approx(r["final_pitch_deg"], abs=2e-3)  # 3.705 vs trim 3.708 (§5.10)
    # "10400 N" is the 20 m/s trim tension rounded to 3 figures (statics: 10403.3 N).
    T_trim, _ = static_tension(model.vehicle, trim(model.vehicle, 20.0, rho=model.rho).alpha, 20.0, model.rho)
    assert o["tension_N"][-1] == pytest.approx(r["final_tension_N"], abs=50.0)
    assert o["tension_N"][-1] == pytest.approx(float(T_trim), abs=1.0)
    assert o["tension_N"].max() == pytest.approx(r["peak_tension_N"], abs=5.0)  # 10830, printed to 10 N
    assert o["height_m"][-1] == pytest.approx(r["final_height_m"], abs=0.5)  # 944 m
    assert o["U_ms"].min() == pytest.approx(r["min_forward_speed_ms"], abs=0.05)  # -6.7 m/s
    assert o["t_s"][o["U_ms"].argmin()] == pytest.approx(r["t_min_forward_s"], abs=1.0)


def test_simulation_4_gust_10ms(runs, reported):
    o = runs["thesis-sim4"]
    r = reported["sim4_horizontal_1cos_gust_Tg50_170_to_220s"]
    assert o["pitch_deg"].max() == pytest.approx(r["max_pitch_deg_by_Um"]["10.0"], abs=0.05)  # 5.7 deg
    assert o["t_s"][o["pitch_deg"].argmax()] == pytest.approx(220.0, abs=1.5)  # "at t = 220 s"
    assert o["x_m"].max() == pytest.approx(r["max_x_m_Um10"], abs=0.5)  # 273 m
    assert o["height_m"].min() == pytest.approx(r["min_height_m_Um10"], abs=0.5)  # "about 970 m"
    # Settling: 7523 N at 350 s, with the slow mode still swinging (+-2 N at this time).
    assert o["tension_N"][-1] == pytest.approx(r["final_tension_N"], abs=2.0)
    assert o["t_s"][o["tension_N"].argmax()] == pytest.approx(r["t_peak_tension_s"], abs=2.0)


def test_simulation_4_peak_tension_regression(runs, reported):
    """9103 N printed; jaxstat gives 9116.5 N (0.15% high, see docs/validation.md). This
    guards the present value to 0.2% of the thesis's; the strict check is xfailed below."""
    r = reported["sim4_horizontal_1cos_gust_Tg50_170_to_220s"]
    assert runs["thesis-sim4"]["tension_N"].max() == pytest.approx(r["peak_tension_N_Um10"], rel=2e-3)


@pytest.mark.xfail(strict=True, reason="sim 4 peak tension: 9116.5 N vs 9103 N printed (not reproduced to 1 N)")
def test_simulation_4_peak_tension_printed_precision(runs, reported):
    r = reported["sim4_horizontal_1cos_gust_Tg50_170_to_220s"]
    assert runs["thesis-sim4"]["tension_N"].max() == pytest.approx(r["peak_tension_N_Um10"], abs=0.5)


# --- consistency with the statics ------------------------------------------------------

def test_equilibrium_matches_trim_and_simulation(model, runs):
    """The state at rest in a steady 10 m/s wind (Newton on the full RHS) has pitch = the
    statics' trim angle and tension = eqs 3.1-3.2 at trim; simulation 1 settles there."""
    state, result = dyn.equilibrium_state(model, jnp.array([10.0, 0.0, 0.0]))
    assert bool(result == optx.RESULTS.successful)
    tr = trim(model.vehicle, 10.0, rho=model.rho)
    _, _, env = model.split(state)
    assert float(env[7]) == pytest.approx(float(tr.alpha), abs=1e-10)
    assert math.degrees(float(tr.alpha)) == pytest.approx(2.0946, abs=5e-5)
    T = model.confluence_tension(0.0, state, dyn.ConstantWind(velocity=jnp.array([10.0, 0.0, 0.0])))
    assert float(T) == pytest.approx(float(tr.T1), rel=1e-9)
    o = runs["thesis-sim1"]
    assert o["pitch_deg"][-1] == pytest.approx(math.degrees(float(env[7])), abs=1e-3)
    assert o["x_m"][-1] == pytest.approx(float(env[9]), abs=1.0)  # the slow mode: +-1 m at 350 s
    assert o["height_m"][-1] == pytest.approx(-float(env[11]), abs=0.2)



@pytest.mark.parametrize("nodes", [1, 2, 10])
def test_confluence_tension_is_the_right_hand_sides_top_tension(test_aerostat, nodes):
    """confluence_tension (what every saved sample records) equals the last of the tensions the
    right-hand side computes, at perturbed states (moving, stretched and slack segments)."""
    model = dyn.make_model(test_aerostat, nodes=nodes)
    wind = dyn.ConstantWind(velocity=jnp.array([8.0, 1.0, 0.0]))
    y0 = dyn.initial_state(model)
    rng = np.random.default_rng(nodes)
    for scale in (0.0, 0.5, 5.0):
        y = y0 + scale * jnp.asarray(rng.normal(size=y0.shape))
        expected = model.forces(0.0, y, wind)["tensions"][-1]
        assert float(model.confluence_tension(0.0, y, wind)) == pytest.approx(float(expected), rel=1e-13, abs=1e-9)


# --- gradients -------------------------------------------------------------------------

# --- CLI -------------------------------------------------------------------------------

def _cli(*args):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "jaxstat.cli", *args], capture_output=True, text=True, env=env)


def test_cli_simulate_json_and_out(tmp_path, runs):
    """The CLI run of simulation 1 (350 s: the compiled solve of ``runs`` is reused)."""
    out = tmp_path / "run.csv"
    npz = tmp_path / "run.npz"
    from jaxstat import cli

    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = cli.main(["simulate", "--scenario", "thesis-sim1", "--duration", "350", "--save-every", "0.5",
                       "--tether-unit-mass", "0.294", "--out", str(out), "--json"])
    assert rc == 0
    payload = json.loads(buf.getvalue())
    assert list(payload) == list(dyn.OUTPUT_KEYS)
    assert len(payload["t_s"]) == 701 and payload["t_s"][-1] == 350.0
    np.testing.assert_allclose(payload["tension_N"], runs["thesis-sim1"]["tension_N"], rtol=1e-12)
    assert payload["yaw_deg"][0] == pytest.approx(180.0)
    assert payload["height_m"][0] == pytest.approx(1009.05, abs=0.01)
    table = np.genfromtxt(out, delimiter=",", names=True)
    np.testing.assert_allclose(table["tension_N"], payload["tension_N"], rtol=1e-9)
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(["simulate", "--tether-unit-mass", "0.294", "--out", str(npz), "--json"]) == 0
    with np.load(npz) as z:
        assert sorted(z.files) == sorted(dyn.OUTPUT_KEYS)
        np.testing.assert_allclose(z["pitch_deg"], payload["pitch_deg"])


def test_cli_bad_input_one_line():
    from jaxstat import cli

    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert cli.main(["simulate", "--duration", "-5"]) == 2
        assert cli.main(["simulate", "--out", "x.txt"]) == 2
        assert cli.main(["montecarlo", "--devices", "0"]) == 2
    lines = [ln for ln in err.getvalue().splitlines() if ln]
    assert lines[0].startswith("jaxstat simulate: error: --duration")
    assert lines[1].startswith("jaxstat simulate: error: --out: x.txt")
    assert lines[2].startswith("jaxstat montecarlo: error: --devices: ") and "at least 1" in lines[2]
    r = _cli("simulate", "--scenario", "thesis-sim9")
    assert r.returncode == 2 and len(error_lines(r.stderr)) == 1
