"""The plain numpy/scipy scripts of benchmarks/bench_cli.py (benchmarks/plain/) run without
JAX and compute what jaxstat computes (so the CLI benchmark compares the same job)."""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


def _plain(name, inputs, tmp_path):
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(inputs, default=lambda x: np.asarray(x).tolist()))
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "plain" / f"{name}.py"), str(path)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def test_plain_atmosphere_and_trim_match_jaxstat_without_jax(tmp_path, test_aerostat):
    from bench_trim import numpy_params

    from jaxstat import statics
    from jaxstat.atmosphere import air_density

    out = _plain("atmosphere", {"height_m": 1000.0, "delta_T_K": 15.0}, tmp_path)
    assert out["density_kgm3"] == pytest.approx(float(air_density(1000.0, 15.0)), rel=1e-12)
    speeds = np.array([5.0, 15.0, 25.0])
    out = _plain("trim", {**numpy_params(test_aerostat, 15.0), "speeds": speeds}, tmp_path)
    expected = [np.degrees(float(statics.trim(test_aerostat, V, delta_T=15.0).alpha)) for V in speeds]
    np.testing.assert_allclose(out["alpha_trim_deg"], expected, atol=1e-9)


def test_a_plain_script_that_touches_jax_fails_loudly():
    code = ("import sys; sys.path.insert(0, 'benchmarks/plain'); import _baselines as b; "
            "m = b.load('trim'); m.air_density(1000.0, 15.0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode != 0 and "a JAX-side name" in proc.stderr
