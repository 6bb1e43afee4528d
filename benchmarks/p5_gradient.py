"""P5's gradient as a user meets it, one whole process: d(smooth peak tension)/dXC through the
350 s run of simulation 1 (N = 10, Rodas4 rtol 3e-4 atol 1e-6 as P5 in bench_dynamics),
compiled through ``jaxstat.cache.cached``: the first process traces, exports and compiles it;
a later one loads the compiled gradient from the cache.

    python benchmarks/p5_gradient.py [--mode forward|grad-jacobian|reverse|reverse-every-step]
    # prints {"mode", "peak_N", "dpeak_dXC_N_per_m", "first_call_s", "call_s"}

forward (default): ``jax.jacfwd`` through the run with ``adjoint="forward"`` (diffrax's
ForwardMode), the way to differentiate w.r.t. one or a few inputs; its program recomputes
nothing, so it is compiled with the solve's own options (``dyn.SOLVE_COMPILER_OPTIONS``).
grad-jacobian: ``jax.grad`` (reverse mode, as a user's optax loop asks for it) through the run
with ``adjoint="jacobian"``: forward mode's Jacobian w.r.t. the one perturbed input answers the
reverse-mode request, nothing recomputed (the solve's options again). reverse: ``jax.grad`` with recursive checkpointing (P5 as bench_dynamics times it), the way
for many inputs. reverse-every-step: ``jax.grad`` with a checkpoint at every step
(``checkpoints = max_steps``, 20 000): nothing is recomputed (``SolveConfig.recomputes``), so
it is compiled with the solve's options, at memory for 20 000 copies of the loop's state.
bench_cli.py times each, cold and warm. The entry's name carries a hash of
this file, so that an edit here is a cache miss (the store's key covers jaxstat's sources, not
the benchmarks').
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import time

import equinox as eqx
import jax
import numpy as np

import jaxstat
from jaxstat import dynamics as dyn
from jaxstat.cache import FUSION_EMITTERS, cached
from jaxstat.numerics import smooth_max

CONFIG = dict(rtol=3e-4, atol=1e-6)  # P5's configuration (bench_dynamics.CONFIGS[1])


EVERY_STEP = dyn.SolveConfig(**CONFIG).steps  # checkpoints at every step (max_steps: the default)


def peak_tension(model, wind, XC, adjoint="reverse", checkpoints=None):
    """(smooth peak tension (N), run ok) of simulation 1 with the confluence point at XC."""
    vehicle = eqx.tree_at(lambda q: q.XC, model.vehicle, XC)
    run = dyn.simulate(eqx.tree_at(lambda q: q.vehicle, model, vehicle), wind, duration=350.0, save_every=0.5,
                       throw=False, adjoint=adjoint, checkpoints=checkpoints, **CONFIG)
    return smooth_max(run.outputs["tension_N"], 5.0), run.ok


def _forward(model, wind, XC):
    """(value, ok), gradient by forward mode."""
    def f(x):
        value, ok = peak_tension(model, wind, x, adjoint="forward")
        return value, (value, ok)
    grad, aux = jax.jacfwd(f, has_aux=True)(XC)
    return aux, grad


def _peak_by_jacobian(model, wind, XC):
    return peak_tension(model, wind, XC, adjoint="jacobian")


def _peak_every_step(model, wind, XC):
    return peak_tension(model, wind, XC, checkpoints=EVERY_STEP)


_NAME = "bench_p5_" + hashlib.sha256(pathlib.Path(__file__).read_bytes()).hexdigest()[:12]
GRADIENTS = {
    "forward": cached(_forward, name=_NAME + "_fwd", notice="the P5 gradient (forward mode)",
                      compiler_options=dyn.SOLVE_COMPILER_OPTIONS),
    "grad-jacobian": cached(jax.value_and_grad(_peak_by_jacobian, argnums=2, has_aux=True), name=_NAME + "_jacobian",
                            notice="the P5 gradient (jax.grad, adjoint='jacobian')",
                            compiler_options=dyn.SOLVE_COMPILER_OPTIONS),
    # recursive checkpointing recomputes: XLA's defaults, by name (jaxstat.cache.FUSION_EMITTERS)
    "reverse": cached(jax.value_and_grad(peak_tension, argnums=2, has_aux=True), name=_NAME,
                      notice="the P5 gradient (reverse mode)", compiler_options=FUSION_EMITTERS),
    "reverse-every-step": cached(
        jax.value_and_grad(_peak_every_step, argnums=2, has_aux=True), name=_NAME + "_every_step",
        notice="the P5 gradient (reverse mode, every step checkpointed)",
        compiler_options=FUSION_EMITTERS if dyn.SolveConfig(checkpoints=EVERY_STEP, **CONFIG).recomputes
        else dyn.SOLVE_COMPILER_OPTIONS),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", choices=tuple(GRADIENTS), default="forward")
    mode = ap.parse_args().mode
    gradient = GRADIENTS[mode]
    vehicle = jaxstat.load_vehicle("test-aerostat")
    model = dyn.make_model(vehicle, nodes=10)
    wind = dyn.thesis_wind("thesis-sim1")
    t0 = time.perf_counter()
    (peak, ok), grad = gradient(model, wind, vehicle.XC)
    grad.block_until_ready()
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    gradient(model, wind, vehicle.XC)[1].block_until_ready()
    again = time.perf_counter() - t0
    if not bool(ok):
        raise SystemExit("p5_gradient: the run of simulation 1 failed")
    print(json.dumps({"mode": mode, "peak_N": float(peak), "dpeak_dXC_N_per_m": float(np.asarray(grad)),
                      "first_call_s": first, "call_s": again}))


if __name__ == "__main__":
    main()
