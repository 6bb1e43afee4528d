"""PA-2 (eqs 3.40-3.41, density by element altitude) for the test aerostat over many wind
speeds: one jitted, vmapped jaxstat call against a plain numpy loop of the same recursion, in
the same run; and the gradient of (height, blow-by, T0) w.r.t. five inputs by forward mode
against central finite differences with the numpy version.

    python benchmarks/bench_tether.py [--speeds 2000] [--elements 100]   # writes docs/benchmarks/tether.md
"""

from __future__ import annotations

import argparse
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxstat
from jaxstat.constants import G, ISA_LAPSE, ISA_RHO0, R_AIR
from jaxstat.statics import tension
from jaxstat.tether import ConstantProfile, ISADensityProfile, pa2

RHO0 = ISA_RHO0
DENSITY_EXPONENT = G / (R_AIR * ISA_LAPSE) - 1.0


def numpy_pa2(T1, g1, V, *, length, wc, dc, cd, delta_T, top, N):
    """The same recursion in plain numpy (one speed)."""
    dl = length / N
    T, g, alt = T1, g1, top
    xs = zs = 0.0
    for _ in range(N):
        Th = 288.15 - ISA_LAPSE * alt
        rho = RHO0 * (Th / 288.15) ** DENSITY_EXPONENT * Th / (Th + delta_T)  # eqs 1.4, 1.5, 1.7
        nd = 0.5 * cd * dc * rho * V * V
        P = nd * np.sin(g) ** 2
        h = T * np.cos(g) + P * dl * np.sin(g)
        v = T * np.sin(g) - wc * dl - P * dl * np.cos(g)
        dx, dz = dl * np.cos(g), dl * np.sin(g)
        xs += dx
        zs += dz
        alt -= dz
        T, g = np.hypot(h, v), np.arctan2(v, h)
    return zs, xs, T


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--speeds", type=int, default=2000)
    ap.add_argument("--elements", type=int, default=100)
    args = ap.parse_args()
    v = jaxstat.load_vehicle("test-aerostat")
    N, n = args.elements, args.speeds
    rho = v.air_density()
    dT = float(v.operating.delta_T)
    alpha = np.deg2rad(5.0)
    speeds = np.linspace(1.0, 25.0, n)
    wc, dc, cd, L = (float(x) for x in (v.tether.unit_weight, v.tether.diameter, v.tether.drag_coefficient,
                                        v.tether.length))
    dens = ISADensityProfile(dT)

    def one(p):
        V, dc_, wc_, cd_, dT1 = p
        T1, g1 = tension(v, alpha, V, rho)
        s = pa2(T1 + dT1, g1, length=L, unit_weight=wc_, diameter=dc_, drag_coefficient=cd_,
                wind=ConstantProfile(V), density=dens, top_altitude=1000.0, elements=N)
        return jnp.stack([s.height, s.blowby, s.T0])

    P = jnp.stack([jnp.asarray(speeds), jnp.full(n, dc), jnp.full(n, wc), jnp.full(n, cd), jnp.zeros(n)], axis=1)
    batched = jax.jit(jax.vmap(one))
    t0 = time.perf_counter()
    out = batched(P).block_until_ready()
    compile_s = time.perf_counter() - t0
    reps = 5
    t0 = time.perf_counter()
    for _ in range(reps):
        batched(P).block_until_ready()
    jax_s = (time.perf_counter() - t0) / reps

    T1g = [tuple(float(a) for a in tension(v, alpha, V, rho)) for V in speeds]
    m = min(n, 200)  # the numpy loop is slow: time a subset and scale
    t0 = time.perf_counter()
    ref = [numpy_pa2(*T1g[i], speeds[i], length=L, wc=wc, dc=dc, cd=cd, delta_T=dT, top=1000.0, N=N)
           for i in range(m)]
    np_s = (time.perf_counter() - t0) * n / m
    err = float(np.max(np.abs(np.asarray(out)[:m] - np.array(ref))))

    # gradients: 5 inputs x 3 outputs at 25 m/s; forward mode vs central differences of numpy
    p0 = jnp.array([25.0, dc, wc, cd, 0.0])
    jac = jax.jit(jax.jacfwd(one))
    t0 = time.perf_counter()
    jac(p0).block_until_ready()
    jac_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(reps):
        jac(p0).block_until_ready()
    jac_s = (time.perf_counter() - t0) / reps
    T1_25, g1_25 = (float(a) for a in tension(v, alpha, 25.0, rho))

    def np_f(p):
        V, dc_, wc_, cd_, dT1 = p
        T1, g1 = (float(a) for a in tension(v, alpha, V, rho))
        return np.array(numpy_pa2(T1 + dT1, g1, V, length=L, wc=wc_, dc=dc_, cd=cd_, delta_T=dT, top=1000.0, N=N))

    t0 = time.perf_counter()
    p0n = np.asarray(p0)
    scale = np.array([25.0, dc, wc, cd, T1_25])  # T1 enters as an offset from 0: step on its own scale
    fd = []
    for j in range(5):
        h = 1e-6 * scale[j]
        e = np.zeros(5)
        e[j] = h
        fd.append((np_f(p0n + e) - np_f(p0n - e)) / (2 * h))
    fd_s = time.perf_counter() - t0
    fd = np.array(fd).T
    J = np.asarray(jac(p0))
    rel = float(np.max(np.abs(J - fd) / (np.abs(fd) + 1e-9)))

    device = jax.devices()[0].platform
    md = f"""## Tether: PA-2, test aerostat, density by altitude ({device})

{n} wind speeds x {N} elements (alpha = 5 deg), one `jit(vmap(pa2))` call against a plain numpy
loop of the same recursion (timed on {m} speeds and scaled).

| | time |
|---|---|
| jaxstat compile (first call) | {compile_s:.2f} s |
| jaxstat steady state, {n} speeds | {jax_s * 1e3:.1f} ms |
| numpy loop, {n} speeds | {np_s:.2f} s |
| speed-up (steady state) | {np_s / jax_s:.0f}x |
| max abs difference (m, N) | {err:.1e} |

Gradient of (height, blow-by, T0) w.r.t. (speed, dc, wc, CDc, T1) at 25 m/s:
forward mode {jac_s * 1e3:.2f} ms after a {jac_compile:.2f} s compile, against central finite
differences of the numpy version (10 solves, {fd_s * 1e3:.1f} ms); max relative difference {rel:.1e}.
"""
    print(md)
    path = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "tether.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(md)


if __name__ == "__main__":
    main()
