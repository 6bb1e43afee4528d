# %% [markdown]
# # Chapter 5: nonlinear dynamics of the tethered aerostat
#
# The 6-DOF envelope (buoyancy, gravity, the same aerodynamic coefficients as the statics,
# apparent mass with wind) on a 10-segment lumped-mass spring-damper tether, integrated by
# diffrax with the default solver, Rodas4 (a linearly implicit Rosenbrock method with an O(N)
# structured linear solve of the tether's block-tridiagonal Jacobian), and a PID step controller.
# The thesis's runs use Table 5.1's lumped mass mt = 29.4 kg per 100 m segment.

# %%
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxstat  # noqa: E402
from jaxstat import dynamics as dyn  # noqa: E402
from jaxstat.plotting import trajectory_figure  # noqa: E402

FIG = pathlib.Path("docs/figures")
FIG.mkdir(parents=True, exist_ok=True)

v = jaxstat.load_vehicle("test-aerostat")
model = dyn.make_model(v, nodes=10, tether_unit_mass=0.294)

# %% [markdown]
# ## Simulation 1: the wind ramps from 0 to 10 m/s in 10 s (Figs 5.3-5.7)

# %%
tr = dyn.simulate(model, dyn.thesis_wind("thesis-sim1"), duration=350.0, save_every=0.5, rtol=1e-5, atol=1e-5)
o = {k: np.asarray(x) for k, x in tr.outputs.items()}
print(f"steps: {int(tr.num_steps)}")
print(f"final pitch {o['pitch_deg'][-1]:.4f} deg (thesis 2.094), tension {o['tension_N'][-1]:.1f} N (7521)")
print(f"final CM x {o['x_m'][-1]:.1f} m (133), height {o['height_m'][-1]:.1f} m (999)")
print(f"peak tension {o['tension_N'].max():.1f} N (7716), min U {o['U_ms'].min():.2f} m/s (-4.1)")
fig = trajectory_figure(o, title="thesis simulation 1")
fig.savefig(FIG / "07_nonlinear_sim1.png", dpi=100)
plt.close(fig)

# %% [markdown]
# ## Simulation 4: 1-cosine horizontal gusts (eq 5.28) of 2.5 to 10 m/s from 170 s
# Every thesis scenario has the same wind structure, so the solve compiled above is reused.

# %%
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for Um in (2.5, 5.0, 7.5, 10.0):
    g = dyn.simulate(model, dyn.thesis_wind("thesis-sim4", Um), duration=350.0, save_every=0.5, rtol=1e-5, atol=1e-5)
    go = {k: np.asarray(x) for k, x in g.outputs.items()}
    print(f"Um = {Um:4.1f} m/s: peak tension {go['tension_N'].max():.0f} N, max pitch {go['pitch_deg'].max():.2f} deg")
    axes[0].plot(go["t_s"], go["tension_N"], label=f"Um = {Um} m/s")
    axes[1].plot(go["t_s"], go["pitch_deg"])
axes[0].set_ylabel("FT (N)")
axes[1].set_ylabel("pitch (deg)")
axes[1].set_xlabel("t (s)")
axes[0].legend()
fig.tight_layout()
fig.savefig(FIG / "07_nonlinear_sim4.png", dpi=100)
plt.close(fig)

# %% [markdown]
# ## Consistency: the equilibrium of the full model at 10 m/s is the statics' trim

# %%
import jax.numpy as jnp  # noqa: E402

state, result = dyn.equilibrium_state(model, jnp.array([10.0, 0.0, 0.0]))
print(f"equilibrium pitch {np.degrees(float(state[-5])):.5f} deg, "
      f"trim {np.degrees(float(jaxstat.statics.trim(v, 10.0, rho=model.rho).alpha)):.5f} deg")
