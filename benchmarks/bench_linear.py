"""Eigenvalues of AG and AT over 500 wind speeds (1-25 m/s) in one jitted vmapped call
(``jaxstat.linear.eigenvalue_sweep``: trim -> PA-2 cable -> cable derivatives -> matrices ->
eig), against a plain numpy/scipy loop of the same model (scipy.optimize.brentq trim, a
Python loop over the 100 cable elements, numpy.linalg.eig), in the same run.

    python benchmarks/bench_linear.py          # writes docs/benchmarks/linear.md
"""

from __future__ import annotations

import pathlib
import time

import jax
import numpy as np
from scipy.optimize import brentq

import jaxstat
from jaxstat import linear as L
from jaxstat.atmosphere import air_density, helium_density
from jaxstat.constants import G, ISA_LAPSE, ISA_RHO0, ISA_T0, R_AIR

N_SPEEDS = 500
GL_X, GL_W = np.polynomial.legendre.leggauss(32)


# --- the same model in plain numpy ------------------------------------------------------
def numpy_params(v):
    dT, h = float(v.operating.delta_T), float(v.operating.height_m)
    rho = float(air_density(h, dT))
    Vg = float(v.envelope.gas_volume)
    WG = Vg * float(helium_density(rho, v.purity)) * G
    WS = float(v.mass.structural_weight)
    XB, ZB, XS, ZS = (float(x) for x in (v.mass.XB, v.mass.ZB, v.mass.XS, v.mass.ZS))
    d = v.aero.derivatives
    t = v.tether
    return dict(
        rho=rho, dT=dT, h=h, S=float(v.envelope.reference_area), c=float(v.envelope.reference_length),
        CL=np.asarray(v.aero.static.CL), CD=np.asarray(v.aero.static.CD), Cmn=np.asarray(v.aero.static.Cmn),
        B=Vg * rho * G, Bg=Vg * rho * G - WG, WS=WS, XB=XB, ZB=ZB, XS=XS, ZS=ZS,
        XG=(WS * XS + WG * XB) / (WS + WG), ZG=(WS * ZS + WG * ZB) / (WS + WG), XC=float(v.XC), ZC=float(v.ZC),
        mb=(WS + WG) / G, I=np.asarray(v.mass.inertia), ma=np.asarray(v.mass.apparent_mass),
        **{k: float(getattr(d, k)) for k in d.names()},
        l=float(t.length), wc=float(t.unit_weight), dc=float(t.diameter), CDc=float(t.drag_coefficient),
    )


def coeffs(alpha, p):
    CL = np.polynomial.polynomial.polyval(alpha, p["CL"])
    CD = np.polynomial.polynomial.polyval(alpha, p["CD"])
    Cmn = np.polynomial.polynomial.polyval(alpha, p["Cmn"])
    dCL = np.polynomial.polynomial.polyval(alpha, np.polynomial.polynomial.polyder(p["CL"]))
    dCD = np.polynomial.polynomial.polyval(alpha, np.polynomial.polynomial.polyder(p["CD"]))
    dCmn = np.polynomial.polynomial.polyval(alpha, np.polynomial.polynomial.polyder(p["Cmn"]))
    return CL, CD, Cmn, dCL, dCD, dCmn


def moment(alpha, V, p):
    """Eq 3.14 (the trim equation)."""
    CL, CD, Cmn = coeffs(alpha, p)[:3]
    q = 0.5 * p["rho"] * V**2
    Lf, D, Mn = q * p["S"] * CL, q * p["S"] * CD, q * p["S"] * p["c"] * Cmn
    c, s = np.cos(alpha), np.sin(alpha)
    XG, ZG, XB, ZB, XC, ZC = (p[k] for k in ("XG", "ZG", "XB", "ZB", "XC", "ZC"))
    return (Mn + (D * c - Lf * s) * ZG + (D * s + Lf * c) * XG + (XG - XB) * p["B"] * c - (ZG - ZB) * p["B"] * s
            - (p["Bg"] + Lf - p["WS"]) * ((XG - XC) * c + (ZC - ZG) * s) + D * ((ZC - ZG) * c - (XG - XC) * s))


def isa_rho(h, dT):
    """Eqs 1.4, 1.5, 1.7 in numpy."""
    Th = ISA_T0 - ISA_LAPSE * h
    return ISA_RHO0 * (Th / ISA_T0) ** (G / (R_AIR * ISA_LAPSE) - 1.0) * Th / (Th + dT)


def tau(g, pb):
    q = np.sqrt(1 + pb**2)
    return np.exp(pb / q * (np.log(q + pb - np.cos(g)) - np.log(1 / (q + pb) + np.cos(g))))


def matrices(V, p):
    a = brentq(lambda x: moment(x, V, p), -np.deg2rad(30), np.deg2rad(30), xtol=1e-15, rtol=1e-15)
    CL, CD, Cmn, CLa, CDa, Cmna = coeffs(a, p)
    rho, S, c = p["rho"], p["S"], p["c"]
    q = 0.5 * rho * V**2
    vert = p["Bg"] + q * S * CL - p["WS"]
    T1, g1 = np.hypot(q * S * CD, vert), np.arctan2(vert, q * S * CD)
    # PA-2 cable, element by element
    T, g, alt, x1, z1, dl = T1, g1, p["h"], 0.0, 0.0, p["l"] / 100
    for _ in range(100):
        nd_e = 0.5 * p["CDc"] * p["dc"] * isa_rho(alt, p["dT"]) * V**2
        P = nd_e * np.sin(g) ** 2
        hx = T * np.cos(g) + P * dl * np.sin(g)
        vz = T * np.sin(g) - p["wc"] * dl - P * dl * np.cos(g)
        x1, z1, alt = x1 + dl * np.cos(g), z1 + dl * np.sin(g), alt - dl * np.sin(g)
        T, g = np.hypot(hx, vz), np.arctan2(vz, hx)
    g0 = g
    nd, wc, l = 0.5 * p["CDc"] * p["dc"] * rho * V**2, p["wc"], p["l"]
    s1, c1, s0, c0 = np.sin(g1), np.cos(g1), np.sin(g0), np.cos(g0)
    dlt = x1 * (s1 - s0) + z1 * (c0 - c1) - l * np.sin(g1 - g0)
    kxx = (T1 * c1 * (s1 - s0) + nd * (z1 - l * s0) * s1**3) / dlt
    kxz = (T1 * c1 * (c0 - c1) + nd * (l * c0 - x1) * s1**3) / dlt
    kzx = (T1 * s1 * (s1 - s0) - (wc + nd * s1**2 * c1) * (z1 - l * s0)) / dlt
    kzz = (T1 * s1 * (c0 - c1) - (wc + nd * s1**2 * c1) * (l * c0 - x1)) / dlt
    pb = wc / (2 * nd)
    gg = 0.5 * (g1 + g0) + 0.5 * (g1 - g0) * GL_X
    integral = 0.5 * (g1 - g0) * np.sum(GL_W * np.sqrt(tau(gg, pb) / (np.sin(gg) ** 2 + 2 * pb * np.cos(gg))))
    kyy = nd * np.sqrt(tau(g1, pb) * (s1**2 + 2 * pb * c1)) / integral
    # geometry, inertia, static moments, Cm about the CM (and its exact slope)
    ca, sa = np.cos(a), np.sin(a)
    XG, ZG = p["XG"], p["ZG"]
    xcs = (XG - p["XC"]) * ca + (p["ZC"] - ZG) * sa
    zcs = (p["ZC"] - ZG) * ca - (XG - p["XC"]) * sa
    Ix, Iy, Iz, Ixz = p["I"]
    R = np.array([[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]])
    Is = R @ np.array([[Ix, 0, -Ixz], [0, Iy, 0], [-Ixz, 0, Iz]]) @ R.T
    Ixs, Iys, Izs, Ixzs = Is[0, 0], Is[1, 1], Is[2, 2], -Is[0, 2]
    mx, my, mz = p["ma"]
    Xm = (XG - p["XB"]) * p["Bg"] + (p["XS"] - XG) * p["WS"]
    Zm = (ZG - p["ZB"]) * p["Bg"] + (p["ZS"] - ZG) * p["WS"]
    MS1, MS2 = Xm * sa + Zm * ca, Xm * ca - Zm * sa
    Cm = Cmn + ZG / c * (CD * ca - CL * sa) + XG / c * (CD * sa + CL * ca)
    Cma = (Cmna + ZG / c * (CDa * ca - CD * sa - CLa * sa - CL * ca)
           + XG / c * (CDa * sa + CD * ca + CLa * ca - CL * sa))
    rVS2, rVSc4, rVSc2, rVScc4, qS = rho * V * S / 2, rho * V * S * c / 4, rho * V * S * c / 2, rho * V * S * c**2 / 4, q * S
    T1s, T1c = T1 * s1, T1 * c1
    Mg = np.diag([p["mb"] + mx * ca**2 + mz * sa**2, p["mb"] + mx * sa**2 + mz * ca**2, Iys])
    Cg = np.array([[rVS2 * 2 * CD, rVS2 * (CDa - CL), 0], [rVS2 * 2 * CL, rVS2 * (CLa + CD), rVSc4 * p["CLq"]],
                   [-rVSc2 * 2 * Cm, -rVSc2 * Cma, -rVScc4 * p["Cmq"]]])
    ktt = zcs**2 * kxx - zcs * xcs * (kxz + kzx) + xcs**2 * kzz + zcs * T1s + xcs * T1c
    Kg = np.array([[kxx, kxz, zcs * kxx - xcs * kxz + qS * CDa], [kzx, kzz, zcs * kzx - xcs * kzz + qS * CLa],
                   [zcs * kxx - xcs * kzx, zcs * kxz - xcs * kzz, ktt + MS1 - qS * c * Cma]])
    Ml = np.array([[p["mb"] + my, 0, 0], [0, Ixs, -Ixzs], [0, -Ixzs, Izs]])
    Cl = -np.array([[rVS2 * p["CYbeta"], rVSc4 * p["CYp"], rVSc4 * p["CYr"]],
                    [rVSc2 * p["Clbeta"], rVScc4 * p["Clp"], rVScc4 * p["Clr"]],
                    [rVSc2 * p["Cnbeta"], rVScc4 * p["Cnp"], rVScc4 * p["Cnr"]]])
    Kl = np.array([[kyy, -zcs * kyy - qS * CL, xcs * kyy + qS * (p["CYbeta"] + CD)],
                   [-zcs * kyy, zcs**2 * kyy + zcs * T1s + MS1, -xcs * zcs * kyy + qS * (c * p["Clbeta"] - zcs * CD)],
                   [xcs * kyy, -xcs * zcs * kyy + MS2 - xcs * T1s, xcs**2 * kyy + qS * (c * p["Cnbeta"] + xcs * CD)]])

    def first(M, C, K):
        return np.vstack([-np.linalg.solve(M, np.hstack([C, K])), np.hstack([np.eye(3), np.zeros((3, 3))])])

    return first(Mg, Cg, Kg), first(Ml, Cl, Kl)


def numpy_sweep(speeds, p):
    out_g, out_l = [], []
    for V in speeds:
        AG, AT = matrices(V, p)
        out_g.append(np.linalg.eigvals(AG))
        out_l.append(np.linalg.eigvals(AT))
    return np.array(out_g), np.array(out_l)


# --- timing -----------------------------------------------------------------------------
def best_of(f, n):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(f())
        times.append(time.perf_counter() - t0)
    return min(times)


def max_difference(a, b):
    """Largest |difference| relative to the row's largest |eigenvalue|."""
    return float(max(np.max(np.abs(np.sort_complex(x) - np.sort_complex(y))) / np.max(np.abs(y)) for x, y in zip(a, b)))


def main():
    v = jaxstat.load_vehicle("test-aerostat")
    speeds = np.linspace(1.0, 25.0, N_SPEEDS)
    t0 = time.perf_counter()
    lg, la, _ = jax.block_until_ready(L.eigenvalue_sweep(v, speeds))
    compile_s = time.perf_counter() - t0
    jax_s = best_of(lambda: L.eigenvalue_sweep(v, speeds), 5)

    p = numpy_params(v)
    t0 = time.perf_counter()
    ng, nl = numpy_sweep(speeds, p)
    numpy_s = time.perf_counter() - t0
    diff = max(max_difference(np.asarray(lg), ng), max_difference(np.asarray(la), nl))
    lg1, la1, _ = L.eigenvalue_sweep(v, speeds[:1])
    t0 = time.perf_counter()
    numpy_sweep(speeds[:1], p)
    one_numpy = time.perf_counter() - t0
    one_jax = best_of(lambda: L.eigenvalue_sweep(v, speeds[:1]), 5)

    dev = jax.devices()[0]
    text = f"""## Linear stability (issue 5)

Test aerostat; {dev.platform}: {dev.device_kind}, {jax.device_count()} device(s).

### Eigenvalues of AG and AT at {N_SPEEDS} wind speeds (1-25 m/s)

Per speed: trim, tension, PA-2 cable (100 elements, density by altitude), cable derivatives
(eqs 4.23-4.24, 32-point Gauss-Legendre for kyy), the two 6x6 matrices and their eigenvalues.

| implementation | time (s) | ratio |
| --- | --- | --- |
| jaxstat `eigenvalue_sweep` (one jitted vmapped call) | {jax_s:.4f} | 1 |
| numpy loop (scipy `brentq` trim, Python loop over cable elements, `numpy.linalg.eigvals`) | {numpy_s:.3f} | {numpy_s / jax_s:.0f}x slower |

Compile time (first call, apart): {compile_s:.2f} s. One speed: jaxstat {1e3 * one_jax:.2f} ms (jitted),
numpy {1e3 * one_numpy:.2f} ms. Largest difference between the two implementations' eigenvalues,
relative to the largest eigenvalue at that speed: {diff:.1e} (the numpy loop is an independent
transcription of the same equations; the difference is largest at 1 m/s, where delta of eq 4.24
keeps only about 6 digits).
"""
    out = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "linear.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
