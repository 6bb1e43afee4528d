# %% [markdown]
# # Chapter 4: linear dynamic stability
# The linearised longitudinal and lateral models about trim (§4.4-4.5), their eigenvalues
# and eigenvectors at 5 m/s (Tables 4.3, 4.5), damping and frequency over wind speed and the
# root loci (Figs 4.7-4.12), the split of longitudinal mode 1 (§4.9.1), responses to the
# initial disturbances of Tables 4.7-4.8 (Figs 4.13-4.26), and the eigenvalue gradients.

# %%
import pathlib

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxstat  # noqa: E402
from jaxstat import linear as L  # noqa: E402
from jaxstat.plotting import damping_frequency_figure, response_figure, root_locus_figure  # noqa: E402

FIG = pathlib.Path("docs/figures")
FIG.mkdir(parents=True, exist_ok=True)
v = jaxstat.load_vehicle("test-aerostat")

# %% Damping and frequency vs speed (Figs 4.7-4.8, 4.10-4.11); Tables 4.3 and 4.5 at 5 m/s
speeds = np.linspace(1.0, 25.0, 97)  # includes 5 and 20 m/s
sw = L.sweep(v, speeds)
swq = L.sweep(v, speeds, thesis_lateral_quirk=True)
i5 = int(np.argmin(np.abs(speeds - 5.0)))


def show(title, lam):
    print(title)
    for z in sorted(np.asarray(lam), key=lambda z: -abs(z.imag))[::2]:
        print(f"   {z.real:+.4f} {z.imag:+.4f}i")


show("longitudinal (Table 4.3: -0.1160+0.5860i, -0.0876+2.7361i, -0.0074+0.0551i)", sw.longitudinal[i5])
show("lateral, alpha = 0.05 rad, Ixzb = 0 (Table 4.5: -0.3311+1.7958i, -0.2444+0.3152i, -0.0042+0.0541i)",
     swq.lateral[i5])
show("lateral, physical (trim alpha, Ixzb kept)", sw.lateral[i5])
print("largest real part 1-25 m/s: longitudinal %.2e, lateral %.2e (1/s)"
      % (float(jnp.max(sw.longitudinal.real)), float(jnp.max(sw.lateral.real))))
Vs = float(L.split_speed(v))
print(f"longitudinal mode 1 splits into two real roots at {Vs:.3f} m/s (thesis 14.4)")

fig = damping_frequency_figure(sw, L.THESIS_MODE_NUMBERS)
for ax in fig.axes[:2]:
    ax.set_ylim(-2.5, 0.05)
for ax in fig.axes[2:]:
    ax.set_ylim(0, 3.2)  # the heave frequency grows fast below 4 m/s (68 rad/s at 1 m/s)
fig.axes[0].axvline(Vs, color="k", ls=":", lw=0.8)
fig.savefig(FIG / "05_linear_damping_frequency.png", dpi=100)

# %% Root loci with speed as the parameter (Figs 4.9, 4.12), 5 and 20 m/s marked
fig = root_locus_figure(sw, L.THESIS_MODE_NUMBERS, marked_speeds=(5.0, 20.0))
fig.axes[0].set_ylim(0, 3.2)
fig.axes[0].set_xlim(-2.0, 0.05)
fig.savefig(FIG / "05_linear_root_locus.png", dpi=100)

# %% The thesis's lateral quirk over speed, beside the physical model
fig, ax = plt.subplots(figsize=(6, 4))
for j in range(6):
    ax.plot(np.asarray(sw.lateral[:, j].real), np.asarray(sw.lateral[:, j].imag), "C0", lw=1)
    ax.plot(np.asarray(swq.lateral[:, j].real), np.asarray(swq.lateral[:, j].imag), "C3--", lw=1)
ax.plot([], [], "C0", label="trim alpha, Ixzb kept")
ax.plot([], [], "C3--", label="alpha = 0.05 rad, Ixzb = 0 (thesis)")
ax.set_ylim(0, None)
ax.set_xlabel("eta (1/s)")
ax.set_ylabel("omega (rad/s)")
ax.set_title("lateral root locus, 1-25 m/s")
ax.legend()
ax.grid(True, alpha=0.3)
fig.tight_layout()
fig.savefig(FIG / "05_linear_lateral_quirk.png", dpi=100)

# %% Responses to initial disturbances at 5 m/s (Figs 4.13, 4.17, 4.20, 4.26)
AG, AT = L.system_matrices(v, 5.0)  # eager: host checks, then the compiled operating point
t = jnp.linspace(0.0, 100.0, 1001)
modal, expm = jax.jit(L.modal_response), jax.jit(L.expm_response)
for case in ("LO1", "LO5", "LA1", "LA7"):
    family, x0 = L.case_initial_state(case)
    A = L.select_family(family, AG, AT)
    x, xe = modal(A, x0, t), expm(A, x0, t)
    print(f"{case}: modal vs expm, largest difference {float(jnp.max(jnp.abs(x - xe))):.1e}")
    response_figure(t, L.to_table_units(family, x), L.states_of(family), L.TABLE_UNITS, f"{case} at 5 m/s (modal superposition)").savefig(
        FIG / f"05_linear_response_{case}.png", dpi=100)
plt.close("all")

# %% Eigenvalue gradients at 5 m/s: which design parameter moves which mode
g = L.eigenvalue_gradients(v, 5.0)
for fam in L.FAMILIES:
    lam = np.asarray(sorted(np.asarray(getattr(sw, fam)[i5]), key=lambda z: -abs(z.imag)))
    print(fam, "modes (Re, |Im|):", ", ".join(f"({z.real:+.4f}, {abs(z.imag):.4f})" for z in lam[::2]))
    for k in L.DESIGN_PARAMETERS:
        d = np.asarray(g[fam][k])[::2]
        if np.any(d != 0):
            print(f"   d Re / d {k:6s}: " + "  ".join(f"{x:+.3e}" for x in d))
true_margin = -max(float(jnp.max(sw.longitudinal.real)), float(jnp.max(sw.lateral.real)))
print(f"stability margin over 1-25 m/s: smooth {float(L.stability_margin(v, speeds)):.5f} 1/s, "
      f"exact {true_margin:.5f} 1/s")
print("done")
