"""Plain counterpart of ``jaxstat moment --speed V --alpha ... --delta-t DT --json``: eq 3.14 in
numpy (benchmarks/bench_trim.py) over the angles."""

import numpy as np

from _baselines import done, inputs, load

bench = load("trim")
p = inputs()
done({"moment_Nm": bench.numpy_moment(np.deg2rad(p["alpha_deg"]), p["speed_ms"], p)})
