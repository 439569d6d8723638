"""Verification cases of Chung & Ooi (2011), "Benchmark tests for verifying discrete element
modelling codes at particle impact level", Granular Matter 13:643-656, plus extra single-contact
checks. Used by ``reposekit check-dem`` and by the tests.

Each case returns a :class:`CaseResult` with the inputs, the simulated outcomes, the analytic
values and whether they agree within the stated tolerance. Materials and velocities are those of
the paper (as in the Yade reproduction scripts): Test 1 glass / limestone, two spheres
R = 10 mm at +-10 m/s; Test 2 aluminium alloy / magnesium alloy, R = 0.1 m on a wall at 0.2 m/s;
Test 3 alumina / cast iron, R = 2.5 mm at 3.9 m/s with e = 0.2-1.0; Test 4 alumina, R = 2.5 mm,
|v| = 3.9 m/s, mu = 0.092, e = 0.98 at 5-85 degrees; the walls are 1000 times stiffer than the
spheres, as in those scripts.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from dem.materials import ContactModel, Interaction, Material, effective_youngs
from dem.restitution import beta_for, rebound_coefficient
from dem.simulation import Simulation
from dem.walls import Plane

MATERIALS = {
    "glass": dict(youngs_modulus=4.8e10, poisson=0.20, density=2800.0),
    "limestone": dict(youngs_modulus=2.0e10, poisson=0.25, density=2500.0),
    "aluminium_alloy": dict(youngs_modulus=7.0e10, poisson=0.30, density=2699.0),
    "magnesium_alloy": dict(youngs_modulus=4.0e10, poisson=0.35, density=1800.0),
    "aluminium_oxide": dict(youngs_modulus=3.8e11, poisson=0.23, density=4000.0),
    "cast_iron": dict(youngs_modulus=1.0e11, poisson=0.25, density=7000.0),
    "aluminium_alloy_t4": dict(youngs_modulus=7.0e10, poisson=0.33, density=2700.0),
}

#: integral of dx / sqrt(1 - x^2.5) from 0 to 1: t_c = 2 * HERTZ_T * d_max / v
HERTZ_T = math.sqrt(math.pi) * math.gamma(1.4) / math.gamma(0.9)


@dataclass
class CaseResult:
    case: str
    inputs: dict
    simulated: dict
    analytic: dict
    tolerance: dict = field(default_factory=dict)
    passed: bool = False

    def to_dict(self):
        d = asdict(self)
        d["pass"] = d.pop("passed")
        return d


def hertz_impact(e_star, r_star, m_star, v):
    """Peak overlap, peak force and duration of an elastic Hertz impact at approach speed v."""
    k = 4.0 / 3.0 * e_star * math.sqrt(r_star)
    dmax = (15.0 * m_star * v * v / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    return {"peak_overlap": dmax, "peak_force": k * dmax**1.5,
            "contact_duration": 2.0 * HERTZ_T * dmax / v}


def _mat(name, stiff=1.0):
    p = MATERIALS[name]
    return Material(name if stiff == 1.0 else name + "_wall", density=p["density"],
                    youngs_modulus=p["youngs_modulus"] * stiff, poisson=p["poisson"])


def _rel(a, b):
    return abs(a - b) / abs(b) if b != 0 else abs(a)


def _wall_sim(matname, e, mu, model, dt):
    m = _mat(matname)
    w = _mat(matname, 1000.0)
    inter = Interaction(restitution=e, static_friction=mu, rolling_friction=0.0)
    sim = Simulation([m, w], {(m.name, m.name): inter, (m.name, w.name): inter}, model=model,
                     gravity=(0, 0, 0), dt=dt, chunk=1, threads=1)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1)), material=w.name)
    return sim, m, w


def _track_wall_impact(sim, r, max_steps):
    """Step a single sphere against wall 0 until it has left; returns per-step histories."""
    over, force = [], []
    touched = False
    for _ in range(max_steps):
        sim.step(1)
        d = r - sim.body_positions()[0, 2]
        if d > 0:
            touched = True
            over.append(d)
            force.append(np.linalg.norm(sim.wall_force(0)))
        elif touched:
            break
    return np.array(over), np.array(force)


def normal_impact_spheres(material="glass", radius=0.010, speed=10.0, radius2=None,
                          steps_per_contact=800):
    """Test 1 (and Test 8 with ``radius2``): elastic normal impact of two spheres."""
    m = _mat(material)
    r1 = radius
    r2 = radius if radius2 is None else radius2
    inter = Interaction(restitution=1.0, static_friction=0.35)
    m1 = 4 / 3 * math.pi * r1**3 * m.density
    m2 = 4 / 3 * math.pi * r2**3 * m.density
    ms = m1 * m2 / (m1 + m2)
    rs = r1 * r2 / (r1 + r2)
    es = effective_youngs(m, m)
    ana = hertz_impact(es, rs, ms, 2 * speed)
    dt = ana["contact_duration"] / steps_per_contact
    sim = Simulation([m], {(m.name, m.name): inter}, gravity=(0, 0, 0), dt=dt, chunk=1,
                     threads=1)
    gap = 0.02 * ana["peak_overlap"]
    sim.add_spheres([[-r1 - gap, 0, 0], [r2 + gap, 0, 0]], [r1, r2], material=m.name,
                    velocities=[[speed, 0, 0], [-speed, 0, 0]])
    over, force = [], []
    touched = False
    for _ in range(4 * steps_per_contact):
        sim.step(1)
        x = sim.body_positions()
        d = r1 + r2 - (x[1, 0] - x[0, 0])
        if d > 0:
            touched = True
            over.append(d)
            force.append(abs(sim.body_forces()[0, 0]))
        elif touched:
            break
    over = np.array(over)
    v = sim.body_velocities()
    simd = {"peak_overlap": float(over.max()), "peak_force": float(np.max(force)),
            "contact_duration": len(over) * dt,
            "rebound_velocity_1": float(v[0, 0]), "rebound_velocity_2": float(v[1, 0])}
    v1 = ((m1 - m2) * speed + 2 * m2 * -speed) / (m1 + m2)
    v2 = ((m2 - m1) * -speed + 2 * m1 * speed) / (m1 + m2)
    ana = dict(ana, rebound_velocity_1=v1, rebound_velocity_2=v2)
    tol = {"peak_overlap": 0.02, "peak_force": 0.02, "contact_duration": 0.02,
           "rebound_velocity_1": 0.01, "rebound_velocity_2": 0.01}
    ok = all(_rel(simd[k], ana[k]) <= tol[k] for k in tol)
    name = "test1_two_spheres" if radius2 is None else "test8_two_spheres_different_radii"
    inputs = {"material": material, **MATERIALS[material], "radius_1": r1, "radius_2": r2,
              "velocity_1": [speed, 0, 0], "velocity_2": [-speed, 0, 0], "restitution": 1.0,
              "dt": dt}
    return CaseResult(f"{name}_{material}", inputs, simd, ana, tol, ok)


def normal_impact_wall(material="aluminium_alloy", radius=0.10, speed=0.2,
                       steps_per_contact=800):
    """Test 2: elastic normal impact of a sphere with a (1000x stiffer) plane."""
    m0 = _mat(material)
    w0 = _mat(material, 1000.0)
    es = effective_youngs(m0, w0)
    mass = 4 / 3 * math.pi * radius**3 * m0.density
    ana = hertz_impact(es, radius, mass, speed)
    dt = ana["contact_duration"] / steps_per_contact
    sim, m, w = _wall_sim(material, 1.0, 0.0, ContactModel(rolling="none"), dt)
    sim.add_spheres([[0, 0, radius + 0.02 * ana["peak_overlap"]]], [radius], material=m.name,
                    velocities=[[0, 0, -speed]])
    over, force = _track_wall_impact(sim, radius, 4 * steps_per_contact)
    simd = {"peak_overlap": float(over.max()), "peak_force": float(force.max()),
            "contact_duration": len(over) * dt,
            "rebound_velocity": float(sim.body_velocities()[0, 2])}
    ana = dict(ana, rebound_velocity=speed)
    tol = {"peak_overlap": 0.02, "peak_force": 0.02, "contact_duration": 0.02,
           "rebound_velocity": 0.01}
    ok = all(_rel(simd[k], ana[k]) <= tol[k] for k in tol)
    inputs = {"material": material, **MATERIALS[material], "wall_youngs_modulus": w.youngs_modulus,
              "radius": radius, "velocity": [0, 0, -speed], "restitution": 1.0, "dt": dt}
    return CaseResult(f"test2_sphere_wall_{material}", inputs, simd, ana, tol, ok)


def restitution_wall(e, damping="exact", limit_force=False, material="aluminium_oxide",
                     radius=0.0025, speed=3.9, steps_per_contact=600):
    """Test 3: normal impact with a wall at restitution ``e``.

    With ``damping="exact"`` the analytic rebound is ``e`` itself (tolerance 1 %); with the
    EDEM formula it is the rebound of the Hertz dashpot ODE (``dem.restitution``), which equals
    ``e`` when the force may turn attractive and exceeds it when the force is clipped.
    """
    m0 = _mat(material)
    w0 = _mat(material, 1000.0)
    mass = 4 / 3 * math.pi * radius**3 * m0.density
    tc = hertz_impact(effective_youngs(m0, w0), radius, mass, speed)["contact_duration"]
    dt = tc / steps_per_contact
    model = ContactModel(rolling="none", damping=damping, limit_force=limit_force)
    sim, m, w = _wall_sim(material, e, 0.0, model, dt)
    sim.add_spheres([[0, 0, radius + 1e-7]], [radius], material=m.name,
                    velocities=[[0, 0, -speed]])
    _track_wall_impact(sim, radius, 6 * steps_per_contact)
    e_sim = sim.body_velocities()[0, 2] / speed
    beta = beta_for(e, damping, limit_force)
    e_ana = e if damping == "exact" else rebound_coefficient(beta, limit_force)
    tol = {"rebound_e": 0.01}
    inputs = {"material": material, **MATERIALS[material], "radius": radius,
              "velocity": [0, 0, -speed], "restitution_input": e, "damping": damping,
              "limit_force": limit_force, "beta": beta, "dt": dt}
    return CaseResult(f"test3_restitution_{damping}{'_limited' if limit_force else ''}_e{e:g}",
                      inputs, {"rebound_e": float(e_sim)}, {"rebound_e": float(e_ana)}, tol,
                      _rel(e_sim, e_ana) <= tol["rebound_e"])


def oblique_impact_wall(angle_deg, material="aluminium_oxide", radius=0.0025, speed=3.9,
                        mu=0.092, e=0.98, spin=0.0, steps_per_contact=600):
    """Tests 4 and 6: oblique impact with a wall at ``angle_deg`` from the normal, optional
    initial spin ``spin`` (rad/s, about +y: positive spin moves the contact point along -x).

    Analytic: the angular impulse about the contact point vanishes, so
    ``w' = w0 - 5/2 (v_t' - v_t) / r`` always; in gross sliding (the contact slips throughout)
    ``v_t' = v_t - mu (1 + e) v_n sign(slip)``, and for a rigid sphere that stops slipping
    ``v_t' = (5 v_t + 2 w0 r)/7`` (rolling). Gross sliding holds when the initial slip
    ``|v_t - w0 r|`` exceeds ``7/2 mu (1 + e) v_n``.
    """
    th = math.radians(angle_deg)
    vt, vn = speed * math.sin(th), speed * math.cos(th)
    m0 = _mat(material)
    w0m = _mat(material, 1000.0)
    mass = 4 / 3 * math.pi * radius**3 * m0.density
    tc = hertz_impact(effective_youngs(m0, w0m), radius, mass, vn)["contact_duration"]
    dt = tc / steps_per_contact
    sim, m, w = _wall_sim(material, e, mu, ContactModel(rolling="none", damping="exact"), dt)
    sim.add_spheres([[0, 0, radius + 1e-7]], [radius], material=m.name,
                    velocities=[[vt, 0, -vn]], omegas=[[0, spin, 0]])
    _track_wall_impact(sim, radius, 6 * steps_per_contact)
    v, w = sim.body_velocities()[0], sim.body_omegas()[0]
    vt2, vn2, w2 = float(v[0]), float(v[2]), float(w[1])
    # slip velocity of the contact point (bottom of the sphere) along +x: v_t - w_y r
    slip0 = vt - spin * radius
    sgn = 1.0 if slip0 > 0 else -1.0
    sliding = abs(slip0) > 3.5 * mu * (1 + e) * vn  # slip would change by this much
    if sliding:
        vt_a = vt - sgn * mu * (1 + e) * vn
        regime = "gross sliding"
    else:
        vt_a = (5 * vt + 2 * spin * radius) / 7.0
        regime = "sticking (rigid-body rolling)"
    w_a = spin - 2.5 * (vt_a - vt) / radius
    sim_res = {"rebound_vt": vt2, "rebound_vn": vn2, "rebound_spin": w2,
               "contact_rebound_angle_deg": math.degrees(math.atan2(vt2 - w2 * radius, vn2)),
               "spin_from_impulse": spin - 2.5 * (vt2 - vt) / radius}
    ana = {"regime": regime, "rebound_vt": vt_a, "rebound_vn": e * vn, "rebound_spin": w_a,
           "contact_rebound_angle_deg": math.degrees(math.atan2(vt_a - w_a * radius, e * vn)),
           "spin_from_impulse": w2}
    # the angular impulse about the contact point is zero up to the lever r - d instead of r
    if sliding:
        tol = {"rebound_vt": 0.02, "rebound_vn": 0.01, "rebound_spin": 0.02,
               "spin_from_impulse": 0.005}
    else:
        # tangential compliance (Maw et al. 1976) makes the sticking rebound differ from rigid
        # rolling; only the impulse relation and the normal rebound are exact there
        tol = {"rebound_vn": 0.01, "spin_from_impulse": 0.005}
    ok = True
    for k, t in tol.items():
        scale = max(abs(ana[k]), 0.02 * speed / (radius if "spin" in k else 1.0))
        ok &= abs(sim_res[k] - ana[k]) <= t * scale
    name = f"test{'6' if spin else '4'}_oblique_{material}_{angle_deg:g}deg"
    inputs = {"material": material, **MATERIALS[material], "radius": radius,
              "velocity": [vt, 0, -vn], "spin": [0, spin, 0], "incident_angle_deg": angle_deg,
              "restitution": e, "static_friction": mu, "dt": dt}
    return CaseResult(name, inputs, sim_res, ana, tol, bool(ok))


def impact_suite(quick=False):
    """All impact benchmarks (``quick``: a representative subset)."""
    out = []
    mats1 = ["glass"] if quick else ["glass", "limestone"]
    for mname in mats1:
        out.append(normal_impact_spheres(mname))
    mats2 = ["aluminium_alloy"] if quick else ["aluminium_alloy", "magnesium_alloy"]
    for mname in mats2:
        out.append(normal_impact_wall(mname))
    es = [0.2, 0.6, 1.0] if quick else [0.2, 0.4, 0.6, 0.8, 1.0]
    for mname in (["aluminium_oxide"] if quick else ["aluminium_oxide", "cast_iron"]):
        for e in es:
            out.append(restitution_wall(e, "exact", material=mname))
            out.append(restitution_wall(e, "exact", limit_force=True, material=mname))
            out.append(restitution_wall(e, "edem", limit_force=True, material=mname))
    angles = [5, 20, 45, 70, 85] if quick else [5, 10, 20, 30, 40, 50, 60, 70, 80, 85]
    for a in angles:
        out.append(oblique_impact_wall(a))
    out.append(oblique_impact_wall(20, spin=-1000.0))  # spin against the slip: sliding
    out.append(oblique_impact_wall(0, spin=3000.0))  # normal impact of a spinning sphere
    if not quick:
        out.append(oblique_impact_wall(20, spin=1000.0))  # spin with the slip: sticking
    out.append(normal_impact_spheres("glass", radius=0.010, radius2=0.005, speed=5.0))
    return out
