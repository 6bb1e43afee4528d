"""Issue 14: each README command as a whole process, cold (an empty compilation cache) and warm
(the second run on the same cache), beside a plain numpy/scipy script of the same job and a
bare ``python -c "import jax; jax.numpy.ones(1)"`` process, all in the same run.

    python benchmarks/bench_cli.py [--repeats K] [--commands trim,simulate]   # writes docs/benchmarks/cli.md
    python benchmarks/bench_cli.py --quick                                   # smoke run: 3 commands, K = 1, prints only

Each time is the best of K. Cold: each of the K runs gets a fresh empty ``JAXSTAT_CACHE_DIR``;
warm: K more runs on the directory of the last cold run. The plain scripts
(``benchmarks/plain/*.py``) run the numpy/scipy models of bench_trim, bench_tether, bench_linear,
bench_dynamics and bench_optimize without importing JAX; the numbers they start from (the
vehicle's parameters, the initial state) are derived by jaxstat in this process, outside the
timing. Commands run from this checkout (``python -m jaxstat.cli``, ``python -m optimize.cli``)
with ``--json`` (no figures), their output discarded.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import platform
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
PLAIN = ROOT / "benchmarks" / "plain"
sys.path.insert(0, str(ROOT / "benchmarks"))

BARE_JAX = [sys.executable, "-c", "import jax; jax.numpy.ones(1)"]

# (name, command line, plain script, target): target (kind, factor) bounds warm (or cold) time
# as a multiple of the plain script ("plain") or of the bare JAX process ("jax")
COMMANDS = [
    ("atmosphere", ["jaxstat", "atmosphere", "--height", "1000", "--delta-t", "15", "--json"], "atmosphere",
     [("warm", "jax", 1.5)]),
    ("hull", ["jaxstat", "hull", "--diameter", "11.1", "--json"], None, [("warm", "jax", 1.5)]),
    ("aero", ["jaxstat", "aero", "--method", "semi-empirical", "--alpha=-20:20:2", "--json"], None,
     [("warm", "jax", 1.5)]),
    ("tension", ["jaxstat", "tension", "--vehicle", "small-aerostat", "--alpha", "5", "--speed", "5:25:5", "--json"],
     None, [("warm", "jax", 1.5)]),
    ("trim", ["jaxstat", "trim", "--speed", "0:25:1", "--delta-t", "15", "--json"], "trim", [("warm", "jax", 1.5)]),
    ("sensitivity", ["jaxstat", "sensitivity", "--speed", "25", "--delta-t", "15", "--json"], None,
     [("warm", "jax", 1.5)]),
    ("moment", ["jaxstat", "moment", "--speed", "5", "--alpha=-10:10:0.5", "--delta-t", "15", "--json"], "moment", []),
    ("cable", ["jaxstat", "cable", "--speed", "25", "--method", "pa2", "--elements", "100", "--alpha", "5", "--json"],
     "cable", [("warm", "jax", 1.5)]),
    ("stability", ["jaxstat", "stability", "--speed", "5,20", "--json"], "stability", [("warm", "jax", 2.0)]),
    ("response", ["jaxstat", "response", "--case", "LO1", "--speed", "5", "--duration", "100", "--json"], None, []),
    ("simulate", ["jaxstat", "simulate", "--scenario", "thesis-sim1", "--duration", "350", "--nodes", "10", "--json"],
     "simulate", [("warm", "plain", 2.0), ("cold", "plain", 8.0)]),
    ("montecarlo", ["jaxstat", "montecarlo", "--scenario", "gust", "--runs", "20", "--chunk", "20", "--json"], None, []),
    ("confluence", ["jaxstat-optimize", "confluence", "--speeds", "0:25:5", "--target-trim-deg", "3",
                    "--bounds", "XC=5:25", "--bounds", "ZC=6:15", "--json"], "confluence", [("warm", "jax", 2.0)]),
    ("size", ["jaxstat-optimize", "size", "--payload-kg", "300", "--height", "1000", "--delta-t", "0:30:15",
              "--speeds", "0:25:5", "--json"], None, []),
    # P5's gradient through the 350 s run (benchmarks/p5_gradient.py): the whole process bounds its compile;
    # forward mode (one input, XC; jax.jacfwd), jax.grad answered from forward mode's Jacobian
    # (adjoint="jacobian"), reverse mode (recursive checkpointing) and reverse mode with every step
    # checkpointed (compiled with the solve's options: nothing is recomputed), under the same bounds
    ("p5-gradient", ["p5_gradient.py", "--mode", "forward"], None, [("cold", "s", 20.0), ("warm", "s", 3.0)]),
    ("p5-gradient-grad-jacobian", ["p5_gradient.py", "--mode", "grad-jacobian"], None,
     [("cold", "s", 20.0), ("warm", "s", 3.0)]),
    ("p5-gradient-reverse", ["p5_gradient.py", "--mode", "reverse"], None, [("cold", "s", 20.0), ("warm", "s", 3.0)]),
    ("p5-gradient-reverse-every-step", ["p5_gradient.py", "--mode", "reverse-every-step"], None,
     [("cold", "s", 20.0), ("warm", "s", 3.0)]),
]
QUICK = ("atmosphere", "trim", "simulate")
MODULES = {"jaxstat": "jaxstat.cli", "jaxstat-optimize": "optimize.cli"}


def plain_inputs():
    """The numbers each plain script starts from, derived by jaxstat (untimed)."""
    import jax.numpy as jnp
    import numpy as np

    import jaxstat
    import optimize
    from bench_dynamics import NumpyModel
    from bench_linear import numpy_params as linear_params
    from bench_trim import numpy_params as trim_params
    from jaxstat import dynamics as dyn
    from jaxstat.statics import tension

    v = jaxstat.load_vehicle("test-aerostat")
    trim15 = trim_params(v, 15.0)
    rho = v.air_density()
    alpha = np.deg2rad(5.0)
    T1, g1 = (float(x) for x in tension(v, alpha, 25.0, rho))
    model = dyn.make_model(v, nodes=10)
    nm = NumpyModel(v, 10, model.rho, float(v.tether.lumped_unit_mass))
    problem = optimize.design_problem(v, {"XC": (5.0, 25.0), "ZC": (6.0, 15.0)}, speeds=jnp.arange(0.0, 26.0, 5.0),
                                      objective=optimize.TrimTracking(3.0))
    x0, _ = optimize.project_start(problem)
    return {
        "atmosphere": {"height_m": 1000.0, "delta_T_K": 15.0},
        "trim": {**trim15, "speeds": np.arange(0.0, 26.0, 1.0)},
        "moment": {**trim15, "speed_ms": 5.0, "alpha_deg": np.arange(-10.0, 10.25, 0.5)},
        "cable": {"T1": T1, "g1": g1, "speed_ms": 25.0, "length": float(v.tether.length),
                  "wc": float(v.tether.unit_weight), "dc": float(v.tether.diameter),
                  "cd": float(v.tether.drag_coefficient), "delta_T": float(v.operating.delta_T),
                  "top": float(v.operating.height_m), "elements": 100},
        "stability": {**linear_params(v), "speeds": [5.0, 20.0]},
        "simulate": {**vars(nm), "y0": np.asarray(dyn.initial_state(model)), "duration": 350.0},
        "confluence": {**trim_params(v, float(v.operating.delta_T)), "delta_T": float(v.operating.delta_T),
                       "x0": np.asarray(x0)},
    }


def _env(cache_dir):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_COMPILATION_CACHE", "JAX_PERSISTENT_CACHE"))}
    env.pop("JAXSTAT_CACHE", None)
    # Python's default, as on a user's machine: imported modules keep their bytecode (a sandbox's
    # PYTHONDONTWRITEBYTECODE=1 made every process compile jaxstat's own 55 modules from source)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.update(JAXSTAT_CACHE_DIR=str(cache_dir), MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    return env


def timed(argv, env):
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {proc.returncode}: {proc.stderr.strip()[-500:]}")
    return seconds


def cache_size(path):
    files = [p for p in pathlib.Path(path).rglob("*") if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


def command(argv):
    """The whole process of a row: a console command from this checkout, or a benchmark script."""
    if argv[0] in MODULES:
        return [sys.executable, "-m", MODULES[argv[0]], *argv[1:]]
    return [sys.executable, str(ROOT / "benchmarks" / argv[0]), *argv[1:]]


def measure(name, argv, plain, inputs, repeats, work):
    cmd = command(argv)
    cold, cache = math.inf, None
    for _ in range(repeats):
        if cache is not None:
            shutil.rmtree(cache)
        cache = pathlib.Path(tempfile.mkdtemp(prefix=f"cache-{name}-", dir=work))
        cold = min(cold, timed(cmd, _env(cache)))
    warm = min(timed(cmd, _env(cache)) for _ in range(repeats))
    entries, size = cache_size(cache)
    plain_s = None
    if plain is not None:
        path = work / f"{plain}.json"
        path.write_text(json.dumps(inputs[plain], default=lambda x: __import__("numpy").asarray(x).tolist()))
        plain_s = min(timed([sys.executable, str(PLAIN / f"{plain}.py"), str(path)], _env(work / "none"))
                      for _ in range(repeats))
    return dict(cold=cold, warm=warm, plain=plain_s, entries=entries, bytes=size)


def verdict(row, targets, bare):
    text, met = [], []
    for which, base, factor in targets:
        if base == "s":  # an absolute bound, in seconds
            text.append(f"{which} < {factor:g} s")
            met.append(row[which] < factor)
            continue
        ref = row["plain"] if base == "plain" else bare
        label = "plain" if base == "plain" else "import jax"
        text.append(f"{which} <= {factor:g}x {label}")
        if ref is not None:
            met.append(row[which] <= factor * ref)
    if not text:
        return "-", "-"
    return "; ".join(text), ("yes" if all(met) else "**no**") if met else "-"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3, help="K: each time is the best of K runs")
    ap.add_argument("--commands", default=None, help="comma list of command names (default: all)")
    ap.add_argument("--quick", action="store_true", help="smoke run: K = 1, print only (default commands: atmosphere, trim, simulate)")
    args = ap.parse_args()
    repeats = 1 if args.quick else args.repeats
    chosen = args.commands.split(",") if args.commands else (QUICK if args.quick else [c[0] for c in COMMANDS])
    unknown = set(chosen) - {c[0] for c in COMMANDS}
    if unknown:
        ap.error(f"--commands: unknown {sorted(unknown)}; known: {[c[0] for c in COMMANDS]}")
    inputs = plain_inputs()
    work = pathlib.Path(tempfile.mkdtemp(prefix="bench-cli-"))
    try:
        timed(BARE_JAX, _env(work / "none"))  # untimed: the first process after a while reads its files from disk
        bare = min(timed(BARE_JAX, _env(work / "none")) for _ in range(max(5, repeats)))
        print(f"bare import jax: {bare:.2f} s", flush=True)
        rows = []
        for name, argv, plain, targets in COMMANDS:
            if name not in chosen:
                continue
            r = measure(name, argv, plain, inputs, repeats, work)
            target, met = verdict(r, targets, bare)
            rows.append((name, argv, r, target, met))
            print(f"{name}: cold {r['cold']:.2f} s, warm {r['warm']:.2f} s, plain "
                  f"{'-' if r['plain'] is None else format(r['plain'], '.2f')} s, cache {r['entries']} files; "
                  f"{target}: {met}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    lines = table(rows, bare, repeats)
    print("\n".join(lines))
    if not args.quick:
        out = ROOT / "docs" / "benchmarks" / "cli.md"
        notes = ROOT / "docs" / "benchmarks" / "notes" / "cli.md"  # hand-written findings, kept across runs
        text = "\n".join(lines) + "\n"
        if notes.exists():
            text += "\n" + notes.read_text()
        out.write_text(text)
        print("wrote", out)


def table(rows, bare, repeats):
    import jax

    def ratio(a, b):
        return "-" if b is None else f"{a / b:.1f}x"

    lines = ["## Whole commands, cold and warm (issue 14)", "",
             f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, JAX {jax.__version__}; "
             f"best of {repeats} whole processes each. Cold: a fresh empty `JAXSTAT_CACHE_DIR`; warm: the second run "
             "on the same directory. Plain: the same job as a numpy/scipy script (`benchmarks/plain/`, the models of "
             "the other benchmarks, without JAX; '-' where there is none). A bare "
             f"`python -c \"import jax; jax.numpy.ones(1)\"` took **{bare:.2f} s** (best of 5 after one untimed run): "
             "the statics targets are "
             "multiples of it. Commands as in the README with `--json` (no figures); montecarlo with 20 runs; "
             "`p5_gradient.py`: P5's gradient d(peak tension)/dXC through the 350 s run (benchmarks/p5_gradient.py) "
             "in forward mode (`simulate(adjoint=\"forward\")`, `jax.jacfwd`), by `jax.grad` answered from "
             "forward mode's Jacobian (`simulate(adjoint=\"jacobian\")`), in reverse mode (recursive "
             "checkpointing, `jax.grad`) and in reverse mode with a checkpoint at every step (`checkpoints` = "
             "max_steps: nothing recomputed, compiled with the solve's options), its whole process bounding the "
             "gradient's compile time.", "",
             "| command | cold (s) | warm (s) | plain (s) | warm/plain | cold/plain | warm/import jax | cache files | "
             "target | met? |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, argv, r, target, met in rows:
        plain = "-" if r["plain"] is None else f"{r['plain']:.2f}"
        lines.append(f"| `{' '.join(argv)}` | {r['cold']:.2f} | {r['warm']:.2f} | {plain} | "
                     f"{ratio(r['warm'], r['plain'])} | {ratio(r['cold'], r['plain'])} | {r['warm'] / bare:.1f}x | "
                     f"{r['entries']} | {target} | {met} |")
    return lines + [""]


if __name__ == "__main__":
    main()
