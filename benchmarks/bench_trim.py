"""P1: trim over 10,000 speeds x 3 temperatures in one jitted vmapped call, against a plain
numpy/scipy loop of the same equation (scipy.optimize.brentq per case), in the same run.
P2: the gradient of alpha_t with respect to all parameters (reverse mode through the implicit
trim) against central finite differences (2n+1 solves).

    python benchmarks/bench_trim.py            # writes docs/benchmarks/trim.md
"""

from __future__ import annotations

import pathlib
import time

import jax
import numpy as np
from scipy.optimize import brentq

import jaxstat
from jaxstat import statics
from jaxstat.atmosphere import air_density, helium_density
from jaxstat.constants import G


def numpy_moment(alpha, V, p):
    """Eq 3.14 in plain numpy, the same equation as jaxstat.statics.moment_about_cg."""
    q = 0.5 * p["rho"] * V**2
    CL = p["CL"][0] + p["CL"][1] * alpha
    CD = p["CD"][0] + p["CD"][1] * alpha + p["CD"][2] * alpha**2
    Cmn = p["Cmn"][0] + p["Cmn"][1] * alpha
    L, D, Mn = q * p["S"] * CL, q * p["S"] * CD, q * p["S"] * p["c"] * Cmn
    c, s = np.cos(alpha), np.sin(alpha)
    XG, ZG, XB, ZB, XC, ZC = p["XG"], p["ZG"], p["XB"], p["ZB"], p["XC"], p["ZC"]
    return (Mn + (D * c - L * s) * ZG + (D * s + L * c) * XG + (XG - XB) * p["B"] * c - (ZG - ZB) * p["B"] * s
            - (p["Bg"] + L - p["WS"]) * ((XG - XC) * c + (ZC - ZG) * s) + D * ((ZC - ZG) * c - (XG - XC) * s))


def numpy_params(v, dT):
    rho = float(air_density(v.operating.height_m, dT))
    rho_g = float(helium_density(rho, v.purity))
    Vg = float(v.envelope.gas_volume)
    WS = float(v.mass.structural_weight)
    WG = Vg * rho_g * G
    XB, ZB = float(v.mass.XB), float(v.mass.ZB)
    XG = (WS * float(v.mass.XS) + WG * XB) / (WS + WG)
    ZG = (WS * float(v.mass.ZS) + WG * ZB) / (WS + WG)
    return dict(rho=rho, S=float(v.envelope.reference_area), c=float(v.envelope.reference_length),
                CL=np.asarray(v.aero.static.CL), CD=np.asarray(v.aero.static.CD), Cmn=np.asarray(v.aero.static.Cmn),
                B=Vg * rho * G, Bg=Vg * (rho - rho_g) * G, WS=WS, XG=XG, ZG=ZG, XB=XB, ZB=ZB,
                XC=float(v.XC), ZC=float(v.ZC))


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(n_speeds=10_000):
    v = jaxstat.load_vehicle("test-aerostat")
    speeds = np.linspace(0.0, 25.0, n_speeds)
    temps = np.array([0.0, 15.0, 30.0])
    lines = ["## Trim (issue 3: P1, P2)", "",
             f"Test aerostat; CPU: {jax.devices()[0].device_kind}, {jax.local_device_count()} device(s).", ""]

    # --- P1 ----------------------------------------------------------------------------
    t0 = time.perf_counter()
    out = statics.trim_sweep(v, speeds, temps)
    out.alpha.block_until_ready()
    compile_s = time.perf_counter() - t0
    jax_s = best_of(lambda: statics.trim_sweep(v, speeds, temps).alpha.block_until_ready())

    bracket = np.deg2rad(30.0)
    n_loop = 3000  # the scipy loop is timed on a subset and scaled (it is linear in the cases)
    sub = speeds[:: max(1, n_speeds // (n_loop // 3))]

    def scipy_loop():
        res = []
        for dT in temps:
            p = numpy_params(v, dT)
            for V in sub:
                res.append(brentq(numpy_moment, -bracket, bracket, args=(V, p), xtol=1e-14, rtol=1e-14))
        return np.array(res)

    loop_s = best_of(scipy_loop, repeats=1) * (len(speeds) * len(temps)) / (len(sub) * len(temps))
    ref = scipy_loop().reshape(len(temps), -1)
    jax_sub = np.asarray(statics.trim_sweep(v, sub, temps).alpha)
    agree = float(np.max(np.abs(ref - jax_sub)))
    lines += ["### P1: 10,000 speeds x 3 temperatures", "",
              "| implementation | time (s) | ratio |", "| --- | --- | --- |",
              f"| jaxstat `trim_sweep` (one jitted vmapped call, bisection start + Newton, implicit adjoint) | {jax_s:.4f} | 1 |",
              f"| numpy + `scipy.optimize.brentq` loop (same equation) | {loop_s:.3f} | {loop_s / jax_s:.0f}x slower |",
              "", f"Compile time (first call, apart): {compile_s:.2f} s. Largest difference between the two: "
              f"{agree:.1e} rad. The scipy loop was timed on {len(sub) * len(temps)} cases and scaled linearly.", ""]

    # --- P2 ----------------------------------------------------------------------------
    rho = v.air_density()
    p0 = statics.nominal_parameters(v, rho)
    V = 15.0

    @jax.jit
    def alpha_of(p):
        return statics.trim(statics.apply_parameters(v, p, rho), V, rho=rho, throw=False).alpha

    grad_fn = jax.jit(jax.grad(alpha_of))
    alpha_of(p0).block_until_ready()
    grad_fn(p0)["XC"].block_until_ready()
    one_s = best_of(lambda: alpha_of(p0).block_until_ready(), 20)
    grad_s = best_of(lambda: jax.block_until_ready(grad_fn(p0)), 20)

    def fd():
        g = {}
        base = alpha_of(p0)
        for k, x in p0.items():
            h = max(abs(float(x)) * 1e-6, 1e-7)
            g[k] = (float(alpha_of({**p0, k: x + h})) - float(alpha_of({**p0, k: x - h}))) / (2 * h)
        return base, g

    fd_s = best_of(fd, 5)
    g_ad = grad_fn(p0)
    _, g_fd = fd()
    rel = max(abs(float(g_ad[k]) - g_fd[k]) / max(abs(g_fd[k]), 1e-12) for k in p0 if abs(g_fd[k]) > 1e-9)
    n = len(p0)
    lines += ["### P2: gradient of alpha_t w.r.t. all parameters at 15 m/s", "",
              "| what | time (ms) | ratio to one trim |", "| --- | --- | --- |",
              f"| one trim (jitted) | {1e3 * one_s:.3f} | 1 |",
              f"| reverse-mode gradient, {n} parameters (implicit adjoint) | {1e3 * grad_s:.3f} | {grad_s / one_s:.1f} |",
              f"| central finite differences ({2 * n + 1} solves) | {1e3 * fd_s:.3f} | {fd_s / one_s:.1f} |",
              "", f"Largest relative difference, autodiff vs FD: {rel:.1e}.", ""]
    text = "\n".join(lines)
    print(text)
    out_path = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "trim.md"
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(text + "\n")


if __name__ == "__main__":
    main()
