"""Reverse mode through the nonlinear solve with a checkpoint at every step
(``simulate(checkpoints=max_steps)``): nothing is recomputed (``SolveConfig.recomputes``), so
its gradient may be compiled with the solve's options (``SOLVE_COMPILER_OPTIONS``, XLA:CPU's
loop emitters), about half the compilation. The gradient's program is a
``jaxstat.cache.cached`` entry (named by a hash of this file, ``helpers.entry_name``),
so that a warm run loads it instead of tracing it again.

The run is explicit (Tsit5): the mechanism (each step linearised at its stored state) does not
depend on the solver, and Rodas4's reverse-mode program would add about 40 s to a cold suite
(55 s against 13 s here). Rodas4's case was checked on P5 instead (the gradient within 9e-10 of
recursive checkpointing's; docs/findings.md)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstat import dynamics as dyn
from jaxstat.cache import cached
from jaxstat.errors import InputError
from jaxstat.numerics import smooth_max

from .helpers import entry_name

STEPS = 20_000  # max_steps, and as many checkpoints: one at every step


def _responses(model, wind, p):
    """(smooth peak tension, final CM blow-by x) and the run's flag, with (XC, Ks, tether
    diameter) = p."""
    v = eqx.tree_at(lambda q: (q.XC, q.tether.axial_stiffness, q.tether.diameter), model.vehicle,
                    (p[0], p[1] * model.rest_length, p[2]))
    m = eqx.tree_at(lambda q: q.vehicle, model, v)
    tr = dyn.simulate(m, wind, duration=20.0, save_every=0.5, rtol=1e-9, atol=1e-9, throw=False, solver="tsit5",
                      max_steps=STEPS, checkpoints=STEPS)
    o = tr.outputs
    return jnp.stack([smooth_max(o["tension_N"], 5.0), o["x_m"][-1]]), tr.ok


def _value_and_row(model, wind, p, ct):
    """The responses (for the differences), the run's flag and the gradient row ct . J, from
    one program."""
    (value, ok), pullback = jax.vjp(lambda q: _responses(model, wind, q), p)
    return value, ok, pullback((ct, np.zeros(ok.shape, dtype=jax.dtypes.float0)))[0]


value_and_row = cached(_value_and_row, name=entry_name("test_every_step", __file__),
                       compiler_options=dyn.SOLVE_COMPILER_OPTIONS)


def test_reverse_mode_with_every_step_checkpointed_takes_the_solve_options(test_aerostat):
    """d(smooth peak tension, final CM blow-by x) / d(XC, Ks, tether diameter) through the 20 s
    ramp of test_dynamics_batch.py's gradient tests (N = 3; Tsit5 at rtol = atol = 1e-9),
    reverse mode with every step checkpointed, compiled with SOLVE_COMPILER_OPTIONS, against
    central finite differences (the bound of those tests). With recursive checkpointing the
    same options moved a gradient by 6e-4 (docs/findings.md); that path's guard is
    test_dynamics_batch.py's reverse-mode test, compiled with XLA's defaults."""
    model = dyn.make_model(test_aerostat, nodes=3)
    wind = dyn.ramp(0.0, 10.0, 0.0, 10.0)
    p0 = jnp.array([model.vehicle.XC, model.stiffness, model.vehicle.tether.diameter])
    assert not dyn.SolveConfig(max_steps=STEPS, checkpoints=STEPS).recomputes
    assert dyn.SolveConfig(max_steps=STEPS, checkpoints=64).recomputes and dyn.SolveConfig().recomputes

    rows = [value_and_row(model, wind, p0, ct) for ct in jnp.eye(2)]
    assert all(bool(ok) for _, ok, _ in rows)  # the run fits in max_steps
    jac = np.stack([np.asarray(row) for _, _, row in rows])
    ct = jnp.eye(2)[0]
    steps = np.array([1e-3, 1e-4 * float(p0[1]), 1e-4 * float(p0[2])])
    for k in range(3):
        e = jnp.zeros(3).at[k].set(steps[k])
        fd = (np.asarray(value_and_row(model, wind, p0 + e, ct)[0])
              - np.asarray(value_and_row(model, wind, p0 - e, ct)[0])) / (2 * steps[k])
        scale = np.abs(fd) + np.abs(jac[:, k]).max() * 1e-6 + 1e-9
        assert np.all(np.abs(jac[:, k] - fd) <= 2e-4 * scale + 1e-7), (k, jac[:, k], fd)
    assert np.abs(jac[0, 0]) > 1.0  # a real sensitivity (N/m)
    with pytest.raises(InputError, match="checkpoints"):
        dyn.simulate(model, wind, duration=1.0, max_steps=100, checkpoints=101)
