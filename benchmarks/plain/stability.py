"""Plain counterpart of ``jaxstat stability --speed ... --json``: trim, PA-2 cable, cable
stiffnesses and the chapter 4 matrices in numpy, then their eigenvalues
(benchmarks/bench_linear.py's ``numpy_sweep``)."""

from _baselines import done, inputs, load

bench = load("linear")
p = inputs()
longitudinal, lateral = bench.numpy_sweep(p["speeds"], p)
done({"longitudinal": [[z.real, z.imag] for z in longitudinal.ravel()],
      "lateral": [[z.real, z.imag] for z in lateral.ravel()]})
