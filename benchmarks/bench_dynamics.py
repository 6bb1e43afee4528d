"""Benchmark: one 350 s run of thesis simulation 1, jaxstat (diffrax) vs a plain numpy/scipy
implementation of the same right-hand side (solve_ivp Radau with the Jacobian's sparsity
pattern, the best scipy configuration measured in issue 6), in the same run.

    python benchmarks/bench_dynamics.py [--nodes 10,50,100] [--batch 1000] [--chunk 100] [--skip-batch]

Prints a markdown section and writes it to docs/benchmarks/dynamics.md (followed by the
hand-written findings in docs/benchmarks/notes/dynamics.md). Compile time is reported apart
from the steady-state time. The solver configurations are compared at matched ACCURACY: at
each N, each one's errors in the peak tension, the tension time series, the final pitch and
the final position against a tight reference (rtol = atol = 1e-10) are printed beside its
time. P4 (gust batch throughput) runs ``--batch`` gust amplitudes in vmapped chunks against a
scipy loop over ``--scipy-cases`` of them; P5 times a gradient through a 350 s run.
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


CONFIGS = (  # (label, simulate keyword arguments); rodas4 is the default solver
    ("rodas4 rtol 1e-3 atol 1e-6", dict(rtol=1e-3, atol=1e-6)),
    ("rodas4 rtol 3e-4 atol 1e-6", dict(rtol=3e-4, atol=1e-6)),
    ("rodas4 rtol = atol = 1e-4", dict(rtol=1e-4, atol=1e-4)),
    ("rodas4 rtol = atol = 5e-5", dict(rtol=5e-5, atol=5e-5)),
    ("rodas4 rtol = atol = 1e-5", dict(rtol=1e-5, atol=1e-5)),
    ("rodas4 rtol = atol = 5e-5, PID (0.2, 0.6)", dict(rtol=5e-5, atol=5e-5, pid=(0.2, 0.6, 0.0))),
    ("kvaerno5 rtol = atol = 1e-5, Newton atol 1e-3", dict(solver="kvaerno5", rtol=1e-5, atol=1e-5,
                                                          newton=(1e-5, 1e-3, 1e-2))),
)
DENSE = ("rodas4 rtol 3e-4 atol 1e-6, dense LU", dict(rtol=3e-4, atol=1e-6, linear_solver="dense"))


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


def _ready(out):
    jax_leaf = out.ys if out.ys is not None else out.outputs["tension_N"]
    jax_leaf.block_until_ready()


def _timed(fn, repeats=3):
    t0 = time.perf_counter()
    out = fn()
    _ready(out)
    first = time.perf_counter() - t0
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        _ready(out)
        best = min(best, time.perf_counter() - t0)
    return out, best, first - best


def _matched(rows, scipy_err):
    """The fastest row whose peak-tension and tension-series errors are both at most scipy's."""
    ok = [r for r in rows if r["err"][0] <= scipy_err[0] and r["err"][1] <= scipy_err[1]]
    return min(ok, key=lambda r: r["time"]) if ok else None


def main():
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    import jaxstat
    from jaxstat import dynamics as dyn
    from jaxstat.batch import simulate_batch, use_cpu_devices

    # One JAX device per core (before the first computation), so P4 can shard its batches.
    # The single runs of P3 and P5 stay on device 0 (measured: no slower than with one device).
    use_cpu_devices()
    p = argparse.ArgumentParser()
    p.add_argument("--nodes", default="10,50,100")
    p.add_argument("--batch", type=int, default=1000, help="P4: gust cases")
    p.add_argument("--chunk", type=int, default=100, help="P4: cases per vmapped solve")
    p.add_argument("--scipy-cases", type=int, default=5, help="P4: gust cases run by the scipy loop")
    p.add_argument("--skip-batch", action="store_true")
    p.add_argument("--only", choices=("P5",), default=None,
                   help="P5: only the gradient at the first --nodes, with the configuration P3 matched at N = 10 "
                        "(rtol 3e-4, atol 1e-6); printed, docs/benchmarks/dynamics.md left as it is")
    args = p.parse_args()
    nodes_list = [int(n) for n in args.nodes.split(",")]
    v = jaxstat.load_vehicle("test-aerostat")
    unit = 0.294
    if args.only == "P5":
        print("\n".join(p5_gradient(dyn.make_model(v, nodes=nodes_list[0], tether_unit_mass=unit), CONFIGS[1][1])))
        return
    wind = dyn.thesis_wind("thesis-sim1")
    lines = ["## Nonlinear dynamics (thesis simulation 1, 350 s)", "",
             f"Machine: {platform.processor() or platform.machine()}, {jax.device_count()} JAX device(s) "
             f"({jax.devices()[0].platform}), 2 cores, timings noisy (up to ~1.5x between runs). Output every 0.5 s. "
             "scipy baseline: solve_ivp Radau with jac_sparsity on a plain numpy RHS, rtol 1e-3, atol 1e-6 "
             "(the best scipy configuration of issue 6), best of 5. jaxstat: diffrax, best of 20 after compilation; "
             "'compile' is the first call minus the steady-state time. Errors are against a tight reference "
             "at the same N (rodas4 at rtol = atol = 1e-10): the peak tension, the tension time series (max over "
             "the 0.5 s samples), the final pitch and the final CM position. 'matched' is the fastest jaxstat "
             "configuration whose peak-tension and tension-series errors are both at most scipy's.", ""]

    summary = []
    matched_kw = {}
    for N in nodes_list:
        model = dyn.make_model(v, nodes=N, tether_unit_mass=unit)
        nm = NumpyModel(v, N, model.rho, unit)
        y0 = np.asarray(dyn.initial_state(model))
        rng = np.random.default_rng(0)
        y_test = y0 + 0.01 * rng.standard_normal(y0.size)
        d_np = nm.rhs(5.0, y_test)
        d_jx = np.asarray(eqx.filter_jit(lambda m, y: m.rhs(5.0, y, wind))(model, jnp.asarray(y_test)))
        assert np.allclose(d_np, d_jx, rtol=1e-9, atol=1e-9), np.abs(d_np - d_jx).max()
        t0 = time.perf_counter()
        tr = dyn.simulate(model, wind, rtol=1e-10, atol=1e-10, max_steps=400_000)
        ref = _outputs_jx(tr)
        print(f"N = {N}: reference {time.perf_counter() - t0:.0f} s, {int(tr.num_steps)} steps, "
              f"peak {ref['T'].max():.4f} N", flush=True)
        t_sp = math.inf
        for _ in range(5):
            t, sol = scipy_run(nm, y0)
            t_sp = min(t_sp, t)
        e_sp = _errors(_outputs_np(nm, sol), ref)
        lines += [f"### N = {N}", "",
                  "| configuration | time (s) | steps (rejected) / work | compile (s) | peak T err (N) | "
                  "T(t) max err (N) | final pitch err (deg) | final position err (m) | speed-up |",
                  "|---|---|---|---|---|---|---|---|---|",
                  f"| scipy Radau+sparsity rtol 1e-3 atol 1e-6 | {t_sp:.3f} | {sol.nfev} RHS, {sol.njev} Jac | - | "
                  f"{e_sp[0]:.2g} | {e_sp[1]:.2g} | {e_sp[2]:.1e} | {e_sp[3]:.1e} | 1 |"]
        rows = []
        for label, kw in CONFIGS + ((DENSE,) if N <= 10 else ()):
            out, best, comp = _timed(lambda: dyn.simulate(model, wind, **kw), repeats=20)
            e = _errors(_outputs_jx(out), ref)
            rows.append(dict(label=label, kw=kw, time=best, comp=comp, err=e, steps=int(out.num_steps)))
            lines.append(f"| {label} | {best:.4f} | {int(out.num_steps)} ({int(out.num_rejected)}) | {comp:.1f} | "
                         f"{e[0]:.2g} | {e[1]:.2g} | {e[2]:.1e} | {e[3]:.1e} | {t_sp / best:.1f}x |")
            print(lines[-1], flush=True)
        best_row = _matched(rows, e_sp)
        compile_s = max(r["comp"] for r in rows if r["kw"].get("solver", "rodas4") == "rodas4"
                        and "pid" not in r["kw"] and "linear_solver" not in r["kw"])
        if best_row is None:
            lines += ["", "No configuration matched scipy's accuracy at this N.", ""]
        else:
            matched_kw[N] = best_row["kw"]
            lines += ["", f"Matched at N = {N}: {best_row['label']}, {best_row['time']:.4f} s vs scipy {t_sp:.3f} s: "
                      f"**{t_sp / best_row['time']:.1f}x**.", ""]
            summary.append(f"| {N} | {t_sp:.3f} | {best_row['label']} | {best_row['time']:.4f} | {compile_s:.1f} | "
                           f"{t_sp / best_row['time']:.1f}x |")
    lines += ["### P3 summary (matched accuracy)", "",
              "| N | scipy (s) | jaxstat configuration | jaxstat (s) | compile (s) | speed-up |",
              "|---|---|---|---|---|---|"] + summary + [""]

    if not args.skip_batch:
        N = nodes_list[0]
        model = dyn.make_model(v, nodes=N, tether_unit_mass=unit)
        nm = NumpyModel(v, N, model.rho, unit)
        y0 = np.asarray(dyn.initial_state(model))
        amps = np.linspace(0.0, 15.0, args.batch)
        chunk = min(args.chunk, args.batch)
        gust = lambda q: dyn.thesis_wind("thesis-sim4", q)  # noqa: E731

        # The batch reports peak tensions, so its tolerance is matched on them: on the
        # cases the scipy loop runs, the loosest configuration whose largest peak-tension
        # error (against rodas4 at 1e-10) is at most scipy's largest.
        sp_amps = np.linspace(0.0, 15.0, args.scipy_cases)
        t_sp, sp_peaks, ref_peaks = 0.0, [], []
        for a in sp_amps:
            t, sol = scipy_run(nm, y0, amplitude=float(a))
            t_sp += t
            sp_peaks.append(_outputs_np(nm, sol)["T"].max())
            tr = dyn.simulate(model, gust(float(a)), rtol=1e-10, atol=1e-10, max_steps=400_000)
            ref_peaks.append(float(np.max(np.asarray(tr.outputs["tension_N"]))))
        sp_err = np.abs(np.array(sp_peaks) - ref_peaks)
        rodas_configs = [(lab, k) for lab, k in CONFIGS if k.get("solver", "rodas4") == "rodas4" and "pid" not in k]
        acc_rows, (label, kw) = [], rodas_configs[-1]
        for lab, k in rodas_configs:
            peaks = [float(np.max(np.asarray(dyn.simulate(model, gust(float(a)), **k).outputs["tension_N"])))
                     for a in sp_amps]
            err = np.abs(np.array(peaks) - ref_peaks)
            ok = err.max() <= sp_err.max()
            acc_rows.append(f"| {lab} | " + " | ".join(f"{e:.2g}" for e in err) + f" | {err.max():.2g} | "
                            f"{'yes' if ok else 'no'} |")
            if ok:
                label, kw = lab, k
                break

        def run_all(mesh):
            peaks, failed = [], 0
            for start in range(0, args.batch, chunk):
                winds = jax.vmap(gust)(jnp.asarray(amps[start:start + chunk]))
                traj, bad = simulate_batch(model, winds, duration=350.0, save_every=0.5, pad_to=chunk, mesh=mesh,
                                           outputs=("tension_N",), **kw)
                peaks.append(np.asarray(jnp.max(traj.outputs["tension_N"], axis=-1)))
                failed += int(np.sum(bad))
            return np.concatenate(peaks), failed

        batch_runs = {}  # devices -> (first chunk with compilation, best of 2 passes, peaks, failed)
        for mesh in ((None, "auto") if jax.device_count() > 1 else (None,)):
            n_dev = jax.device_count() if mesh == "auto" else 1
            t0 = time.perf_counter()
            traj, _ = simulate_batch(model, jax.vmap(gust)(jnp.asarray(amps[:chunk])), duration=350.0,
                                     save_every=0.5, pad_to=chunk, mesh=mesh, outputs=("tension_N",), **kw)
            traj.outputs["tension_N"].block_until_ready()
            t_first = time.perf_counter() - t0
            t_best = math.inf
            for _ in range(2):
                t0 = time.perf_counter()
                peaks, failed = run_all(mesh)
                t_best = min(t_best, time.perf_counter() - t0)
            batch_runs[n_dev] = (t_first, t_best, peaks, failed)
            print(f"P4 on {n_dev} device(s): {t_best:.2f} s", flush=True)
        shared = [int(np.argmin(np.abs(amps - a))) for a in sp_amps]
        diffs = [abs(sp_peaks[i] - batch_runs[1][2][j]) for i, j in enumerate(shared) if abs(amps[j] - sp_amps[i]) < 1e-12]
        thr_sp = args.scipy_cases / t_sp
        lines += [f"### P4: {args.batch} gust cases (N = {N}, simulation 4 with Um = 0..15 m/s)", "",
                  f"Tolerance matched on the peak tension (what the batch reports) over the {args.scipy_cases} "
                  f"cases of the scipy loop (Um = {', '.join(f'{a:g}' for a in sp_amps)} m/s), against rodas4 "
                  "at rtol = atol = 1e-10; the loosest rodas4 configuration whose largest error is at most "
                  "scipy's largest is used.", "",
                  "| configuration | " + " | ".join(f"peak T err, Um = {a:g} (N)" for a in sp_amps)
                  + " | largest (N) | at most scipy's |", "|---" * (len(sp_amps) + 3) + "|",
                  "| scipy Radau+sparsity rtol 1e-3 atol 1e-6 | " + " | ".join(f"{e:.2g}" for e in sp_err)
                  + f" | {sp_err.max():.2g} | - |"]
        lines += acc_rows + [""]
        lines += [f"jaxstat: {label}, vmapped solves of {chunk} cases (`simulate_batch`, {args.batch // chunk} "
                  f"chunks; best of 2 passes). scipy loop ({args.scipy_cases} of the cases, one process): "
                  f"{t_sp:.2f} s = {thr_sp:.2f} cases/s. Peak tension jaxstat vs scipy on the shared cases: max "
                  f"difference {max(diffs) if diffs else float('nan'):.2g} N.", "",
                  f"| JAX devices | {args.batch} cases (s) | cases/s | first chunk with compilation (s) | failed | "
                  "throughput vs the scipy loop |", "|---|---|---|---|---|---|"]
        for n_dev, (t_first, t_batch, _, failed) in batch_runs.items():
            how = "1 (no sharding)" if n_dev == 1 else f"{n_dev} CPU devices, one per core (`--devices auto`)"
            lines.append(f"| {how} | {t_batch:.2f} | {args.batch / t_batch:.1f} | {t_first:.1f} | {failed} | "
                         f"**{args.batch / t_batch / thr_sp:.1f}x** |")
        if len(batch_runs) > 1:
            spread = max(float(np.max(np.abs(r[2] - batch_runs[1][2]))) for r in batch_runs.values())
            lines.append(f"\nSharded and single-device peak tensions differ by at most {spread:.2g} N.")
        lines.append("")
        print("\n".join(lines[-(12 + len(acc_rows) + len(batch_runs)):]), flush=True)

        # P5 runs the configuration matched at this N in P3.
        kw = matched_kw.get(N, CONFIGS[3][1])
        lines += p5_gradient(model, kw)
    lines += ["Targets of issue 6: P3 >= 10x the scipy baseline at N = 10, 50, 100 with compilation under 30 s; "
              "P4 >= 100x throughput; P5 <= 10x.", ""]
    text = "\n".join(lines)
    print(text)
    out = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "dynamics.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    findings = out.parent / "notes" / "dynamics.md"  # hand-written findings, kept beside the measurement
    if findings.exists():
        text += "\n" + findings.read_text()
    out.write_text(text + "\n")


def p5_gradient(model, kw):
    """P5: the gradient of a smooth peak tension w.r.t. XC through the 350 s run of simulation 1,
    in reverse mode (recursive checkpointing) and in forward mode (``adjoint="forward"``, compiled
    with the solve's options), each with its compile time and its run time beside the forward
    run's (markdown lines)."""
    import equinox as eqx
    import jax

    from jaxstat import dynamics as dyn
    from jaxstat.cache import FUSION_EMITTERS
    from jaxstat.numerics import smooth_max

    N = model.nodes
    label = next((lab for lab, k in CONFIGS if k is kw), str(kw))

    def peak(XC, adjoint="reverse"):
        vv = eqx.tree_at(lambda q: q.XC, model.vehicle, XC)
        m = eqx.tree_at(lambda q: q.vehicle, model, vv)
        tr = dyn.simulate(m, dyn.thesis_wind("thesis-sim1"), duration=350.0, save_every=0.5, adjoint=adjoint, **kw)
        return smooth_max(tr.outputs["tension_N"], 5.0)

    f = jax.jit(peak)
    XC = model.vehicle.XC
    f(XC).block_until_ready()
    gradients = {"reverse": jax.jit(jax.grad(peak), compiler_options=FUSION_EMITTERS),  # it recomputes
                 "forward": jax.jit(jax.jacfwd(lambda x: peak(x, "forward")), compiler_options=dyn.SOLVE_COMPILER_OPTIONS)}
    timed = {}
    for mode, g in gradients.items():
        t0 = time.perf_counter()
        value = float(g(XC).block_until_ready())
        t_gc = time.perf_counter() - t0
        t_g = t_f = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            g(XC).block_until_ready()
            t_g = min(t_g, time.perf_counter() - t0)
            t0 = time.perf_counter()
            f(XC).block_until_ready()
            t_f = min(t_f, time.perf_counter() - t0)
        timed[mode] = (t_g, t_f, t_gc - t_g, value)
    (t_g, t_f, t_c, g_rev), (t_gf, t_ff, t_cf, g_fwd) = timed["reverse"], timed["forward"]
    return ["### P5: gradient through the run", "",
            f"Gradient of a smooth peak tension w.r.t. XC through the 350 s run of simulation 1 (N = {N}, "
            f"{label}, reverse mode with recursive checkpointing): {t_g:.3f} s vs forward {t_f:.3f} s = "
            f"**{t_g / t_f:.1f}x** (compile {t_c:.1f} s).", "",
            f"The same gradient in forward mode (`adjoint=\"forward\"`, `jax.jacfwd`, compiled with "
            f"`SOLVE_COMPILER_OPTIONS`): {t_gf:.3f} s vs forward {t_ff:.3f} s = **{t_gf / t_ff:.1f}x** (compile "
            f"{t_cf:.1f} s); the two gradients differ by {abs(g_fwd - g_rev) / abs(g_rev):.1e} relative.", ""]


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
