# %% [markdown]
# # Chapter 2: inputs for the static and dynamic analysis
# Hull geometry (Table 2.1), apparent mass (Table 4.1), and the aerodynamic coefficients from
# the semi-empirical method, CFD and the wind tunnel (Tables 2.4-2.6, Figs 2.25-2.27).

# %%
import pathlib

import jax
import numpy as np

import jaxstat
from jaxstat import apparent_mass, geometry, plotting
from jaxstat.cli.statics import aero_curves, tension_curves

FIG = pathlib.Path("docs/figures")
FIG.mkdir(parents=True, exist_ok=True)

hull = geometry.ThesisHull(11.1)
print(f"volume {float(geometry.volume(hull)):.3f} m^3 (Table 2.1 solid model 2023.138)")
print(f"centre of buoyancy {float(geometry.centre_of_buoyancy(hull)):.3f} m (15.357)")
print(f"surface {float(geometry.surface_area(hull)):.3f} m^2 (917.795)")
print(f"centre of surface {float(geometry.centre_of_surface(hull)):.3f} m (15.742)")
fr = geometry.equivalent_fineness_ratio(hull)
print(f"equivalent fineness ratio {float(fr):.4f}; Lamb k1, k2, kr = {[round(float(k), 4) for k in apparent_mass.lamb_coefficients(fr)]}")

# %% The hull profile
import matplotlib.pyplot as plt

xi = np.linspace(0.0, float(hull.length), 400)
r = jax.vmap(hull.radius)(xi)
fig, ax = plt.subplots(figsize=(8, 2.5))
ax.plot(xi, r, "k")
ax.plot(xi, -r, "k")
ax.set_aspect("equal")
ax.set_xlabel("distance from the nose (m)")
fig.savefig(FIG / "01_inputs_hull.png", dpi=100)

# %% Figs 2.25-2.27: three sources (and the Table 3.2 fit)
alpha_deg = np.arange(-20.0, 20.1, 1.0)
fig = plotting.aero_figure(alpha_deg, aero_curves("test-aerostat", alpha_deg))
fig.savefig(FIG / "01_inputs_aero.png", dpi=100)

# %% Tension at the confluence point (Figs 3.2-3.5)
for name in ("small-aerostat", "test-aerostat"):
    v = jaxstat.load_vehicle(name)
    fig = plotting.tension_figure(*tension_curves(v, v.air_density()), title=f"{v.name}: tension at the confluence point")
    fig.savefig(FIG / f"01_inputs_tension_{name}.png", dpi=100)
print("done")
