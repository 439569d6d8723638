"""Heap angles from particles: silhouettes, single slope, the LIGGGHTS analyze_heap method."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import binom

from reposekit import heap, scenarios


def cone_heap(angle_deg, *, R=0.025, r=0.0011, seed=0, density=2.0, fill=0, jitter=0.0):
    """Spheres whose centres lie on the cone z = (R - rho) tan(angle) + r (plus interior ones).

    The silhouette of such a heap is the cone offset by r: the same angle.
    """
    rng = np.random.default_rng(seed)
    t = math.tan(math.radians(angle_deg))
    n = int(density * R * R / (r * r * math.cos(math.radians(angle_deg))))
    rho = R * np.sqrt(rng.random(n))
    phi = 2 * math.pi * rng.random(n)
    z = (R - rho) * t + r + jitter * r * rng.standard_normal(n)
    pts = np.c_[rho * np.cos(phi), rho * np.sin(phi), z]
    if fill:
        rho2 = R * np.sqrt(rng.random(fill))
        phi2 = 2 * math.pi * rng.random(fill)
        z2 = r + rng.random(fill) * np.maximum((R - rho2) * t - r, 0)
        pts = np.vstack([pts, np.c_[rho2 * np.cos(phi2), rho2 * np.sin(phi2), z2]])
    return pts, np.full(len(pts), r)


def write_dump(path, c, r):
    with open(path, "w") as f:
        f.write(f"ITEM: TIMESTEP\n500000\nITEM: NUMBER OF ATOMS\n{len(c)}\n"
                "ITEM: BOX BOUNDS ff ff ff\n-0.08 0.08\n-0.08 0.08\n-0.002 0.11\n"
                "ITEM: ATOMS id type radius x y z\n")
        for i, (p, rr) in enumerate(zip(c, r, strict=True)):
            f.write(f"{i + 1} 1 {rr:.9g} {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}\n")


@pytest.mark.parametrize("angle", [18.0, 27.5, 38.0])
def test_cone_angle_recovered_from_silhouettes(angle):
    c, r = cone_heap(angle, seed=int(angle), fill=400)
    a = heap.heap_angles(c, r)
    assert a.valid.sum() == 16
    assert a.mean == pytest.approx(angle, abs=0.3)
    assert a.std < 0.6
    assert a.height == pytest.approx(0.025 * math.tan(math.radians(angle)) + 2 * 0.0011, rel=0.05)
    d = a.to_dict()
    assert d["n_flanks"] == 16 and len(d["flanks"]) == 16
    assert "mean" in a.summary()


def test_heap_angles_follow_the_window_and_floor():
    c, r = cone_heap(30.0, seed=5)
    lifted = c + [0.01, -0.02, 0.5]  # anywhere in space, floor found from the lowest sphere
    a = heap.heap_angles(lifted, r, n_views=3, window=(0.3, 0.7))
    assert len(a.angles) == 6
    assert a.floor_z == pytest.approx(0.5, abs=1e-3)
    assert a.mean == pytest.approx(30.0, abs=0.4)


def test_asymmetric_heap_left_and_right():
    # left flank 25 deg, right flank 35 deg (seen from azimuth 0: image right is +y)
    rng = np.random.default_rng(2)
    r = 0.001
    y = rng.uniform(-0.04, 0.03, 6000)
    x = rng.uniform(-0.004, 0.004, y.size)
    top = np.where(y < 0, 0.02 + y * math.tan(math.radians(25)),
                   0.02 - y * math.tan(math.radians(35)))
    keep = top > 0
    c = np.c_[x[keep], y[keep], top[keep] + r]
    a = heap.heap_angles(c, np.full(len(c), r), azimuths=[0.0])
    left, right = a.angles
    assert a.sides.tolist() == ["left", "right"]
    assert left == pytest.approx(25.0, abs=0.3)
    assert right == pytest.approx(35.0, abs=0.3)


def test_single_sphere_silhouette_is_a_semicircle():
    r = 0.002
    u, h = heap.silhouette_profile([[0.0, 0.0, r]], [r], azimuth=0.0, center=(0, 0), step=r / 50)
    ok = np.isfinite(h)
    assert h[ok] == pytest.approx(r + np.sqrt(np.clip(r * r - u[ok] ** 2, 0, None)), abs=1e-12)
    assert np.nanmax(h) == pytest.approx(2 * r, rel=1e-3)


def test_single_slope_of_a_box_deposit():
    # what the pumping plate leaves: flat at the back wall (x < 0.01) then a 31 deg slope to +x;
    # some seeds that flowed out lie on the plate beyond the gate at x = 0.06
    rng = np.random.default_rng(4)
    r = 0.001
    x = rng.uniform(0.0, 0.06, 5000)
    y = rng.uniform(-0.01, 0.01, x.size)
    top = np.minimum(0.035, 0.035 - (x - 0.01) * math.tan(math.radians(31)))
    keep = top > 0.002
    c = np.c_[x[keep], y[keep], top[keep] + r]
    out = np.c_[rng.uniform(0.065, 0.1, 300), rng.uniform(-0.02, 0.02, 300), np.full(300, r)]
    allc = np.vstack([c, out])
    rr = np.full(len(allc), r)
    a = heap.slope_angle(allc, rr, azimuth=90.0, u_limits=(-0.06, 0.0))
    assert len(a.angles) == 1
    assert a.angles[0] == pytest.approx(31.0, abs=0.3)
    # from the other side the slope falls to the image's right instead
    b = heap.slope_angle(allc, rr, azimuth=-90.0, u_limits=(0.0, 0.06))
    assert b.sides[0] != a.sides[0]
    assert b.angles[0] == pytest.approx(31.0, abs=0.3)


def test_fit_flank_rejects_bad_window():
    with pytest.raises(ValueError, match="window"):
        heap.fit_flank(np.arange(10.0), np.arange(10.0), "left", window=(0.8, 0.2))
    with pytest.raises(ValueError, match="side"):
        heap.fit_flank(np.arange(10.0), np.arange(10.0), "up")


def test_liggghts_method_on_a_cone():
    # dense, so that every 1 mm bin of every sector holds a sphere near the surface
    c, r = cone_heap(27.5, seed=3, density=10.0)
    L = heap.liggghts_angles(c, r)
    assert L.silhouette.shape == (8,) and L.sectors.shape == (8,)
    assert L.silhouette_mean == pytest.approx(27.5, abs=0.6)
    assert L.sector_mean == pytest.approx(27.5, abs=0.6)
    assert L.pooled == pytest.approx(27.5, abs=0.6)
    assert "silhouette" in L.summary()


def test_liggghts_reimplementation_matches_analyze_heap_script(shared_dir, tmp_path):
    script = shared_dir / "peers" / "liggghts" / "analyze_heap.py"
    if not script.is_file():
        pytest.skip(f"{script} is absent")
    c, r = cone_heap(24.0, seed=11, jitter=0.4, fill=500)
    dump = tmp_path / "heap_final.dump"
    write_dump(dump, c, r)
    out = subprocess.run([sys.executable, str(script), str(dump)], capture_output=True,
                         text=True, check=True, timeout=120).stdout

    def grab(label):
        m = re.search(label + r".*?mean=([-\d.]+) deg\s+std=([-\d.]+)", out)
        return float(m.group(1)), float(m.group(2))

    L = heap.measure_liggghts_dump(dump)
    assert (L.silhouette_mean, L.silhouette_std) == pytest.approx(grab("silhouette angles"),
                                                                  abs=0.006)
    assert (L.sector_mean, L.sector_std) == pytest.approx(grab("sector angles"), abs=0.006)
    pooled = float(re.search(r"pooled profile: .*angle=([-\d.]+)", out).group(1))
    assert L.pooled == pytest.approx(pooled, abs=0.006)
    cone = float(re.search(r"cone estimate.*-> ([-\d.]+) deg", out).group(1))
    assert L.cone == pytest.approx(cone, abs=0.006)


README_ANGLES = {"np1_epsd2": 17.3, "np2_epsd2": 17.0, "np1_cdt": 15.3,
                 "np1_epsd2_mur030": 27.7}


def test_liggghts_peer_dumps_give_the_readme_angles(shared_dir):
    folder = shared_dir / "peers" / "liggghts"
    dumps = sorted(folder.glob("*_final.dump"))
    if not dumps:
        pytest.skip(f"no *_final.dump files in {folder} (the README lists them, the folder "
                    "holds only the logs)")
    checked = 0
    for p in dumps:
        tag = p.name.replace("_final.dump", "")
        if tag in README_ANGLES:
            L = heap.measure_liggghts_dump(p)
            assert L.silhouette_mean == pytest.approx(README_ANGLES[tag], abs=0.051), tag
            checked += 1
    assert checked, f"none of {[p.name for p in dumps]} is a run the README lists"


def test_read_liggghts_dump_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.dump"):
        heap.read_liggghts_dump(tmp_path / "missing.dump")
    p = tmp_path / "log.dump"
    p.write_text("LIGGGHTS (Version 3.8)\nnot a dump\n")
    with pytest.raises(ValueError, match="log.dump.*ITEM: ATOMS"):
        heap.read_liggghts_dump(p)
    q = tmp_path / "nocols.dump"
    q.write_text("ITEM: TIMESTEP\n1\nITEM: ATOMS id type x y z\n1 1 0 0 0\n")
    with pytest.raises(ValueError, match="radius"):
        heap.read_liggghts_dump(q)


# The reduced heap at 600 seeds in a 22 mm tube (the count and the tube scaled together from
# the reduced 300 in 16 mm): its angle moves by a few degrees between random seeds, a 300-seed
# heap's by about 5. Reference over the random seeds 0-4 (and the two friction variants on
# seeds 0-1), from
#   python benchmarks/heap_seeds.py --count 600 --tube 0.022 --seeds 0-4
#   python benchmarks/heap_seeds.py --count 600 --tube 0.022 --seeds 0-1 --factor mu_s_pp=0.2
#   python benchmarks/heap_seeds.py --count 600 --tube 0.022 --seeds 0-1 --factor mu_r_pp=0.1
HEAP = dict(count=600, inner_diameter=0.022)
HEAP_SEEDS = (0, 1)
# seeds 0-4: 41.9, 45.3, 44.7, 42.2, 41.0 deg from the particles
REF_ANGLE, REF_SD = 43.02, 1.84  # their mean and sd (deg)
# mu_s_pp 0.2: 22.6, 26.1; mu_r_pp 0.1: 27.7, 25.8 (seeds 0, 1)
REF_LOW_MU_S, REF_LOW_MU_R = 24.37, 26.74


@pytest.fixture(scope="module")
def heaps():
    """The 600-seed reduced cylinder-lift heap from two random fills, simulated once."""
    return [scenarios.reduced_cylinder_lift(seed=s, **HEAP).run() for s in HEAP_SEEDS]


@pytest.mark.slow
def test_reduced_cylinder_lift_heap_forms_at_the_reference_angle(heaps):
    for run in heaps:
        assert run.n_bodies == 600
        x, r = run.positions, run.radii
        # a heap on the plate: nothing below it, nothing left up in the lifted cylinder
        assert (x[:, 2] - r).min() > -0.05 * r.min()
        assert x[:, 2].max() < 0.03
        assert np.hypot(x[:, 0], x[:, 1]).max() > 0.011  # spread beyond the 11 mm tube radius
        assert run.angle.valid.sum() == 16
        assert run.angle.height > 5 * 2 * r.mean()
        assert [p["name"] for p in run.phases] == ["fill", "lift", "settle"]
    # the mean of the random fills against the reference: within 3 standard errors
    mean = np.mean([run.angle.mean for run in heaps])
    assert mean == pytest.approx(REF_ANGLE, abs=3 * REF_SD / math.sqrt(len(heaps)))


@pytest.mark.slow
def test_render_of_the_heap_matches_the_particles(heaps):
    from reposekit.imaging import measure
    from reposekit.render import render_heap

    pooled_img, pooled_part = [], []
    for run in heaps:
        img, part = [], []
        for az in np.arange(8) * 22.5:
            out = render_heap(run.positions, run.radii, run.body, azimuth=az, floor_z=0.0,
                              width=800, height=560)
            m = measure(out.image)
            p = heap_angles_at(run, az)
            for side in ("left", "right"):
                got = getattr(m, f"{side}_deg")
                if got is not None:
                    img.append(got)
                    part.append(p[side])
        # the render reads (nearly) every flank; each heap's mean within 1 deg of the
        # particles' on the same flanks (seeds 0-4: -0.56, -0.12, -0.63, +0.48, +0.08 deg)
        assert len(img) >= 14
        assert np.mean(img) == pytest.approx(np.mean(part), abs=1.0)
        pooled_img += img
        pooled_part += part
    # flank by flank the render follows the particles: of the 78 flanks of seeds 0-4, 86 % read
    # within 3 deg (a rough heap has a few 5-10 deg off); that rate, with a binomial margin
    within = int(np.sum(np.abs(np.subtract(pooled_img, pooled_part)) <= 3.0))
    assert within >= binom.ppf(0.0005, len(pooled_img), 0.86)


def heap_angles_at(run, az):
    a = heap.heap_angles(run.positions, run.radii, azimuths=[az], center=(0.0, 0.0),
                         floor_z=0.0)
    return dict(zip(a.sides.tolist(), a.angles.tolist(), strict=True))


@pytest.mark.slow
def test_heap_angle_grows_with_seed_seed_friction(heaps):
    # the signs of the paper's two largest main effects (equation 5: +1.01 mu_s_pp, +1.02
    # mu_r_pp): lowering either friction from the centre value (0.4, 0.5) gives a flatter heap,
    # by more than the seed-to-seed spread, to the reference of seeds 0-1
    from reposekit.params import load_params

    base = load_params()
    low_s = scenarios.reduced_cylinder_lift(base.with_factors(mu_s_pp=0.2), seed=0, **HEAP).run()
    low_r = scenarios.reduced_cylinder_lift(base.with_factors(mu_r_pp=0.1), seed=0, **HEAP).run()
    centre = heaps[0].angle.mean
    assert low_s.angle.mean < centre - 3 * REF_SD
    assert low_r.angle.mean < centre - 3 * REF_SD
    assert low_s.angle.mean == pytest.approx(REF_LOW_MU_S, abs=3 * REF_SD)
    assert low_r.angle.mean == pytest.approx(REF_LOW_MU_R, abs=3 * REF_SD)


# The reduced pumping plate (1200 seeds, 40 x 24 x 40 mm box) with free rolling (mu_r 0.1
# seed-seed and seed-plate; at the reduced centre values, rolling-locked, the fill stands as a
# 45-57 deg face and its render is refused on some seeds): every seed of 10-17 left one slope,
# read on the render too (reference seeds, not the test's):
#   scenarios.reduced_pumping_plate(load_params().with_factors(mu_r_pp=0.1, mu_r_ps=0.1),
#                                   seed=s) for s in 10..17
# particles 31.1, 34.6, 33.1, 32.7, 30.2, 27.6, 33.6, 31.0 deg (31.73 +- 2.23); render -
# particles +0.10 to +1.24 deg (seeds 0-17, 12-30 s a run on one core)
PP_FACTORS = dict(mu_r_pp=0.1, mu_r_ps=0.1)
PP_SEEDS = (0, 1, 2)
PP_REF, PP_SD = 31.73, 2.23


@pytest.mark.slow
def test_reduced_pumping_plate_leaves_a_slope_that_the_render_reads_alike():
    from reposekit.params import load_params

    params = load_params().with_factors(**PP_FACTORS)
    angles, diffs = [], []
    for seed in PP_SEEDS:
        vt = scenarios.reduced_pumping_plate(params, seed=seed)
        run = vt.run()
        pp = vt.params.scenario.pumping_plate
        x, r = run.positions, run.radii
        assert (x[:, 0] > pp.box_length).sum() >= 0.05 * run.n_bodies  # seeds flowed out
        assert np.all(x[:, 0] < pp.box_length + pp.apron)  # the catch wall held them
        a = run.angle
        assert a.valid.sum() == 1 and a.n_points[0] >= 20
        assert a.height > 5 * 2 * r.mean()
        # the same single slope on the render (camera through the box's side wall)
        _, m = scenarios.render_and_measure(x, r, run.body, scenario="pumping-plate")
        assert m["ok"], (seed, m["error"])
        diffs.append(m["mean_deg"] - a.mean)
        angles.append(a.mean)
    # one flank a heap: each within 2 deg (1.24 the largest of eleven), on average within 1
    assert np.abs(diffs).max() <= 2.0
    assert abs(np.mean(diffs)) <= 1.0
    assert np.mean(angles) == pytest.approx(PP_REF, abs=3 * PP_SD / math.sqrt(len(angles)))


#: The paper's optimum (Table 4 row, section 3.5) with equivalent spheres and LIGGGHTS' epsd
#: rolling law (the law that follows EDEM, docs/edem_gap.md), as soft reduced seeds.
OPTIMUM_EPSD = """
[parameters]
v_p = 0.22
mu_s_pp = 0.25
mu_r_pp = 0.67
C_p = 0.64
mu_s_ps = 0.55
mu_r_ps = 0.45
C_s = 0.34
[model]
rolling = "epsd"
[shape]
model = "sphere"
"""


@pytest.mark.slow
def test_reduced_pumping_plate_box_is_wide_enough_to_leave_a_slope_at_the_optimum():
    # At the paper's optimum the reduced box once 12 mm wide (five seeds) left a slope on one
    # random seed of 0-2 only (22.4 deg; the fill held between the side walls). Boxes 36 and
    # 48 mm wide left one on every seed, at 32.2 and 33.4 deg (three seeds each, 31.6-34.4):
    # the reduced box, 24 mm, must do the same and read what they read.
    from reposekit.params import loads_params

    params = loads_params(OPTIMUM_EPSD, source="optimum_epsd.toml")
    angles = []
    for seed in (0, 1, 2):
        run = scenarios.reduced_pumping_plate(params, seed=seed).run()
        assert run.angle.valid.sum() == 1, seed
        angles.append(run.angle.mean)
    # the six wider boxes' mean; the spread between seeds, pooled over 24-48 mm
    wider, sd = 32.8, 1.2
    assert np.mean(angles) == pytest.approx(wider, abs=3 * sd / math.sqrt(len(angles)))


def test_phases_end_when_the_time_left_is_shorter_than_a_step():
    # a settle bounded by less than one step once hung (the remainder rounded to no step)
    run = scenarios.reduced_cylinder_lift(seed=0, count=20, max_time=1e-7, lift_distance=0.002,
                                          final_settle=1e-7).run()
    assert run.n_bodies == 20
    assert run.sim.step_count > 0
