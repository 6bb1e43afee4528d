"""Aerostat sizing (``optimize.sizing``, ``jaxstat-optimize size``; issue 15 item 4).

Every test uses ONE problem structure (the CLI's defaults: ISA+0..30 K in 15 K steps, 0..25 m/s
in 5 m/s steps, all eight variables free, volume objective), so that the pipeline is compiled
once for the module (``optimize.sizing.step_trace_count``; a stored entry of jaxstat.cache, so a
warm run traces it not at all): the constraint gradients, the two starts, the derivative-free
check and the CLI run share it.
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstat.design import load_design
from optimize.sizing import VARIABLES, constraint_report, size, sizing_problem, step_trace_count
from optimize.sizing._solver import _evaluate

from .helpers import run_main

DELTA_TS = [0.0, 15.0, 30.0]
SPEEDS = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0]
REQUIREMENTS = dict(payload_kg=300.0, height_m=1000.0, delta_Ts=DELTA_TS, speeds=SPEEDS)


@pytest.fixture(scope="module")
def problem():
    return sizing_problem(load_design("test-aerostat-design"), **REQUIREMENTS)


@pytest.fixture(scope="module")
def solution(problem):
    return size(problem)


def test_constraint_gradients_match_central_differences(problem):
    """The exact (forward-mode) Jacobian of the objective and of every constraint entry (each
    named constraint at every condition), through the compiled evaluation the solver uses,
    against central differences along two random directions of the unit box."""
    rng = np.random.default_rng(0)
    u = np.clip(np.asarray(problem.to_unit(problem.start())), 0.05, 0.95)
    names = {}
    k = 0
    shapes = jax.eval_shape(lambda x: problem.constraints(problem.from_unit(x)), jnp.asarray(u))  # no compilation
    for name, gi in shapes.items():
        names.update({k + i: name for i in range(int(np.prod(gi.shape)))})
        k += int(np.prod(gi.shape))
    _, _, df, J, _ = _evaluate(problem, jnp.asarray(u))
    h = 1e-5
    for _ in range(2):
        direction = rng.normal(size=u.size)
        direction /= np.linalg.norm(direction)
        f_up, g_up = _evaluate(problem, jnp.asarray(u + h * direction))[:2]
        f_dn, g_dn = _evaluate(problem, jnp.asarray(u - h * direction))[:2]
        assert float(np.asarray(df) @ direction) == pytest.approx(float(f_up - f_dn) / (2 * h), rel=1e-6)
        fd = (np.asarray(g_up) - np.asarray(g_dn)) / (2 * h)
        exact = np.asarray(J) @ direction
        for i in range(fd.size):
            assert exact[i] == pytest.approx(fd[i], rel=2e-4, abs=2e-6), (names[i], i)


def test_size_converges_to_a_feasible_design(problem, solution):
    assert solution.converged, solution.history[-3:]
    report = constraint_report(problem, solution)
    assert all(r["satisfied"] for r in report.values()), report
    assert any(r["active"] for r in report.values())
    # the smallest envelope is smaller than the test aerostat's 2023 m^3 hull, which lifts its own structure only
    assert 500.0 < solution.objective < 5000.0
    assert step_trace_count() <= 1  # traced once at most (not at all where the store has it)


def test_size_from_another_start_finds_the_same_volume(problem, solution):
    x0 = problem.start()
    names = list(problem.names)
    x0[names.index("hull_diameter")] = 12.5
    x0[names.index("hull_fineness")] = 3.3
    x0[names.index("XC_ratio")] = 0.28
    before = step_trace_count()
    other = size(problem, x0=x0)
    assert other.converged
    assert other.objective == pytest.approx(solution.objective, rel=1e-2)
    assert step_trace_count() == before <= 1  # no new trace (none at all where the store has the program)


def test_optimum_is_a_minimum_of_a_derivative_free_search_in_two_variables(problem, solution):
    """Nelder-Mead (scipy, no derivatives) on the reduced problem in (hull diameter, fineness)
    with the other six variables at the optimum, exact penalty on the violations, finds no
    feasible design smaller than the augmented Lagrangian's (and the same one to 1%)."""
    from scipy.optimize import minimize

    i, j = problem.names.index("hull_diameter"), problem.names.index("hull_fineness")
    u_opt = np.asarray(problem.to_unit(solution.x))

    def penalised(w):
        u = u_opt.copy()
        u[[i, j]] = np.clip(w, 0.0, 1.0)
        f, g = _evaluate(problem, jnp.asarray(u))[:2]
        return float(f) / solution.objective + 100.0 * float(np.sum(np.maximum(-np.asarray(g), 0.0)))

    start = u_opt[[i, j]] + np.array([0.08, -0.08])
    res = minimize(penalised, start, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-7, "maxfev": 150})
    assert res.fun >= penalised(u_opt[[i, j]]) - 1e-3
    assert res.fun == pytest.approx(1.0, rel=1e-2)


def test_cli_sizes_and_the_vehicle_file_passes_trim_stability_and_cable(tmp_path):
    from jaxstat.cli import main as jaxstat_main
    from optimize.cli import main as optimize_main

    out = tmp_path / "sized.toml"
    rc, stdout, stderr = run_main(optimize_main, [
        "size", "--payload-kg", "300", "--height", "1000", "--delta-t", "0:30:15", "--speeds", "0:25:5",
        "--trim-band-deg=-5:6", "--safety-factor", "3", "--out", str(out), "--plot", str(tmp_path / "s.png"),
        "--json"])
    assert rc == 0, stderr
    doc = json.loads(stdout)
    assert set(doc) >= {"design", "hull_volume_m3", "objective", "objective_name", "constraints", "converged",
                        "iterations", "vehicle_file"}
    assert doc["converged"] and doc["vehicle_file"] == str(out) and out.exists()
    assert (tmp_path / "s.png").exists()
    for row in doc["constraints"].values():
        assert set(row) == {"value", "limit", "satisfied", "active"} and row["satisfied"]
    breaking = doc["constraints"]["tether_strength"]["limit"]
    for dT in DELTA_TS:
        rc, stdout, stderr = run_main(jaxstat_main, ["trim", "--vehicle", str(out), "--speed", "0:25:5",
                                                     "--delta-t", str(dT), "--json"])
        assert rc == 0, stderr
        trim = json.loads(stdout)
        alpha = np.array(trim["alpha_trim_deg"])
        assert np.all(alpha >= -5.0 - 1e-3) and np.all(alpha <= 6.0 + 1e-3), (dT, alpha)
        assert all(trim["stable"])
        rc, stdout, stderr = run_main(jaxstat_main, ["stability", "--vehicle", str(out), "--speed", "5,10,15,20,25",
                                                     "--delta-t", str(dT), "--json"])
        assert rc == 0, stderr
        eig = json.loads(stdout)
        for family in ("longitudinal", "lateral"):
            for row in eig[family]:
                assert max(z["re"] for z in row) < 0.0, (dT, family, row)
        rc, stdout, stderr = run_main(jaxstat_main, ["cable", "--vehicle", str(out), "--speed", "25",
                                                     "--delta-t", str(dT), "--json"])
        assert rc == 0, stderr
        cable = json.loads(stdout)
        assert 3.0 * cable["T1_N"] <= breaking * (1 + 1e-6), (dT, cable["T1_N"], breaking)


@pytest.mark.parametrize("argv, flag", [
    (["--payload-kg", "50000"], "--payload-kg"),
    (["--payload-kg", "-1"], "--payload-kg"),
    (["--payload-kg", "300", "--trim-band-deg=6:-5"], "--trim-band-deg"),
    (["--payload-kg", "300", "--free-lift", "1.5"], "--free-lift"),
    (["--payload-kg", "300", "--height", "20000"], "--height"),
    (["--payload-kg", "300", "--fix", "wingspan"], "--fix"),
    (["--payload-kg", "300", "--objective", "cost"], "--objective"),
])
def test_bad_requests_get_one_line_errors(argv, flag):
    from optimize.cli import main as optimize_main

    base = {"--height": "1000"}
    argv = list(argv) + [x for k, v in base.items() if k not in argv for x in (k, v)]
    rc, stdout, stderr = run_main(optimize_main, ["size", *argv, "--json"])
    assert rc == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0], stderr
    assert "Traceback" not in stderr


def test_variables_are_documented():
    for name, var in VARIABLES.items():
        assert var.description and len(var.bounds) == 2 and var.bounds[0] < var.bounds[1], name
