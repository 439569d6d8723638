"""``[shape] size_spread``: a spread of seed size drawn per seed by the factory.

The drawn sizes must have the asked relative standard deviation of a seed's linear size and
keep the shape's mean volume (number-weighted); a spread of 0 must leave every run as it was
(positions after a few steps compared with digests recorded before the spread existed).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from reposekit.params import ParamError, ParamSet, loads_params
from reposekit.runs import make_spec
from reposekit.virtual import scenarios
from reposekit.virtual.shapes import SIZE_CLASSES, size_factors


@pytest.mark.parametrize("spread", [0.05, 0.1, 0.3, 0.5])
def test_size_factors_have_the_spread_and_keep_the_mean_volume(spread):
    s = size_factors(spread)
    assert len(s) == SIZE_CLASSES and np.all(np.diff(s) > 0)
    assert s.std() / s.mean() == pytest.approx(spread, rel=1e-9)
    assert np.mean(s**3) == pytest.approx(1.0, rel=1e-12)
    # lognormal: log-sizes symmetric about their mean
    ls = np.log(s)
    np.testing.assert_allclose(ls - ls.mean(), -(ls - ls.mean())[::-1], atol=1e-12)
    # the mean diameter falls by about spread^2 (lognormal: exp(-sigma^2) with a mean cube 1)
    assert 1.0 - s.mean() == pytest.approx(spread**2, rel=0.35)


def test_size_factors_of_no_spread_and_out_of_range():
    assert size_factors(0.0).tolist() == [1.0]
    with pytest.raises(ValueError, match="size spread"):
        size_factors(0.6)


def _drawn(text, count, seed=3):
    """Volumes (m^3) of the seeds one factory batch made, in a region roomy enough that none
    is postponed (a crowded region re-draws the seeds that do not fit, favouring small ones)."""
    p = scenarios.reduced_params(loads_params(text))
    vt = scenarios.cylinder_lift(p, seed=seed, count=count, fill="pack", inner_diameter=0.12,
                                 fill_z=(0.003, 0.1), height=0.11)
    vt.sim.run(vt.sim.dt)
    assert vt.sim.n_bodies == count
    return vt.sim.body_masses() / p.materials.rho_p, p


def _volume(t) -> float:
    return 4.0 / 3.0 * math.pi * t**3 if isinstance(t, float) else float(t.volume)


@pytest.mark.parametrize("spread", [0.1, 0.3])
def test_drawn_spheres_have_the_spread_and_the_mean_volume(spread):
    n = 1500
    v, p = _drawn(f"[shape]\nsize_spread = {spread}\n", n)
    r = (3.0 * v / (4.0 * math.pi)) ** (1.0 / 3.0)
    r0 = scenarios.EQUIVALENT_RADIUS
    f = r / r0
    # every seed one of the size classes, each class about 1/9 of the seeds
    k = np.argmin(np.abs(f[:, None] - size_factors(spread)[None, :]), axis=1)
    np.testing.assert_allclose(f, size_factors(spread)[k], rtol=1e-9)
    counts = np.bincount(k, minlength=SIZE_CLASSES)
    assert counts.min() > 0.5 * n / SIZE_CLASSES
    # spread and mean volume within 4 standard errors of their sampling
    cv = f.std(ddof=1) / f.mean()
    assert abs(cv - spread) < 4 * spread / math.sqrt(2 * n)
    m = v / (4.0 / 3.0 * math.pi * r0**3)
    assert abs(m.mean() - 1.0) < 4 * m.std(ddof=1) / math.sqrt(n)


def test_drawn_clumps_have_the_spread_and_the_mean_volume_of_table1():
    n, spread = 600, 0.2
    text = f'[shape]\nmodel = "table1"\nspheres_per_clump = 3\nsize_spread = {spread}\n'
    v, p = _drawn(text, n)
    tm, w, info = scenarios.seed_templates(p)
    assert info["size_spread"] == spread and len(tm) == 7 * SIZE_CLASSES
    vols = np.array([_volume(t) for t in tm])
    k = np.argmin(np.abs(v[:, None] - vols[None, :]), axis=1)
    np.testing.assert_allclose(v, vols[k], rtol=1e-9)  # each seed a scaled class template
    f = size_factors(spread)[k % SIZE_CLASSES]
    cv = f.std(ddof=1) / f.mean()
    assert abs(cv - spread) < 4 * spread / math.sqrt(2 * n)
    base, wb, _ = scenarios.seed_templates(p.replace("shape", size_spread=0.0))
    mean0 = float(np.dot(wb, [_volume(t) for t in base]))  # the Table 1 mixture's mean
    rel = v / mean0
    assert abs(rel.mean() - 1.0) < 4 * rel.std(ddof=1) / math.sqrt(n)
    # the quality gate's seed size is the mixture's, spread or not (the fills' volumes, which
    # dem's voxel integration of the templates matches to 0.3 %)
    assert scenarios.grain_diameter(info) == pytest.approx(
        2.0 * (3.0 * mean0 / (4.0 * math.pi)) ** (1.0 / 3.0), rel=1e-3)


#: Sphere centres (m) of a reduced cylinder lift (seed 3) after 40 steps, per shape: the
#: code before [shape] size_spread existed gave these. Recorded first as sha256 digests of
#: the centres rounded to 1e-12 m (94ed4cf4e648a46c, and ef1a42333aeaca64 for the clumps);
#: with the same code, a fresh install on 2026-12-21 gives the clumps' last digits otherwise
#: (ad319a89b81839e3; neither scipy 1.16, trimesh 4.12, numba 0.67, numpy 2.3 nor a generic
#: CPU target alone restores it), so the arrays are kept and compared to 0.1 micrometre, far
#: below what any change to a run gives (a seed drawn otherwise moves by millimetres).
_BEFORE = {"spheres_60": ("", 60),
           "table1_3spheres_40": ('model = "table1"\nspheres_per_clump = 3\n', 40)}
_BEFORE_FILE = os.path.join(os.path.dirname(__file__), "data",
                            "positions_before_size_spread.npz")


@pytest.mark.parametrize("case", list(_BEFORE))
def test_no_spread_reproduces_the_positions_of_before(case):
    lines, count = _BEFORE[case]
    runs = []
    for spread in ("", "size_spread = 0.0\n"):
        vt = scenarios.reduced_cylinder_lift(loads_params("[shape]\n" + lines + spread),
                                             seed=3, count=count)
        vt.sim.run(40 * vt.sim.dt)
        runs.append(vt.sim.sphere_positions())
    np.testing.assert_array_equal(runs[0], runs[1])  # spread 0 is no spread, to the bit
    before = np.load(_BEFORE_FILE)[case]
    assert runs[0].shape == before.shape
    np.testing.assert_allclose(runs[0], before, rtol=0.0, atol=1e-7)


def test_no_spread_keeps_run_keys_and_files():
    d = ParamSet().to_dict()
    assert "size_spread" not in d["shape"]  # absent means 0: the keys of older ledgers hold
    p0 = loads_params("[shape]\nsize_spread = 0\n")
    assert make_spec(p0, 1).key == make_spec(ParamSet(), 1).key
    p1 = loads_params("[shape]\nsize_spread = 0.1\n")
    assert make_spec(p1, 1).key != make_spec(p0, 1).key
    assert loads_params(p1.to_toml()).shape.size_spread == 0.1
    assert "size_spread" not in p0.to_toml()


def test_bad_spread_names_the_file_and_the_key():
    with pytest.raises(ParamError, match=r"m\.toml: shape\.size_spread"):
        loads_params("[shape]\nsize_spread = 0.7\n", source="m.toml")
    with pytest.raises(ParamError, match=r"size_spread: must be a number"):
        loads_params('[shape]\nsize_spread = "wide"\n', source="m.toml")
