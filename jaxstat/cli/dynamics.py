"""``jaxstat simulate`` and ``jaxstat montecarlo``: the chapter-5 nonlinear runs.

diffrax (through ``jaxstat.dynamics``) is imported inside the handlers only, so that
``jaxstat --help`` does not load it.
"""

from __future__ import annotations

import sys

import numpy as np

from ..errors import InputError, SolveError, raise_if_failed
from .common import (
    add_output_options,
    add_vehicle_options,
    atomic_write,
    check_figure_path,
    check_output_path,
    check_payload,
    emit,
    note,
    parse_float,
    parse_int,
    load_plotting,
    save_figure,
    tolist,
    vehicle_from_args,
)

MAX_SAMPLES = 200_001


def _model(args):
    from ..dynamics import make_model

    vehicle = vehicle_from_args(args)
    nodes = parse_int(args.nodes, "--nodes")
    unit = None if args.tether_unit_mass is None else parse_float(args.tether_unit_mass, "--tether-unit-mass")
    return make_model(vehicle, nodes=nodes, tether_unit_mass=unit)


def _tolerances(args):
    rtol = parse_float(args.rtol, "--rtol")
    atol = parse_float(args.atol, "--atol")
    if not (0 < rtol < 1) or atol <= 0:
        raise InputError("--rtol", f"{args.rtol} (--atol {args.atol}): need 0 < rtol < 1 and atol > 0")
    return rtol, atol


def _write_table(path, payload):
    keys = list(payload)
    columns = np.stack([np.asarray(payload[k], dtype=float) for k in keys], axis=1)
    lower = path.lower()
    if lower.endswith(".npz"):
        def write(tmp):
            with open(tmp, "wb") as f:
                np.savez(f, **{k: np.asarray(payload[k], dtype=float) for k in keys})
    elif lower.endswith(".csv"):
        def write(tmp):
            np.savetxt(tmp, columns, delimiter=",", header=",".join(keys), comments="", fmt="%.10g")
    else:
        raise InputError("--out", f"{path}: the file must end in .npz or .csv")
    atomic_write(path, write, flag="--out")


def _simulate(args):
    from ..dynamics import OUTPUT_KEYS, save_times, scenario_wind, simulate

    if args.out:  # before the run: a bad path must not cost the run's results
        check_output_path(args.out, "--out", (".npz", ".csv"))
    if args.plot:
        check_figure_path(args.plot)
    duration = parse_float(args.duration, "--duration")
    model = _model(args)
    wind = scenario_wind(args.scenario, gust_amplitude=parse_float(args.gust_amplitude, "--gust-amplitude"),
                         mean_speed=parse_float(args.mean_wind, "--mean-wind"),
                         seed=parse_int(args.seed, "--seed"), wind_csv=args.wind_csv)
    save_every = parse_float(args.save_every, "--save-every")
    rtol, atol = _tolerances(args)
    ts = save_times(duration, save_every)  # the library checks duration and save_every
    if ts.size > MAX_SAMPLES:
        raise InputError("--save-every", f"{save_every:g}: {ts.size} samples is too many (at most {MAX_SAMPLES}); "
                         "save less often")
    traj = simulate(model, wind, duration=duration, save_every=save_every, solver=args.solver, rtol=rtol,
                    atol=atol, throw=False)
    # the hint suits a failed integration (diffrax's results); a plausibility guard's result says its own cause
    # a failed integration (diffrax's result) gets the hint; a plausibility guard says its own cause
    raise_if_failed(traj.result, "simulate", lambda _: "try another --solver or tighter --rtol/--atol")
    traj.raise_if_failed("simulate")
    outputs = {k: np.asarray(traj.outputs[k]) for k in OUTPUT_KEYS}
    if not all(np.all(np.isfinite(v)) for v in outputs.values()):
        raise SolveError("simulate", "the solution became non-finite; check the vehicle and the wind")
    payload = {k: tolist(outputs[k]) for k in OUTPUT_KEYS}
    check_payload(payload)
    if args.out:
        _write_table(args.out, outputs)
    if args.plot:
        save_figure(load_plotting().trajectory_figure(outputs, title=args.scenario), args.plot)
    T = outputs["tension_N"]
    lines = [
        f"{args.scenario}: {duration:g} s, N = {model.nodes}, {int(traj.num_steps)} steps ({args.solver})",
        f"final: pitch {outputs['pitch_deg'][-1]:.4f} deg, tension {T[-1]:.1f} N, "
        f"CM x {outputs['x_m'][-1]:.2f} m, height {outputs['height_m'][-1]:.2f} m",
        f"peak tension {T.max():.1f} N at {outputs['t_s'][T.argmax()]:.1f} s; "
        f"min U {outputs['U_ms'].min():.3f} m/s at {outputs['t_s'][outputs['U_ms'].argmin()]:.1f} s",
    ]
    emit(args, payload, lines)


def _montecarlo(args):
    import jax
    import jax.numpy as jnp

    from ..batch import failures, simulate_batch, use_cpu_devices
    from ..dynamics import montecarlo_wind

    # Before the first computation: the chunks are sharded over the CPU's cores as JAX devices.
    devices = None if args.devices == "auto" else parse_int(args.devices, "--devices")
    if not use_cpu_devices(devices) and devices is not None and devices != jax.local_device_count():
        note("jaxstat montecarlo", f"JAX already runs on {jax.local_device_count()} device(s); "
             f"--devices {devices} takes effect in a fresh process")
    runs = parse_int(args.runs, "--runs", minimum=1)
    chunk = parse_int(args.chunk, "--chunk", minimum=1)
    seed = parse_int(args.seed, "--seed", minimum=0)
    duration = parse_float(args.duration, "--duration")
    rtol, atol = _tolerances(args)
    mean = parse_float(args.mean_wind, "--mean-wind")
    amplitude = parse_float(args.gust_amplitude, "--gust-amplitude")
    model = _model(args)
    keys = jax.random.split(jax.random.PRNGKey(seed), runs)

    def make_wind(key):
        return montecarlo_wind(args.scenario, key, mean_speed=mean, max_gust_amplitude=amplitude, duration=duration)

    peaks, failed, messages = [], [], []
    done = 0
    for start in range(0, runs, chunk):
        batch = keys[start:start + chunk]
        ws = jax.vmap(make_wind)(batch)
        traj, bad = simulate_batch(model, ws, duration=duration, save_every=args.save_every_mc, solver=args.solver,
                                   rtol=rtol, atol=atol, pad_to=chunk, outputs=("tension_N",))
        bad_mask = np.asarray(bad, bool).reshape(-1)
        peaks.append(np.asarray(jnp.max(traj.outputs["tension_N"], axis=-1)))
        failed.append(bad_mask)
        chunk_messages = [None] * bad_mask.size
        for f in failures(traj):  # per member: the guard or the solver's cause
            chunk_messages[f["index"]] = f["reason"]
        messages.extend(chunk_messages)
        done += batch.shape[0]
        if args.fail_fast and bad_mask.any():
            i = int(np.flatnonzero(bad_mask)[0])
            if not args.json or args.progress:
                sys.stderr.write("\n")
            raise SolveError("montecarlo", f"run {start + i} failed: {messages[start + i]} (--fail-fast: any failed "
                                           f"run is fatal; {done} of {runs} runs done)")
        if not args.json or args.progress:
            width = 30
            filled = int(width * done / runs)
            sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{runs} runs")
            sys.stderr.flush()
    if not args.json or args.progress:
        sys.stderr.write("\n")
    peaks = np.concatenate(peaks)
    failed = np.concatenate(failed)
    # a member flagged as a success with a non-finite peak is a failure too (never a NaN statistic)
    failed = failed | ~np.isfinite(peaks)
    for i in np.flatnonzero(failed):
        if messages[i] is None:
            messages[i] = "non-finite tension"
    good = peaks[~failed]
    indices = [int(i) for i in np.flatnonzero(failed)]
    stats = {"mean": None, "p50": None, "p95": None, "p99": None, "max": None}
    if good.size:
        stats = {
            "mean": float(np.mean(good)),
            "p50": float(np.percentile(good, 50)),
            "p95": float(np.percentile(good, 95)),
            "p99": float(np.percentile(good, 99)),
            "max": float(np.max(good)),
        }
    kinds = {}
    for i in indices:
        kinds[messages[i]] = kinds.get(messages[i], 0) + 1
    payload = {"runs": runs, "peak_tension_N": stats, "failed_runs": len(indices),
               "failed_run_indices": indices,
               # the statistics cover the runs that succeeded only (null when none did)
               "statistics_exclude_failed": bool(indices), "statistics_runs": int(good.size),
               "failure_messages": kinds}
    prefix = "jaxstat montecarlo"
    if indices and good.size:
        shown = ", ".join(str(i) for i in indices[:20]) + (", ..." if len(indices) > 20 else "")
        why = "; ".join(f"{n} x {m}" for m, n in kinds.items())
        note(prefix, f"{len(indices)} of {runs} runs failed (runs {shown}: {why}); the statistics exclude them and "
                     f"cover the other {good.size} runs")
    emit(args, payload)
    if indices and not good.size:
        why = "; ".join(f"{n} x {m}" for m, n in kinds.items())
        raise SolveError("montecarlo", f"all {runs} runs failed ({why}); no statistics")


def _common(p, duration="350"):
    p.add_argument("--duration", default=duration, help="simulated time, s")
    p.add_argument("--nodes", default="10", help="tether segments N")
    p.add_argument("--solver", default="rodas4",
                   help="rodas4 (default; Rosenbrock, linearly implicit), kvaerno5, kvaerno3, kvaerno4 (implicit "
                        "ESDIRK), tsit5, dopri5 (explicit)")
    p.add_argument("--rtol", default="1e-5", help="relative tolerance of the step controller")
    p.add_argument("--atol", default="1e-5", help="absolute tolerance of the step controller")
    p.add_argument("--gust-amplitude", default="10", help="gust amplitude Um, m/s (thesis-sim4..6; montecarlo gust: max)")
    p.add_argument("--mean-wind", default="10", help="mean wind for turbulence, m/s")
    p.add_argument("--seed", default="0", help="turbulence seed")
    p.add_argument("--tether-unit-mass", default=None,
                   help="tether mass per length lumped into the nodes, kg/m (default: the vehicle's; the thesis's "
                        "runs use Table 5.1's 29.4 kg per 100 m = 0.294)")
    add_vehicle_options(p)


def register(subparsers):
    p = subparsers.add_parser("simulate", help="nonlinear 6-DOF run on a lumped-mass tether (chapter 5)")
    p.add_argument("--scenario", default="thesis-sim1",
                   help="thesis-sim1 .. thesis-sim6 (the thesis's runs, §5.7), turbulence (Dryden, --mean-wind, "
                        "--seed) or csv (--wind-csv)")
    p.add_argument("--save-every", default="0.5", help="output interval, s")
    p.add_argument("--wind-csv", default=None, help="wind table for --scenario csv (t_s, speed_ms[, direction_deg])")
    p.add_argument("--out", default=None, metavar="FILE.npz|FILE.csv", help="write the time series")
    _common(p)
    add_output_options(p)
    p.set_defaults(func=_simulate)

    p = subparsers.add_parser("montecarlo", help="peak-tension statistics over random turbulence or gusts")
    p.add_argument("--scenario", default="turbulence", choices=["turbulence", "gust"])
    p.add_argument("--runs", default="100", help="number of runs")
    p.add_argument("--chunk", default="100", help="runs per vmapped batch")
    p.add_argument("--devices", default="auto",
                   help="CPU devices to shard each chunk over (default auto: one per core; 1: no sharding)")
    p.add_argument("--progress", action="store_true", help="show the progress bar with --json too")
    p.add_argument("--fail-fast", "--strict", dest="fail_fast", action="store_true",
                   help="any failed run is fatal: stop at the first chunk with one, exit 2 (default: report the "
                        "failed runs, exclude them from the statistics, exit 2 only when all failed)")
    p.set_defaults(save_every_mc=1.0)
    _common(p, duration="350")
    add_output_options(p, plot=False)
    p.set_defaults(func=_montecarlo)
