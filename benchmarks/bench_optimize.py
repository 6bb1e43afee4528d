"""Time to solve the two `jaxstat-optimize` problems, against finite-difference optimisers.

For each CLI problem (confluence: XC, ZC; cg: XG; speeds 0:25:5, target 3 deg, ISA+15):
- optimize.solve (optax L-BFGS, exact gradients through the implicit trim, one jitted step),
  compile (first solve) apart from steady state;
- scipy L-BFGS-B with finite-difference gradients on a plain numpy/scipy model of the same
  objective (eq 3.14 in numpy, scipy.optimize.brentq per speed: benchmarks/bench_trim.py);
- scipy L-BFGS-B with finite-difference gradients on jaxstat's jitted objective;
- scipy L-BFGS-B with jaxstat's exact jitted gradient (the optimiser alone compared);
- the CLI end to end in a fresh process (imports and compilation included).

    python benchmarks/bench_optimize.py        # writes docs/benchmarks/optimize.md
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq, minimize  # noqa: E402

import jaxstat  # noqa: E402
import optimize  # noqa: E402
from bench_trim import numpy_moment, numpy_params  # noqa: E402

SPEEDS = np.arange(0.0, 26.0, 5.0)
TARGET = 3.0
PROBLEMS = {
    "confluence": ({"XC": (5.0, 25.0), "ZC": (6.0, 15.0)},
                   "confluence --speeds 0:25:5 --target-trim-deg 3 --bounds XC=5:25 --bounds ZC=6:15 --json"),
    "cg": ({"XG": (16.0, 20.0)}, "cg --speeds 0:25:5 --target-trim-deg 3 --bounds XG=16:20 --json"),
}


def numpy_objective(v, names):
    """mean over speeds of (alpha_t deg - 3)^2 in plain numpy/scipy (brentq on eq 3.14)."""
    base = numpy_params(v, float(v.operating.delta_T))
    bracket = np.deg2rad(30.0)

    def f(x):
        p = {**base, **dict(zip(names, map(float, x)))}
        alpha = []
        for V in SPEEDS:
            try:
                alpha.append(brentq(numpy_moment, -bracket, bracket, args=(V, p), xtol=1e-14, rtol=1e-14))
            except ValueError:  # no sign change: outside the trim region
                alpha.append(bracket)
        return float(np.mean((np.rad2deg(np.array(alpha)) - TARGET) ** 2))

    return f


def best_of(fn, repeats=5):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def cli_wall(args):
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "optimize.cli", *args.split()], cwd=ROOT, capture_output=True, text=True)
    return time.perf_counter() - t, r.returncode


def main():
    v = jaxstat.load_vehicle("test-aerostat")
    lines = ["## Design optimisation (issue 7)", "",
             f"Test aerostat, speeds 0:25:5 m/s, target 3 deg, ISA+15; CPU: {jax.devices()[0].device_kind}, "
             f"{jax.local_device_count()} device(s). Times are the best of 5 solves from the vehicle's own "
             "values; compile time apart.", ""]
    for name, (bounds, cli_args) in PROBLEMS.items():
        p = optimize.design_problem(v, bounds, speeds=SPEEDS, objective=optimize.TrimTracking(TARGET))
        x0, _ = optimize.project_start(p)
        box = [bounds[n] for n in p.names]

        t = time.perf_counter()
        sol = optimize.solve(p, x0)
        first_s = time.perf_counter() - t
        jax_s, sol = best_of(lambda: optimize.solve(p, x0))

        f_np = numpy_objective(v, p.names)
        np_s, r_np = best_of(lambda: minimize(f_np, x0, method="L-BFGS-B", bounds=box,
                                              options=dict(ftol=1e-15, gtol=1e-10, maxiter=500)))
        np_trims = r_np.nfev * len(SPEEDS)

        value = eqx.filter_jit(lambda q, x: q(x))
        vg = eqx.filter_jit(lambda q, x: jax.value_and_grad(q)(x))
        f_jax = lambda x: float(value(p, jnp.asarray(x)))  # noqa: E731

        def fg_jax(x):
            f, g = vg(p, jnp.asarray(x))
            return float(f), np.asarray(g)

        f_jax(x0)
        fg_jax(x0)
        fd_s, r_fd = best_of(lambda: minimize(f_jax, x0, method="L-BFGS-B", bounds=box,
                                              options=dict(ftol=1e-15, gtol=1e-10, maxiter=500)))
        ex_s, r_ex = best_of(lambda: minimize(fg_jax, x0, jac=True, method="L-BFGS-B", bounds=box,
                                              options=dict(ftol=1e-15, gtol=1e-10, maxiter=500)))
        wall_s, rc = cli_wall(cli_args)

        def row(label, seconds, x, f, evals):
            xs = ", ".join(f"{n} {x[i]:.4f}" for i, n in enumerate(p.names))
            return f"| {label} | {seconds * 1e3:.1f} | {seconds / jax_s:.1f} | {xs} | {f:.6f} | {evals} |"

        lines += [f"### `jaxstat-optimize {name}`", "",
                  "| optimiser | time (ms) | ratio | optimum (m) | objective (deg^2) | evaluations |",
                  "| --- | --- | --- | --- | --- | --- |",
                  row("optax L-BFGS, exact gradient (implicit trim), one jitted step", jax_s, sol.x, sol.value,
                      f"{sol.iterations} steps"),
                  row("scipy L-BFGS-B, FD gradient, numpy + brentq model", np_s, r_np.x, r_np.fun,
                      f"{r_np.nfev} f ({np_trims} brentq trims)"),
                  row("scipy L-BFGS-B, FD gradient, jaxstat jitted objective", fd_s, r_fd.x, r_fd.fun,
                      f"{r_fd.nfev} f"),
                  row("scipy L-BFGS-B, exact jaxstat gradient", ex_s, r_ex.x, r_ex.fun, f"{r_ex.nfev} f+g"),
                  "",
                  f"Compile (first solve, tracing and XLA compilation of the step): {first_s:.1f} s. "
                  f"The CLI end to end in a fresh process (imports, compilation, solve, checks): {wall_s:.1f} s "
                  f"(exit status {rc}).", ""]
        print(f"{name}: optax {jax_s * 1e3:.1f} ms, numpy FD {np_s * 1e3:.1f} ms, jax FD {fd_s * 1e3:.1f} ms, "
              f"exact {ex_s * 1e3:.1f} ms, compile {first_s:.1f} s, CLI {wall_s:.1f} s")
    lines += ["All four optimisers reach the same optimum (confluence: ZC on its lower bound, 6 m). Steady-"
              "state solves take milliseconds and are noisy on the shared 2-core machine (rerun to refresh). "
              "The FD optimisers pay 2n extra objective evaluations per gradient (and an FD error that grows "
              "with the number of design variables); the exact gradient removes them. The optax step "
              "evaluates the objective and gradient at each iterate and again inside its zoom line search "
              "(it cannot reuse the line search's gradient after the box projection), so per iteration it "
              "does about twice the work of scipy's L-BFGS-B fed the same exact gradient. The one-off "
              "compilation (seconds) dominates a single CLI run; the compiled step pays off over repeated "
              "solves (new targets, bounds, starts or weights reuse it: the notebook solves 8 problems on "
              "one compilation).", ""]
    out = ROOT / "docs" / "benchmarks" / "optimize.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    print("wrote", out)


if __name__ == "__main__":
    main()
