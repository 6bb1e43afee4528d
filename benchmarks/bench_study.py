"""Benchmark (issue 16): 1000 gust cases as a `jaxstat montecarlo` study on 1 and 2 processes,
beside the single-process run sharded over the cores and the serial scipy loop of P4
(``bench_dynamics``: the numpy model, solve_ivp Radau with the Jacobian's sparsity), in one run;
the start-up cost of the distributed runtime; what a K-machine study would cost.

    python benchmarks/bench_study.py [--runs 1000] [--chunk 100] [--scipy-cases 5] [--quick]

Each configuration is the command line a user runs (a fresh process: imports, start-up,
compilation and the study), timed twice: with one chunk per process (the fixed cost) and
with all the runs; the steady throughput is (runs - small) / (time - small time). Prints a
markdown section and, without --quick, writes it to docs/benchmarks/study.md (``--quick``: 8
runs of 60 s on tiny chunks, to check that the benchmark works; it writes nothing).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(HERE)]  # this checkout's jaxstat, and bench_dynamics

NODES, UNIT_MASS, RTOL, ATOL = 10, 0.294, 1e-3, 1e-6  # P4's model and its matched tolerance
MAX_GUST = 15.0

RUNTIME_PROBE = """
import sys, time
t0 = time.perf_counter()
import jax
from jaxstat.study import Runtime
t1 = time.perf_counter()
rt = Runtime(sys.argv[1], 2, int(sys.argv[2]), 60).start()
t2 = time.perf_counter()
rt.barrier("bench")
rt.allgather([1.0])
t3 = time.perf_counter()
rt.shutdown()
print(f"{t1 - t0} {t2 - t1} {t3 - t2} {time.perf_counter() - t3}")
"""


# one compilation cache for the benchmark's processes, empty at the start: the first run of each
# configuration compiles (cold), the timed ones after it find their programs (warm)
CACHE = tempfile.mkdtemp(prefix="jaxstat-bench-study-")


def _study(runs, chunk, duration, extra):
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT), JAXSTAT_CACHE_DIR=CACHE)
    cmd = [sys.executable, "-m", "jaxstat.cli", "montecarlo", "--scenario", "gust", "--runs", str(runs), "--chunk",
           str(chunk), "--duration", str(duration), "--nodes", str(NODES), "--tether-unit-mass", str(UNIT_MASS),
           "--rtol", str(RTOL), "--atol", str(ATOL), "--gust-amplitude", str(MAX_GUST), "--json", "--no-progress",
           *extra]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed: {r.stderr[-2000:]}")
    return wall, json.loads(r.stdout)


def _runtime_startup():
    from jaxstat.study import free_port

    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT))
    address = f"127.0.0.1:{free_port()}"
    procs = [subprocess.Popen([sys.executable, "-c", RUNTIME_PROBE, address, str(i)], stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, text=True, env=env) for i in range(2)]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    return np.array([[float(x) for x in o.split()] for o in outs])  # (process, [import, join, barrier+gather, shutdown])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--chunk", type=int, default=100)
    p.add_argument("--duration", type=float, default=350.0)
    p.add_argument("--scipy-cases", type=int, default=5)
    p.add_argument("--quick", action="store_true")
    args = p.parse_args()
    if args.quick:
        args.runs, args.chunk, args.duration, args.scipy_cases = 8, 2, 60.0, 1
    import jaxstat
    from bench_dynamics import NumpyModel, scipy_run
    from jaxstat import dynamics as dyn
    from jaxstat.batch import available_cores

    cores = available_cores()
    # the serial scipy loop (P4's baseline) on gusts of the same range
    v = jaxstat.load_vehicle("test-aerostat")
    model = dyn.make_model(v, nodes=NODES, tether_unit_mass=UNIT_MASS)
    nm = NumpyModel(v, NODES, model.rho, UNIT_MASS)
    y0 = np.asarray(dyn.initial_state(model))
    t_sp = sum(scipy_run(nm, y0, amplitude=float(a), duration=args.duration)[0]
               for a in np.linspace(0.0, MAX_GUST, args.scipy_cases))
    thr_sp = args.scipy_cases / t_sp
    print(f"scipy loop: {thr_sp:.3f} cases/s", flush=True)

    configs = [("1 process, 1 device (no sharding)", 1, ["--devices", "1"]),
               (f"1 process, {cores} CPU devices (sharded, `--devices auto`)", 1, []),
               ("2 processes (`--processes 2`), 1 device each", 2, ["--processes", "2"])]
    rows, stats, steady_of, fixed_of = [], {}, {}, {}
    for label, procs, extra in configs:
        small = args.chunk * procs
        t_cold, _ = _study(small, args.chunk, args.duration, extra)  # compiles; fills the cache
        t_small, _ = _study(small, args.chunk, args.duration, extra)
        t_all, out = _study(args.runs, args.chunk, args.duration, extra)
        # a machine busy with other jobs can make the small run the slower one: no steady rate then
        steady = (args.runs - small) / (t_all - t_small) if t_all > t_small else float("nan")
        stats[label] = out["peak_tension_N"]
        steady_of[label], fixed_of[label] = steady, t_small
        rate = "-" if steady != steady else f"{steady:.1f}"
        ratio = "-" if steady != steady else f"**{steady / thr_sp:.1f}x**"
        rows.append(f"| {label} | {t_all:.1f} | {args.runs / t_all:.2f} | {t_cold:.1f} | {t_small:.1f} | {rate} | "
                    f"{out['failed_runs']} | {ratio} |")
        print(rows[-1], flush=True)
    spread = max(abs(s["mean"] - stats[configs[0][0]]["mean"]) for s in stats.values())
    startup = _runtime_startup()
    join, collect, leave = (float(startup[:, k].max()) for k in (1, 2, 3))
    lines = [f"### Studies: {args.runs} gust cases as `jaxstat montecarlo` (N = {NODES}, Um uniform in 0..{MAX_GUST:g} "
             f"m/s, {args.duration:g} s, rodas4 rtol {RTOL:g} atol {ATOL:g}, chunks of {args.chunk})", "",
             f"Machine: {platform.processor() or platform.machine()}, {cores} cores. Each row is the command a user "
             "runs, in a fresh process, timed with all the runs and with one chunk per process (the fixed cost: "
             "start-up, the distributed runtime, loading the cached programs), both with a warm compilation cache; "
             "cold = the first one-chunk run on an empty cache (compilation included); steady = the other runs over "
             "the time they added. "
             f"scipy loop ({args.scipy_cases} cases, one process): {thr_sp:.2f} cases/s.", "",
             "| configuration | all runs, warm (s) | cases/s overall | one chunk per process, cold (s) | one chunk per "
             "process, warm (s) | steady cases/s | failed | steady vs the scipy loop |", "|---|---|---|---|---|---|---|---|", *rows, "",
             f"The mean peak tension differs between the configurations by at most {spread:.2g} N.", "",
             f"Distributed runtime (2 processes on this machine): joining (`jax.distributed.initialize`, the "
             f"coordination service) {join:.2f} s, a barrier and a first gloo gather {collect:.2f} s, leaving "
             f"{leave:.2f} s (the slower process of the two).", ""]
    # a K-machine study: each machine one process sharded over its cores, at the sharded row's rate
    rate, fixed = steady_of[configs[1][0]], fixed_of[configs[1][0]]
    if rate != rate:
        lines += ["No K-machine estimate: the sharded row has no steady rate (rerun on a quieter machine).", ""]
    else:
        lines += [f"What a K-machine study would cost, from these numbers: each machine like this one runs one "
                  f"process sharded over its {cores} cores at {rate:.1f} cases/s after a fixed {fixed:.0f} s "
                  f"(start-up and compilation, in parallel on every machine) plus {join:.2f} s to join; the gather "
                  "moves 29 bytes per run. Time = fixed + join + R / (K x rate), assuming no machine is slower "
                  "than this one:", "", "| runs R | K = 1 | K = 4 | K = 16 | K = 64 |", "|---|---|---|---|---|"]
        for R in (10_000, 1_000_000):
            cells = [f"{(fixed + join + R / (K * rate)) / 60:.1f} min" for K in (1, 4, 16, 64)]
            lines.append(f"| {R:,} | " + " | ".join(cells) + " |")
        lines.append("")
    text = "\n".join(lines)
    print(text)
    if not args.quick:
        notes = HERE.parent / "docs" / "benchmarks" / "notes" / "study.md"
        extra = notes.read_text() if notes.exists() else ""
        (HERE.parent / "docs" / "benchmarks" / "study.md").write_text(text + "\n" + extra)


if __name__ == "__main__":
    main()
