"""Plain counterpart of ``jaxstat cable --speed V --method pa2 --elements N --alpha A --json``:
the PA-2 recursion of benchmarks/bench_tether.py from the confluence-point tension (T1, gamma1),
which the harness takes from jaxstat (as bench_tether does)."""

from _baselines import done, inputs, load

bench = load("tether")
p = inputs()
height, blowby, T0 = bench.numpy_pa2(p["T1"], p["g1"], p["speed_ms"], length=p["length"], wc=p["wc"], dc=p["dc"],
                                     cd=p["cd"], delta_T=p["delta_T"], top=p["top"], N=int(p["elements"]))
done({"height_m": height, "blowby_m": blowby, "T0_N": T0})
