"""``jaxstat simulate`` and ``jaxstat montecarlo``: the chapter-5 nonlinear runs."""

from __future__ import annotations

import sys

import numpy as np

from .._cli_common import (
    add_output_options,
    add_vehicle_options,
    atomic_write,
    emit,
    parse_float,
    save_figure,
    tolist,
    vehicle_from_args,
)
from ..errors import InputError

EXTRA_SCENARIOS = ("csv", "turbulence")


def _int(text, name, minimum):
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"--{name} {text!r}: not an integer") from None
    if value < minimum:
        raise InputError(f"--{name} {value}: must be >= {minimum}")
    return value


def _sim_module():
    """The module jaxstat.dynamics.simulate (the package re-exports a function of that name)."""
    import importlib

    return importlib.import_module("jaxstat.dynamics.simulate")


def _model(args):
    from .model import make_model

    vehicle = vehicle_from_args(args)
    nodes = _int(args.nodes, "nodes", 1)
    unit = None
    if args.tether_unit_mass is not None:
        unit = parse_float(args.tether_unit_mass, "tether-unit-mass")
        if unit <= 0:
            raise InputError(f"--tether-unit-mass {unit}: the tether mass per length must be positive (kg/m)")
    return make_model(vehicle, nodes=nodes, tether_unit_mass=unit)


def _wind(args):
    from . import winds

    amplitude = parse_float(args.gust_amplitude, "gust-amplitude")
    if args.scenario == "csv":
        if not args.wind_csv:
            raise InputError("--scenario csv: give the wind table with --wind-csv FILE")
        return winds.read_wind_csv(args.wind_csv)
    if args.scenario == "turbulence":
        mean = parse_float(args.mean_wind, "mean-wind", minimum=0.0)
        seed = _int(args.seed, "seed", 0)
        return winds.ramp(0.0, 10.0, 0.0, mean) + winds.DrydenTurbulence.from_seed(seed, mean_speed=max(mean, 1.0))
    return winds.thesis_wind(args.scenario, amplitude)


def _tolerances(args):
    rtol = parse_float(args.rtol, "rtol")
    atol = parse_float(args.atol, "atol")
    if not (0 < rtol < 1) or atol <= 0:
        raise InputError(f"--rtol {args.rtol} --atol {args.atol}: need 0 < rtol < 1 and atol > 0")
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
        raise InputError(f"--out {path}: the file must end in .npz or .csv")
    atomic_write(path, write)


def _simulate(args):
    sim = _sim_module()

    if args.out and not args.out.lower().endswith((".npz", ".csv")):
        raise InputError(f"--out {args.out}: the file must end in .npz or .csv")
    if args.plot and not args.plot.lower().endswith(".png"):
        raise InputError(f"--plot {args.plot}: the figure file must end in .png")
    duration = parse_float(args.duration, "duration")
    model = _model(args)
    wind = _wind(args)
    save_every = parse_float(args.save_every, "save_every")
    rtol, atol = _tolerances(args)
    if args.solver not in sim.SOLVERS:
        raise InputError(f"--solver {args.solver}: must be one of {', '.join(sim.SOLVERS)}")
    ts = sim.save_times(duration, save_every)  # validates duration and save_every
    if ts.size > 200_001:
        raise InputError(f"--save-every {save_every}: {ts.size} samples is too many; save less often")
    traj = sim.simulate(model, wind, duration=duration, save_every=save_every, solver=args.solver, rtol=rtol,
                        atol=atol, throw=False)
    if int(traj.result) != 0:
        raise InputError(f"simulate: the solve failed ({_result_message(traj.result)}); try another --solver or "
                         "tighter --rtol/--atol")
    outputs = {k: np.asarray(traj.outputs[k]) for k in sim.OUTPUT_KEYS}
    if not all(np.all(np.isfinite(v)) for v in outputs.values()):
        raise InputError("simulate: the solution became non-finite; check the vehicle and the wind")
    payload = {k: tolist(outputs[k]) for k in sim.OUTPUT_KEYS}
    if args.out:
        _write_table(args.out, outputs)
    if args.plot:
        from .plotting import trajectory_figure

        save_figure(trajectory_figure(outputs, title=args.scenario), args.plot)
    T = outputs["tension_N"]
    lines = [
        f"{args.scenario}: {duration:g} s, N = {model.nodes}, {int(traj.num_steps)} steps ({args.solver})",
        f"final: pitch {outputs['pitch_deg'][-1]:.4f} deg, tension {T[-1]:.1f} N, "
        f"CM x {outputs['x_m'][-1]:.2f} m, height {outputs['height_m'][-1]:.2f} m",
        f"peak tension {T.max():.1f} N at {outputs['t_s'][T.argmax()]:.1f} s; "
        f"min U {outputs['U_ms'].min():.3f} m/s at {outputs['t_s'][outputs['U_ms'].argmin()]:.1f} s",
    ]
    emit(args, payload, lines)


def _result_message(code):
    import diffrax

    try:
        return str(diffrax.RESULTS[int(code)])
    except Exception:  # noqa: BLE001 - a message is all we need
        return f"diffrax result code {int(code)}"


def _montecarlo(args):
    import jax
    import jax.numpy as jnp

    sim = _sim_module()
    from . import winds

    # Before the first computation: the chunks are sharded over the CPU's cores as JAX devices.
    devices = None if args.devices == "auto" else _int(args.devices, "devices", 1)
    if not sim.use_cpu_devices(devices) and devices is not None and devices != jax.local_device_count():
        sys.stderr.write(f"jaxstat montecarlo: note: JAX already runs on {jax.local_device_count()} device(s); "
                         f"--devices {devices} takes effect in a fresh process\n")
    model = _model(args)
    runs = _int(args.runs, "runs", 1)
    chunk = _int(args.chunk, "chunk", 1)
    seed = _int(args.seed, "seed", 0)
    duration = parse_float(args.duration, "duration")
    rtol, atol = _tolerances(args)
    mean = parse_float(args.mean_wind, "mean-wind", minimum=0.0)
    if args.scenario not in ("turbulence", "gust"):
        raise InputError(f"--scenario {args.scenario}: montecarlo takes turbulence or gust")
    keys = jax.random.split(jax.random.PRNGKey(seed), runs)

    def make_wind(key):
        base = winds.ramp(0.0, 10.0, 0.0, mean)
        if args.scenario == "turbulence":
            return base + winds.DrydenTurbulence.from_seed(key, mean_speed=max(mean, 1.0))
        amp = jax.random.uniform(key, (), minval=0.0, maxval=parse_float(args.gust_amplitude, "gust-amplitude"))
        return base + winds.OneMinusCosineGust(start=min(winds.GUST_START_S, 0.5 * duration),
                                               duration=winds.GUST_DURATION_S, amplitude=amp, axis=(1.0, 0.0, 0.0))

    peaks, failed = [], []
    done = 0
    for start in range(0, runs, chunk):
        batch = keys[start:start + chunk]
        ws = jax.vmap(make_wind)(batch)
        traj, bad = sim.simulate_batch(model, ws, duration=duration, save_every=args.save_every_mc, solver=args.solver,
                                       rtol=rtol, atol=atol, pad_to=chunk, outputs=("tension_N",))
        peaks.append(np.asarray(jnp.max(traj.outputs["tension_N"], axis=-1)))
        failed.append(np.asarray(bad))
        done += batch.shape[0]
        if not args.json or args.progress:
            width = 30
            filled = int(width * done / runs)
            sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{runs} runs")
            sys.stderr.flush()
    if not args.json or args.progress:
        sys.stderr.write("\n")
    peaks = np.concatenate(peaks)
    failed = np.concatenate(failed)
    good = peaks[~failed]
    stats = {"mean": None, "p50": None, "p95": None, "p99": None, "max": None}
    if good.size:
        stats = {
            "mean": float(np.mean(good)),
            "p50": float(np.percentile(good, 50)),
            "p95": float(np.percentile(good, 95)),
            "p99": float(np.percentile(good, 99)),
            "max": float(np.max(good)),
        }
    payload = {"runs": runs, "peak_tension_N": stats, "failed_runs": int(np.count_nonzero(failed)),
               "failed_run_indices": [int(i) for i in np.nonzero(failed)[0]]}
    emit(args, payload)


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
    from .winds import SCENARIOS

    p = subparsers.add_parser("simulate", help="nonlinear 6-DOF run on a lumped-mass tether (chapter 5)")
    p.add_argument("--scenario", default="thesis-sim1", choices=list(SCENARIOS) + list(EXTRA_SCENARIOS))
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
    p.set_defaults(save_every_mc=1.0)
    _common(p, duration="350")
    add_output_options(p, plot=False)
    p.set_defaults(func=_montecarlo)
