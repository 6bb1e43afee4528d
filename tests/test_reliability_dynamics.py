"""Issue 13 (no plausible wrong answer), the nonlinear dynamics and batches: the plausibility
guards of a run (``SimulationResults``), per-member failures of a batch, the inputs of
``make_model`` and ``simulate``, winds without breakpoints, wind tables that do not cover the
run and explicit solvers on stiff tethers.

Short runs on a 2-segment tether; the explicit-solver runs share one compiled solve."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstat import batch
from jaxstat import dynamics as dyn
from jaxstat.dynamics import integrate
from jaxstat.errors import InputError, SolveError
from jaxstat.vehicle import load_vehicle

R = dyn.SimulationResults
SHORT = dict(duration=2.0, save_every=0.5, solver="tsit5", rtol=1e-5, atol=1e-5)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("test-aerostat")


@pytest.fixture(scope="module")
def model2(vehicle):
    return dyn.make_model(vehicle, nodes=2)


def _input_error(argument, fn, *args, **kwargs):
    with pytest.raises(InputError) as info:
        fn(*args, **kwargs)
    assert info.value.argument == argument, str(info.value)
    return info.value.message


# --- make_model's inputs (probe class 3) and the CG inside the hull (class 1) ----------------

@pytest.mark.parametrize("kwargs, argument", [
    (dict(tether_unit_mass=-0.3), "tether_unit_mass"),
    (dict(tether_unit_mass=float("nan")), "tether_unit_mass"),
    (dict(tether_unit_mass=float("inf")), "tether_unit_mass"),
    (dict(nodes=2.5), "nodes"),
    (dict(nodes=0), "nodes"),
    (dict(nodes=True), "nodes"),
    (dict(rho=-1.0), "rho"),
    (dict(rho=float("nan")), "rho"),
    (dict(slack_width=0.0), "slack_width"),
])
def test_make_model_refuses_bad_input(vehicle, kwargs, argument):
    message = _input_error(argument, dyn.make_model, vehicle, **kwargs)
    assert str(next(iter(kwargs.values()))) in message


def test_make_model_refuses_cg_outside_the_hull():
    """The loader refuses a CG outside the hull; a vehicle moved there in code (past the loader)
    is refused by make_model."""
    from jaxstat.vehicle import with_combined_cg

    with pytest.raises(InputError) as e:
        load_vehicle("test-aerostat", set={"XG": 1000.0})
    assert e.value.argument == "set" and "outside the hull" in e.value.message
    v = load_vehicle("test-aerostat")
    XG, ZG = (float(x) for x in v.centre_of_mass(v.air_density()))
    message = _input_error("mass.XS_m", dyn.make_model, with_combined_cg(v, 1000.0, ZG))
    assert "XG = 1000 m" in message and "33.855 m" in message
    message = _input_error("mass.ZS_m", dyn.make_model, with_combined_cg(v, XG, 30.0))
    assert "ZG = 30 m" in message and "5.55 m" in message
    dyn.make_model(load_vehicle("test-aerostat", set={"XG": 20.0, "ZG": -2.0}))  # inside: accepted


# --- simulate's inputs (class 3) ---------------------------------------------------------------

@pytest.mark.parametrize("kwargs, argument", [
    (dict(duration=0.0), "duration"),
    (dict(duration=float("nan")), "duration"),
    (dict(save_every=-1.0), "save_every"),
    (dict(rtol=0.0), "rtol"),
    (dict(rtol=1.0), "rtol"),
    (dict(atol=2.0), "atol"),
    (dict(atol=float("nan")), "atol"),
    (dict(dt0=0.0), "dt0"),
    (dict(max_steps=0), "max_steps"),
    (dict(max_steps=2.5), "max_steps"),
    (dict(y0=np.zeros(3)), "y0"),
    (dict(y0=np.full(18, np.nan)), "y0"),
])
def test_simulate_refuses_bad_input_before_the_solve(model2, kwargs, argument):
    _input_error(argument, dyn.simulate, model2, dyn.ConstantWind(velocity=[5.0, 0.0, 0.0]), **{**SHORT, **kwargs})


def test_every_wind_has_a_valid_breakpoint_array():
    winds = [dyn.ConstantWind(velocity=[1.0, 0, 0]), dyn.DrydenTurbulence.from_seed(0), dyn.ramp(0.0, 10.0, 0.0, 5.0),
             dyn.StepWind(time=3.0, velocity=[1.0, 0, 0]), dyn.thesis_wind("thesis-sim4"),
             dyn.ConstantWind(velocity=[1.0, 0, 0]) + dyn.DrydenTurbulence.from_seed(1)]
    for w in winds:
        b = w.breakpoints()
        assert b.ndim == 1 and b.dtype == jnp.float64


# --- wind tables must cover the run (class 4) -----------------------------------------------

def test_wind_table_must_cover_the_run(model2, tmp_path):
    late = dyn.TabulatedWind(times=[5.0, 400.0], velocities=[[5.0, 0, 0], [5.0, 0, 0]])
    message = _input_error("wind", dyn.simulate, model2, late, **{**SHORT, "duration": 350.0})
    assert "covers 5 to 400 s" in message and "0 to 350 s" in message
    short = dyn.TabulatedWind(times=[0.0, 100.0], velocities=[[5.0, 0, 0], [5.0, 0, 0]])
    message = _input_error("wind", dyn.simulate, model2, short + dyn.DrydenTurbulence.from_seed(0),
                           **{**SHORT, "duration": 350.0})
    assert "covers 0 to 100 s" in message
    path = tmp_path / "late.csv"
    path.write_text("t_s,speed_ms\n5,10\n10,12\n")
    _input_error("wind", dyn.simulate, model2, dyn.read_wind_csv(path), **SHORT)
    _input_error("wind", dyn.simulate, model2, dyn.HorizontalWind(times=[5.0, 10.0], speeds=[0.0, 10.0],
                                                                  directions=[0.0, 0.0]), **SHORT)
    # a profile holds its last knot (the thesis's ramps end at 180 s); ramp(t0 > 0) starts at 0 s
    assert float(dyn.ramp(5.0, 10.0, 0.0, 5.0).coverage()[0]) == 0.0
    integrate.check_wind_covers(dyn.thesis_wind("thesis-sim2"), np.array([0.0, 350.0]))
    # batches: the latest start of any member is checked
    winds = jax.vmap(lambda t0: dyn.TabulatedWind(times=jnp.stack([t0, t0 + 400.0]),
                                                  velocities=jnp.ones((2, 3))))(jnp.array([0.0, 3.0]))
    _input_error("wind", batch.simulate_batch, model2, winds, **SHORT)
    # a traced gust on a concrete table (a vmap over amplitudes): the table is still checked, on
    # the host; a traced table is left to the caller
    def gusty(amplitude, times=np.array([5.0, 400.0])):
        gust = dyn.OneMinusCosineGust(start=1.0, duration=2.0, amplitude=amplitude, axis=jnp.array([1.0, 0.0, 0.0]))
        integrate.check_wind_covers(dyn.TabulatedWind(times=times, velocities=np.ones((2, 3))) + gust,
                                    np.array([0.0, 350.0]))
        return amplitude

    with pytest.raises(InputError, match="covers 5 to 400 s"):
        jax.vmap(gusty)(jnp.array([1.0, 2.0]))
    jax.vmap(gusty)(jnp.array([1.0, 2.0]), jnp.array([[5.0, 400.0], [5.0, 400.0]]))


# --- explicit solvers on stiff tethers (class 4) ------------------------------------------------

def test_explicit_solver_refused_on_a_stiff_tether(vehicle):
    """The measured case: EA x 1000 on 10 segments, tsit5 at rtol 1e-3 gave a tension swinging
    between 0 and 36 kN in a steady 10 m/s wind (Rodas4: 7.67 kN steady)."""
    stiff = dyn.make_model(load_vehicle("test-aerostat", scale={"tether.axial_stiffness_N": 1000.0}), nodes=10)
    message = _input_error("solver", dyn.simulate, stiff, dyn.thesis_wind("thesis-sim1"),
                           **{**SHORT, "solver": "tsit5", "rtol": 1e-3, "atol": 1e-3})
    assert "tsit5" in message and "10 segments" in message and "rodas4" in message and "rtol 0.001" in message
    winds = jax.vmap(lambda a: dyn.thesis_wind("thesis-sim4", a))(jnp.array([5.0, 10.0]))
    _input_error("solver", batch.simulate_batch, stiff, winds, **{**SHORT, "solver": "dopri5", "rtol": 1e-3,
                                                                  "atol": 1e-3})
    config = integrate.SolveConfig(solver="tsit5", rtol=1e-5, atol=1e-5)
    integrate.check_stiffness(stiff, config)  # 20 N of noise at 1e-5: allowed
    for nodes in (2, 3, 5, 10, 50):  # the test aerostat's tether: the tests', the optimiser's, the CLI's runs
        integrate.check_stiffness(dyn.make_model(vehicle, nodes=nodes), config)
    integrate.check_stiffness(stiff, integrate.SolveConfig(solver="rodas4", rtol=1e-3, atol=1e-3))  # implicit


# --- the guards (class 1): one compiled explicit solve on 2 segments ----------------------------

def test_constant_wind_runs_and_guards_pass(model2):
    traj = dyn.simulate(model2, dyn.ConstantWind(velocity=[5.0, 0.0, 0.0]), **SHORT)
    assert bool(traj.ok) and traj.check == R.successful and np.isnan(float(traj.check_time))
    assert traj.message() == ""


def test_below_ground_overstretched_and_tension_guards(model2, vehicle):
    wind = dyn.ConstantWind(velocity=[5.0, 0.0, 0.0])
    below = dyn.initial_state(model2, height=-50.0)
    traj = dyn.simulate(model2, wind, y0=below, throw=False, **SHORT)
    assert traj.check == R.below_ground and not bool(traj.ok) and float(traj.check_time) == 0.0
    assert traj.result == dyn.SolverResults.successful  # the solver itself succeeded
    with pytest.raises(SolveError) as info:
        dyn.simulate(model2, wind, y0=below, **SHORT)
    assert info.value.what == "simulate" and "below the anchor plane" in info.value.message
    assert "t = 0 s" in info.value.message

    stretched = dyn.simulate(model2, wind, y0=dyn.initial_state(model2, height=1200.0), throw=False, **SHORT)
    assert stretched.check == R.overstretched and "10%" in stretched.message()

    stiff = dyn.make_model(load_vehicle("test-aerostat", set={"tether.axial_stiffness_N": 1e8}), nodes=2)
    high = dyn.simulate(stiff, wind, y0=dyn.initial_state(stiff, height=1050.0), throw=False, **SHORT)
    assert high.check == R.tension_too_high and "20 times" in high.message()


def test_solver_failure_carries_the_solvers_message(model2):
    traj = dyn.simulate(model2, dyn.ConstantWind(velocity=[5.0, 0.0, 0.0]), max_steps=2, throw=False, **SHORT)
    assert traj.check == R.solver_failed and traj.result == dyn.SolverResults.max_steps_reached
    assert "did not reach the end" in traj.message() and "steps" in traj.message()
    with pytest.raises(SolveError):
        traj.raise_if_failed()


def test_check_priorities_and_first_time(model2):
    ts = jnp.arange(4.0)
    ok_tension = jnp.full(4, 1e4)
    ok = jnp.zeros(4)
    finite = jnp.ones(4, bool)
    check = integrate._check

    def code(depth=ok, strain=ok, tension=ok_tension, finite=finite, result=dyn.SolverResults.successful):
        c, t = check(model2, result, ts, depth, strain, tension, finite)
        return c, float(t)

    assert code()[0] == R.successful
    assert code(depth=jnp.array([0.0, 0.5, 2.0, 0.0])) == (R.below_ground, 2.0)  # 1 m tolerance
    assert code(strain=jnp.array([0.0, 0.11, 0.0, 0.0]))[0] == R.overstretched
    assert code(tension=jnp.array([1e4, 1e4, 1e4, 1e7])) == (R.tension_too_high, 3.0)
    assert code(finite=jnp.array([True, False, True, True]), depth=jnp.array([0.0, 0.0, 5.0, 0.0]))[0] == R.non_finite
    # the first guard in time wins; the solver's failure wins over all
    assert code(depth=jnp.array([0.0, 0.0, 5.0, 0.0]), strain=jnp.array([0.0, 0.5, 0.0, 0.0]))[0] == R.overstretched
    assert code(depth=jnp.full(4, 5.0), result=dyn.SolverResults.max_steps_reached)[0] == R.solver_failed


# --- the CLI probes, at the library level, and a batch's per-member failures (class 1, 2) ---

def test_thesis_sim4_extreme_gusts_fail_per_member(vehicle):
    """``simulate --scenario thesis-sim4 --gust-amplitude=+-200 --nodes 2 --duration 200``:
    -200 m/s ended 1515 m below the ground, +200 stretched the tether by 49%; both now fail at
    the first guard to fire (the tether stretches beyond 10% before the aerostat reaches the
    ground); 10 m/s (the thesis's) passes. One vmapped solve (Tsit5: a 2-segment tether is not stiff, and it compiles fast)."""
    model = dyn.make_model(vehicle, nodes=2)
    winds = jax.vmap(lambda a: dyn.thesis_wind("thesis-sim4", a))(jnp.array([10.0, -200.0, 200.0]))
    traj, failed = batch.simulate_batch(model, winds, duration=200.0, save_every=1.0, solver="tsit5", rtol=1e-5,
                                        atol=1e-5, mesh=None, outputs=("tension_N", "height_m"))
    assert list(np.asarray(failed)) == [False, True, True]
    assert list(batch.failure_codes(traj)) == ["successful", "overstretched", "overstretched"]
    report = batch.failures(traj)
    assert [(r["index"], r["code"]) for r in report] == [(1, "overstretched"), (2, "overstretched")]
    assert all("10% of its rest length" in r["message"] and "first at t = " in r["message"] for r in report)
    assert all(170.0 <= float(traj.check_time[i]) <= 200.0 for i in (1, 2))
    with pytest.raises(SolveError) as info:
        traj.raise_if_failed("montecarlo")
    assert "member 1 of 3; 2 failed" in info.value.message
