# %% [markdown]
# # Section 3.4: the tether's equilibrium shape, tension and angle
# Neumark's closed form against the polygonal approximations PA-1 and PA-2 (Figs 3.22-3.28),
# the small aerostat over wind speed (Figs 3.29-3.31), the test aerostat with the density by
# altitude (Figs 3.32-3.34), holding 1000 m (Fig 3.35), and a wind profile (Figs 3.36-3.39:
# the thesis's measured profile is only plotted, so a power law stands in for it).
# All cases start from T1, gamma1 at alpha = 5 deg (Table 3.3).

# %%
import functools
import pathlib

import equinox as eqx
import jax
import matplotlib.pyplot as plt
import numpy as np

import jaxstat
from jaxstat.errors import raise_if_failed
from jaxstat.statics import tension
from jaxstat.tether import ConstantProfile, ISADensityProfile
from jaxstat.tether import cable, hold_height, neumark, neumark_ends, pa1, pa2
from jaxstat.tether.profiles import PowerLawProfile

FIG = pathlib.Path("docs/figures")
FIG.mkdir(parents=True, exist_ok=True)
ALPHA = np.deg2rad(5.0)
small = jaxstat.load_vehicle("small-aerostat")
test = jaxstat.load_vehicle("test-aerostat")


def compiled(fn):
    """``fn`` under ``eqx.filter_jit`` with ``throw=False``, its result code checked on the host: a
    program without an in-program error check (a host callback) is one the persistent compilation
    cache keeps, so a second run of this notebook compiles none of them."""
    run = eqx.filter_jit(functools.partial(fn, throw=False))

    def checked(*args, **kwargs):
        out = run(*args, **kwargs)
        raise_if_failed(out.result, fn.__name__)
        return out

    return checked


# cable() compiles and caches its own solve; the methods themselves are compiled here
jcable = cable
jneumark, jends, jhold, jpa1, jpa2 = (compiled(f) for f in (neumark, neumark_ends, hold_height, pa1, pa2))


def tkw(v):
    return dict(unit_weight=v.tether.unit_weight, diameter=v.tether.diameter,
                drag_coefficient=v.tether.drag_coefficient)


def lc(sol):
    return np.linspace(1.0, 0.0, np.asarray(sol.x).size)


def plot_three(axes, sol, length, label, **style):
    x, z, T, g = (np.asarray(a) for a in (sol.x, sol.z, sol.T, sol.gamma))
    axes[0].plot(x / length, z / length, label=label, **style)
    axes[1].plot(lc(sol), T / T[0], label=label, **style)
    axes[2].plot(lc(sol), g / g[0], label=label, **style)


def finish(fig, axes, title, path):
    for a, (xl, yl) in zip(axes, (("x/l", "z/l"), ("lc/l", "T/T1"), ("lc/l", "gamma/gamma1"))):
        a.set(xlabel=xl, ylabel=yl)
        a.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# %% Figs 3.22-3.27: PA-1 and PA-2 against Neumark, small aerostat, 20 m/s
V = 20.0
rho = small.air_density()
T1, g1 = tension(small, ALPHA, V, rho)
L = float(small.tether.length)
uniform = dict(wind=ConstantProfile(V), density=ConstantProfile(rho), top_altitude=100.0, length=L, **tkw(small))
ref = jneumark(T1, g1, wind_speed=V, density=rho, length=L, elements=200, **tkw(small))
for name in ("pa1", "pa2"):
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for N in (2, 5, 10, 50):
        plot_three(axes, jcable(T1, g1, method=name, elements=N, **uniform), L, f"N={N}", marker=".", ms=3)
    plot_three(axes, ref, L, "Neumark", color="k", lw=1)
    finish(fig, axes, f"small aerostat, {V:g} m/s, {name.upper()} (Figs 3.22-3.27)", FIG / f"04_tether_{name}_vs_neumark.png")

# %% Fig 3.28: percentage error against N (x1, z1, T0, gamma0 against the closed form)
Ns = np.array([2, 3, 5, 7, 10, 15, 20, 30, 40, 50])
ends = jends(T1, g1, wind_speed=V, density=rho, length=L, **tkw(small))
exact = np.array([float(ends.x1), float(ends.z1), float(ends.T0), float(ends.gamma0)])
errors = {}
for name, fn in (("pa1", jpa1), ("pa2", jpa2)):
    e = []
    for N in Ns:
        s = fn(T1, g1, elements=int(N), **uniform)
        got = np.array([float(s.blowby), float(s.height), float(s.T0), float(s.gamma0)])
        e.append(100 * np.abs(got / exact - 1.0))
    errors[name] = np.array(e)
fig, axes = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
for a, name in zip(axes, ("pa1", "pa2")):
    for k, lab in enumerate(("x", "z", "T", "gamma")):
        a.semilogy(Ns, np.maximum(errors[name][:, k], 1e-8), marker="o", ms=3, label=lab)
    a.set(ylabel="% error", title=f"Polygonal approximation {name[-1]}")
    a.grid(alpha=0.3, which="both")
    a.legend()
axes[-1].set_xlabel("No. of elements")
fig.tight_layout()
fig.savefig(FIG / "04_tether_error_vs_N.png", dpi=100)
plt.close(fig)
for name in ("pa1", "pa2"):
    i50 = int(np.nonzero(Ns == 50)[0][0])
    print(f"{name}: position error at N=50: x {errors[name][i50, 0]:.4f} %, z {errors[name][i50, 1]:.4f} %")
print("PA-1 solved exactly is far more accurate than the thesis's Fig 3.28 shows (ERRATA)")

# %% Figs 3.29-3.31: small aerostat over wind speed (closed form, uniform wind and density)
fig, axes = plt.subplots(1, 3, figsize=(13, 4))
for V in (5.0, 10.0, 15.0, 20.0, 25.0):
    T1, g1 = tension(small, ALPHA, V, rho)
    s = jneumark(T1, g1, wind_speed=V, density=rho, length=L, elements=100, **tkw(small))
    plot_three(axes, s, L, f"{V:g} m/s")
    if V == 25.0:
        p10 = jcable(T1, g1, method="pa2", elements=10, **{**uniform, "wind": ConstantProfile(V)})
        print(f"25 m/s: closed form {float(s.height):.2f} m, {float(s.blowby):.2f} m; PA-2 N=10 "
              f"{float(p10.height):.2f} m, {float(p10.blowby):.2f} m; thesis 96.3 m, 26.8 m")
finish(fig, axes, "small aerostat, Neumark (Figs 3.29-3.31)", FIG / "04_tether_small_speeds.png")

# %% Figs 3.32-3.34: test aerostat, PA-2, 100 elements, ISA+15 density by altitude
Lt = float(test.tether.length)
rho_t = test.air_density()
isa = ISADensityProfile(test.operating.delta_T)
fig, axes = plt.subplots(1, 3, figsize=(13, 4))
for V in (5.0, 10.0, 15.0, 20.0, 25.0):
    T1, g1 = tension(test, ALPHA, V, rho_t)
    s = jcable(T1, g1, method="pa2", length=Lt, wind=ConstantProfile(V), density=isa, top_altitude=1000.0,
               elements=100, **tkw(test))
    plot_three(axes, s, Lt, f"{V:g} m/s")
    if V == 25.0:
        print(f"test aerostat 25 m/s: height {float(s.height):.2f} m, blow-by {float(s.blowby):.2f} m "
              "(thesis 908.8, 388.5)")
finish(fig, axes, "test aerostat, PA-2, N=100, density by altitude (Figs 3.32-3.34)", FIG / "04_tether_test_speeds.png")

# %% Fig 3.35: hold the confluence point 1000 m above the anchor
fig, axes = plt.subplots(1, 3, figsize=(13, 4))
for V in (5.0, 10.0, 15.0, 20.0, 25.0):
    T1, g1 = tension(test, ALPHA, V, rho_t)
    h = jhold(T1, g1, height=1000.0, nominal_length=Lt, wind=ConstantProfile(V), density=isa, top_altitude=1000.0,
              elements=100, **tkw(test))
    plot_three(axes, h.solution, float(h.length), f"{V:g} m/s")
    print(f"hold 1000 m at {V:g} m/s: tether {float(h.length):.1f} m, extra {float(h.extra_length):.1f} m "
          f"weighing {float(h.extra_weight):.0f} N")
finish(fig, axes, "test aerostat held at 1000 m (Fig 3.35)", FIG / "04_tether_hold.png")

# %% Figs 3.36-3.39: a wind profile (power law 1/7, equal to 17 m/s at the confluence point)
V = 17.0
T1, g1 = tension(test, ALPHA, V, rho_t)
prof = PowerLawProfile(V, 0.14)
s = jcable(T1, g1, method="pa2", length=Lt, wind=prof, density=isa, top_altitude=1000.0, elements=500, **tkw(test))
u = jcable(T1, g1, method="pa2", length=Lt, wind=ConstantProfile(V), density=isa, top_altitude=1000.0, elements=500,
           **tkw(test))
print(f"power law 0.14, 17 m/s at the top: height {float(s.height):.1f} m, blow-by {float(s.blowby):.1f} m "
      f"(uniform 17 m/s: {float(u.height):.1f} m, {float(u.blowby):.1f} m)")
anchored = prof.anchored(1000.0 - float(s.height), float(s.height))
hs = np.linspace(0.0, float(s.height), 200)
fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(hs, np.asarray(jax.vmap(anchored)(1000.0 - float(s.height) + hs)))
ax.set(xlabel="Height above the anchor (m)", ylabel="Wind speed (m/s)", title="power-law profile (cf. Fig 3.36)")
ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(FIG / "04_tether_wind_profile.png", dpi=100)
plt.close(fig)
fig, axes = plt.subplots(1, 3, figsize=(13, 4))
plot_three(axes, s, Lt, "power law 0.14")
plot_three(axes, u, Lt, "uniform", ls="--")
finish(fig, axes, "test aerostat, PA-2, N=500, wind profile (cf. Figs 3.37-3.39)", FIG / "04_tether_profile_shape.png")
