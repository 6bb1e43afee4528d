"""Rows for §3.4: the tether's equilibrium (Neumark, PA-1, PA-2), alpha = 5 deg (Table 3.3)."""

import numpy as np

TITLE = "§3.4: equilibrium tether configuration (T1, gamma1 at alpha = 5 deg, Table 3.3)"


def rows():
    import equinox as eqx

    import jaxstat
    from jaxstat.statics import tension
    from jaxstat.tether import ConstantProfile, ISADensityProfile
    from jaxstat.tether import cable, neumark_ends

    alpha = np.deg2rad(5.0)
    small = jaxstat.load_vehicle("small-aerostat")
    test = jaxstat.load_vehicle("test-aerostat")
    jcable, jends = eqx.filter_jit(cable), eqx.filter_jit(neumark_ends)

    def tkw(v):
        return dict(unit_weight=v.tether.unit_weight, diameter=v.tether.diameter,
                    drag_coefficient=v.tether.drag_coefficient, length=v.tether.length)

    out = []
    T1, g1 = tension(test, alpha, 25.0, test.air_density())
    s = jcable(T1, g1, method="pa2", wind=ConstantProfile(25.0), density=ISADensityProfile(test.operating.delta_T),
               top_altitude=1000.0, elements=100, **tkw(test))
    note = "density by element altitude from 1000 m at the confluence point (ERRATA); PA-2, N = 100 is not converged"
    out.append(dict(section="§3.4.3", quantity="test aerostat 25 m/s height, m", thesis=908.8,
                    jaxstat=float(s.height), tolerance="0.3 m", note=note))
    out.append(dict(section="§3.4.3", quantity="test aerostat 25 m/s blow-by, m", thesis=388.5,
                    jaxstat=float(s.blowby), tolerance="0.3 m", note=note))
    rho = small.air_density()
    T1, g1 = tension(small, alpha, 25.0, rho)
    e = jends(T1, g1, wind_speed=25.0, density=rho, **{k: v for k, v in tkw(small).items()})
    p10 = jcable(T1, g1, method="pa2", wind=ConstantProfile(25.0), density=ConstantProfile(rho), top_altitude=100.0,
                 elements=10, **tkw(small))
    for q, t, closed, pa in (("height", 96.3, e.z1, p10.height), ("blow-by", 26.8, e.x1, p10.blowby)):
        out.append(dict(section="§3.4.3", quantity=f"small aerostat 25 m/s {q}, m (PA-2, N = 10)", thesis=t,
                        jaxstat=float(pa), tolerance="0.05 m",
                        note="the thesis calls it Neumark's; it is PA-2 with N = 10 (ERRATA)"))
        out.append(dict(section="§3.4.3", quantity=f"small aerostat 25 m/s {q}, m (closed form)", thesis=t,
                        jaxstat=float(closed), tolerance="-",
                        note="NOT the printed value: the closed form (eqs 3.23-3.35) gives this"))
    T1, g1 = tension(small, alpha, 20.0, rho)
    e = jends(T1, g1, wind_speed=20.0, density=rho, **tkw(small))
    for m in ("pa1", "pa2"):
        s = jcable(T1, g1, method=m, wind=ConstantProfile(20.0), density=ConstantProfile(rho), top_altitude=100.0,
                   elements=50, **tkw(small))
        err = 100 * max(abs(float(s.blowby / e.x1) - 1), abs(float(s.height / e.z1) - 1))
        out.append(dict(section="Fig 3.28", quantity=f"{m.upper()} position error at N = 50, small 20 m/s, %",
                        thesis="< 1", jaxstat=err, tolerance="< 1 %",
                        note="PA-1 solved exactly (Newton) is far more accurate than Fig 3.28 shows (ERRATA)"
                        if m == "pa1" else ""))
    return out
