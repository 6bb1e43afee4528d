"""Benchmark: one 350 s run of thesis simulation 1, jaxstat (diffrax) vs a plain numpy/scipy
implementation of the same right-hand side (solve_ivp Radau with the Jacobian's sparsity
pattern, the best scipy configuration measured in issue 6), in the same run.

    python benchmarks/bench_dynamics.py [--nodes 10,50,100] [--reference ref.npz] [--batch 16] [--skip-batch]

Prints a markdown section and writes it to docs/benchmarks/dynamics.md. Compile time is
reported apart from the steady-state time. The solver configurations are compared at matched
ACCURACY: each one's errors in the peak tension, the tension time series, the final pitch and
the final position against a tight reference (rtol = atol = 1e-9) are printed beside its time. P4 (gust batch throughput) and P5 (gradient vs
forward) are measured on a batch of ``--batch`` gust amplitudes and a 350 s gradient.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import platform
import time

import numpy as np
import scipy.sparse
from scipy.integrate import solve_ivp

G = 9.81


# ----------------------------------------------------------------------------------------
# The plain numpy model (a separate implementation of jaxstat.dynamics.model)
# ----------------------------------------------------------------------------------------

class NumpyModel:
    """Chapter 5's RHS in numpy, with the same state layout and readings as jaxstat."""

    def __init__(self, vehicle, nodes, rho, unit_mass):
        v = vehicle
        f = lambda x: float(np.asarray(x))  # noqa: E731
        self.N = nodes
        self.rho = f(rho)
        self.L = f(v.tether.length)
        self.l0 = self.L / nodes
        self.mt = unit_mass * self.l0
        self.Ks = f(v.tether.axial_stiffness) / self.l0
        self.Cv = f(v.tether.axial_damping) / self.l0
        self.dc, self.CDc = f(v.tether.diameter), f(v.tether.drag_coefficient)
        self.B = f(v.buoyancy(rho))
        self.mb = f(v.total_mass(rho))
        FT0 = self.B - self.mb * G
        j = np.arange(1, nodes + 1)
        self.T0 = FT0 - (nodes - j) * self.mt * G
        XG, ZG = (f(a) for a in v.centre_of_mass(rho))
        self.XG, self.ZG = XG, ZG
        self.r_cp = np.array([XG - f(v.XC), 0.0, f(v.ZC) - ZG])
        self.r_cb = np.array([XG - f(v.mass.XB), 0.0, f(v.mass.ZB) - ZG])
        self.S = f(v.envelope.reference_area)
        self.c = f(v.envelope.reference_length)
        self.IAM = np.asarray(v.mass.apparent_mass, float)
        Ixx, Iyy, Izz, Ixz = np.asarray(v.mass.inertia, float)
        Iat = f(v.mass.apparent_pitch_inertia)
        self.J = np.array([[Ixx, 0, -Ixz], [0, Iyy + Iat, 0], [-Ixz, 0, Izz + Iat]])
        self.Jinv = np.linalg.inv(self.J)
        self.CL = np.asarray(v.aero.static.CL, float)
        self.CD = np.asarray(v.aero.static.CD, float)
        self.Cmn = np.asarray(v.aero.static.Cmn, float)
        d = v.aero.derivatives
        self.CYb, self.Clb, self.Clp, self.Cmq, self.Cnb, self.Cnr = (f(x) for x in (
            d.CYbeta, d.Clbeta, d.Clp, d.Cmq, d.Cnbeta, d.Cnr))

    @staticmethod
    def wind(t, amplitude=0.0):
        """Simulation 1 (amplitude 0) or 4: ramp to 10 m/s over 10 s plus a 1-cosine gust."""
        V = 10.0 * min(max(t / 10.0, 0.0), 1.0)
        dV = 1.0 if 0.0 <= t < 10.0 else 0.0
        s = (t - 170.0) / 50.0
        if 0.0 <= s <= 1.0:
            V += 0.5 * amplitude * (1 - math.cos(2 * math.pi * s))
            dV += 0.5 * amplitude * 2 * math.pi / 50.0 * math.sin(2 * math.pi * s)
        return np.array([V, 0.0, 0.0]), np.array([dV, 0.0, 0.0])

    def rhs(self, t, y, amplitude=0.0):
        N = self.N
        tet = y[: 6 * (N - 1)].reshape(N - 1, 6)
        nv, npos = tet[:, 0:3], tet[:, 3:6]
        env = y[6 * (N - 1):]
        Vb, Om = env[0:3], env[3:6]
        psi, th, ph = env[6:9]
        pos = env[9:12]
        cps, sps, cth, sth, cph, sph = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
        R = np.array([[cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
                      [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
                      [-sth, sph * cth, cph * cth]])
        Rt = R.T
        w, wdot = self.wind(t, amplitude)
        xc = pos + R @ self.r_cp
        vc = R @ (Vb + np.cross(Om, self.r_cp))
        P = np.vstack([np.zeros(3), npos, xc])
        Vn = np.vstack([np.zeros(3), nv, vc])
        seg, dseg = P[1:] - P[:-1], Vn[1:] - Vn[:-1]
        l = np.sqrt(np.sum(seg**2, axis=1))
        ldot = np.sum(seg * dseg, axis=1) / l
        Tr = self.T0 + self.Ks * (l - self.l0) + self.Cv * ldot
        T = 0.5 * (Tr + np.sqrt(Tr**2 + 1.0))
        e = seg / l[:, None]
        F = T[:, None] * e
        rel = nv - w
        eu = e[1:]
        vn = rel - np.sum(rel * eu, axis=1)[:, None] * eu
        D = -0.5 * self.rho * self.CDc * self.dc * self.l0 * np.sqrt(np.sum(vn**2, axis=1))[:, None] * vn
        acc = (F[1:] - F[:-1] + np.array([0, 0, self.mt * G]) + D) / self.mt
        FTb = Rt @ F[-1]
        FB = Rt @ np.array([0, 0, -self.B])
        FW = Rt @ np.array([0, 0, self.mb * G])
        wb = Rt @ w
        VA = Vb - wb
        uA, vA, wA = VA
        Va = math.sqrt(uA * uA + vA * vA + wA * wA)
        a = math.atan2(wA, uA) if (uA or wA) else 0.0
        b = math.atan2(vA, math.hypot(uA, wA)) if Va > 0 else 0.0
        CL = np.polyval(self.CL[::-1], a)
        CD = np.polyval(self.CD[::-1], a)
        Cmn = np.polyval(self.Cmn[::-1], a)
        qS = 0.5 * self.rho * Va * Va * self.S
        FA = qS * np.array([CL * math.sin(a) - CD * math.cos(a), self.CYb * b, -(CL * math.cos(a) + CD * math.sin(a))])
        rate = 0.25 * self.rho * self.S * self.c**2 * Va
        MA = np.array([qS * self.c * self.Clb * b + rate * self.Clp * Om[0],
                       qS * self.c * Cmn - self.ZG * FA[0] - self.XG * FA[2] + rate * self.Cmq * Om[1],
                       qS * self.c * self.Cnb * b + rate * self.Cnr * Om[2]])
        m = self.mb + self.IAM
        lin = (FA + FW + FB - FTb - np.cross(Om, m * Vb) + self.IAM * (Rt @ wdot)
               + np.cross(Om, self.IAM * wb) - self.IAM * np.cross(Om, wb))
        rot = MA + np.cross(self.r_cb, FB) - np.cross(self.r_cp, FTb) - np.cross(Om, self.J @ Om)
        Pb, Qb, Rb = Om
        euler = [(sph * Qb + cph * Rb) / cth, cph * Qb - sph * Rb, Pb + (sph * Qb + cph * Rb) * math.tan(th)]
        env_dot = np.concatenate([lin / m, self.Jinv @ rot, euler, R @ Vb])
        return np.concatenate([np.hstack([acc, nv]).reshape(-1), env_dot])

    def sparsity(self):
        """Nodes couple to their neighbours; the envelope to the top node."""
        N = self.N
        n = 6 * (N - 1) + 12
        S = np.zeros((n, n), bool)
        for k in range(N - 1):
            lo, hi = max(0, 6 * (k - 1)), min(n, 6 * (k + 2))
            S[6 * k:6 * k + 6, lo:hi] = True
        top = 6 * (N - 2)
        S[top:top + 6, 6 * (N - 1):] = True
        S[6 * (N - 1):, top:] = True
        return scipy.sparse.csr_matrix(S)


def scipy_run(nm, y0, amplitude=0.0, rtol=1e-3, atol=1e-6, duration=350.0):
    t_eval = np.arange(0.0, duration + 1e-9, 0.5)
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, y: nm.rhs(t, y, amplitude), (0.0, duration), y0, method="Radau", t_eval=t_eval,
                    rtol=rtol, atol=atol, jac_sparsity=nm.sparsity())
    return time.perf_counter() - t0, sol


CONFIGS = (  # (label, simulate keyword arguments)
    ("kvaerno5 rtol 1e-3 atol 1e-6 (dense LU)", dict(rtol=1e-3, atol=1e-6, linear_solver="dense")),
    ("kvaerno5 rtol 1e-3 atol 1e-6", dict(rtol=1e-3, atol=1e-6)),
    ("kvaerno5 rtol 1e-3 atol 1e-3", dict(rtol=1e-3, atol=1e-3)),
    ("kvaerno5 rtol 1e-5 atol 1e-5", dict(rtol=1e-5, atol=1e-5)),
    ("kvaerno5 rtol 1e-5 atol 1e-5, Newton atol 1e-3", dict(rtol=1e-5, atol=1e-5, newton=(1e-5, 1e-3, 1e-2))),
    ("kvaerno3 rtol 1e-5 atol 1e-5", dict(rtol=1e-5, atol=1e-5, solver="kvaerno3")),
)
MATCHED = 4  # the configuration of CONFIGS at the scipy baseline's accuracy (see the table)


def _outputs_np(nm, sol):
    N = nm.N
    T = np.array([nm_tension(nm, sol.t[i], sol.y[:, i]) for i in range(sol.t.size)])
    env = sol.y[6 * (N - 1):, :]
    return dict(T=T, pitch=np.degrees(env[7]), x=env[9], h=-env[11])


def _outputs_jx(tr):
    o = tr.outputs
    return {k: np.asarray(o[j]) for k, j in (("T", "tension_N"), ("pitch", "pitch_deg"), ("x", "x_m"),
                                             ("h", "height_m"))}


def _errors(o, ref):
    return (abs(o["T"].max() - ref["T"].max()), np.abs(o["T"] - ref["T"]).max(), abs(o["pitch"][-1] - ref["pitch"][-1]),
            max(abs(o["x"][-1] - ref["x"][-1]), abs(o["h"][-1] - ref["h"][-1])))


def _timed(fn, repeats=3):
    t0 = time.perf_counter()
    out = fn()
    out.ys.block_until_ready() if hasattr(out, "ys") else None
    first = time.perf_counter() - t0
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        out.ys.block_until_ready()
        best = min(best, time.perf_counter() - t0)
    return out, best, first - best


def main():
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    import jaxstat
    from jaxstat import dynamics as dyn
    from jaxstat.dynamics.simulate import simulate_batch, smooth_max

    p = argparse.ArgumentParser()
    p.add_argument("--nodes", default="10,50,100")
    p.add_argument("--accuracy-nodes", type=int, default=10, help="N of the matched-accuracy table")
    p.add_argument("--reference", default=None, help="cache file (.npz) for the tight reference run")
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--skip-batch", action="store_true")
    args = p.parse_args()
    nodes_list = [int(n) for n in args.nodes.split(",")]
    v = jaxstat.load_vehicle("test-aerostat")
    unit = 0.294
    wind = dyn.thesis_wind("thesis-sim1")
    lines = ["## Nonlinear dynamics (thesis simulation 1, 350 s)", "",
             f"Machine: {platform.processor() or platform.machine()}, {jax.device_count()} JAX device(s) "
             f"({jax.devices()[0].platform}), shared with other jobs (timings noisy by up to 2x). Output every 0.5 s. "
             "scipy baseline: solve_ivp Radau with jac_sparsity on a plain numpy RHS, rtol 1e-3, atol 1e-6 "
             "(the best scipy configuration of issue 6). jaxstat: diffrax, best of 3 after compilation; "
             "'compile' is the first call minus the steady-state time.", ""]

    # --- matched accuracy -------------------------------------------------------------
    N = args.accuracy_nodes
    model = dyn.make_model(v, nodes=N, tether_unit_mass=unit)
    nm = NumpyModel(v, N, model.rho, unit)
    y0 = np.asarray(dyn.initial_state(model))
    ref_path = pathlib.Path(args.reference) if args.reference else None
    if ref_path is not None and ref_path.exists():
        ref = dict(np.load(ref_path))
    else:
        t0 = time.perf_counter()
        tr = dyn.simulate(model, wind, rtol=1e-9, atol=1e-9, max_steps=400_000)
        ref = _outputs_jx(tr)
        print(f"reference: {time.perf_counter() - t0:.0f} s, {int(tr.num_steps)} steps")
        if ref_path is not None:
            np.savez(ref_path, **ref)
    lines += [f"### Accuracy against a tight reference (N = {N}; kvaerno5 at rtol = atol = 1e-9)", "",
              "Errors of the outputs users read: the peak tension, the tension time series (max over the 0.5 s "
              "samples), the final pitch and the final CM position. Compare wall times only between rows "
              "of similar error.", "",
              "| configuration | time (s) | steps (rejected) / work | peak T err (N) | T(t) max err (N) | "
              "final pitch err (deg) | final position err (m) |", "|---|---|---|---|---|---|---|"]
    t_sp, sol = scipy_run(nm, y0)
    e = _errors(_outputs_np(nm, sol), ref)
    lines.append(f"| scipy Radau+sparsity rtol 1e-3 atol 1e-6 | {t_sp:.3f} | {sol.nfev} RHS, {sol.njev} Jac | "
                 f"{e[0]:.2g} | {e[1]:.2g} | {e[2]:.1e} | {e[3]:.1e} |")
    t_matched = None
    for k, (label, kw) in enumerate(CONFIGS):
        tr, best, comp = _timed(lambda: dyn.simulate(model, wind, **kw))
        e = _errors(_outputs_jx(tr), ref)
        lines.append(f"| {label} | {best:.3f} | {int(tr.num_steps)} ({int(tr.num_rejected)}) | {e[0]:.2g} | "
                     f"{e[1]:.2g} | {e[2]:.1e} | {e[3]:.1e} |")
        if k == MATCHED:
            t_matched = best
    lines += ["", f"At this N the matched-accuracy configuration ({CONFIGS[MATCHED][0]}) is "
              f"{t_sp / t_matched:.1f}x the scipy baseline (same run).", ""]

    # --- P3: N = 10, 50, 100 ------------------------------------------------------------
    lines += ["### P3: one run at N = " + ", ".join(map(str, nodes_list)), "",
              "| N | scipy (s) | scipy work | jaxstat config | jaxstat (s) | steps (rej) | compile (s) | speed-up | "
              "peak T scipy / jaxstat (N) |", "|---|---|---|---|---|---|---|---|---|"]
    for N in nodes_list:
        model = dyn.make_model(v, nodes=N, tether_unit_mass=unit)
        nm = NumpyModel(v, N, model.rho, unit)
        y0 = np.asarray(dyn.initial_state(model))
        rng = np.random.default_rng(0)
        y_test = y0 + 0.01 * rng.standard_normal(y0.size)
        d_np = nm.rhs(5.0, y_test)
        d_jx = np.asarray(eqx.filter_jit(lambda m, y: m.rhs(5.0, y, wind))(model, jnp.asarray(y_test)))
        assert np.allclose(d_np, d_jx, rtol=1e-9, atol=1e-9), np.abs(d_np - d_jx).max()
        t_sp, sol = scipy_run(nm, y0)
        T_sp = _outputs_np(nm, sol)["T"].max()
        for label, kw in (CONFIGS[MATCHED], CONFIGS[2]) + ((CONFIGS[0],) if N <= 50 else ()):
            tr, best, comp = _timed(lambda: dyn.simulate(model, wind, **kw), repeats=2)
            lines.append(f"| {N} | {t_sp:.3f} | {sol.nfev} RHS, {sol.njev} Jac | {label} | {best:.3f} | "
                         f"{int(tr.num_steps)} ({int(tr.num_rejected)}) | {comp:.1f} | {t_sp / best:.1f}x | "
                         f"{T_sp:.1f} / {float(jnp.max(tr.outputs['tension_N'])):.1f} |")
            print(lines[-1], flush=True)
    if not args.skip_batch:
        N = nodes_list[0]
        model = dyn.make_model(v, nodes=N, tether_unit_mass=unit)
        nm = NumpyModel(v, N, model.rho, unit)
        y0 = np.asarray(dyn.initial_state(model))
        amps = jnp.linspace(0.0, 10.0, args.batch)
        winds = jax.vmap(lambda a: dyn.thesis_wind("thesis-sim4", a))(amps)
        t0 = time.perf_counter()
        traj, failed = simulate_batch(model, winds, duration=350.0, save_every=0.5, **CONFIGS[MATCHED][1])
        traj.ys.block_until_ready()
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        traj, failed = simulate_batch(model, winds, duration=350.0, save_every=0.5, **CONFIGS[MATCHED][1])
        traj.ys.block_until_ready()
        t_batch = time.perf_counter() - t0
        n_sp = 3
        t_sp = sum(scipy_run(nm, y0, amplitude=float(a))[0] for a in np.linspace(0, 10, n_sp))
        lines += ["", f"P4, gust batch (N = {N}, {args.batch} amplitudes 0..10 m/s of simulation 4, one vmapped solve): "
                  f"{args.batch / t_batch:.1f} runs/s (compile {t_first - t_batch:.1f} s, {int(np.sum(failed))} "
                  f"failed) vs the scipy loop {n_sp / t_sp:.1f} runs/s: {(args.batch / t_batch) / (n_sp / t_sp):.1f}x."]

        def peak(XC):
            vv = eqx.tree_at(lambda q: q.XC, model.vehicle, XC)
            m = eqx.tree_at(lambda q: q.vehicle, model, vv)
            tr = dyn.simulate(m, dyn.thesis_wind("thesis-sim1"), duration=350.0, save_every=0.5,
                              **CONFIGS[MATCHED][1])
            return smooth_max(tr.outputs["tension_N"], 5.0)

        g = jax.jit(jax.grad(peak))
        f = jax.jit(peak)
        XC = model.vehicle.XC
        t0 = time.perf_counter()
        g(XC).block_until_ready()
        t_gc = time.perf_counter() - t0
        f(XC).block_until_ready()
        t0 = time.perf_counter()
        g(XC).block_until_ready()
        t_g = time.perf_counter() - t0
        t0 = time.perf_counter()
        f(XC).block_until_ready()
        t_f = time.perf_counter() - t0
        lines += ["", f"P5, gradient of a smooth peak tension w.r.t. XC through the 350 s run (reverse mode, "
                  f"recursive checkpointing): {t_g:.3f} s vs forward {t_f:.3f} s = {t_g / t_f:.1f}x "
                  f"(compile {t_gc - t_g:.1f} s)."]
    lines += ["", "Targets of issue 6: P3 >= 10x the scipy baseline at N = 10, 50, 100 with compilation under 30 s; "
              "P4 >= 100x throughput; P5 <= 10x.", ""]
    text = "\n".join(lines)
    print(text)
    out = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "dynamics.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")


def nm_tension(nm, t, y):
    N = nm.N
    env = y[6 * (N - 1):]
    psi, th, ph = env[6:9]
    cps, sps, cth, sth, cph, sph = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    R = np.array([[cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
                  [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
                  [-sth, sph * cth, cph * cth]])
    xc = env[9:12] + R @ nm.r_cp
    vc = R @ (env[0:3] + np.cross(env[3:6], nm.r_cp))
    top = y[6 * (N - 2):6 * (N - 1)] if N > 1 else np.zeros(6)
    seg = xc - top[3:6]
    dseg = vc - top[0:3]
    l = np.linalg.norm(seg)
    Tr = nm.T0[-1] + nm.Ks * (l - nm.l0) + nm.Cv * seg @ dseg / l
    return 0.5 * (Tr + math.sqrt(Tr * Tr + 1.0))


if __name__ == "__main__":
    main()
