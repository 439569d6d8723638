"""A camera turned about the vertical: the table's edges converge, and the level at the heap
is that of the converging lines where it stands, not any one edge's."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from reposekit.imaging.scene import LevelEdge, LevelLines, level_edges, level_lines, segment_scene
from reposekit.synth_scenes import random_scene, scene_photo, turn_camera

SEEDS = range(100, 160)


def _pencil_edges(rows, a, b, x0=40.0, x1=760.0, contrast=80.0):
    """Level edges on the lines y = y0 + (x - x0) (a + b y0) through rows ``rows`` at x0."""
    out = []
    for y0 in rows:
        s = a + b * y0
        out.append(LevelEdge(y0, y0 + (x1 - x0) * s, x0, x1, contrast,
                             math.degrees(math.atan(s))))
    return out


def test_converging_edges_give_the_lines_through_a_vanishing_point():
    a, b = 0.01, 6e-5                       # tilts 0.9 deg at row 100 to 2.1 at row 450
    edges = _pencil_edges([100.0, 300.0, 450.0], a, b)
    lines, kept = level_lines(edges)
    assert not lines.parallel and len(kept) == 3
    assert lines.a == pytest.approx(a, abs=1e-6) and lines.b == pytest.approx(b, rel=1e-3)
    # A point between the edges: the line through it passes the vanishing point too.
    x, y = 400.0, 220.0
    y0 = (y - a * (x - 40.0)) / (1 + b * (x - 40.0))
    assert lines.roll_at(x, y) == pytest.approx(math.degrees(math.atan(a + b * y0)), abs=1e-9)
    # (edges of one table converge to one point: each line's row there is the same)
    vx = 40.0 - 1 / b
    ys = [y0 + (vx - 40.0) * (a + b * y0) for y0 in (100.0, 300.0, 450.0)]
    assert np.ptp(ys) < 1e-6


def test_parallel_edges_stay_parallel_and_noise_does_not_converge_them():
    rng = np.random.default_rng(3)
    for _ in range(50):
        tilt = rng.uniform(-3, 3)
        edges = [LevelEdge(y, y + 720 * math.tan(math.radians(tilt + d)), 40.0, 760.0, 60.0,
                           tilt + d) for y, d in zip((120.0, 330.0, 360.0),
                                                     rng.normal(0, 0.03, 3), strict=True)]
        lines, kept = level_lines(edges)
        assert lines.parallel and len(kept) == 3


def test_an_edge_off_the_others_is_dropped_not_taken_for_convergence():
    # Three parallel edges and a fourth tilted 2 deg off: no line through all fits better.
    edges = _pencil_edges([100.0, 250.0, 400.0], 0.02, 0.0)
    edges.append(_pencil_edges([300.0], 0.02 + math.tan(math.radians(2.0)), 0.0)[0])
    lines, kept = level_lines(sorted(edges, key=lambda e: e.y_left))
    assert lines.parallel and len(kept) == 3
    assert math.degrees(math.atan(lines.a)) == pytest.approx(math.degrees(math.atan(0.02)))


def test_two_edges_converging_more_than_a_turned_camera_would_are_not_a_pencil():
    edges = _pencil_edges([150.0, 400.0], 0.0, math.tan(math.radians(4.0)) / 250.0)
    lines, kept = level_lines(edges)
    assert lines.parallel and len(kept) == 1


def test_the_background_model_follows_converging_bands():
    # Wall, table top and a dark cloth, their boundaries converging as a turned camera sees
    # them: modelled along converging lines nothing differs from the bands; along one tilt,
    # the band boundaries in the middle of the picture are pixels off the model.
    h, w = 480, 800
    a, b = 0.005, 8e-5
    ys, xs = np.mgrid[0:h, 0:w].astype(float)
    x0 = 0.07 * w
    row0 = (ys - a * (xs - x0)) / (1 + b * (xs - x0))    # each pixel's line, at column x0
    img = np.where(row0 < 200, 200.0, np.where(row0 < 380, 120.0, 35.0))
    img = cv2.GaussianBlur(img, (0, 0), 1.0)
    img = np.repeat(img[..., None], 3, axis=2)
    img += np.random.default_rng(0).normal(0, 2.0, img.shape)
    img = np.clip(img, 0, 255).astype(np.uint8)
    edges = level_edges(img)
    lines, kept = level_lines(edges)
    assert not lines.parallel and len(kept) == 2
    pencil = segment_scene(img, kept, lines)
    flat = segment_scene(img, kept, math.degrees(math.atan(lines.a + lines.b * 200)))
    assert pencil.heap.sum() == 0

    def worst_residual(classes):   # (the middle third, where the model is carried furthest)
        return np.quantile(np.linalg.norm(classes.residual[:, w // 3: 2 * w // 3], axis=2),
                           0.999)

    assert worst_residual(pencil) < 25 < 50 < worst_residual(flat)   # (15 and 66)


def test_turning_the_camera_maps_the_truth_with_the_picture():
    sc = scene_photo(**random_scene(104, "bench"))
    same = turn_camera(sc, 0.0)
    assert np.array_equal(same.image, sc.image)
    for k in ("left_deg", "right_deg", "roll_deg"):
        assert same.truth[k] == pytest.approx(sc.truth[k], abs=1e-9)
    turned = turn_camera(sc, 5.0)
    # The table's front edge, found in the turned picture, lies where the truth maps it.
    (fx0, fy0), (fx1, fy1) = turned.truth["table_front_px"]
    front = math.degrees(math.atan2(fy1 - fy0, fx1 - fx0))
    found = [e.roll_deg for e in level_edges(turned.image)]
    assert min(abs(r - front) for r in found) < 0.1
    # A turned camera sees the edges converge: the front edge and the back one differ.
    (bx0, by0), (bx1, by1) = turned.truth["table_back_px"]
    assert abs(front - math.degrees(math.atan2(by1 - by0, bx1 - bx0))) > 0.3


@pytest.mark.parametrize("yaw", [4.0, -6.0])
def test_a_turned_camera_reads_the_level_where_the_heap_stands(yaw):
    # Before the level followed converging edges, turned by 4 deg: 46 of 60 measured, 0.35 deg
    # mean, 1.89 at worst ("the heap is only 1 px high"; the shadow scenes 3.06 deg off with
    # ok: true). A single level edge still gives its own tilt, the one case left.
    from reposekit.imaging import measure

    results = []
    for s in SEEDS:
        sc = turn_camera(scene_photo(**random_scene(s, "bench")), yaw)
        results.append((sc.truth, measure(sc.image[:, :, ::-1])))
    ok = [(t, m) for t, m in results if m.ok]
    assert len(ok) >= 0.95 * len(results)
    err = np.abs([getattr(m, f"{s}_deg") - t[f"{s}_deg"] for t, m in ok
                  for s in ("left", "right") if getattr(m, f"{s}_deg") is not None])
    assert err.mean() <= 0.3 and err.max() <= 1.0, (err.mean(), err.max())
    converged = [m for _, m in ok if any("edges converge" in w for w in m.warnings)]
    assert len(converged) >= 0.5 * len(ok)
    assert all(abs(m.roll_deg - t["roll_deg"]) <= 0.5 for t, m in ok)


def test_level_lines_of_parallel_edges_are_one_roll():
    lines = LevelLines(40.0, math.tan(math.radians(1.5)))
    assert lines.parallel
    assert lines.roll_at(10.0, 500.0) == pytest.approx(1.5)
    assert np.allclose(lines.slope_at(np.arange(3.0), np.arange(3.0)), lines.a)
