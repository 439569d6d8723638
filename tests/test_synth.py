"""The heap-image generator: reproducible, exact geometry, truth files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reposekit.imaging.baseline import detect_base
from reposekit.imaging.contour import select_heap, upper_profile
from reposekit.imaging.fit import robust_line
from reposekit.synth import SAMPLES, random_params, read_truth, synth_heap, write_samples


def test_same_seed_same_image_other_seed_other_image():
    a = synth_heap(megapixels=0.1, seed=5)
    b = synth_heap(megapixels=0.1, seed=5)
    c = synth_heap(megapixels=0.1, seed=6)
    assert np.array_equal(a.image, b.image) and a.jpeg == b.jpeg
    assert not np.array_equal(a.image, c.image)
    assert random_params(3) == random_params(3) != random_params(4)


def test_size_and_truth_fields():
    h = synth_heap(megapixels=0.5, aspect=1.5, left_deg=22, right_deg=35, roll_deg=-2, seed=1)
    H, W = h.image.shape[:2]
    assert W * H == pytest.approx(0.5e6, rel=0.01) and W / H == pytest.approx(1.5, rel=0.01)
    t = h.truth
    assert (t["left_deg"], t["right_deg"], t["roll_deg"]) == (22, 35, -2)
    assert h.jpeg[:3] == b"\xff\xd8\xff"


@pytest.mark.parametrize("roll", [-3.0, 2.0])
def test_flank_lines_are_exact_without_texture(roll):
    # Clean render (finest grains, no noise/blur/JPEG/shadow): the dark region's upper
    # edge, taken in the true base frame, follows the requested angles; single proud
    # grains scatter it by a pixel or two, so the tolerance is a tenth of a degree.
    h = synth_heap(megapixels=0.8, left_deg=26.0, right_deg=33.0, roll_deg=roll, noise=0,
                   blur=0, jpeg_quality=None, grain_frac=0.0001, shadow=False, loose_seeds=0,
                   polarity="dark", shading=0.0, seed=2)
    gray = h.image.mean(axis=2)
    region = select_heap(gray < 0.5 * (gray.max() + gray.min()))
    x0, y0 = h.truth["base_point_px"]
    r = np.radians(roll)
    x, y = upper_profile(region.mask)
    u = (x - x0) * np.cos(r) + (y - y0) * np.sin(r)
    v = (x - x0) * np.sin(r) - (y - y0) * np.cos(r)
    hc = h.truth["height_px"]
    apex_u = u[np.argmax(v)]
    for side, ang in (("left", 26.0), ("right", 33.0)):
        sel = (v > 0.1 * hc) & (v < 0.85 * hc) & ((u < apex_u) if side == "left" else (u > apex_u))
        fit = robust_line(u[sel], v[sel])
        assert abs(abs(fit.angle_deg) - ang) < 0.1
    # The base (the heap's lower edge) is the rolled table line through base_point_px.
    base = detect_base(region.mask)
    assert base.roll_deg == pytest.approx(roll, abs=0.05)
    assert abs(base.y_at(x0) - y0) < 1.5
    assert max(v) == pytest.approx(hc * (1 - 0.08 / 2), rel=0.03)  # rounded apex below corner


def test_the_drawn_outline_departs_from_the_flank_line_by_chance_only():
    # Each heap's grains turn its drawn edge by chance, either way, a few tenths at most.
    d = np.array([[h.truth[f"{s}_outline_deg"] - h.truth[f"{s}_deg"] for s in ("left", "right")]
                  for h in (synth_heap(megapixels=0.3, left_deg=25.0, right_deg=32.0,
                                       roll_deg=1.0, seed=seed) for seed in range(16))])
    assert 0.03 <= np.sqrt(np.mean(d ** 2)) <= 0.3 and np.abs(d).max() <= 0.8
    assert abs(d.mean()) <= 0.1


def test_the_drawn_outline_of_fine_grains_is_the_flank_line():
    h = synth_heap(megapixels=0.8, left_deg=26.0, right_deg=33.0, roll_deg=2.0, noise=0,
                   blur=0, jpeg_quality=None, grain_frac=0.0001, shadow=False, seed=2)
    assert h.truth["left_outline_deg"] == pytest.approx(26.0, abs=0.05)
    assert h.truth["right_outline_deg"] == pytest.approx(33.0, abs=0.05)
    w = synth_heap(megapixels=0.3, kind="wall", wall_side="left", right_deg=28, seed=4)
    assert w.truth["left_outline_deg"] is None
    assert w.truth["right_outline_deg"] == pytest.approx(28, abs=0.8)


def test_wall_heap_has_one_flank():
    h = synth_heap(megapixels=0.3, kind="wall", wall_side="left", right_deg=28, seed=4)
    assert h.truth["left_deg"] is None and h.truth["right_deg"] == 28
    with pytest.raises(ValueError):
        synth_heap(megapixels=0.1, kind="pyramid")


def test_random_params_ranges():
    ps = [random_params(s, megapixels=(0.5, 12)) for s in range(50)]
    for p in ps:
        assert 18 <= p["left_deg"] <= 40 and 18 <= p["right_deg"] <= 40
        assert abs(p["left_deg"] - p["right_deg"]) >= 1.5
        assert abs(p["roll_deg"]) <= 3 and 60 <= p["jpeg_quality"] <= 95
        assert 0.5 <= p["megapixels"] <= 12


def test_write_samples_keeps_other_rows_and_columns(tmp_path):
    (tmp_path / "truth.csv").write_text(
        "file,kind,left_deg,right_deg,notes,sim_id\n"
        "render_01.png,render,31.2,,one flank,run-7\n")
    small = {"s1.jpg": dict(megapixels=0.05, left_deg=25, right_deg=30, seed=1),
             "w1.png": dict(megapixels=0.05, kind="wall", wall_side="right", left_deg=33,
                            jpeg_quality=None, seed=2)}
    write_samples(tmp_path, small)
    t = read_truth(tmp_path / "truth.csv")
    assert set(t) == {"s1.jpg", "w1.png", "render_01.png"}
    assert t["render_01.png"]["kind"] == "render" and t["render_01.png"]["sim_id"] == "run-7"
    assert t["render_01.png"]["right_deg"] is None and t["render_01.png"]["left_deg"] == 31.2
    assert t["w1.png"]["right_deg"] is None and t["w1.png"]["left_deg"] == 33.0
    assert (tmp_path / "w1.png").read_bytes()[:4] == b"\x89PNG"


def test_repo_samples_match_the_generator(repo_dir):
    truth = read_truth(repo_dir / "images" / "truth.csv")
    for name, params in SAMPLES.items():
        assert (repo_dir / "images" / name).is_file(), name
        row = truth[name]
        assert row["kind"] == "synthetic-photo"
        for side in ("left", "right"):
            want = params.get(f"{side}_deg")
            if params.get("kind") == "wall" and (
                    (side == "left") == (params.get("wall_side") == "left")):
                assert row[f"{side}_deg"] is None
            elif want is not None:
                assert math.isclose(row[f"{side}_deg"], want, abs_tol=0.006)
    total = sum(p.stat().st_size for p in (repo_dir / "images").iterdir())
    assert total < 3e6
