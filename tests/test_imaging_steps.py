"""The pipeline's steps one by one, against independent truths."""

from __future__ import annotations

import json
import math
import struct

import cv2
import numpy as np
import pytest

from reposekit.imaging import Measurement, measure
from reposekit.imaging.baseline import detect_base
from reposekit.imaging.binarize import binarize, parse_threshold
from reposekit.imaging.contour import clean_mask, fill_holes, select_heap, upper_profile
from reposekit.imaging.fit import (
    autocorr_time,
    line_clear_of_excursions,
    part_offsets,
    ransac_line,
    robust_line,
)
from reposekit.imaging.flanks import find_flanks
from reposekit.imaging.load import ImageError, header_size, load_image
from reposekit.imaging.perspective import order_quad, rectify


def _cone_mask(h=300, w=700, left=30.0, right=25.0, roll=0.0, base_y=230, hc=110.0):
    """Exact binary cone standing on a line, rolled by ``roll`` degrees."""
    ys, xs = np.mgrid[0:h, 0:w].astype(float)
    r = np.radians(roll)
    x0 = w / 2
    u = (xs - x0) * np.cos(r) + (ys - base_y) * np.sin(r)
    v = (xs - x0) * np.sin(r) - (ys - base_y) * np.cos(r)
    prof = np.minimum(hc + np.tan(np.radians(left)) * u, hc - np.tan(np.radians(right)) * u)
    return (v >= 0) & (v <= prof)


# -- fit ----------------------------------------------------------------------------------

def test_robust_line_ignores_protruding_grains():
    rng = np.random.default_rng(1)
    u = np.arange(400.0)
    v = 5 + np.tan(np.radians(31.0)) * u + rng.normal(0, 1.0, u.size)
    v[rng.choice(u.size, 40, replace=False)] += rng.uniform(8, 20, 40)  # single seeds
    ls = robust_line(u, v, loss="ls")
    tk = robust_line(u, v)
    assert abs(tk.angle_deg - 31.0) < 0.1
    assert abs(ls.angle_deg - 31.0) > abs(tk.angle_deg - 31.0)
    assert tk.inlier.sum() < u.size - 30  # the outliers got zero weight


def test_angle_standard_error_matches_scatter():
    # Over many noisy lines the spread of the angle equals the reported se.
    rng = np.random.default_rng(2)
    u = np.arange(200.0)
    angles, ses = [], []
    for _ in range(200):
        v = np.tan(np.radians(25.0)) * u + rng.normal(0, 2.0, u.size)
        f = robust_line(u, v)
        angles.append(f.angle_deg)
        ses.append(f.se_deg)
    assert np.std(angles) == pytest.approx(np.mean(ses), rel=0.2)


def test_parallel_lines_one_per_part_recover_the_shift_and_the_slope():
    # A 25 deg line whose last 40 % is 3 px lower (an outline further in on the table than
    # against the wall), 1 px noise, a grain standing proud: the common slope is the line's,
    # the offset is the shift, and over many draws both standard errors match the scatter.
    rng = np.random.default_rng(4)
    u = np.arange(200.0)
    part = (u >= 120).astype(int)
    slope = np.tan(np.radians(25.0))
    angles, ses, offs, off_ses = [], [], [], []
    for _ in range(200):
        v = slope * u - 3.0 * part + rng.normal(0, 1.0, u.size)
        v[rng.integers(200)] += 8.0
        off, off_se, se = part_offsets(u, v, part)
        # (the slope as the pipeline reads it: one line with each part's offset taken off)
        angles.append(robust_line(u, v - off[part]).angle_deg)
        offs.append(off[1])
        off_ses.append(off_se[1])
        ses.append(se)
        assert off[0] == 0.0
    assert np.mean(offs) == pytest.approx(-3.0, abs=0.05)
    assert np.std(offs) == pytest.approx(np.mean(off_ses), rel=0.25)
    assert np.mean(angles) == pytest.approx(25.0, abs=0.02)
    assert np.std(angles) == pytest.approx(np.mean(ses), rel=0.25)
    # one line through the shifted points turns by about a degree; a line without the
    # shift is surer than the parts' common slope (each part's intercept is free)
    assert robust_line(u, slope * u - 3.0 * part).angle_deg - 25.0 < -0.5
    assert np.mean(ses) > 1.2 * robust_line(u, slope * u + rng.normal(0, 1.0, u.size)).se_deg


def test_standard_error_accounts_for_correlated_residuals():
    rng = np.random.default_rng(3)
    u = np.arange(600.0)
    bumps = np.convolve(rng.normal(0, 1, u.size + 20), np.ones(21) / 21 * 4, "valid")
    f = robust_line(u, 0.5 * u + bumps)
    white = robust_line(u, 0.5 * u + rng.normal(0, bumps.std(), u.size))
    assert autocorr_time(bumps) > 5
    assert f.se_deg > 2 * white.se_deg


def test_line_through_a_point():
    u = np.linspace(0, 100, 50)
    f = robust_line(u, 3 + 0.4 * u, through=(0.0, 3.0))
    assert f.slope == pytest.approx(0.4) and f.intercept == pytest.approx(3.0)


@pytest.mark.parametrize("start, stop, off", [(230, 290, 7.0), (40, 100, 7.0),
                                              (240, 300, -7.0)])
def test_a_stretch_traced_on_something_else_is_left_out_of_the_line(start, stop, off):
    # Flanks of 3 px grains (correlated roughness of 1-1.6 px rms) whose outline followed
    # something else (a cast shadow's rim, a band edge) for 60 columns, 7 px off the
    # line: each point there is too close to be a biweight outlier, together they tilt
    # the line, most where the stretch is near an end.
    u = np.arange(300.0)
    true_deg = np.degrees(np.arctan(0.7))
    plain, clear, left_out = [], [], []
    for seed in range(12):
        rng = np.random.default_rng(seed)
        rough = np.convolve(rng.normal(0, 1, u.size + 8), np.ones(9) / 2.0, "valid")
        v = 0.7 * u + rough + np.where((u >= start) & (u < stop), off, 0.0)
        plain.append(abs(robust_line(u, v).angle_deg - true_deg))
        fit = line_clear_of_excursions(u, v, 1.5 * 3.0, 6)
        clear.append(abs(fit.angle_deg - true_deg))
        left_out.append(np.mean(~fit.inlier[start:stop]))
        assert fit.n == u.size
        # Without the stretch nothing is left out: the biweight's own line.
        assert line_clear_of_excursions(u, 0.7 * u + rough, 4.5, 6).slope == pytest.approx(
            robust_line(u, 0.7 * u + rough).slope)
    assert np.mean(plain) > 0.4
    assert np.mean(clear) < 0.5 * np.mean(plain) and np.mean(clear) < 0.2
    assert np.median(left_out) > 0.9


def test_the_curvature_check_leaves_out_what_the_fit_left_out():
    # A straight right flank (apex at u = 0, toe at u = 300) whose upper half was traced
    # 7 px off its line for 60 columns: read with that stretch, its halves differ by
    # degrees more than the clean flank's ("curved"); without it, as the clean flank's.
    from reposekit.imaging.flanks import Flank
    from reposekit.imaging.pipeline import _bend

    rng = np.random.default_rng(0)
    u = np.arange(301.0)
    v = 200.0 - 0.7 * u + np.convolve(rng.normal(0, 1, u.size + 8), np.ones(9) / 2.0, "valid")
    off = (u > 40) & (u <= 100)
    v[off] += 7.0
    fl = Flank("right", u, v, v.copy(), 300, float(v[300]), 200.0)
    with_it = _bend(fl, 0.1, 0.9)
    fit = line_clear_of_excursions(u[fl.window(0.1, 0.9)], v[fl.window(0.1, 0.9)], 4.5, 6)
    excluded = np.zeros(u.size, bool)
    excluded[np.flatnonzero(fl.window(0.1, 0.9))[fit.left_out]] = True
    assert excluded[off].mean() > 0.9
    without = _bend(fl, 0.1, 0.9, excluded)
    v_clean = v - np.where(off, 7.0, 0.0)
    clean = _bend(Flank("right", u, v_clean, v_clean.copy(), 300, float(v_clean[300]), 200.0),
                  0.1, 0.9)
    assert abs(with_it["delta_deg"] - clean["delta_deg"]) > 2.0
    assert abs(without["delta_deg"] - clean["delta_deg"]) < 0.5


def test_a_curved_flank_is_not_cut_down_to_a_line():
    # A parabola departs from its chord everywhere: more than 40 % would go, so the
    # first fit stands (the curvature check, not this, reports it).
    u = np.arange(300.0)
    v = 0.7 * u + 0.0006 * (u - 150.0) ** 2
    fit = line_clear_of_excursions(u, v, depart=2.0, run=8)
    assert fit.slope == pytest.approx(robust_line(u, v).slope)


def test_ransac_finds_the_majority_line():
    rng = np.random.default_rng(4)
    u = rng.uniform(0, 100, 300)
    v = 2 * u + 1
    v[:100] = rng.uniform(0, 200, 100)
    a, b, inl = ransac_line(u, v, 1.0, seed=0)
    assert b == pytest.approx(2.0, abs=1e-6) and inl[100:].all()


# -- binarise and contour ---------------------------------------------------------------------

@pytest.mark.parametrize("heap_dark", [True, False])
def test_polarity_is_detected(heap_dark):
    mask = _cone_mask()
    img = np.where(mask, 60, 200) if heap_dark else np.where(mask, 200, 60)
    m, info = binarize(img.astype(np.uint8))
    assert info["polarity"] == ("dark" if heap_dark else "light")
    assert (m == mask).mean() > 0.99


def test_adaptive_threshold_copes_with_a_gradient():
    mask = _cone_mask()
    # Left background darker than Otsu's level: a global threshold takes it for heap.
    grad = np.linspace(110, 250, mask.shape[1])[None, :] * np.ones((mask.shape[0], 1))
    img = np.where(mask, 0.4 * grad, grad).astype(np.uint8)
    m, _ = binarize(img, "adaptive", polarity="dark")
    g, _ = binarize(img, "otsu", polarity="dark")
    assert (clean_mask(m) == mask).mean() > 0.98
    assert (g == mask).mean() < (clean_mask(m) == mask).mean()


def test_parse_threshold():
    assert parse_threshold("otsu") == ("otsu", None)
    assert parse_threshold("128") == ("fixed", 128.0)
    with pytest.raises(ValueError):
        parse_threshold("300")


def test_fill_holes_and_largest_region():
    m = np.zeros((100, 100), bool)
    m[20:80, 20:80] = True
    m[40:50, 40:50] = False    # a hole
    m[5:8, 90:95] = True       # a speck
    filled = fill_holes(m)
    assert filled[45, 45]
    r = select_heap(filled)
    assert r.area == 60 * 60 and not r.mask[6, 92]


def test_upper_profile_of_a_cone():
    mask = _cone_mask()
    x, y = upper_profile(mask)
    assert x.size == np.count_nonzero(mask.any(axis=0))
    assert y.min() == pytest.approx(230 - 110, abs=1)


# -- base line and flanks ---------------------------------------------------------------------

@pytest.mark.parametrize("roll", [-3.0, 0.0, 2.5])
def test_base_line_recovers_roll(roll):
    mask = _cone_mask(roll=roll)
    b = detect_base(mask)
    assert b.roll_deg == pytest.approx(roll, abs=0.15)
    assert b.method == "bottom"


def test_base_line_on_a_table_band():
    mask = _cone_mask(roll=1.5)
    ys, xs = np.mgrid[0:300, 0:700]
    table = (ys - 230) > (xs - 350) * np.tan(np.radians(1.5))
    b = detect_base(mask | table)
    assert b.method == "ground" and b.roll_deg == pytest.approx(1.5, abs=0.2)


def test_flanks_of_an_exact_cone_and_a_wall():
    mask = _cone_mask(left=33, right=21)
    b = detect_base(mask)
    x, y = upper_profile(mask)
    u, v = b.to_base(x, y)
    split = find_flanks(u, v)
    assert split.mode == "both" and split.apex_v == pytest.approx(110, abs=2)
    for fl, ang in ((split.left, 33), (split.right, 21)):
        sel = fl.window(0.2, 0.8)
        assert abs(abs(robust_line(fl.u[sel], fl.v[sel]).angle_deg) - ang) < 0.3
    wall = mask.copy()
    wall[:, 400:] = False
    x, y = upper_profile(wall)
    u, v = b.to_base(x, y)
    s2 = find_flanks(u, v)
    assert s2.mode == "left" and s2.sides["right"] == "wall"


def test_a_flank_wavering_about_half_height_is_not_cut_but_a_far_wall_is():
    # a 30 deg right flank with a grain-sized bump below half height (having fallen to 0.42 H
    # the profile climbs back over 0.5 H): still one flank down to its toe
    u = np.linspace(-400, 400, 1601)
    v = np.clip(200 - np.abs(u) * math.tan(math.radians(30)), 0, None)
    bump = (u > 200) & (u < 235)
    v[bump] = 106.0
    split = find_flanks(u, v)
    assert split.mode == "both" and split.right.toe_u == pytest.approx(340, abs=3)
    # a channel's far wall rising beyond the toe ends the side there
    v2 = v.copy()
    v2[u > 370] = 180.0
    s2 = find_flanks(u, v2)
    assert s2.right.u.max() < 371 and s2.right.toe_u == pytest.approx(340, abs=3)


def test_exact_cone_measured_to_a_hundredth():
    img = np.where(_cone_mask(left=32, right=24, roll=2.0), 50, 210).astype(np.uint8)
    m = measure(img)
    assert m.ok, m.error
    assert m.left_deg == pytest.approx(32, abs=0.15) and m.right_deg == pytest.approx(24, abs=0.15)
    assert m.roll_deg == pytest.approx(2.0, abs=0.1)
    assert not m.curved


def test_curved_flank_is_flagged():
    h, w = 300, 600
    ys, xs = np.mgrid[0:h, 0:w].astype(float)
    u = xs - 50
    prof = 200 * (np.clip(u, 0, 500) / 500) ** 2  # concave-up ramp to a wall at u = 500
    mask = (250 - ys >= 0) & (250 - ys <= prof) & (u <= 500)
    m = measure(np.where(mask, 220, 30).astype(np.uint8))
    assert m.ok, m.error
    assert m.mode == "left" and m.curved
    assert m.segment("left", "toe") < m.segment("left", "middle") < m.segment("left", "top")


# -- load ---------------------------------------------------------------------------------------

def _jpeg_with_orientation(img, orientation):
    ok, buf = cv2.imencode(".jpg", img)
    b = buf.tobytes()
    tiff = (b"II*\x00" + struct.pack("<I", 8) + struct.pack("<H", 1)
            + struct.pack("<HHII", 0x0112, 3, 1, orientation) + struct.pack("<I", 0))
    app1 = b"Exif\x00\x00" + tiff
    return b[:2] + b"\xff\xe1" + struct.pack(">H", len(app1) + 2) + app1 + b[2:]


def test_exif_orientation_is_honoured(tmp_path):
    img = np.zeros((40, 80, 3), np.uint8)
    p = tmp_path / "rotated.jpg"
    p.write_bytes(_jpeg_with_orientation(img, 6))
    assert load_image(p).shape[:2] == (80, 40)
    assert header_size(p.read_bytes()) == (80, 40)


def test_unicode_path_and_reduced_decode(tmp_path):
    img = np.full((400, 600, 3), 99, np.uint8)
    p = tmp_path / "häufen_堆.jpg"
    ok, buf = cv2.imencode(".jpg", img)
    p.write_bytes(buf.tobytes())
    assert load_image(p).shape == (400, 600, 3)
    assert load_image(p, max_side=150).shape == (100, 150, 3)


def test_array_inputs():
    g = np.zeros((20, 30))
    assert load_image(g).dtype == np.uint8
    rgb = np.zeros((20, 30, 3), np.uint8)
    rgb[..., 0] = 255  # red in RGB
    assert load_image(rgb)[0, 0].tolist() == [0, 0, 255]  # BGR inside
    with pytest.raises(ImageError):
        load_image(np.zeros((5, 5, 2)))


# -- perspective ---------------------------------------------------------------------------------

def test_perspective_rectification_restores_angles():
    img = np.where(_cone_mask(left=30, right=30, h=400, w=600, base_y=300), 40, 220).astype(
        np.uint8)
    # A known square (the image corners) seen obliquely: warp, then rectify back.
    src = np.float32([[0, 0], [600, 0], [600, 400], [0, 400]])
    dst = np.float32([[30, 20], [570, 0], [600, 400], [0, 380]])
    Hm = cv2.getPerspectiveTransform(src, dst)
    oblique = cv2.warpPerspective(img, Hm, (600, 400), borderValue=220)
    skew = measure(oblique)
    fixed = measure(oblique, perspective=dst.ravel().tolist())
    assert fixed.ok, fixed.error
    assert abs(fixed.left_deg - 30) < 0.4 and abs(fixed.right_deg - 30) < 0.4
    assert abs(skew.left_deg - 30) + abs(skew.right_deg - 30) > 1.0
    assert order_quad(dst[[2, 0, 3, 1]]).tolist() == dst.tolist()
    out, H = rectify(oblique, dst)
    assert out.ndim == 2 and H.shape == (3, 3)


# -- result object --------------------------------------------------------------------------------

def test_measurement_dict_summary_and_scale():
    img = np.where(_cone_mask(left=30, right=26), 50, 210).astype(np.uint8)
    m = measure(img, scale=0.25, roi="0,0,700,300")
    d = json.loads(json.dumps(m.to_dict(profile=True)))
    for key in ("path", "ok", "left_deg", "right_deg", "mean_deg", "error", "warnings",
                "segments"):
        assert key in d
    assert d["height_mm"] == pytest.approx(d["height_px"] * 0.25)
    assert m.height_px == pytest.approx(110, abs=2)
    assert {s["part"] for s in d["segments"]} == {"toe", "middle", "top"}
    assert "left flank" in m.summary() and "mean" in m.summary()
    assert isinstance(Measurement().row(), dict)
    assert len(d["profile_px"]) > 100


def test_roi_limits_the_search():
    img = np.where(_cone_mask(left=30, right=26), 50, 210).astype(np.uint8)
    big = np.full((300, 1100), 210, np.uint8)
    big[:, :700] = img
    big[50:60, 800:1090] = 0  # a dark bar to the right that the ROI excludes
    m = measure(big, roi=(0, 0, 720, 300))
    assert m.ok and abs(m.left_deg - 30) < 0.3


# -- options that must change the answer ----------------------------------------------------------

def test_roi_that_excludes_the_other_heap_reads_each_heap_alone():
    # two exact cones on one line, 30 and 42 deg: each ROI must read its own heap's angles
    a = _cone_mask(h=300, w=600, left=30, right=30, hc=110.0)
    b = _cone_mask(h=300, w=600, left=42, right=42, hc=110.0)
    img = np.where(np.hstack([a, b]), 50, 210).astype(np.uint8)
    left = measure(img, roi=(0, 0, 600, 300))
    right = measure(img, roi=(600, 0, 600, 300))
    assert left.ok and right.ok, (left.error, right.error)
    assert left.left_deg == pytest.approx(30, abs=0.3) and left.right_deg == pytest.approx(
        30, abs=0.3)
    assert right.left_deg == pytest.approx(42, abs=0.3) and right.right_deg == pytest.approx(
        42, abs=0.3)


def _parabolic_ramp(height=200.0, length=500.0):
    """A concave-up ramp v = H (u / L)^2 rising to a wall at u = L (image 300 x 600)."""
    ys, xs = np.mgrid[0:300, 0:600].astype(float)
    u = xs - 50
    prof = height * (np.clip(u, 0, length) / length) ** 2
    mask = (250 - ys >= 0) & (250 - ys <= prof) & (u <= length)
    return np.where(mask, 220, 30).astype(np.uint8)


@pytest.mark.parametrize("window", [(0.05, 0.35), (0.6, 0.95)])
def test_fit_range_moves_a_curved_flanks_angle_as_the_parabola_says(window):
    # a least-squares line through v = H (u/L)^2 over u1..u2 has the slope of the parabola at
    # the middle, H (u1 + u2) / L^2; the window's heights a, b are at u = L sqrt(a), L sqrt(b)
    lo, hi = window
    truth = math.degrees(math.atan(200.0 * (math.sqrt(lo) + math.sqrt(hi)) / 500.0))
    m = measure(_parabolic_ramp(), fit_range=window, flanks="left")
    assert m.ok, m.error
    assert m.left_deg == pytest.approx(truth, abs=0.5)


def test_window_search_moves_a_curved_flanks_angle():
    img = _parabolic_ramp()
    fixed = measure(img, flanks="left")
    search = measure(img, flanks="left", window="search")
    assert fixed.ok and search.ok
    # the default 20-80 % window: u = L sqrt(0.2) .. L sqrt(0.8)
    assert fixed.left_deg == pytest.approx(math.degrees(math.atan(0.4 * (0.2**0.5 + 0.8**0.5))),
                                           abs=0.5)
    assert abs(search.left_deg - fixed.left_deg) > 1.0


# -- marks drawn over the photo ---------------------------------------------------------------

def _drawn_cone(marks_on_slope: bool):
    """A light cone (30 deg) on a dark ground, colour, with red dots and a red-lettered label
    drawn on its left flank, or the same marks on the floor far left of it."""
    img = np.where(_cone_mask(h=300, w=700, left=30, right=30)[..., None], 200, 40).astype(
        np.uint8).repeat(3, axis=2)
    tan = math.tan(math.radians(30))
    pts = [(260, 230 - (260 - 160) * tan), (300, 230 - (300 - 160) * tan)] if marks_on_slope \
        else [(20, 280), (60, 280)]
    for x, y in pts:
        cv2.circle(img, (int(x), int(y)), 4, (230, 0, 0), -1)  # red (an RGB array)
        cv2.line(img, (int(x), int(y)), (int(x) + 40, int(y)), (0, 0, 0), 1)
    x, y = (int(pts[0][0]) + 8, int(pts[0][1]) - 4) if marks_on_slope else (10, 286)
    cv2.rectangle(img, (x, y), (x + 70, y + 14), (255, 255, 255), -1)
    cv2.putText(img, "T0: 30", (x + 2, y + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (230, 0, 0), 1)
    return img


def test_marks_drawn_over_the_slope_refuse_the_photo_and_say_what_they_are():
    m = measure(_drawn_cone(True))
    assert not m.ok and m.left_deg is None
    assert "marks are drawn over the slope" in m.error
    assert "2 red dots" in m.error and "label box" in m.error
    # the same marks on the floor beside the heap change nothing
    clean = measure(_drawn_cone(False))
    assert clean.ok, clean.error
    assert clean.left_deg == pytest.approx(30, abs=0.5)


def test_bright_grains_of_a_reddish_heap_are_not_taken_for_drawn_dots():
    # Bench scene 140 (bright lentils on a white table) through a gamma curve of 1.6: its
    # brightest grains turn saturated red (red 238 over green 118), and 61 of them were
    # counted as red dots drawn on the slope: refused, "marks are drawn over the slope (2
    # red dots)". A drawn dot stands out in red from what surrounds it (200 against 0 on the
    # bead photos); such a grain does not (70-80 against 35-60).
    from reposekit.imaging.annotations import find_marks
    from reposekit.synth_scenes import random_scene, scene_photo

    sc = scene_photo(**random_scene(140, "bench"))
    bgr = (255 * (sc.image / 255.0) ** 1.6).astype(np.uint8)
    assert find_marks(bgr).dots == []
    m = measure(bgr[:, :, ::-1])
    assert m.ok, m.error
    for side in ("left", "right"):
        assert abs(getattr(m, f"{side}_deg") - sc.truth[f"{side}_deg"]) < 0.7
