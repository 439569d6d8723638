"""The bench-scene generator: its truth against geometry worked out independently."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from reposekit.imaging.perspective import cone_angle_from_silhouette, silhouette_angle_of_cone
from reposekit.synth_outline import outline_tilt
from reposekit.synth_scenes import (
    TABLES,
    ellipse_tangents,
    random_scene,
    scene_photo,
)


@pytest.mark.parametrize("p", [(3.0, 2.0, 1.0, 0.4), (-0.5, 1.5, 2.0, 0.7), (0.2, 5.0, 1.0, 0.01)])
def test_tangent_points_touch_the_ellipse_tangentially(p):
    px, py, a, b = p
    for tx, ty in ellipse_tangents(px, py, a, b):
        assert (tx / a) ** 2 + (ty / b) ** 2 == pytest.approx(1.0, abs=1e-9)
        # The line to the point is perpendicular to the ellipse's normal there.
        normal = np.array([tx / a ** 2, ty / b ** 2])
        assert np.dot(normal, [px - tx, py - ty]) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError):
        ellipse_tangents(0.1, 0.0, 1.0, 1.0)


@pytest.mark.parametrize("cone,elev", [(30.0, 0.0), (32.0, 10.0), (40.0, 20.0), (28.0, 15.0)])
def test_upright_cone_outline_matches_the_projection_formula(cone, elev):
    # The generator's truth (tangent lines from the projected apex to the projected
    # footprint) against the closed form for an orthographic view of a cone.
    sc = scene_photo(width=320, cone_deg=cone, skew=0.0, elevation_deg=elev, shadow=False,
                     jpeg_quality=None, seed=1)
    t = sc.truth
    expect = silhouette_angle_of_cone(cone, elev)
    assert t["left_deg"] == pytest.approx(expect, abs=1e-6)
    assert t["right_deg"] == pytest.approx(expect, abs=1e-6)
    assert cone_angle_from_silhouette(t["left_deg"], elev) == pytest.approx(cone, abs=1e-6)
    if elev > 0:
        assert t["left_deg"] < cone - 0.1  # foreshortened: flatter than the cone


def test_a_level_camera_sees_the_cone_angle_and_toes_on_the_table_top():
    sc = scene_photo(width=400, cone_deg=33.0, elevation_deg=0.0, shadow=False, seed=2)
    t = sc.truth
    assert t["left_deg"] == pytest.approx(33.0, abs=1e-3)
    (lx, ly), (rx, ry) = t["toes_px"]
    back = t["table_back_px"][0][1]
    assert ly == pytest.approx(back, abs=0.01) and ry == pytest.approx(back, abs=0.01)


def test_oblique_cone_has_different_flanks_and_the_apex_lies_on_both_lines():
    sc = scene_photo(width=400, cone_deg=32.0, skew=0.15, elevation_deg=8.0, shadow=False,
                     jpeg_quality=None, seed=3)
    t = sc.truth
    assert abs(t["left_deg"] - t["right_deg"]) > 1.0
    (lx, ly), (rx, ry) = t["toes_px"]
    ax, ay = t["apex_px"]
    # Image rows grow downwards: each flank rises from its toe to the apex at its angle.
    assert math.degrees(math.atan2(ly - ay, ax - lx)) == pytest.approx(t["left_deg"], abs=1e-6)
    assert math.degrees(math.atan2(ry - ay, rx - ax)) == pytest.approx(t["right_deg"], abs=1e-6)


def test_the_image_shows_the_heap_where_the_truth_puts_it():
    sc = scene_photo(width=480, cone_deg=35.0, elevation_deg=6.0, shadow=False, noise=0.0,
                     blur=0.0, jpeg_quality=None, seed=4, table="white plastic",
                     seeds="rape")
    img = sc.image.astype(float)
    (lx, ly), (rx, ry) = sc.truth["toes_px"]
    ax, ay = sc.truth["apex_px"]
    mid_l = np.array([(lx + ax) / 2, (ly + ay) / 2])
    # Normal of the left flank pointing away from the heap (up-left on screen).
    d = np.array([ax - lx, ay - ly]) / math.hypot(ax - lx, ay - ly)
    out = np.array([d[1], -d[0]])
    g = sc.truth["grain_px"]
    inside = img[tuple(np.round(mid_l - 3 * g * out).astype(int)[::-1])]
    outside = img[tuple(np.round(mid_l + 3 * g * out).astype(int)[::-1])]
    assert inside.mean() < 120 < outside.mean()  # dark seeds, light wall


def test_shadow_is_darker_table_of_the_same_colour_on_the_far_side_from_the_lamp():
    kw = dict(width=480, cone_deg=35.0, elevation_deg=8.0, noise=0.0, blur=0.0,
              jpeg_quality=None, table="oak", light_gradient=0.0, shadow_elev_deg=20.0,
              shadow_dark=0.5, shadow_soft_px=0.5, seed=5)
    lit = scene_photo(shadow=False, light_side="left", **kw)
    dark = scene_photo(shadow=True, light_side="left", **kw)
    assert dark.truth["shadow"]["side"] == "right"
    tip = np.array(dark.truth["shadow"]["tip_px"])
    toe = np.array(dark.truth["toes_px"][1])
    p = np.round(0.5 * (tip + toe)).astype(int)
    a, b = lit.image[p[1], p[0]].astype(float), dark.image[p[1], p[0]].astype(float)
    assert b.sum() < 0.7 * a.sum()
    assert np.allclose(b / b.sum(), a / a.sum(), atol=0.02)  # same hue
    with pytest.raises(ValueError):
        scene_photo(width=200, cone_deg=25.0, elevation_deg=30.0)  # above the slope


def _triangle_coverage(pts, shape=(300, 400), k=8):
    """Share of each pixel inside the triangle ``pts`` (pixel centres at integers), from
    k x k samples a pixel."""
    ys, xs = np.mgrid[0:shape[0] * k, 0:shape[1] * k]
    xs, ys = (xs + 0.5) / k - 0.5, (ys + 0.5) / k - 0.5
    (x0, y0), (x1, y1), (x2, y2) = pts
    sides = [(bx - ax) * (ys - ay) - (by - ay) * (xs - ax)
             for (ax, ay), (bx, by) in (((x0, y0), (x1, y1)), ((x1, y1), (x2, y2)),
                                        ((x2, y2), (x0, y0)))]
    inside = ((sides[0] >= 0) & (sides[1] >= 0) & (sides[2] >= 0)) | (
        (sides[0] <= 0) & (sides[1] <= 0) & (sides[2] <= 0))
    return inside.reshape(shape[0], k, shape[1], k).mean(axis=(1, 3)).astype(np.float32)


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("tilt", [-0.4, 0.0, 0.3])
def test_outline_tilt_of_a_straight_edge_turned_about_the_toe(side, tilt):
    # A heap whose flank was drawn turned by `tilt` deg about its toe (outwards at the apex
    # for positive): the tilt read from the line toe-apex is that angle.
    toes, apex = [(60.0, 250.0), (340.0, 250.0)], np.array([200.0, 80.0])
    k = 0 if side == "left" else 1
    toe = np.array(toes[k])
    a = math.radians(tilt if side == "left" else -tilt)  # counterclockwise on screen: y up
    rel = apex - toe
    turned = toe + [rel[0] * math.cos(a) + rel[1] * math.sin(a),
                    -rel[0] * math.sin(a) + rel[1] * math.cos(a)]
    got = outline_tilt(_triangle_coverage([toes[0], turned, toes[1]]), toe, apex, toes[1 - k],
                       grain=3.0, window=(0.06, 0.9))
    assert got == pytest.approx(tilt, abs=0.01)


def test_the_drawn_outline_departs_from_the_tangent_lines_by_chance_only():
    # The grains along each flank make its drawn edge a little rough: its straight line is
    # off the cone's tangent by a few tenths of a degree either way, not on average.
    d = np.array([[t["left_outline_deg"] - t["left_deg"], t["right_outline_deg"] - t["right_deg"]]
                  for t in (scene_photo(**{**random_scene(s, "shadow"), "width": 400}).truth
                            for s in range(16))])
    assert 0.04 <= np.sqrt(np.mean(d ** 2)) <= 0.3
    assert abs(d.mean()) <= 0.08 and np.abs(d).max() <= 0.8
    box = scene_photo(**{**random_scene(3, "shadow"), "width": 400, "box": "left"}).truth
    assert box["left_outline_deg"] is None and box["right_outline_deg"] is not None


def test_outline_truths_are_fitted_over_the_readings_windows():
    from reposekit import synth, synth_scenes
    from reposekit.imaging.pipeline import FIT_RANGE

    assert synth_scenes.OUTLINE_WINDOW == FIT_RANGE["straight flank"]
    assert synth.OUTLINE_WINDOW == FIT_RANGE["base line"]
    assert math.isnan(outline_tilt(np.zeros((20, 20), np.float32), (2, 18), (6, 14), (10, 18),
                                   grain=3.0, window=(0.06, 0.9)))


@pytest.mark.parametrize("seed", range(4))
def test_the_drawn_outline_truth_is_the_edge_the_picture_shows(seed):
    # Coarse grains, black on white, no noise, blur or JPEG: the edge a threshold finds,
    # fitted column by column, turns from the tangent line by the grains' chance, and the
    # outline truth (found along normals to that line in the drawn coverage) follows it.
    sc = scene_photo(width=640, cone_deg=30.0 + 2 * seed, skew=0.1, elevation_deg=2.0,
                     shadow=False, noise=0.0, blur=0.0, jpeg_quality=None, grain_frac=0.014,
                     table="white plastic", wall_tone=210.0, seeds="rape", light_gradient=0.0,
                     seed=seed)
    t = sc.truth
    dark = sc.image.mean(axis=2) < 120
    ax = t["apex_px"][0]
    for side, (tx, _) in zip(("left", "right"), t["toes_px"], strict=True):
        # Columns of the window's heights along the line (chosen by the line, not by the
        # edge found: choosing by the edge's own heights would bias its slope).
        cols = np.arange(int(tx + 0.06 * (ax - tx)), int(tx + 0.9 * (ax - tx)),
                         1 if ax > tx else -1)
        tops = np.array([np.argmax(dark[:, c]) for c in cols], float)
        slope = np.polyfit(cols, tops, 1)[0]
        got = math.degrees(math.atan(abs(slope)))
        assert got == pytest.approx(t[f"{side}_outline_deg"], abs=0.08), side
        assert abs(t[f"{side}_outline_deg"] - t[f"{side}_deg"]) < 0.8


def test_every_random_step_follows_the_seed():
    p = random_scene(7, "bench")
    a, b = scene_photo(**p), scene_photo(**p)
    assert np.array_equal(a.image, b.image)
    c = scene_photo(**{**p, "seed": 8})
    assert not np.array_equal(a.image, c.image)
    assert random_scene(7, "bench") == p


def test_parameter_sets_cover_what_the_issues_ask():
    shadow = [random_scene(s, "shadow") for s in range(60)]
    assert all(p["shadow"] for p in shadow)
    assert {p["light_side"] for p in shadow} == {"left", "right"}  # shadows on either side
    assert sum(p["roll_deg"] == 0 for p in shadow) > 15 and max(
        abs(p["roll_deg"]) for p in shadow) > 2.5
    for key in ("shadow_dark", "shadow_soft_px", "shadow_elev_deg"):
        v = [p[key] for p in shadow]
        assert max(v) > 1.5 * min(v)
    bench = [random_scene(s, "bench") for s in range(100, 160)]
    elev = [p["elevation_deg"] for p in bench]
    assert min(elev) < 2.0 and max(elev) > 18.0 and max(elev) <= 20.0
    assert {p["below"] for p in bench} == {"dark cloth", "check cloth", "stripe cloth",
                                           "floor"}
    assert {TABLES[p["table"]][1] for p in bench} == {True, False}  # wood and plastic
    assert {p["front_depth"] > 2 for p in bench} == {True, False}
    # Seeds within 15 % of the table's gray level.
    from reposekit.synth_scenes import SEEDS
    for p in bench:
        t = np.dot(TABLES[p["table"]][0], [0.114, 0.587, 0.299])
        s = np.dot(SEEDS[p["seeds"]][0], [0.114, 0.587, 0.299]) * p["seed_gain"]
        assert abs(s / t - 1) <= 0.15 + 1e-9


def test_loose_seeds_lie_on_the_table_beside_the_heap_and_change_nothing_else():
    p = {**random_scene(104, "bench"), "jpeg_quality": None, "noise": 0.0, "blur": 0.0}
    bare = scene_photo(**p)
    assert np.array_equal(bare.image, scene_photo(**p, loose_seeds=0).image)
    strewn = scene_photo(**p, loose_seeds=40)
    assert strewn.truth == bare.truth
    ys, xs = np.nonzero(np.abs(strewn.image.astype(int) - bare.image.astype(int)).max(axis=2) > 8)
    assert xs.size > 40 * 3                           # (seeds of a few pixels each)
    t = bare.truth

    def row_of(line):
        (x0, y0), (x1, y1) = line
        return y0 + (xs - x0) * (y1 - y0) / (x1 - x0)

    # On the table top (between its back and front edges), and none inside the heap's
    # outline above the line through its toes.
    assert np.all((ys >= row_of(t["table_back_px"]) - 4) & (ys <= row_of(t["table_front_px"]) + 4))
    heap = np.array([t["toes_px"][0], t["apex_px"], t["toes_px"][1]], np.float32)
    depth = [cv2.pointPolygonTest(heap, (float(x), float(y)), True)
             for x, y in zip(xs, ys, strict=True)]
    assert max(depth) <= 3


def test_the_tube_stands_beside_the_heap_clear_of_it_and_of_the_margins():
    p = {**random_scene(116, "bench"), "jpeg_quality": None, "noise": 0.0, "blur": 0.0}
    bare = scene_photo(**p)
    for side in ("left", "right"):
        sc = scene_photo(**p, tube=side)
        assert sc.truth["left_deg"] == bare.truth["left_deg"]
        corners = np.array(sc.truth["tube_px"])
        ys, xs = np.nonzero(np.abs(sc.image.astype(int) - bare.image.astype(int)).max(axis=2) > 8)
        assert xs.min() >= corners[:, 0].min() - 2 and xs.max() <= corners[:, 0].max() + 2
        toe = sc.truth["toes_px"][0 if side == "left" else 1][0]
        assert (xs.max() < toe) if side == "left" else (xs.min() > toe)
        assert 0.12 * sc.image.shape[1] < xs.min() and xs.max() < 0.88 * sc.image.shape[1]
    with pytest.raises(ValueError):
        scene_photo(**p, tube="middle")
