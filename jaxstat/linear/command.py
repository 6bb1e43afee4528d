"""The ``stability`` and ``response`` subcommands, and the chapter-4 figures.

``jaxstat stability --speed 5,20 [--plot rootlocus.png] --json`` ->
``{"speed_ms": [...], "longitudinal": [[{"re", "im"} x 6], ...], "lateral": [...]}``;
``jaxstat response --case LO1 --speed 5 --duration 100 [--plot F.png] --json`` ->
``{"t_s": [...], "<state>": [...] x 6}`` in m, m/s, deg, deg/s.
Matplotlib is imported only when a figure is asked for.
"""

from __future__ import annotations

import numpy as np

from .._cli_common import (
    add_output_options,
    add_vehicle_options,
    emit,
    parse_float,
    parse_range,
    save_figure,
    tolist,
    vehicle_from_args,
)
from ..errors import InputError
from .model import MIN_SPEED
from .response import DISTURBANCE_CASES, TABLE_UNITS, states_of

_TITLES = {
    "us": "Forward velocity", "ws": "Vertical velocity", "qs": "Pitch rate", "xs": "Forward position",
    "zs": "Vertical position", "theta_s": "Pitch angle", "vs": "Side velocity", "ps": "Roll rate",
    "rs": "Yaw rate", "ys": "Side position", "phi_s": "Roll angle", "psi_s": "Yaw angle",
}


# --- figures ----------------------------------------------------------------------------
def _mode_curves(sweep, family):
    """(label, eigenvalue column) per mode of a tracked sweep: the +Im member of each pair
    that starts complex, plus its partner where it has become real (modes 1a, 1b)."""
    from .eigen import THESIS_MODE_NUMBERS

    lam = np.asarray(getattr(sweep, family))
    numbers = THESIS_MODE_NUMBERS[family]
    curves = []
    for j in range(0, 6, 2):
        first, second = lam[:, j], lam[:, j + 1]
        if np.any(first.imag < 0):
            first, second = second, first
        real = np.abs(second.imag) < 1e-12
        if np.any(real) and np.any(np.abs(first.imag) < 1e-12):
            curves.append((f"mode {numbers[j]}a", first))
            curves.append((f"mode {numbers[j]}b", np.where(real, second, np.nan)))
        else:
            curves.append((f"mode {numbers[j]}", first))
    return curves


def root_locus_figure(sweep, marked_speeds=()):
    """Root loci (eta, omega) of both families over a tracked ``Sweep`` (Figs 4.9, 4.12),
    with the ``marked_speeds`` (m/s) shown as dots. Mode numbers as the thesis's, valid for
    a sweep that starts below the longitudinal split (~14.4 m/s for the test aerostat)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    speeds = np.asarray(sweep.speeds)
    for ax, name in zip(axes, ("longitudinal", "lateral")):
        for k, (label, lam) in enumerate(_mode_curves(sweep, name)):
            ax.plot(lam.real, np.abs(lam.imag), lw=1.4, color=f"C{k}", label=label)
        lam = np.asarray(getattr(sweep, name))
        for V in marked_speeds:
            i = int(np.argmin(np.abs(speeds - V)))
            ax.plot(lam[i].real, np.abs(lam[i].imag), "k.", ms=6)
            j = int(np.argmax(np.abs(lam[i].imag)))
            ax.annotate(f"{speeds[i]:g} m/s", (lam[i, j].real, abs(lam[i, j].imag)), fontsize=7)
        ax.set_xlabel("eta (1/s)")
        ax.set_ylabel("omega (rad/s)")
        ax.set_title(f"{name} root locus, {speeds[0]:g}-{speeds[-1]:g} m/s")
        ax.axvline(0.0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def damping_frequency_figure(sweep):
    """Damping parameter eta and circular frequency omega vs speed (Figs 4.7-4.8, 4.10-4.11)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    speeds = np.asarray(sweep.speeds)
    for col, name in enumerate(("longitudinal", "lateral")):
        for k, (label, lam) in enumerate(_mode_curves(sweep, name)):
            axes[0, col].plot(speeds, lam.real, lw=1.4, color=f"C{k}", label=label)
            axes[1, col].plot(speeds, np.abs(lam.imag), lw=1.4, color=f"C{k}", label=label)
        axes[0, col].set_title(name)
        axes[0, col].set_ylabel("eta (1/s)")
        axes[1, col].set_ylabel("omega (rad/s)")
        axes[1, col].set_xlabel("wind speed (m/s)")
        axes[0, col].legend(fontsize=8)
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def response_figure(family, t, x, title=""):
    """Six panels of a disturbance response (Figs 4.13-4.26); x in table units."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5))
    for ax, name, col in zip(axes.ravel(), states_of(family), np.asarray(x).T):
        ax.plot(np.asarray(t), col, lw=1.2)
        ax.set_title(f"{_TITLES[name]} ({TABLE_UNITS[name]})", fontsize=9)
        ax.set_xlabel("t (s)", fontsize=8)
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


# --- handlers ---------------------------------------------------------------------------
def _check_speeds(speeds):
    low = speeds[speeds < MIN_SPEED]
    if low.size:
        raise InputError(
            f"--speed {low[0]:g}: below {MIN_SPEED} m/s, the smallest speed at which the linear cable model is "
            "defined (the cable drag and the cable derivatives of eqs 4.23-4.24 vanish or become singular as "
            "V -> 0)"
        )


def _check_trim(result, speeds, delta_T):
    from ..statics.equilibrium import RESULT_MESSAGES

    bad = np.nonzero(np.asarray(result) != 0)[0]
    if bad.size:
        i = int(bad[0])
        where = "" if delta_T is None else f", ISA{delta_T:+g} K"
        raise InputError(f"trim: no trim at speed {speeds[i]:g} m/s{where}: {RESULT_MESSAGES[int(result[i])]}")


def _eigen_rows(lam):
    return [[{"re": float(z.real), "im": float(z.imag)} for z in row] for row in np.asarray(lam)]


def _stability(args):
    from .eigen import eigenvalue_sweep, sweep

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "speed")
    _check_speeds(speeds)
    lg, la, result = eigenvalue_sweep(vehicle, speeds, delta_T=args.delta_t,
                                      thesis_lateral_quirk=args.thesis_lateral_quirk)
    _check_trim(result, speeds, args.delta_t)
    payload = {"speed_ms": tolist(speeds), "longitudinal": _eigen_rows(lg), "lateral": _eigen_rows(la)}
    if args.plot:
        lo, hi = float(speeds.min()), float(speeds.max())
        dense = np.linspace(lo, hi, 49) if hi > lo else np.array([lo])
        sw = sweep(vehicle, dense, delta_T=args.delta_t, thesis_lateral_quirk=args.thesis_lateral_quirk)
        _check_trim(sw.result, dense, args.delta_t)
        save_figure(root_locus_figure(sw, marked_speeds=speeds), args.plot)
    lines = []
    for V, rl, ra in zip(speeds, np.asarray(lg), np.asarray(la)):
        lines.append(f"V = {V:g} m/s")
        lines.append("  longitudinal: " + "  ".join(f"{z.real:+.4f}{z.imag:+.4f}i" for z in rl))
        lines.append("  lateral:      " + "  ".join(f"{z.real:+.4f}{z.imag:+.4f}i" for z in ra))
    emit(args, payload, lines)


def _response(args):
    from .response import disturbance_response

    vehicle = vehicle_from_args(args)
    if args.case not in DISTURBANCE_CASES:
        raise InputError(f"--case {args.case!r}: must be one of {', '.join(DISTURBANCE_CASES)} (Tables 4.7-4.8)")
    speed = parse_float(args.speed, "speed")
    _check_speeds(np.array([speed]))
    duration = parse_float(args.duration, "duration")
    if not duration > 0.0:
        raise InputError(f"--duration {args.duration}: must be a positive number of seconds")
    points = int(parse_float(args.points, "points"))
    if points < 2 or points > 200001:
        raise InputError(f"--points {args.points}: must be an integer from 2 to 200001")
    family, t, x = disturbance_response(vehicle, args.case, speed=speed, duration=duration, points=points,
                                        method=args.method, delta_T=args.delta_t,
                                        thesis_lateral_quirk=args.thesis_lateral_quirk)
    payload = {"t_s": tolist(t)}
    for name, col in zip(states_of(family), np.asarray(x).T):
        payload[name] = tolist(col)
    if args.plot:
        save_figure(response_figure(family, t, x, f"{args.case} at {speed:g} m/s ({args.method})"), args.plot)
    names = states_of(family)
    lines = ["t (s)  " + "  ".join(f"{n} ({TABLE_UNITS[n]})" for n in names)]
    step = max(1, len(t) // 20)
    for k in range(0, len(t), step):
        lines.append(f"{float(t[k]):7.2f}  " + "  ".join(f"{float(v):+.5f}" for v in np.asarray(x)[k]))
    emit(args, payload, lines)


def register(subparsers):
    p = subparsers.add_parser("stability", help="eigenvalues of the linear longitudinal and lateral models")
    p.add_argument("--speed", default="5,20", help="wind speeds, m/s (>= %g)" % MIN_SPEED)
    p.add_argument("--delta-t", type=float, default=None, help="ISA offset, K (default: the vehicle's)")
    p.add_argument("--thesis-lateral-quirk", action="store_true",
                   help="lateral terms at alpha = 0.05 rad with Ixzb = 0, as the thesis's tables")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_stability)

    p = subparsers.add_parser("response", help="linear response to a Table 4.7/4.8 initial disturbance")
    p.add_argument("--case", default="LO1", help="LO1..LO7 (longitudinal), LA1..LA7 (lateral)")
    p.add_argument("--speed", default="5", help="wind speed, m/s (>= %g)" % MIN_SPEED)
    p.add_argument("--duration", default="100", help="time span, s")
    p.add_argument("--points", default="1001", help="number of output times")
    p.add_argument("--method", choices=["modal", "expm"], default="modal",
                   help="modal superposition (the thesis's) or the matrix exponential")
    p.add_argument("--delta-t", type=float, default=None, help="ISA offset, K (default: the vehicle's)")
    p.add_argument("--thesis-lateral-quirk", action="store_true",
                   help="lateral terms at alpha = 0.05 rad with Ixzb = 0, as the thesis's tables")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_response)
