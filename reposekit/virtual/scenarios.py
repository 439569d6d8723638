"""Virtual angle-of-repose tests on the ``dem`` engine: cylinder lifting and the pumping plate.

Each scenario is a function that builds a :class:`dem.Simulation` from a parameter set
(:mod:`reposekit.params`; the paper's values by default, every dimension a parameter) and returns
a :class:`VirtualTest` whose :meth:`~VirtualTest.run` goes through the test's phases and returns a
:class:`HeapRun` (final state, phase times, wall time, the angle from the particles).

* :func:`cylinder_lift` (paper section 2.7): a bottomless steel cylinder (50 mm inner diameter,
  200 mm high) stands on a steel plate; a factory in its top 20 mm makes the seeds (1000 per
  second, 0.1 m/s downwards) up to the count asked (2000); they settle; the cylinder rises at
  0.05 m/s; the run ends when the heap is still. ``fill = "pack"`` instead inserts all seeds at
  once in a region, as the LIGGGHTS peer runs do.
* :func:`pumping_plate`: seeds fill a box on the plate; its side gate (the wall at
  ``x = box_length``) is pulled upwards; part of the seeds flow out and the slope left in the
  box is the measured angle (one flank, :func:`reposekit.heap.slope_angle`).
* :func:`reduced_cylinder_lift`, :func:`reduced_pumping_plate`: a few hundred equivalent
  spheres, a soft seed (G_p = 4 MPa, the bottom of the paper's range, for a 2.5x larger time
  step than at its 102 MPa centre), a narrower cylinder / smaller box; for tests and quick looks.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from reposekit.params import ParamSet, load_params, to_dem
from reposekit.virtual import deposit as _deposit
from reposekit.virtual import heap as _heap

__all__ = [
    "EQUIVALENT_RADIUS",
    "grain_diameter",
    "VirtualTest",
    "HeapRun",
    "seed_templates",
    "cylinder_lift",
    "pumping_plate",
    "REDUCED_DIMS",
    "REDUCED_PARAMS",
    "reduced_overrides",
    "reduced_params",
    "reduced_cylinder_lift",
    "reduced_pumping_plate",
    "build",
    "render_and_measure",
    "simulate",
    "summarize",
]

#: Radius of the sphere of the paper's mean seed volume (5.74 mm^3): 1.11 mm.
EQUIVALENT_RADIUS = (3.0 * 5.74e-9 / (4.0 * math.pi)) ** (1.0 / 3.0)


# --------------------------------------------------------------------------- shapes


@functools.lru_cache(maxsize=32)
def _class_fill(name: str, n_spheres: int):
    from reposekit.virtual import shapes

    mesh = shapes.seed_mesh(name)
    return shapes.equivalent_sphere(mesh) if n_spheres == 1 else shapes.fill_spheres(
        mesh, n_spheres)


def seed_templates(params: ParamSet):
    """Factory templates and weights for the shape model of ``params``.

    Returns
    -------
    templates : list
        Floats (sphere radii) or ``dem.ClumpTemplate``.
    weights : list of float
        Number fractions.
    info : dict
        What was used (names, spheres per template, volumes; with ``[shape] size_spread``
        the spread and the size factors) for the run record.
    """
    templates, weights, info = _shape_templates(params)
    if params.shape.size_spread > 0.0:
        templates, weights, info = _spread_sizes(templates, weights, info,
                                                 params.shape.size_spread)
    return templates, weights, info


def _spread_sizes(templates, weights, info, spread):
    """Each template as :data:`~reposekit.virtual.shapes.SIZE_CLASSES` equally likely sizes
    (:func:`~reposekit.virtual.shapes.size_factors`): the factory's draw of a template per
    seed, seeded by the run's seed, then draws its size too."""
    import dem
    from reposekit.virtual import shapes

    factors = shapes.size_factors(spread)
    out_t, out_w = [], []
    for t, w in zip(templates, weights, strict=True):
        for f in factors:
            out_t.append(float(t) * f if isinstance(t, float) else dem.ClumpTemplate(
                t.centers * f, t.radii * f, t.resolution, t.name))
            out_w.append(w / len(factors))
    return out_t, out_w, {**info, "size_spread": float(spread),
                          "size_factors": [float(f) for f in factors]}


def _shape_templates(params: ParamSet):
    """:func:`seed_templates` of the shape alone (every seed its shape's size)."""
    from reposekit.virtual import shapes

    sh = params.shape
    if sh.model == "sphere":
        r = EQUIVALENT_RADIUS if sh.radius is None else sh.radius
        return [float(r)], [1.0], {"model": "sphere", "radius": float(r)}
    if sh.model == "mesh":
        mesh = shapes.load_mesh(sh.mesh_path(params.base_dir), scale=sh.mesh_scale)
        fills = [shapes.equivalent_sphere(mesh) if sh.spheres_per_clump == 1 else
                 shapes.fill_spheres(mesh, sh.spheres_per_clump)]
        weights = [1.0]
    else:
        dist = shapes.table1_distribution() if sh.model == "table1" else shapes.SeedDistribution(
            (shapes.seed_class(sh.model),), np.array([1.0]))
        fills = [_class_fill(c.name, sh.spheres_per_clump) for c in dist.classes]
        weights = [float(w) for w in dist.weights]
    templates = [float(f.radii[0]) if f.n_spheres == 1 else f.to_dem() for f in fills]
    info = {"model": sh.model, "spheres_per_clump": sh.spheres_per_clump,
            "templates": [{"name": f.name, "n_spheres": f.n_spheres, "volume": f.volume,
                           "mesh_volume": f.mesh_volume, "weight": w}
                          for f, w in zip(fills, weights, strict=True)]}
    return templates, weights, info


def _bounding_radius(templates) -> float:
    return max(t if isinstance(t, float) else float(t.bounding_radius) for t in templates)


def _min_radius(templates) -> float:
    return min(t if isinstance(t, float) else float(np.min(t.radii)) for t in templates)


# --------------------------------------------------------------------------- run objects


@dataclass
class HeapRun:
    """A finished virtual test: final state and how it went.

    Attributes
    ----------
    scenario : str
    positions, radii : ndarray
        Final sphere centres (m, clump members included) and radii.
    body : ndarray of int
        Body of each sphere.
    n_bodies : int
    sim_time : float
        Simulated time (s).
    wall_time : float
        Seconds the run took.
    phases : list of dict
        ``name``, ``t_start``, ``t_end``, ``wall`` per phase.
    angle : reposekit.heap.HeapAngles
        Angle from the particles (silhouettes over 8 azimuths, or the single slope).
    info : dict
        Shape templates, seed, dt, counts.
    sim : dem.Simulation
        The simulation itself (for saving or continuing).
    """

    scenario: str
    positions: np.ndarray
    radii: np.ndarray
    body: np.ndarray
    n_bodies: int
    sim_time: float
    wall_time: float
    phases: list
    angle: object
    info: dict
    sim: object = field(repr=False, default=None)

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "n_bodies": self.n_bodies,
                "n_spheres": int(len(self.radii)), "sim_time_s": self.sim_time,
                "wall_time_s": self.wall_time, "phases": self.phases,
                "angle_particles": self.angle.to_dict(), **self.info}


@dataclass
class VirtualTest:
    """A built scenario: the simulation and the phases still to run.

    Attributes
    ----------
    name : str
    sim : dem.Simulation
    params : ParamSet
    walls : dict
        Wall ids by name (``"plate"``, ``"cylinder"``, ``"gate"``, ...).
    info : dict
    """

    name: str
    sim: object
    params: ParamSet
    walls: dict
    info: dict
    _phases: list = field(default_factory=list, repr=False)

    def run(self, progress=None) -> HeapRun:
        """Run every phase; ``progress``: True for a bar, or a callable ``(phase, t, info)``."""
        t_wall = time.perf_counter()
        phases = []
        for name, fn in self._phases:
            t0, w0 = self.sim.time, time.perf_counter()
            cb = progress
            if callable(progress):
                def cb(t, info, _n=name):
                    return progress(_n, t, info)
            fn(cb)
            phases.append({"name": name, "t_start": t0, "t_end": self.sim.time,
                           "wall": time.perf_counter() - w0})
        wall = time.perf_counter() - t_wall
        x, r = self.sim.sphere_positions(), self.sim.sphere_radii()
        angle = self.measure(x, r)
        info = dict(self.info, dt=self.sim.dt, step_count=self.sim.step_count)
        return HeapRun(self.name, x, r, self.sim.sphere_body(), self.sim.n_bodies,
                       self.sim.time, wall, phases, angle, info, self.sim)

    @property
    def grain_diameter(self) -> float:
        """Size of one seed (m): the equivalent-volume diameter, weighted by number."""
        return grain_diameter(self.info["shape"])

    def measure(self, positions, radii):
        """Angle from the particles for this scenario (see :mod:`reposekit.heap`), with the
        quality gate of :func:`reposekit.heap.angle_quality` in seed diameters."""
        d = self.grain_diameter
        if self.name == "pumping-plate":
            pp = self.params.scenario.pumping_plate
            # camera on the +y side: image u = -x; the box is -L <= u <= 0. The seeds that flow
            # out pile up on the plate in front of the gate and carry on the slope, whose toe
            # then lies outside the box: fit the whole slope, up to the catch wall, as a photo
            # of the test sees it (the box alone may never fall to the window's 20 %)
            return _heap.slope_angle(positions, radii, azimuth=90.0,
                                     u_limits=(-(pp.box_length + pp.apron), 0.0), floor_z=0.0,
                                     grain_diameter=d)
        return _heap.heap_angles(positions, radii, n_views=8, center=(0.0, 0.0), floor_z=0.0,
                                 grain_diameter=d)


def grain_diameter(shape_info: dict) -> float:
    """Equivalent-volume diameter of the seeds of a run's shape record (m; number-weighted
    mean volume), the unit of the heap's quality gate."""
    if shape_info.get("model") == "sphere":
        return 2.0 * float(shape_info["radius"])
    t = shape_info["templates"]
    w = np.array([x["weight"] for x in t], dtype=float)
    v = float(np.dot(w, [x["volume"] for x in t]) / w.sum())
    return 2.0 * (3.0 * v / (4.0 * math.pi)) ** (1.0 / 3.0)


def _run_for(sim, duration, progress, piece=0.02):
    """Run ``duration`` s; ``progress(t, info)`` is called between pieces of ``piece`` s.

    (Handing the callback to ``sim.run`` instead would split its numba chunks at every 1 %.)
    """
    # counted in whole steps: a remainder shorter than half a step would round to no step at
    # all and never end the loop
    left = int(round(duration / sim.dt))
    per = max(1, int(round(piece / sim.dt)))
    while left > 0:
        n = min(per, left)
        sim.run(n * sim.dt)
        left -= n
        if progress is not None:
            progress(sim.time, _info(sim))


def _info(sim):
    return {"step": sim.step_count, "bodies": sim.n_bodies,
            "kinetic_energy": sim.kinetic_energy()}


def _settle(sim, duration, ke_per_body, max_time, min_time=0.0, check_every=0.02):
    """Run ``duration`` s, or (None) until the mean kinetic energy per body is below the limit
    and every factory is done (at most ``max_time`` s)."""
    def go(progress):
        if duration is not None:
            _run_for(sim, duration, progress, check_every)
            return
        left = max(1, int(round(max_time / sim.dt)))  # whole steps, as in _run_for
        per = max(1, int(round(check_every / sim.dt)))
        start = sim.time
        while left > 0:
            n = min(per, left)
            sim.run(n * sim.dt)
            left -= n
            info = _info(sim)
            if progress is not None:
                progress(sim.time, info)
            done = all(f.inserted >= f.count for f in sim.factories)
            if done and sim.time - start >= min_time and \
                    info["kinetic_energy"] < ke_per_body * max(sim.n_bodies, 1):
                break
    return go


def _setup(params, name, seed, dims):
    """The parameter set of scenario ``name`` with ``dims`` applied, its dimensions, the random
    seed and the seed templates: ``(params, dims, seed, templates, weights, shape_info)``."""
    section = name.replace("-", "_")
    p = params if isinstance(params, ParamSet) else load_params(params)
    if dims:
        p = p.replace(section, **dims)
    p = p.replace("scenario", name=name)
    seed = p.run.random_seed if seed is None else int(seed)
    return (p, getattr(p.scenario, section), seed, *seed_templates(p))


def _fill_phase(sim, fill_time, s):
    """Phase: make the seeds for ``fill_time`` s, then settle for ``s.settle_time`` s or (None)
    until still."""
    def go(progress):
        if s.settle_time is not None:
            _run_for(sim, fill_time + s.settle_time, progress)
        else:
            _run_for(sim, fill_time, progress)
            _settle(sim, None, s.ke_threshold, s.max_time)(progress)
    return go


def _move_phase(sim, wall, speed, distance):
    """Phase: move ``wall`` upwards at ``speed`` by ``distance``, starting now."""
    def go(progress):
        import dem

        t0 = sim.time
        duration = distance / speed
        sim.set_wall_motion(wall, dem.LinearMotion((0.0, 0.0, speed), start=t0,
                                                   stop=t0 + duration))
        _run_for(sim, duration, progress)
    return go


def _simulation(params: ParamSet, seed: int, domain, templates):
    import dem

    kw = to_dem(params)
    threads = params.run.threads
    return dem.Simulation(kw["materials"], kw["interactions"], model=kw["model"],
                          gravity=kw["gravity"], dt=kw["dt"], dt_fraction=kw["dt_fraction"],
                          domain=domain, seed=seed, threads=threads)


# --------------------------------------------------------------------------- cylinder lift


def cylinder_lift(params: ParamSet | str | None = None, *, seed: int | None = None,
                  **dims) -> VirtualTest:
    """Build the cylinder-lifting test (paper section 2.7).

    Parameters
    ----------
    params : ParamSet, path or None
        Parameter set (None: the defaults, i.e. the paper's centre values and dimensions).
    seed : int, optional
        Random seed of the factory and orientations (default ``params.run.random_seed``).
    **dims
        Overrides of :class:`reposekit.params.CylinderLift` fields, e.g. ``count=500``,
        ``inner_diameter=0.03``, ``lift_speed=0.02``.

    Returns
    -------
    VirtualTest
        Call ``.run()`` for the :class:`HeapRun`.
    """
    import dem

    p, s, seed, templates, weights, shape_info = _setup(params, "cylinder-lift", seed, dims)
    R = s.inner_diameter / 2.0
    b = _bounding_radius(templates)
    if b >= R / 2:
        raise ValueError(f"seeds of bounding radius {b * 1e3:.2f} mm do not fit a cylinder of "
                         f"inner radius {R * 1e3:.1f} mm")
    reach = R + s.count ** (1 / 3) * 4 * b + s.lift_distance  # generous: the heap spreads
    domain = ((-reach, -reach, -0.01), (reach, reach, s.height + s.lift_distance + 0.01))
    sim = _simulation(p, seed, domain, templates)
    plate = sim.add_wall(dem.Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)), material="steel")
    tube = sim.add_wall(dem.CylinderShell((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), R, s.height,
                                          inside=True), material="steel")
    if s.fill == "factory":
        region = dem.CylinderRegion((0.0, 0.0), R - 0.2 * b, s.height - s.factory_depth,
                                    s.height)
        rate, vel = s.rate, (0.0, 0.0, -s.insert_speed)
    else:
        rf = R - b if s.fill_radius is None else s.fill_radius
        z0, z1 = (2 * b, s.height - b) if s.fill_z is None else s.fill_z
        region = dem.CylinderRegion((0.0, 0.0), rf, z0, z1)
        rate, vel = None, (0.0, 0.0, 0.0)
    sim.add_factory(dem.Factory(region=region, rate=rate, count=s.count, velocity=vel,
                                templates=templates, weights=weights, material="seed",
                                seed=seed))
    fill_time = 0.0 if rate is None else s.count / rate
    ke = s.ke_threshold

    fill = _fill_phase(sim, fill_time, s)  # paper: 2 s of production, then settling
    lift = _move_phase(sim, tube, s.lift_speed, s.lift_distance)

    vt = VirtualTest("cylinder-lift", sim, p, {"plate": plate, "cylinder": tube},
                     {"seed": seed, "shape": shape_info, "count": s.count,
                      "min_radius": _min_radius(templates)})
    vt._phases = [("fill", fill), ("lift", lift),
                  ("settle", _settle(sim, s.final_settle, ke, s.max_time))]
    return vt


# --------------------------------------------------------------------------- pumping plate


def pumping_plate(params: ParamSet | str | None = None, *, seed: int | None = None,
                  **dims) -> VirtualTest:
    """Build the pumping-plate (slip stacking) test.

    The box spans ``0 <= x <= box_length``, ``|y| <= box_width / 2`` on the steel plate
    (``z = 0``); its back wall is at ``x = 0``, the gate at ``x = box_length``. A factory over
    the box fills it; once the seeds are still the gate rises at ``gate_speed`` by
    ``gate_lift``; seeds flow out onto the plate (a catch wall at ``box_length + apron`` keeps
    them in the domain) and the run ends when the rest is still. The seeds that flowed out pile
    up in front of the gate and carry on the slope left in the box, so the angle is fitted on
    the whole single slope, from the back wall to its toe (as a photo of the test reads it).

    Parameters
    ----------
    params : ParamSet, path or None
    seed : int, optional
    **dims
        Overrides of :class:`reposekit.params.PumpingPlate` fields.

    Returns
    -------
    VirtualTest
    """
    import dem

    p, s, seed, templates, weights, shape_info = _setup(params, "pumping-plate", seed, dims)
    b = _bounding_radius(templates)
    L, W, H = s.box_length, s.box_width, s.box_height
    if 2 * b >= min(L, W) / 2:
        raise ValueError(f"seeds of bounding radius {b * 1e3:.2f} mm are too large for a "
                         f"{L * 1e3:.0f} x {W * 1e3:.0f} mm box")
    lift = H if s.gate_lift is None else s.gate_lift
    spread = W / 2 + s.apron
    domain = ((-0.01, -spread, -0.01), (L + s.apron + 0.01, spread, H + lift + 0.01))
    sim = _simulation(p, seed, domain, templates)
    ex, ey, ez = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    walls = {
        "plate": sim.add_wall(dem.Plane((0.0, 0.0, 0.0), ez), material="steel"),
        "back": sim.add_wall(dem.Plate((0.0, 0.0, H / 2), ey, ez, W / 2, H / 2),
                             material="steel"),
        "side_left": sim.add_wall(dem.Plate((L / 2, -W / 2, H / 2), ex, ez, L / 2, H / 2),
                                  material="steel"),
        "side_right": sim.add_wall(dem.Plate((L / 2, W / 2, H / 2), ex, ez, L / 2, H / 2),
                                   material="steel"),
        "gate": sim.add_wall(dem.Plate((L, 0.0, H / 2), ey, ez, W / 2, H / 2),
                             material="steel"),
        "catch": sim.add_wall(dem.Plate((L + s.apron, 0.0, H / 2), ey, ez, spread, H / 2),
                              material="steel"),
    }
    region = dem.BoxRegion((0.2 * b, -W / 2 + 0.2 * b, 0.5 * H), (L - 0.2 * b, W / 2 - 0.2 * b,
                                                                  H - 0.2 * b))
    sim.add_factory(dem.Factory(region=region, rate=s.rate, count=s.count,
                                velocity=(0.0, 0.0, -s.insert_speed), templates=templates,
                                weights=weights, material="seed", seed=seed))
    fill_time = s.count / s.rate
    ke = s.ke_threshold

    fill = _fill_phase(sim, fill_time, s)
    open_gate = _move_phase(sim, walls["gate"], s.gate_speed, lift)

    vt = VirtualTest("pumping-plate", sim, p, walls,
                     {"seed": seed, "shape": shape_info, "count": s.count,
                      "min_radius": _min_radius(templates)})
    vt._phases = [("fill", fill), ("gate", open_gate),
                  ("settle", _settle(sim, s.final_settle, ke, s.max_time))]
    return vt


# --------------------------------------------------------------------------- reduced


#: The reduced tests' dimensions (soft seeds, few of them, a small cylinder or box). Each
#: applies unless the parameter file sets that key (:attr:`ParamSet.explicit`).
REDUCED_DIMS = {
    "cylinder-lift": dict(inner_diameter=0.016, height=0.04, count=300, fill="pack",
                          fill_radius=None, fill_z=(0.0025, 0.038), settle_time=None,
                          lift_speed=0.1, lift_distance=0.02, final_settle=None, max_time=1.0),
    # (a box 24 mm, 11 sphere diameters wide: at the paper's optimum a 12 mm box left a slope on
    # one random seed of three, 24, 36 and 48 mm on every one, at 31.9, 32.2 and 33.4 deg;
    # docs/validation.md)
    "pumping-plate": dict(box_length=0.04, box_width=0.024, box_height=0.04, count=1200,
                          rate=6000.0, settle_time=None, gate_speed=0.1, gate_lift=0.03,
                          apron=0.05, final_settle=None, max_time=1.0),
}
#: The reduced tests' material and time step: a soft seed, the automatic step.
REDUCED_PARAMS = {"parameters.G_p": 4e6, "model.dt": None}


def _reduced_settings(scenario: str) -> dict:
    section = scenario.replace("-", "_")
    return {**REDUCED_PARAMS, **{f"scenario.{section}.{k}": v
                                 for k, v in REDUCED_DIMS[scenario].items()}}


def _current(params: ParamSet, key: str):
    obj = params
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def reduced_overrides(params: ParamSet | str | None = None, scenario: str | None = None,
                      *, keep=()) -> dict:
    """What the reduced test changes in ``params``: ``{"section.key": {"from": v, "to": w}}``.

    Keys the parameter file sets (:attr:`reposekit.params.ParamSet.explicit`) and those in
    ``keep`` (e.g. ``"scenario.cylinder_lift.count"`` given on the command line) are left as
    they are and not listed; nor are keys whose value is already the reduced one.
    """
    p = params if isinstance(params, ParamSet) else load_params(params)
    name = p.scenario.name if scenario is None else scenario
    out = {}
    for key, value in _reduced_settings(name).items():
        if key in p.explicit or key in keep:
            continue
        now = _current(p, key)
        if now != value:
            out[key] = {"from": now, "to": value}
    return out


def reduced_params(params: ParamSet | str | None = None, *, G_p: float = 4e6) -> ParamSet:
    """The parameter set with a soft seed (``G_p``, default 4 MPa) and an automatic time step,
    unless the parameter file sets ``G_p`` or ``dt`` itself (that value wins).

    Softer seeds allow a larger stable step (the Rayleigh step grows as ``G^-1/2``); the angle of
    repose depends little on the modulus (its main effect in the paper's equation (5) is not
    significant).
    """
    p = params if isinstance(params, ParamSet) else load_params(params)
    if "parameters.G_p" not in p.explicit:
        p = p.with_factors(G_p=G_p)
    if "model.dt" not in p.explicit:
        p = p.replace("model", dt=None)
    return p


def _reduced_dims(p: ParamSet, scenario: str, dims: dict) -> dict:
    """The reduced dimensions the file does not set, then ``dims`` on top."""
    section = scenario.replace("-", "_")
    base = {k: v for k, v in REDUCED_DIMS[scenario].items()
            if f"scenario.{section}.{k}" not in p.explicit}
    return {**base, **dims}


def reduced_cylinder_lift(params: ParamSet | str | None = None, *, seed: int | None = None,
                          **dims) -> VirtualTest:
    """A small cylinder-lift heap: 300 equivalent spheres in a 16 mm cylinder, G_p = 4 MPa.

    All seeds are packed in at once and settle until still, the cylinder is
    lifted 20 mm at 0.1 m/s and the heap settles until still (about 0.7 s simulated in all).
    ``dims`` override any of these; so does every key the parameter file sets
    (:data:`REDUCED_DIMS`, :data:`REDUCED_PARAMS`; see :func:`reduced_overrides`).
    """
    p = reduced_params(params)
    return cylinder_lift(p, seed=seed, **_reduced_dims(p, "cylinder-lift", dims))


def reduced_pumping_plate(params: ParamSet | str | None = None, *, seed: int | None = None,
                          **dims) -> VirtualTest:
    """A small pumping-plate box: 1200 equivalent spheres, 40 x 24 x 40 mm box, G_p = 4 MPa
    (keys the parameter file sets win, as in :func:`reduced_cylinder_lift`)."""
    p = reduced_params(params)
    return pumping_plate(p, seed=seed, **_reduced_dims(p, "pumping-plate", dims))


def build(params: ParamSet | str | None = None, *, seed: int | None = None,
          reduced: bool = False, **dims) -> VirtualTest:
    """The scenario named in ``params`` (``[scenario] name``), full size or reduced;
    ``dims`` override the scenario's dimensions (e.g. ``count``)."""
    p = params if isinstance(params, ParamSet) else load_params(params)
    if p.scenario.name == "pumping-plate":
        return (reduced_pumping_plate if reduced else pumping_plate)(p, seed=seed, **dims)
    return (reduced_cylinder_lift if reduced else cylinder_lift)(p, seed=seed, **dims)


# --------------------------------------------------------------------------- run records


def deposit_of(vt: VirtualTest, run: HeapRun) -> dict:
    """How far the seeds ran out (m): the heap's base radius after a cylinder lift; after a
    pumping plate (or a column collapse) the deposit's front, run-out beyond the gate, height
    at the back wall and toe and top angles (:mod:`reposekit.deposit`)."""
    d = vt.grain_diameter
    if vt.name == "pumping-plate":
        return _deposit.column_deposit(run.positions, run.radii, grain_diameter=d,
                                       box_length=vt.params.scenario.pumping_plate.box_length
                                       ).to_dict()
    return {"runout": _deposit.heap_runout(run.positions, run.radii, d)}


def render_and_measure(positions, radii, body=None, *, scenario: str = "cylinder-lift",
                       azimuth: float | None = None, **render_kw):
    """Render a final state from the side and measure the image like a photo.

    Parameters
    ----------
    positions, radii, body : arrays
        Spheres of the final state.
    scenario : {"cylinder-lift", "pumping-plate"}
        Chooses the default view (azimuth 0, or 90 looking through the box's side wall) and
        the flanks measured (both, or the single slope).
    azimuth : float, optional
    **render_kw
        Passed to :func:`reposekit.render.render_heap`.

    Returns
    -------
    render : reposekit.render.Render
    result : dict
        ``ok``, ``left_deg``, ``right_deg``, ``mean_deg``, ``error``, ``warnings`` of
        :func:`reposekit.imaging.measure`, plus the view.
    """
    from reposekit.virtual import render as _render

    az = (90.0 if scenario == "pumping-plate" else 0.0) if azimuth is None else float(azimuth)
    rend = _render.render_heap(positions, radii, body, azimuth=az, floor_z=0.0, **render_kw)
    out = {"azimuth_deg": az, "scale_m_per_px": rend.scale, "floor_row": rend.floor_row}
    try:
        from reposekit.imaging import measure
    except ImportError as exc:  # the image pipeline is optional for a run record
        out.update(ok=False, error=f"reposekit.imaging unavailable ({exc})")
        return rend, out
    m = measure(rend.image, scale=rend.scale * 1e3)
    out.update(ok=bool(m.ok), left_deg=m.left_deg, right_deg=m.right_deg, mean_deg=m.mean_deg,
               error=m.error, warnings=list(m.warnings))
    return rend, out


def _view_angle(vt, run, az):
    """Gated angle from the particles seen from one azimuth (both flanks, or the single
    slope); None where the gate refuses it."""
    if vt.name == "pumping-plate":
        return run.angle.angle_deg
    return _heap.heap_angles(run.positions, run.radii, azimuths=[az], center=(0.0, 0.0),
                             floor_z=0.0, grain_diameter=vt.grain_diameter).angle_deg


def _angle_verdict(angle, renders, limits=None) -> dict:
    """The run record's angle fields: the gated particle angle, and its comparison with the
    render readings of the same views (:data:`reposekit.heap.HEAP_LIMITS`)."""
    lim = {**_heap.HEAP_LIMITS, **(limits or {})}
    pairs = [(v["mean_deg"], v["angle_particles_deg"]) for v in renders
             if v.get("mean_deg") is not None and v.get("angle_particles_deg") is not None]
    rend = float(np.mean([p[0] for p in pairs])) if pairs else None
    same = float(np.mean([p[1] for p in pairs])) if pairs else None
    warnings = list(angle.angle_warnings)
    disagrees = False
    if pairs and abs(rend - same) > lim["max_render_diff_deg"]:
        disagrees = True
        warnings.append(f"the renders read {rend:.2f} deg, the particles of the same views "
                        f"{same:.2f} deg: they differ by more than "
                        f"{lim['max_render_diff_deg']:g} deg")
    elif angle.angle_ok and not pairs:
        reasons = sorted({str(v.get("error")) for v in renders if v.get("mean_deg") is None})
        warnings.append("no render view could be measured, the particle angle is not "
                        f"cross-checked ({'; '.join(reasons)})")
    measured = [v["mean_deg"] for v in renders if v.get("mean_deg") is not None]
    return {
        "angle_ok": bool(angle.angle_ok), "angle_error": angle.angle_error,
        "angle_warnings": warnings,
        "angle_particles_deg": angle.angle_deg, "angle_particles_std_deg": angle.angle_std_deg,
        "angle_particles_raw_deg": angle.mean, "angle_particles_raw_std_deg": angle.std,
        "angle_render_deg": float(np.mean(measured)) if measured else None,
        "angle_render_same_views_deg": rend, "angle_particles_same_views_deg": same,
        "angle_render_disagrees": disagrees,
    }


def summarize(records: list[dict]) -> dict:
    """``summary.json`` of a set of run records: mean +- sd over the repeats with an angle
    (``angle_ok``), and which ones have none."""
    ok = [r for r in records if r["angle_ok"]]
    angles = np.array([r["angle_particles_deg"] for r in ok], dtype=float)
    rend = np.array([r["angle_render_deg"] for r in ok if r["angle_render_deg"] is not None],
                    dtype=float)
    return {
        "scenario": records[0]["scenario"], "repeats": len(records),
        "reduced": records[0]["reduced"],
        "n_ok": len(ok), "n_failed": len(records) - len(ok),
        "failed": [{"seed_index": r["seed_index"], "angle_error": r["angle_error"]}
                   for r in records if not r["angle_ok"]],
        "n_render_disagrees": sum(bool(r.get("angle_render_disagrees")) for r in records),
        "angle_particles_mean_deg": float(angles.mean()) if angles.size else None,
        "angle_particles_std_deg": float(angles.std(ddof=1)) if angles.size > 1 else None,
        "angle_render_mean_deg": float(rend.mean()) if rend.size else None,
        "angle_render_std_deg": float(rend.std(ddof=1)) if rend.size > 1 else None,
        "wall_time_s": float(sum(r["wall_time_s"] for r in records)),
        "runs": [f"seed_{r['seed_index']:03d}/result.json" for r in records],
    }


def simulate(scenario: str | None = None, params: ParamSet | str | None = None, *,
             count: int | None = None, repeats: int | None = None, out_dir=None,
             reduced: bool = False,
             progress=None, overwrite: bool = False,
             render_views=(0.0, 45.0, 90.0, 135.0)) -> list[dict]:
    """Run a virtual test for one or more random seeds and write one record per repeat.

    For seed ``i`` (random seed ``params.run.random_seed + i``) the folder
    ``out_dir/seed_<i>`` receives ``state.npz`` + ``state.json`` (the final ``dem`` state),
    ``heap.png`` (a side-view render; cylinder lift: also ``heap_az045.png`` ... for the other
    views) and ``result.json``: the angle from the particles (8 azimuths), the angle measured by
    :func:`reposekit.imaging.measure` on the renders (mean over ``render_views``) beside the
    particle angle of the same views, the LIGGGHTS ``analyze_heap.py`` angles, the parameters,
    versions and wall time. ``out_dir/summary.json`` gathers them (:func:`summarize`).

    The particle angle passes the quality gate of :func:`reposekit.heap.angle_quality`:
    ``angle_ok`` False (with ``angle_error``) when the grains left no heap, and then
    ``angle_particles_deg`` is None (the raw number stays in ``angle_particles_raw_deg``).
    Render and particle readings of the same views that differ by more than
    ``HEAP_LIMITS["max_render_diff_deg"]`` set ``angle_render_disagrees`` and a warning in
    ``angle_warnings``.

    Parameters
    ----------
    scenario : {"cylinder-lift", "pumping-plate"}, optional
        Overrides ``[scenario] name`` of the parameter file.
    params : ParamSet, path or None
    count : int, optional
        Number of seeds (particles) in the test; overrides the scenario's ``count``.
    repeats : int, optional
        Number of replicate runs, random seeds ``random_seed + i`` (default
        ``params.run.repeats``).
    out_dir : path-like
    reduced : bool
        Use :func:`reduced_cylinder_lift` / :func:`reduced_pumping_plate`; what they change
        (keys the file does not set) is recorded as ``reduced_overrides``
        (:func:`reduced_overrides`).
    progress : callable, optional
        ``progress(seed_index, phase, t, info)``; after the run, phase ``"render"`` (info
        ``{"views": n}``) while the views are rendered and measured.
    overwrite : bool
        Replace existing result files.
    render_views : sequence of float
        Azimuths rendered and measured for the cylinder lift (the pumping plate is seen from
        the side, azimuth 90).

    Returns
    -------
    list of dict
        The ``result.json`` contents.
    """
    from pathlib import Path

    from reposekit.io import atomic_write_json, refuse_overwrite, versions

    p = params if isinstance(params, ParamSet) else load_params(params)
    if scenario is not None:
        p = p.replace("scenario", name=scenario)
    n = p.run.repeats if repeats is None else int(repeats)
    if n < 1:
        raise ValueError(f"repeats must be >= 1, got {n}")
    if out_dir is None:
        raise ValueError("out_dir is required")
    out = Path(out_dir)
    for i in range(n):  # refuse before any work is done, not after the first repeat
        refuse_overwrite(out / f"seed_{i:03d}" / "result.json", overwrite)
    section = p.scenario.name.replace("-", "_")
    overrides = reduced_overrides(
        p, keep=() if count is None else (f"scenario.{section}.count",)) if reduced else {}
    records = []
    for i in range(n):
        seed = p.run.random_seed + i
        folder = out / f"seed_{i:03d}"
        vt = build(p, seed=seed, reduced=reduced,
                   **({} if count is None else {"count": int(count)}))
        cb = None if progress is None else (lambda ph, t, info, _i=i: progress(_i, ph, t, info))
        run = vt.run(progress=cb)
        folder.mkdir(parents=True, exist_ok=True)
        vt.sim.save(folder / "state")
        views = [90.0] if vt.name == "pumping-plate" else list(render_views)
        if progress is not None:  # rendering takes seconds: say so rather than go quiet
            progress(i, "render", run.sim_time, {"views": len(views)})
        renders = []
        for k, az in enumerate(views):
            rend, img = render_and_measure(run.positions, run.radii, run.body,
                                           scenario=vt.name, azimuth=az)
            rend.save(folder / ("heap.png" if k == 0 else f"heap_az{az:03.0f}.png"))
            img["angle_particles_deg"] = _view_angle(vt, run, az)
            renders.append(img)
        rec = {
            "scenario": vt.name, "reduced": reduced, "reduced_overrides": overrides,
            "seed": seed, "seed_index": i,
            **_angle_verdict(run.angle, renders),
            **run.to_dict(),
            "angle_render": renders,
            "parameters": vt.params.to_dict(), "params_file": p.source,
            "state": "state.npz", "render": "heap.png", "versions": versions(),
        }
        if vt.name == "cylinder-lift":
            rec["angle_liggghts_method"] = _heap.liggghts_angles(run.positions,
                                                                 run.radii).to_dict()
        rec["deposit"] = deposit_of(vt, run)
        atomic_write_json(folder / "result.json", rec)
        records.append(rec)
    atomic_write_json(out / "summary.json", summarize(records))
    return records
