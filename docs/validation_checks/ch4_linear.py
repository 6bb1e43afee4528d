"""Rows for chapter 4: linear dynamic stability (Tables 4.3, 4.5, §4.9.1, Figs 4.7-4.12)."""

import csv
import pathlib

import numpy as np

TITLE = "Chapter 4: linear dynamic stability (test aerostat, 1000 m, ISA+15)"
DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data"


def _table(name):
    with open(DATA / name) as f:
        rows = list(csv.DictReader(f))
    out = {}
    for r in rows:
        m = int(r["mode"])
        lam = float(r["eig_re"]) + 1j * float(r["eig_im"])
        vec = float(r["vec_re"]) + 1j * float(r["vec_im"])
        out.setdefault(m, [lam, []])[1].append(vec)
    return {m: (lam, np.array(vec)) for m, (lam, vec) in out.items()}


def _closest(modes, lam_t):
    lam = np.asarray(modes.eigenvalues)
    j = int(np.argmin(np.abs(lam - lam_t)))
    return lam[j], np.asarray(modes.eigenvectors[:, j])


def _vec_error(vec, vec_t):
    sign = np.sign(np.real(vec_t[np.argmax(np.abs(vec_t))]))
    return float(np.max(np.abs(sign * vec - vec_t)))


def rows():
    import jax.numpy as jnp

    import jaxstat
    from jaxstat import linear as L

    v = jaxstat.load_vehicle("test-aerostat")
    phys = L.modes(v, 5.0)
    quirk = L.modes(v, 5.0, thesis_lateral_quirk=True)
    out = []

    def eig_rows(section, modes, table, note, tol="0.2% of |lambda|"):
        for m, (lam_t, vec_t) in sorted(table.items()):
            lam, vec = _closest(modes, lam_t)
            out.append(dict(section=section, quantity=f"mode {m} Re(lambda), 1/s", thesis=float(lam_t.real),
                            jaxstat=float(lam.real), tolerance=tol, note=note if m == 1 else ""))
            out.append(dict(section=section, quantity=f"mode {m} Im(lambda), rad/s", thesis=float(lam_t.imag),
                            jaxstat=float(lam.imag), tolerance=tol, note=""))
            out.append(dict(section=section, quantity=f"mode {m} eigenvector, largest |difference|", thesis=0.0,
                            jaxstat=_vec_error(vec, vec_t), tolerance="1e-3" if tol.startswith("0.2") else "-",
                            note="unit norm, largest component real (the thesis prints it with either sign)"))

    t43 = _table("eigen_table_4_3_longitudinal_5ms.csv")
    t45 = _table("eigen_table_4_5_lateral_5ms.csv")
    eig_rows("Table 4.3", phys["longitudinal"], t43,
             "trim alpha, PA-2 cable (100 elements, density by altitude), ERRATA readings of eqs 4.23c-e, 4.27c")
    eig_rows("Table 4.5", quirk["lateral"], t45,
             "thesis quirk: every alpha-dependent lateral term (xcs, zcs, inertia rotation, MS1, MS2, CL, CD, "
             "and T1, gamma1 and so the cable) at alpha = 0.05 rad, Ixzb = 0")
    for m, (lam_t, _) in sorted(t45.items()):
        lam, _ = _closest(phys["lateral"], lam_t)
        out.append(dict(section="Table 4.5 (physical)", quantity=f"mode {m} |lambda - thesis| / |thesis|",
                        thesis=0.0, jaxstat=float(abs(lam - lam_t) / abs(lam_t)), tolerance="< 3% (not reproduced)",
                        note="built physically (trim alpha = 0.76 deg, Ixzb kept): the thesis's lateral table is "
                             "not reproduced to better than about 1%" if m == 1 else
                             f"physical lambda = {lam.real:+.4f}{lam.imag:+.4f}i"))

    Vs = float(L.split_speed(v))
    out.append(dict(section="§4.9.1", quantity="longitudinal mode 1 splits into two real roots, m/s", thesis=14.4,
                    jaxstat=Vs, tolerance="0.15 m/s", note="bisection on the number of real roots"))
    sw = L.sweep(v, np.linspace(1.0, 25.0, 49))
    out.append(dict(section="Figs 4.7, 4.10", quantity="largest Re(lambda) 1-25 m/s, longitudinal, 1/s",
                    thesis="< 0", jaxstat=float(jnp.max(sw.longitudinal.real)), tolerance="< 0",
                    note="all modes stable"))
    out.append(dict(section="Figs 4.7, 4.10", quantity="largest Re(lambda) 1-25 m/s, lateral, 1/s",
                    thesis="< 0", jaxstat=float(jnp.max(sw.lateral.real)), tolerance="< 0", note=""))
    lam1 = np.asarray(sw.longitudinal[0])
    out.append(dict(section="Fig 4.8", quantity="longitudinal mode 2 frequency at 1 m/s, rad/s", thesis="(axis to 3)",
                    jaxstat=float(np.max(np.abs(lam1.imag))), tolerance="-",
                    note="the heave stiffness kzz of the inextensible cable grows without bound as V -> 0 "
                         "(delta of eq 4.24 ~ V^6); the figure's axis stops at 3 rad/s, so its low-speed end "
                         "cannot be read; the model is refused below 0.5 m/s"))
    i = int(np.argmin(np.abs(np.asarray(sw.speeds) - 20.0)))
    for fam, table in (("longitudinal", "Table 4.4"), ("lateral", "Table 4.6")):
        lam = np.asarray(getattr(sw, fam)[i])  # columns tracked from 1 m/s
        labels = L.THESIS_MODE_NUMBERS[fam]
        text = "; ".join(f"mode {labels[j]}{'ab'[j % 2] if abs(lam[j].imag) < 1e-12 else ''}: "
                         f"{lam[j].real:+.4f}{abs(lam[j].imag):+.4f}i" for j in range(6)
                         if lam[j].imag > 0 or abs(lam[j].imag) < 1e-12)
        out.append(dict(section=table, quantity=f"{fam} eigenvalues at 20 m/s", thesis="(withheld)",
                        jaxstat=text, tolerance="-",
                        note="modes tracked from 1 m/s" + ("; physical model" if fam == "lateral" else "")))
    return out
