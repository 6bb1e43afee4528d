"""Plain counterpart of ``jaxstat-optimize confluence --speeds 0:25:5 --target-trim-deg 3
--bounds XC=5:25 --bounds ZC=6:15 --json``: benchmarks/bench_optimize.py's numpy/brentq
objective minimised by scipy L-BFGS-B with finite-difference gradients, as that benchmark does."""

import types

from scipy.optimize import minimize

from _baselines import done, inputs, load

bench = load("optimize")
p = inputs()
bench.numpy_params = lambda v, dT: p  # the vehicle's numbers, prepared by the harness
f = bench.numpy_objective(types.SimpleNamespace(operating=types.SimpleNamespace(delta_T=p["delta_T"])), ["XC", "ZC"])
r = minimize(f, p["x0"], method="L-BFGS-B", bounds=[(5.0, 25.0), (6.0, 15.0)],
             options=dict(ftol=1e-15, gtol=1e-10, maxiter=500))
done({"x": r.x, "objective": float(r.fun)})
