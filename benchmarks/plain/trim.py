"""Plain counterpart of ``jaxstat trim --speed ... --delta-t DT --json``: eq 3.14 in numpy
(benchmarks/bench_trim.py) solved by scipy's brentq at each speed, as bench_trim's scipy loop."""

import numpy as np
from scipy.optimize import brentq

from _baselines import done, inputs, load

bench = load("trim")
p = inputs()
bracket = np.deg2rad(30.0)
alpha = [brentq(bench.numpy_moment, -bracket, bracket, args=(V, p), xtol=1e-14, rtol=1e-14) for V in p["speeds"]]
done({"alpha_trim_deg": np.rad2deg(alpha)})
