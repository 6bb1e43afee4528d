"""Plain counterpart of ``jaxstat simulate --scenario thesis-sim1 --json``: the numpy right-hand
side of benchmarks/bench_dynamics.py integrated by solve_ivp Radau with its sparsity pattern
(the best scipy configuration of issue 6), output every 0.5 s, with the confluence tension."""

import numpy as np

from _baselines import done, inputs, load

bench = load("dynamics")
p = inputs()
nm = bench.NumpyModel.__new__(bench.NumpyModel)
nm.__dict__.update({k: v for k, v in p.items() if k not in ("y0", "duration")})
nm.N = int(nm.N)
_, sol = bench.scipy_run(nm, p["y0"], duration=float(p["duration"]))
tension = np.array([bench.nm_tension(nm, sol.t[i], sol.y[:, i]) for i in range(sol.t.size)])
done({"t_s": sol.t, "tension_N": tension, "peak_tension_N": float(tension.max())})
