# %% [markdown]
# # Design optimisation: placing the confluence point by gradient descent
# The thesis places the confluence point by reading +-10% sensitivity plots (section
# 3.3.4.2). Here the same physics is differentiated: the trim angle's exact derivative with
# respect to XC, ZC (implicit differentiation through the moment balance, eq 3.14) drives
# L-BFGS (optax) inside the bounds.
#
# One objective with five terms is compiled once; every problem below only changes its
# weights or the stability requirement (array leaves), so the optimisation step is not
# recompiled: trim tracking (deg^2), trim band 1.5..4.5 deg (deg^2), the mean
# static-stability slope dCmg/dalpha (1/rad, eq 3.17), a stability requirement
# dCmg/dalpha <= s_req ((1/rad)^2) and the blow-by at the top speed (m, PA-2). Section 4
# adds the linear model's stability margin (chapter 4) in a second objective.

# %%
import pathlib
import sys
import time

try:  # run as a script from the repository root, or from notebooks/ in Jupyter
    ROOT = pathlib.Path(__file__).resolve().parents[1]
except NameError:
    ROOT = pathlib.Path.cwd().parent if pathlib.Path.cwd().name == "notebooks" else pathlib.Path.cwd()
sys.path.insert(0, str(ROOT))

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxstat  # noqa: E402
import optimize  # noqa: E402
from jaxstat.plotting import design_trim_figure  # noqa: E402
from optimize.cli import design_trim_curves  # noqa: E402


def trim_curves_figure(problem, designs, target_deg):
    V, curves = design_trim_curves(problem, designs)
    return design_trim_figure(V, curves, delta_Ts=np.asarray(problem.delta_Ts), target_deg=target_deg)

FIG = ROOT / "docs" / "figures"
FIG.mkdir(parents=True, exist_ok=True)
t_start = time.time()

v = jaxstat.load_vehicle("test-aerostat")
speeds = np.arange(0.0, 26.0, 5.0)
objective = (optimize.TrimTracking(3.0) + optimize.TrimBand(1.5, 4.5) + optimize.StabilitySlope()
             + optimize.StabilitySlope(max_slope=-0.5) + optimize.BlowBy())
problem = optimize.design_problem(v, {"XC": (5.0, 25.0), "ZC": (6.0, 15.0)}, speeds=speeds, objective=objective)
x0, notes = optimize.project_start(problem)
print("start (the thesis's confluence point):", dict(zip(problem.names, x0)), notes)


def solve(weights, start=x0, **kw):
    p = eqx.tree_at(lambda q: q.objective.weights, problem, jnp.asarray(weights, dtype=float))
    return p, optimize.solve(p, start, **kw)


def terms(p, x):
    return dict(zip(p.objective.names, np.asarray(optimize.term_values(p, jnp.asarray(x))).round(6).tolist()))


def evaluate(p, x):
    return optimize.evaluate(p, jnp.asarray(x, dtype=float))


# %% [markdown]
# ## 1. Trim tracking: alpha_t as close to 3 deg as possible over 0..25 m/s
# (the problem of `jaxstat-optimize confluence --speeds 0:25:5 --target-trim-deg 3
# --bounds XC=5:25 --bounds ZC=6:15`)

# %%
t = time.time()
p_track, sol = solve([1.0, 0.0, 0.0, 0.0, 0.0])
print(f"solved in {time.time() - t:.1f} s (compile included), {sol.iterations} iterations, converged={sol.converged}")
print(f"XC = {sol.x[0]:.4f} m, ZC = {sol.x[1]:.4f} m, objective {sol.initial_value:.4f} -> {sol.value:.4f} deg^2")
traces = optimize.step_trace_count()
print("terms at the start:  ", terms(p_track, x0))
print("terms at the optimum:", terms(p_track, sol.x))

# %% [markdown]
# The optimum sits on the lower bound ZC = 6 m. The objective is a narrow valley in XC
# (a few centimetres move alpha_t by tenths of a degree) whose floor rises slowly with ZC
# (printed below: the best objective over XC at each ZC), so the optimum is unique but ZC
# is weakly determined, and without the bound the confluence point would climb towards
# the hull (radius 5.55 m).

# %%
XC = np.linspace(10.0, 13.5, 36)
ZC = np.linspace(6.0, 15.0, 19)
alpha_grid = np.array([np.asarray(evaluate(problem, [a, b]).alpha) for b in ZC for a in XC])
J = np.mean((np.rad2deg(np.asarray(alpha_grid)) - 3.0) ** 2, axis=(1, 2)).reshape(len(ZC), len(XC))
for k in range(0, len(ZC), 3):
    print(f"ZC = {ZC[k]:5.2f} m: best on the 0.1 m XC grid {J[k].min():.3f} deg^2 at XC = {XC[J[k].argmin()]:.2f} m")
fig, ax = plt.subplots(figsize=(6.4, 4.4))
cs = ax.contourf(XC, ZC, np.log10(J), levels=20, cmap="viridis")
fig.colorbar(cs, label="log10 objective (deg^2)")
path = sol.history["x"]
ax.plot(path[:, 0], path[:, 1], "w.-", lw=1, ms=4, label="L-BFGS iterates")
ax.plot(*x0, "rs", label="thesis (start)")
ax.plot(*sol.x, "r*", ms=12, label="optimum")
ax.set_xlabel("XC (m from the nose)")
ax.set_ylabel("ZC (m below the axis)")
ax.legend(fontsize=8, loc="upper right")
fig.tight_layout()
fig.savefig(FIG / "06_design_optimisation_landscape.png", dpi=100)

# %% Trim curves before and after
fig = trim_curves_figure(p_track, {"thesis XC, ZC (before)": x0, "optimised (after)": sol.x}, target_deg=3.0)
fig.savefig(FIG / "06_design_optimisation_trim_curves.png", dpi=100)

# %% [markdown]
# ## 2. A richer objective: less blow-by, with the trim kept inside 1.5..4.5 deg
# Blow-by at 25 m/s (per 100 m, weight 1) against band violations (deg^2, weight 10).
# Inside the band only the blow-by counts: a confluence point further aft raises the trim
# angle at moderate speed, hence the lift and the tether angle, until the band binds.

# %%
p_blow, sol_blow = solve([0.0, 10.0, 0.0, 0.0, 0.01])
print(f"band + blow-by: XC = {sol_blow.x[0]:.4f} m, ZC = {sol_blow.x[1]:.4f} m, {sol_blow.iterations} iterations,"
      f" converged={sol_blow.converged}")
tb = terms(p_blow, sol_blow.x)
print("terms:", tb)
alpha_blow = np.rad2deg(np.asarray(evaluate(p_blow, sol_blow.x).alpha))[0]
print("trim angles (deg):", np.round(alpha_blow, 3))
print(f"blow-by at 25 m/s: {terms(p_track, x0)['blowby']:.1f} m (thesis point), "
      f"{terms(p_track, sol.x)['blowby']:.1f} m (tracking optimum), {tb['blowby']:.1f} m (here)")

# %% [markdown]
# ## 3. Trade-off: trim tracking against static stability
# A lower confluence point stiffens the vehicle (dCmg/dalpha more negative) but the valley
# floor of the tracking objective rises with ZC. Both change almost linearly along the
# floor, so a weighted sum only finds the two ends; the front comes from the
# epsilon-constraint form instead: minimise the tracking objective subject to
# dCmg/dalpha <= s_req at every speed with wind (a squared-exceedance penalty, weight 1e6),
# for a sweep of s_req. The requirement is an array leaf of the objective: the compiled
# step is reused.

# %%
ev0 = evaluate(p_track, sol.x)
ev1 = evaluate(p_track, [sol.x[0], 15.0])
s_free = float(np.max(np.asarray(ev0.dCmg_dalpha)[0, 1:]))
s_low = float(np.max(np.asarray(ev1.dCmg_dalpha)[0, 1:]))
print(f"least stable slope over 5..25 m/s: {s_free:.4f} 1/rad at the tracking optimum, {s_low:.4f} with ZC = 15 m")
front = []
start = sol.x
for s_req in np.linspace(s_free, s_low, 6):
    p_s = eqx.tree_at(lambda q: q.objective.terms[3].max_slope, problem, jnp.asarray(s_req))
    p_s = eqx.tree_at(lambda q: q.objective.weights, p_s, jnp.array([1.0, 0.0, 0.0, 1e6, 0.0]))
    s_w = optimize.solve(p_s, start)
    slopes = np.asarray(evaluate(p_s, s_w.x).dCmg_dalpha)[0, 1:]
    tv = terms(p_s, s_w.x)
    front.append((s_req, s_w.x[0], s_w.x[1], tv["trim_tracking"], slopes.max(), s_w.converged, s_w.iterations))
    start = s_w.x
print(" s_req    XC (m)   ZC (m)  tracking (deg^2)  max slope (1/rad)  converged  iterations")
for s_req, a, b, track, smax, conv, it in front:
    print(f"{s_req:7.4f} {a:8.4f} {b:8.4f} {track:12.4f} {smax:16.4f}   {conv!s:>10} {it:6d}")
assert optimize.step_trace_count() == traces, "changing the weights recompiled the step"
print("step traced", traces, "time(s) in all: no recompilation across the", 2 + len(front), "problems")

front = np.array([f[:5] for f in front], dtype=float)
fig, ax = plt.subplots(figsize=(5.6, 4.2))
ax.plot(front[:, 4], front[:, 3], "o-")
for b, track, smax in front[:, [2, 3, 4]]:
    ax.annotate(f"ZC={b:.1f} m", (smax, track), fontsize=7, xytext=(4, 2), textcoords="offset points")
ax.set_xlabel("least stable dCmg/dalpha over 5..25 m/s (1/rad)")
ax.set_ylabel("trim tracking, mean (alpha_t - 3 deg)^2 (deg^2)")
ax.invert_xaxis()
ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(FIG / "06_design_optimisation_tradeoff.png", dpi=100)

fig = trim_curves_figure(p_track, {"tracking optimum": sol.x, f"stiffest (ZC = {front[-1, 2]:.1f} m)": front[-1, 1:3],
                                   "band + blow-by": sol_blow.x}, target_deg=3.0)
fig.savefig(FIG / "06_design_optimisation_trim_curves_richer.png", dpi=100)

# %% [markdown]
# ## 4. Trade-off: trim tracking against the linear model's stability margin
# Static stiffness is not dynamic stability. The linear model of chapter 4
# (`jaxstat.linear`) gives the twelve eigenvalues of AG and AT about each trim; its smooth
# stability margin is minus a soft maximum (temperature 2e-4 1/s) of their real parts over
# the speeds, positive when every mode is damped. The linear cable model is defined from
# 0.5 m/s, so the 0 m/s condition is left out of the margin (the warning below) and kept
# in the trim tracking. Objective: tracking + 1e6 max(m_req - margin, 0)^2, the same
# epsilon-constraint form as above, for a sweep of the required margin m_req (1/s); the
# eigenvalue derivatives are exact (first-order perturbation, `jaxstat.linear.eigenvalues`)
# and flow through the PA-2 cable and the implicit trim.

# %%
import warnings  # noqa: E402

t = time.time()
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    p_margin = optimize.design_problem(
        v, {"XC": (5.0, 25.0), "ZC": (6.0, 15.0)}, speeds=speeds,
        objective=optimize.TrimTracking(3.0) + optimize.StabilityMargin(min_margin=0.0) * 1e6)
print("warning:", *[str(c.message) for c in caught])
@eqx.filter_jit
def tracking_and_margin(p, x):
    """(trim tracking in deg^2, the smooth stability margin in 1/s) of design x: one compile."""
    ev = p.evaluate(x)
    return p.objective.terms[0](ev), p.objective.terms[1].margin(ev)


def margin_of(x):
    return float(tracking_and_margin(p_margin, jnp.asarray(x, dtype=float))[1])


m_thesis, m_track = margin_of(x0), margin_of(sol.x)
print(f"stability margin over 5..25 m/s: {m_thesis:.5f} 1/s at the thesis's point, {m_track:.5f} 1/s at the "
      "tracking optimum (unstable: a longitudinal root crosses Re = 0 between 5 and 10 m/s)")
traces_margin = optimize.step_trace_count()
margin_front = [(m_track, sol.x[0], sol.x[1], terms(p_track, sol.x)["trim_tracking"], m_track, True, 0)]
start = sol.x
for m_req in (-0.04, -0.02, 0.0, 0.003, 0.005, 0.01):
    p_m = eqx.tree_at(lambda q: q.objective.terms[1].min_margin, p_margin, jnp.asarray(m_req, dtype=float))
    s_m = optimize.solve(p_m, start)
    track_m, marg_m = map(float, tracking_and_margin(p_m, jnp.asarray(s_m.x)))
    margin_front.append((m_req, s_m.x[0], s_m.x[1], track_m, marg_m, s_m.converged, s_m.iterations))
    start = s_m.x
print(f"{len(margin_front) - 1} solves in {time.time() - t:.1f} s (one compilation of the step included)")
print(" m_req (1/s)  XC (m)   ZC (m)  tracking (deg^2)  margin (1/s)  converged  iterations")
for m_req, a, b, track, marg, conv, it in margin_front:
    print(f"{m_req:9.4f} {a:9.4f} {b:8.4f} {track:12.4f} {marg:15.5f}   {conv!s:>8} {it:6d}")
# one trace of the step for the six solves at most (none when the compiled step comes from jaxstat's cache)
assert optimize.step_trace_count() <= traces_margin + 1, "a new required margin recompiled the step"
print(f"the thesis's point: tracking {terms(p_track, x0)['trim_tracking']:.4f} deg^2, margin {m_thesis:.5f} 1/s")

mf = np.array([f[:5] for f in margin_front], dtype=float)
fig, ax = plt.subplots(figsize=(5.6, 4.2))
ax.plot(mf[:, 4], mf[:, 3], "o-", label="optimised (epsilon-constraint)")
for b, track, marg in mf[:, [2, 3, 4]]:
    ax.annotate(f"ZC={b:.1f} m", (marg, track), fontsize=7, xytext=(4, 2), textcoords="offset points")
ax.plot(m_thesis, terms(p_track, x0)["trim_tracking"], "rs", label="thesis XC, ZC")
ax.axvline(0.0, color="k", lw=0.8, ls=":")
ax.set_xlabel("smooth stability margin over 5..25 m/s (1/s)")
ax.set_ylabel("trim tracking, mean (alpha_t - 3 deg)^2 (deg^2)")
ax.grid(alpha=0.3)
ax.set_yscale("log")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(FIG / "06_design_optimisation_margin_tradeoff.png", dpi=100)

# %% [markdown]
# Requiring a positive margin moves the confluence point back up (ZC from 6 m to about
# 10.2 m for margin >= 0) and costs about 0.7 deg^2 of tracking; the thesis's point is
# stable but tracks the 3 deg target worse than any design on this front. The front has a
# knee near 0.004 1/s: a larger margin exists (e.g. XC = 15 m, ZC = 6 m: about 0.022 1/s)
# but only with the confluence point well aft, where the trim leaves the target by degrees,
# so for m_req = 0.005 and 0.01 the penalised optimum (weight 1e6) stops short of the
# requirement and pays in tracking instead (the last rows). The other optional term, the
# nonlinear model's smooth peak tension under a 1-cosine gust (`optimize.GustPeakTension`),
# composes the same way (tests/test_optimize.py checks its gradient); each evaluation is a
# 30 s simulation, so it is left out of this notebook's time budget.

# %%
print(f"done in {time.time() - t_start:.1f} s")
