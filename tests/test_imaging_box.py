"""A slope against a box's wall in a bench scene (``synth_scenes.scene_photo(box=...)``).

A box or pumping-plate test leaves one slope, from the table up to the box's wall. Seen
from the front the wall is a board standing edge-on at the heap's top, higher than the
heap: the outline's top is then the wall's, not the heap's. The flank asked for by name
is measured from the table up to the wall's face; read without a name, the picture gives
that one slope or a refusal, never a number degrees off.
"""

from __future__ import annotations

import numpy as np
import pytest

from reposekit.imaging import measure
from reposekit.synth_scenes import random_scene, scene_photo

#: Bench scenes (the parameters of the bench test set), the box on alternate sides.
CASES = [(s, "right" if s % 2 == 0 else "left") for s in range(100, 140)]


@pytest.fixture(scope="module")
def results():
    out = []
    for s, box in CASES:
        sc = scene_photo(**{**random_scene(s, "bench"), "box": box})
        flank = "left" if box == "right" else "right"
        img = sc.image[:, :, ::-1]
        out.append((sc.truth, flank, measure(img, flanks=flank), measure(img)))
    return out


def test_the_scene_has_one_flank_and_the_box(results):
    for t, flank, _, _ in results:
        other = "right" if flank == "left" else "left"
        assert t[f"{other}_deg"] is None and t[f"{flank}_deg"] > 20
        (x0, y0), (x1, y1) = t["box_px"]
        apex_x, apex_y = t["apex_px"]
        # The wall stands at the top (its corners' x differ by the roll times its height)...
        assert min(x0, x1) - 10 <= apex_x <= max(x0, x1) + 10
        assert min(y0, y1) < apex_y - 10                        # ... and above it
    with pytest.raises(ValueError, match="box must be"):
        scene_photo(box="front")


def test_the_flank_asked_for_is_measured_up_to_the_wall(results):
    errs = [getattr(m, f"{flank}_deg") - t[f"{flank}_deg"]
            for t, flank, m, _ in results if m.ok]
    assert len(errs) >= 0.9 * len(results)
    assert np.mean(np.abs(errs)) <= 0.3
    assert np.max(np.abs(errs)) <= 1.0
    for _t, flank, m, _ in results:
        if m.ok:
            assert m.mode == flank
            assert m.base["roll_source"] == "level edges"


def test_the_height_is_the_heaps_at_the_wall_not_the_walls(results):
    checked = 0
    for t, flank, m, _ in results:
        if not m.ok or m.base["roll_source"] != "level edges":
            continue
        toe = t["toes_px"][0 if flank == "left" else 1]
        r = np.radians(t["roll_deg"])
        # height of the apex above the toe, across the level direction
        dx, dy = t["apex_px"][0] - toe[0], t["apex_px"][1] - toe[1]
        height = abs(-dx * np.sin(r) + dy * np.cos(r))
        top = min(t["box_px"][0][1], t["box_px"][1][1])
        wall = abs(-(t["apex_px"][0] - toe[0]) * np.sin(r) + (top - toe[1]) * np.cos(r))
        # (the heap's top against the wall is rounded a little below the cone's apex)
        assert 0.85 * height < m.height_px < 1.1 * height < 0.9 * wall, (
            t["seed"], m.height_px, height, wall)
        assert any("top is a wall's standing above the heap" in w for w in m.warnings)
        checked += 1
    assert checked >= 30


def test_without_a_name_one_slope_or_a_refusal_never_a_wrong_number(results):
    measured = 0
    for t, flank, _, m in results:
        if not m.ok:
            continue
        measured += 1
        assert m.mode == flank, (t["seed"], m.mode)     # no flank on the box's side
        err = getattr(m, f"{flank}_deg") - t[f"{flank}_deg"]
        assert abs(err) <= 1.0, (t["seed"], err)
    # Most are read as the one slope against the wall.
    assert measured >= 0.5 * len(results)


def test_a_base_line_along_half_a_footprint_is_not_taken_for_a_rolled_camera():
    # A white table before a white wall, seen from 12 deg above (bench seed 1120, an unseen
    # draw, the box on the right): only the table's front edge shows across the picture,
    # so the gray threshold reads the picture first. Its base line, fitted under one slope
    # against the wall, follows half of the footprint's curve and is tilted 6.4 deg; the
    # left flank came out 23 deg off with ok: true, the front edge's +0.3 deg only warned.
    # A threshold line leaning over 1.5 deg from the one level edge is refused: asked for
    # by name the flank is then read as standing on that edge, within 0.3 deg.
    sc = scene_photo(**{**random_scene(1120, "bench"), "box": "right"})
    t = sc.truth
    named = measure(sc.image[:, :, ::-1], flanks="left")
    assert named.ok and abs(named.left_deg - t["left_deg"]) < 0.3, named.summary()
    assert abs(named.roll_deg - t["roll_deg"]) < 0.2
    auto = measure(sc.image[:, :, ::-1])
    assert not auto.ok or abs(auto.left_deg - t["left_deg"]) < 1.0
    if not auto.ok:
        assert "from the long straight edge across the picture (limit 1.5)" in auto.error
