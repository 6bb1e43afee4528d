"""Plain counterpart of ``jaxstat atmosphere --height H --delta-t DT --json``: the ISA+DT air
density of benchmarks/bench_linear.py (eqs 1.4, 1.5, 1.7)."""

from _baselines import done, inputs, load

p = inputs()
done({"density_kgm3": float(load("linear").isa_rho(p["height_m"], p["delta_T_K"]))})
