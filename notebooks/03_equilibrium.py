# %% [markdown]
# # Section 3.3: trim, static stability and sensitivities
# The trim sweep over speed and temperature (Figs 3.6-3.9), the approximate expressions
# (Figs 3.18-3.19), and the exact derivatives that replace the thesis's +-10% studies
# (Figs 3.10-3.17).

# %%
import pathlib

import jax.numpy as jnp
import numpy as np

import jaxstat
from jaxstat import plotting, statics
from jaxstat.cli.statics import moment_curves, sensitivity_study, trim_curves

FIG = pathlib.Path("docs/figures")
FIG.mkdir(parents=True, exist_ok=True)
v = jaxstat.load_vehicle("test-aerostat")
speeds = np.linspace(0.0, 25.0, 51)

res = statics.trim_sweep(v, speeds, jnp.array([0.0, 15.0, 30.0]))
for i, dT in enumerate((0, 15, 30)):
    a = np.rad2deg(np.asarray(res.alpha[i]))
    print(f"ISA+{dT}: alpha_t(0) = {a[0]:.3f} deg, alpha_t(25) = {a[-1]:.3f} deg")
print("alpha_t(10 m/s) =", float(np.rad2deg(statics.trim(v, 10.0).alpha)), "deg (thesis 2.095)")
print("alpha_t(20 m/s) =", float(np.rad2deg(statics.trim(v, 20.0).alpha)), "deg (thesis 3.708)")

# %% Figs 3.6-3.7 with the approximate expression (Figs 3.18-3.19)
fig = plotting.trim_figure(speeds, trim_curves(v, speeds, approximate_too=True), title=f"{v.name}: trim and static stability")
fig.savefig(FIG / "03_equilibrium_trim.png", dpi=100)

# %% Figs 3.8-3.9
for V in (5.0, 25.0):
    alpha_deg = np.linspace(-10, 10, 41)
    fig = plotting.moment_figure(alpha_deg, moment_curves(v, V, alpha_deg), title=f"V = {V:g} m/s")
    fig.savefig(FIG / f"03_equilibrium_Cmg_{V:g}.png", dpi=100)

# %% Sensitivities: derivative prediction beside the actual +-10% result (Figs 3.10-3.17)
dalpha, dslope = statics.sensitivities(v, jnp.array([0.0, 25.0]))
for k in statics.SENSITIVITY_PARAMETERS:
    print(f"d alpha_t / d {k:3s}: {float(dalpha[k][0]):+.4e} at 0 m/s, {float(dalpha[k][1]):+.4e} at 25 m/s (rad per unit)")
fig = plotting.sensitivity_figure(**sensitivity_study(v, speeds=np.linspace(0.0, 25.0, 11)))
fig.savefig(FIG / "03_equilibrium_sensitivity.png", dpi=100)
print("done")
