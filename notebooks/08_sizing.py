# %% [markdown]
# # Sizing an aerostat for 300 kg at 1000 m
# The thesis's requirement (§1.3.2) is a payload of 300 kg at 1000 m; eq 1.10 and Figure 1.5
# give the envelope volume from the lift alone. Here the whole design is sized at once: the
# smallest hull (``jaxstat-optimize size``) whose design, built by ``jaxstat.design.build``
# (the chapter-2 chain: geometry, masses, inertia, semi-empirical aerodynamics, tail
# derivatives), lifts the payload with 12% free lift at ISA+0..30 K and trims inside
# -5..6 deg, is statically stable (dCmg/dalpha < 0, eq 3.17) and dynamically stable (the
# linear model's smooth margin, chapter 4) at 0..25 m/s, with a tether three times stronger
# than the top-speed tension. Eight variables move: hull diameter and fineness, fin span,
# root chord and station, the confluence point (as ratios to the hull) and the tether
# diameter. The augmented Lagrangian's multipliers then give the sensitivities of the
# optimum volume to the requirements (the envelope theorem), checked by re-sizing.
#
# The design starts from the test aerostat (``test-aerostat-design``); its 741 kg of
# "payload, accessories, ballonet, patches, cordages" (the calibrated remainder of the weighed
# structure) is kept as hardware and the 300 kg payload comes on top, under the hull at 0.57 L.
# (Splitting the 741 kg into 441 kg of hardware and the payload is the other reading; from the
# test aerostat's start the solver did not converge on it in 30 multiplier updates, so it is
# not shown.)

# %%
import pathlib
import sys
import time

try:  # run as a script from the repository root, or from notebooks/ in Jupyter
    ROOT = pathlib.Path(__file__).resolve().parents[1]
except NameError:
    ROOT = pathlib.Path.cwd().parent if pathlib.Path.cwd().name == "notebooks" else pathlib.Path.cwd()
sys.path.insert(0, str(ROOT))

import matplotlib.pyplot as plt  # noqa: E402

from jaxstat.design import load_design  # noqa: E402
from jaxstat.plotting import sizing_figure  # noqa: E402
from optimize.sizing import (  # noqa: E402
    constraint_report,
    requirement_sensitivities,
    size,
    sized_design_summary,
    sizing_figure_arrays,
    sizing_problem,
)

FIG = ROOT / "docs" / "figures"
FIG.mkdir(parents=True, exist_ok=True)
t_start = time.time()

PAYLOAD_KG = 300.0
hardware = load_design("test-aerostat-design")
requirements = dict(height_m=1000.0, delta_Ts=[0.0, 15.0, 30.0], speeds=[0.0, 5.0, 10.0, 15.0, 20.0, 25.0],
                    free_lift=0.12, trim_band_deg=(-5.0, 6.0), safety_factor=3.0)
problem = sizing_problem(hardware, payload_kg=PAYLOAD_KG, **requirements)
sol = size(problem)
print(f"sized in {time.time() - t_start:.0f} s: converged {sol.converged}, {sol.iterations} Newton steps, "
      f"{sol.outer} multiplier updates; hull volume {sol.objective:.1f} m^3 (the test aerostat, which carries the "
      f"741 kg without the payload: 2023 m^3)")
assert sol.converged

# %% [markdown]
# ## The sized design and its constraints
# ``active`` marks the constraints with a positive multiplier: they hold the volume up.

# %%
for k, v in sized_design_summary(problem, sol.x).items():
    print(f"{k:>20s} = {v:.4g}")
report = constraint_report(problem, sol)
for name, row in report.items():
    print(f"{name:>18s}: {row['value']:12.6g}  limit {row['limit']:12.6g}  "
          f"{'ok' if row['satisfied'] else 'VIOLATED':>8s}{'  active' if row['active'] else ''}")
assert all(r["satisfied"] for r in report.values())
active = [k for k, r in report.items() if r["active"]]
print("active:", ", ".join(active))

fig = sizing_figure(**sizing_figure_arrays(problem, sol))
fig.savefig(FIG / "sizing_constraints.png", dpi=110)
plt.close(fig)

# %% [markdown]
# ## Sensitivities of the optimum volume to the requirements
# dV*/dp = dL/dp at the optimum, L = V - f_ref lam . g (the partial derivative of the
# Lagrangian with the design and the multipliers held: first order, same active set). The
# payload's is checked by sizing again for 10 kg more (same compiled problem: the payload is
# an array leaf).

# %%
sens = requirement_sensitivities(problem, sol)
units = {"payload_kg": "m^3/kg", "height_m": "m^3/m", "top_speed": "m^3/(m/s)", "delta_T": "m^3/K"}
for k, v in sens.items():
    print(f"dV*/d{k:<11s} = {v:+.4g} {units[k]}")

more = size(sizing_problem(hardware, payload_kg=PAYLOAD_KG + 10.0, **requirements), x0=sol.x)
fd = (more.objective - sol.objective) / 10.0
print(f"re-sized for {PAYLOAD_KG + 10:g} kg (converged {more.converged}): {more.objective:.1f} m^3, "
      f"(V(310) - V(300)) / 10 = {fd:.4g} m^3/kg (multipliers: {sens['payload_kg']:.4g})")
if more.converged:
    assert abs(fd - sens["payload_kg"]) <= 0.1 * abs(sens["payload_kg"]) + 0.05

fig, ax = plt.subplots(figsize=(6.4, 3.6))
labels = [f"{k}\n({units[k]})" for k in sens]
ax.bar(labels, list(sens.values()), color="tab:blue", alpha=0.8)
ax.axhline(0.0, color="k", lw=0.8)
ax.set_ylabel("d(optimum hull volume)/d(requirement)")
ax.set_title("Sensitivities of the sized volume (from the multipliers)")
ax.grid(alpha=0.3, axis="y")
fig.tight_layout()
fig.savefig(FIG / "sizing_sensitivities.png", dpi=110)
plt.close(fig)
print(f"notebook done in {time.time() - t_start:.0f} s")
