"""``jaxstat stability`` and ``jaxstat response``: the chapter-4 linear models.

``jaxstat stability --speed 5,20 [--plot rootlocus.png] --json`` ->
``{"speed_ms": [...], "longitudinal": [[{"re", "im"} x 6], ...], "lateral": [...]}``;
``jaxstat response --case LO1 --speed 5 --duration 100 [--plot F.png] --json`` ->
``{"t_s": [...], "<state>": [...] x 6}`` in m, m/s, deg, deg/s.
Matplotlib is imported only when a figure is asked for.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, raise_if_failed
from .common import (
    add_output_options,
    add_vehicle_options,
    check_figure_path,
    check_payload,
    emit,
    finite_float,
    parse_float,
    parse_int,
    parse_range,
    load_plotting,
    save_figure,
    tolist,
    vehicle_from_args,
)


# --- handlers ---------------------------------------------------------------------------
def _check_speeds(speeds, min_speed):
    # a traced low speed is eigenvalue_sweep's result below_min_speed; say it here, before the sweep, with the flag
    low = speeds[speeds < min_speed]
    if low.size:
        raise InputError(
            "--speed",
            f"{low[0]:g}: below {min_speed} m/s, the smallest speed at which the linear cable model is "
            "defined (the cable drag and the cable derivatives of eqs 4.23-4.24 vanish or become singular as "
            "V -> 0)",
        )


def _where(speeds, delta_T):
    isa = "" if delta_T is None else f", ISA{delta_T:+g} K"
    return lambda i: f"at speed {speeds[i]:g} m/s{isa}"


def _eigen_rows(lam):
    return [[{"re": float(z.real), "im": float(z.imag)} for z in row] for row in np.asarray(lam)]


def _stability(args):
    from ..linear import MIN_SPEED, THESIS_MODE_NUMBERS, eigenvalue_sweep, sweep

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "--speed")
    _check_speeds(speeds, MIN_SPEED)
    if args.plot:
        check_figure_path(args.plot)
    lg, la, result = eigenvalue_sweep(vehicle, speeds, delta_T=args.delta_t,
                                      thesis_lateral_quirk=args.thesis_lateral_quirk)
    raise_if_failed(result, "operating point", _where(speeds, args.delta_t))
    payload = {"speed_ms": tolist(speeds), "longitudinal": _eigen_rows(lg), "lateral": _eigen_rows(la)}
    check_payload(payload)
    if args.plot:
        lo, hi = float(speeds.min()), float(speeds.max())
        dense = np.linspace(lo, hi, 49) if hi > lo else np.array([lo])
        sw = sweep(vehicle, dense, delta_T=args.delta_t, thesis_lateral_quirk=args.thesis_lateral_quirk)
        raise_if_failed(sw.result, "operating point", _where(dense, args.delta_t))
        save_figure(load_plotting().root_locus_figure(sw, THESIS_MODE_NUMBERS, marked_speeds=speeds), args.plot)
    lines = []
    for V, rl, ra in zip(speeds, np.asarray(lg), np.asarray(la)):
        lines.append(f"V = {V:g} m/s")
        lines.append("  longitudinal: " + "  ".join(f"{z.real:+.4f}{z.imag:+.4f}i" for z in rl))
        lines.append("  lateral:      " + "  ".join(f"{z.real:+.4f}{z.imag:+.4f}i" for z in ra))
    emit(args, payload, lines)


def _response(args):
    from ..linear import TABLE_UNITS, disturbance_response, states_of

    vehicle = vehicle_from_args(args)
    speed = parse_float(args.speed, "--speed")
    duration = parse_float(args.duration, "--duration")
    if not duration > 0.0:
        raise InputError("--duration", f"{args.duration}: must be a positive number of seconds")
    points = parse_int(args.points, "--points", minimum=2, maximum=200001)
    if args.plot:
        check_figure_path(args.plot)
    family, t, x = disturbance_response(vehicle, args.case, speed=speed, duration=duration, points=points,
                                        method=args.method, delta_T=args.delta_t,
                                        thesis_lateral_quirk=args.thesis_lateral_quirk)
    payload = {"t_s": tolist(t)}
    for name, col in zip(states_of(family), np.asarray(x).T):
        payload[name] = tolist(col)
    check_payload(payload)
    if args.plot:
        title = f"{args.case} at {speed:g} m/s ({args.method})"
        figure = load_plotting().response_figure(t, x, states_of(family), TABLE_UNITS, title)
        save_figure(figure, args.plot)
    names = states_of(family)
    lines = ["t (s)  " + "  ".join(f"{n} ({TABLE_UNITS[n]})" for n in names)]
    step = max(1, len(t) // 20)
    for k in range(0, len(t), step):
        lines.append(f"{float(t[k]):7.2f}  " + "  ".join(f"{float(v):+.5f}" for v in np.asarray(x)[k]))
    emit(args, payload, lines)


# jaxstat.linear is imported by the handlers only (it brings the trim's root finder): the help
# names its minimum speed, jaxstat.linear.MIN_SPEED, in words.
_MIN_SPEED_HELP = "at or above the linear cable model's minimum speed, jaxstat.linear.MIN_SPEED"


def register(subparsers):
    p = subparsers.add_parser("stability", help="eigenvalues of the linear longitudinal and lateral models")
    p.add_argument("--speed", default="5,20", help=f"wind speeds, m/s ({_MIN_SPEED_HELP})")
    p.add_argument("--delta-t", type=finite_float, default=None, help="ISA offset, K (default: the vehicle's)")
    p.add_argument("--thesis-lateral-quirk", action="store_true",
                   help="lateral terms at alpha = 0.05 rad with Ixzb = 0, as the thesis's tables")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_stability)

    p = subparsers.add_parser("response", help="linear response to a Table 4.7/4.8 initial disturbance")
    p.add_argument("--case", default="LO1", help="LO1..LO7 (longitudinal), LA1..LA7 (lateral)")
    p.add_argument("--speed", default="5", help=f"wind speed, m/s ({_MIN_SPEED_HELP})")
    p.add_argument("--duration", default="100", help="time span, s")
    p.add_argument("--points", default="1001", help="number of output times")
    p.add_argument("--method", choices=["modal", "expm"], default="modal",
                   help="modal superposition (the thesis's) or the matrix exponential")
    p.add_argument("--delta-t", type=finite_float, default=None, help="ISA offset, K (default: the vehicle's)")
    p.add_argument("--thesis-lateral-quirk", action="store_true",
                   help="lateral terms at alpha = 0.05 rad with Ixzb = 0, as the thesis's tables")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_response)
