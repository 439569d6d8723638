"""Issue 16: a cast shadow beside the heap must not tilt the base line or the flanks.

60 photo-like scenes from :mod:`reposekit.synth_scenes` (a generator independent of the
measurement and of :mod:`reposekit.synth`): a lamp at one side casts the heap's shadow on
the table (length, darkness and softness varied, on either side), cameras 2-10 deg above
the table, roll up to 3 deg in half of them, side-lighting gradients, wood and plastic
tables with their front edge, a cloth or floor below. Truth: the flank lines' angles to
the table's edges, exact by construction; and the straight lines of each flank's outline as
drawn (its grains make it depart from the cone's by 0.13 deg rms), what the reading's own
errors are measured against where the two flanks' are compared.
"""

from __future__ import annotations

import numpy as np
import pytest

from reposekit.imaging import measure
from reposekit.synth_scenes import random_scene, scene_photo

SEEDS = range(0, 60)


@pytest.fixture(scope="module")
def results(measure_scenes):
    return measure_scenes("shadow", SEEDS)


def _errors(results, truth="deg"):
    """(left, right) measured - truth of each scene measured; NaN for a flank refused while
    the other was measured alone. ``truth``: ``"deg"`` the cone's tangent lines,
    ``"outline_deg"`` the straight lines of the outline as drawn, grains and all."""
    rows = []
    for t, m in results:
        if m.ok:
            rows.append([np.nan if got is None else got - t[f"{s}_{truth}"] for s, got in
                         (("left", m.left_deg), ("right", m.right_deg))])
    return np.array(rows)


def test_shadow_photos_are_measured_as_scenes_or_refused_for_a_reason(results):
    ok = [m for _, m in results if m.ok]
    assert len(ok) >= 0.9 * len(results), [(t["seed"], m.error) for t, m in results
                                            if not m.ok]
    assert all(m.mode == "both" or m.refused_flanks for m in ok)  # (no slope at a wall)
    # Read as a scene; where that failed early (the heap not told from the bands) and the
    # gray threshold gave a base line not along a table edge, that reading stands, and
    # says that its roll is not a level reference.
    scene = [m.base["method"] == "toes on level edges" for m in ok]
    assert np.mean(scene) >= 0.95
    for m in ok:
        if m.base["method"] != "toes on level edges":
            assert m.base["roll_source"] == "heap base" and "not" not in m.base["roll_is"][:5]
            assert "only if that line is level" in m.base["roll_is"]
    for _, m in results:
        if not m.ok:
            assert isinstance(m.error, str) and len(m.error) > 30


def test_flank_errors_mean_within_acceptance(results):
    err = np.abs(_errors(results))
    err = err[np.isfinite(err)]
    assert err.size >= 96
    assert err.mean() <= 0.3, f"mean {err.mean():.3f} deg"


def test_flank_errors_worst_within_acceptance(results):
    err = np.abs(_errors(results))
    assert np.nanmax(err) <= 1.0, f"worst {np.nanmax(err):.3f} deg"


def test_standard_errors_stay_honest_on_pictures_half_as_wide(measure_scenes, se_honesty):
    # The same scenes 400 px wide: the heaps 50 px high. A floor constant in degrees (0.12,
    # right for heaps 100 px high) left the errors 1.4 standard errors rms, 86 % within two;
    # the floor rises as the height falls.
    rms, within_2, n = se_honesty(measure_scenes("shadow", SEEDS, width=400))
    assert n >= 90
    assert 0.75 <= rms <= 1.2 and within_2 >= 0.88


def test_standard_errors_are_honest(results, se_honesty):
    # The shadow scenes 0-59: error over standard error rms near 1 and about 95 % within two
    # standard errors (the line fit's own standard error alone: rms 1.69, 82 %).
    rms, within_2, n = se_honesty(results)
    assert n >= 100
    assert 0.75 <= rms <= 1.2 and within_2 >= 0.88


def test_antisymmetric_part_against_the_cone_stays_bounded(results):
    # Against the cone's tangent lines the grains' own roughness (0.13 deg rms a flank, see
    # test_synth_scenes) is in each flank's error: 0.36 deg at worst (seed 29).
    e = _errors(results)
    assert np.nanmax(np.abs(e[:, 0] - e[:, 1]) / 2) <= 0.40


def test_shadow_does_not_tilt_the_flanks_apart(results):
    # A tilted base shows as opposite errors on the two flanks, (left - right) / 2. Measured
    # against the outline the picture shows (its straight lines over the fitted heights), so
    # that what is left is the reading's: 0.25 deg at worst (0.28 and 0.23 on shadow seeds
    # 1000-1059 and 3000-3059), where the grains' chance tilts add 0.36.
    e = _errors(results, "outline_deg")
    anti = np.abs(e[:, 0] - e[:, 1]) / 2
    assert np.nanmax(anti) <= 0.3, f"worst antisymmetric error {np.nanmax(anti):.3f} deg"
    flank = np.abs(e[np.isfinite(e)])
    assert flank.mean() <= 0.12 and flank.max() <= 1.0  # (0.08 and 0.49)


def test_roll_is_the_camera_roll_from_the_table_edges(results):
    for t, m in results:
        if not m.ok or m.base["method"] != "toes on level edges":
            continue
        assert m.base["roll_source"] == "level edges"
        assert "camera's roll" in m.base["roll_is"]
        assert abs(m.roll_deg - t["roll_deg"]) < 0.2, (t["seed"], m.roll_deg, t["roll_deg"])


def test_a_shadow_cut_away_is_said_and_on_the_right_side(results):
    said = []
    for t, m in results:
        if not m.ok:
            continue
        warned = any("cast shadow" in w for w in m.warnings)
        if warned:
            assert m.scene["shadow_side"] == t["shadow"]["side"], t["seed"]
            assert m.scene["shadow_px"], "the overlay needs the shadow's outline"
        said.append(warned)
    # Shadows on a table seen from 2 deg above are a few pixels thin, and a shadow cast
    # towards the back hides behind the heap: about three in four are found and said.
    assert np.mean(said) >= 0.7


def test_the_set_reproduces_the_issue_with_the_threshold_alone(results):
    # The same photos through the gray threshold and the heap's lower edge (the reading
    # before this issue) come out worse: the test set does contain the problem.
    worse = 0
    for t, m in [r for r in results if r[1].ok and not r[1].refused_flanks][:20]:
        sc = scene_photo(**random_scene(t["seed"], "shadow"))
        old = measure(sc.image[:, :, ::-1], base="bottom")
        if not old.ok:
            worse += 1
            continue
        e_old = max(abs(old.left_deg - t["left_deg"]), abs(old.right_deg - t["right_deg"]))
        e_new = max(abs(m.left_deg - t["left_deg"]), abs(m.right_deg - t["right_deg"]))
        worse += e_old > e_new + 0.5
    assert worse >= 10


def test_an_outline_broken_on_one_side_is_refused_not_read_as_a_slope_at_a_wall(
        measure_scenes, hue_blind):
    # Seed 27: along its lower left flank the heap is of the table's colour and darker
    # (read without its hue, as its shadow), so that side ends high; a heap standing on a
    # table has two flanks, so it is refused (one slope against a wall is asked for by name).
    # (Read with its hue the left flank is found, and refused as uncertain by 0.67 deg.)
    ((t, m),) = measure_scenes("shadow", [27])
    assert not m.ok and "ends high, with no flank" in m.error
    assert "ask for its flank by name" in m.error
    sc = scene_photo(**random_scene(27, "shadow"))
    one = measure(sc.image[:, :, ::-1], flanks="right")
    assert one.ok and one.mode == "right"
    assert abs(one.right_deg - t["right_deg"]) < 1.0


def test_a_stretch_of_outline_left_out_of_the_fit_is_said_and_drawn(measure_scenes):
    # Seed 1005 (an unseen draw): near the right toe, where the cast shadow meets it, the
    # outline runs along the shadow's rim for a few grains. The stretch is left out of the
    # fit, said, and drawn.
    from reposekit.imaging.overlay import draw_overlay

    ((t, m),) = measure_scenes("shadow", [1005])
    assert m.ok and abs(m.right_deg - t["right_deg"]) < 0.5
    runs = m.flanks["right"].left_out_px
    assert runs and all(len(r) >= 5 for r in runs)
    assert any("of the right flank's fitted outline was left out" in w for w in m.warnings)
    sc = scene_photo(**random_scene(1005, "shadow"))
    ov = draw_overlay(sc.image, m)
    x, y = (int(round(v)) for v in runs[0][len(runs[0]) // 2])
    patch = ov[y - 1:y + 2, x - 1:x + 2].reshape(-1, 3).astype(int)
    assert np.any((patch[:, 2] > 200) & (patch[:, 1] > 100) & (patch[:, 1] < 180)
                  & (patch[:, 0] < 60))                     # orange (BGR)


def test_a_table_of_the_walls_colour_seen_from_just_above_is_read_on_its_one_edge(results):
    # A white table before a white wall, the camera 2 deg above it: only the table's front
    # edge shows as a level edge. The gray threshold takes the table top in with the wall
    # and finds no heap inside the frame; read as a heap standing on that edge, it is
    # measured (seed 25 was refused as "cut by the right image border").
    t, m = results[list(SEEDS).index(25)]
    assert t["table"] == "white plastic" and t["elevation_deg"] < 3
    assert m.ok, m.error
    assert any("one level edge across the picture" in w for w in m.warnings)
    assert m.base["method"] == "toes on level edges"
    assert abs(m.left_deg - t["left_deg"]) < 0.5 and abs(m.right_deg - t["right_deg"]) < 0.5


def test_a_flank_whose_outline_was_lost_near_the_apex_is_refused(assert_flank_refused,
                                                                 hue_blind):
    # Wheat on oak seen from 19 deg above (bench seed 4163, an unseen draw): near the apex
    # the left flank's outline leaves its line, and 54 % of the upper half of its window is
    # left out of the fit. The line through what remains is 0.9 deg off. (Read earlier,
    # shadow seed 1379's line on such an outline came out 4.2 deg off with ok: true.)
    sc = scene_photo(**random_scene(4163, "bench"))
    t = sc.truth
    m = measure(sc.image[:, :, ::-1])
    assert_flank_refused(m, "left", "upper half of its fitted window", t)
    # (the stretches left out and the faint ones are also 43 % of the window, which the
    # untraced gate refuses: lifted too, to see the line)
    lifted = measure(sc.image[:, :, ::-1], limits={"min_scene_upper_fitted": 0.0,
                                                   "max_scene_weak_edge": 1.0,
                                                   "max_scene_texture_only": 1.0})
    assert lifted.ok and lifted.flanks["left"].fitted_share[1] < 0.5
    assert abs(lifted.left_deg - t["left_deg"]) > 0.6


def test_an_unseen_shadow_scene_gets_no_angle_two_degrees_off_with_ok_true(
        measure_scenes, assert_flank_refused, hide_hue):
    # Shadow seed 1302 (an unseen draw; pine and soy, the camera 7 deg above the table): the
    # lower part of the left flank's outline is lost against the table. Its fitted shares
    # are those of good flanks, but its angle is uncertain by 0.64 deg: refused (limit 0.4),
    # the right flank stands alone. Read without its hue (hide_hue) the toe
    # was placed high too, and at the old limit of 0.7 the left flank came out 2.9 deg off
    # with ok: true.
    ((t, m),) = measure_scenes("shadow", [1302])
    assert_flank_refused(m, "left", "its angle is uncertain by", t)
    hide_hue()
    ((t, m),) = measure_scenes("shadow", [1302])
    assert_flank_refused(m, "left", "its angle is uncertain by", t)
    sc = scene_photo(**random_scene(1302, "shadow"))
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_se_deg": 0.7})
    assert lifted.ok and 0.5 < lifted.flanks["left"].fit_se_deg <= 0.7
    assert abs(lifted.left_deg - t["left_deg"]) > 2.0


def test_a_gray_picture_of_a_scene_is_read_as_a_heap_on_the_table():
    # The same scenes as a monochrome camera sees them: without hue, a cast shadow cannot be
    # told from the heap by darkening every channel alike, but the bands still model what
    # surrounds the heap. Read by the gray threshold alone, 10 of shadow scenes 0-59 were
    # measured, the others refused for reasons such as "the heap is only 1 px high" (the
    # threshold split the dark floor from the rest), 0.43 deg mean, 1.51 at worst; read as
    # heaps on the table, 57 are, 0.20 deg mean.
    import cv2

    for seed in range(12):
        sc = scene_photo(**random_scene(seed, "shadow"))
        m = measure(cv2.cvtColor(sc.image, cv2.COLOR_BGR2GRAY))
        assert m.ok and m.base["method"] == "toes on level edges", (seed, m.error)
        for side in ("left", "right"):
            if getattr(m, f"{side}_deg") is not None:
                assert abs(getattr(m, f"{side}_deg") - sc.truth[f"{side}_deg"]) < 0.6, seed


def _read_within(pictures, bound: float = 0.7) -> list:
    """Measure each ``(image, truth)`` (image BGR) of ``pictures``; every flank reported must
    be within ``bound`` deg of its truth. Returns the measurements."""
    out = []
    for img, truth in pictures:
        m = measure(np.ascontiguousarray(img[:, :, ::-1]))
        for side in ("left", "right"):
            if m.ok and getattr(m, f"{side}_deg") is not None:
                assert abs(getattr(m, f"{side}_deg") - truth[f"{side}_deg"]) < bound, side
        out.append(m)
    return out


@pytest.mark.parametrize("light, at_least", [("vignette", 11), ("lamp", 11),
                                             ("lamp-side", 11), ("window", 11)])
def test_uneven_light_does_not_make_the_whole_middle_a_heap(load_benchmark, light, at_least):
    # The bands read in the margins are lit otherwise than the same bands at the middle (a
    # lens darkening the corners by 30 %; a lamp's pool of light, 15 % brighter at the
    # middle or 20 % off to the right; a window's light from the left, overexposing the wall
    # beside it), and the model, carrying the margins' levels across by a straight line,
    # found the whole middle different from it ("the heap touches the top image border").
    # With a lens's fall-off read from the wall's rows alone, 53, 4, 2 and 32 of shadow
    # scenes 0-59 were measured (none vignetted without it). The light's field, fitted to
    # the blocks of wall and table that differ from the model by a gray ratio alone, now
    # scales the model, and overexposed pixels are no evidence: 58, 58, 59 and 44. A margin
    # strip clipped at white is given the colour the light's line through the rest of its
    # rows reaches there (it was carried as white, darker than the wall beyond it): the
    # window's 44 became 55 (of these 12: 8, now 11).
    lit = load_benchmark("scene_accuracy")._perturbations()[light]
    scenes = [scene_photo(**random_scene(seed, "shadow")) for seed in range(12)]
    ms = _read_within((lit(sc.image), sc.truth) for sc in scenes)
    assert sum(m.ok for m in ms) >= at_least


def test_a_faint_fall_off_on_a_smooth_wall_is_light_not_heap(load_benchmark):
    # A lens darkening the corners by 8 % departs from the margins' straight line by under
    # the 4 % the light's field was fitted from, yet on a smooth wall that is more than the
    # evidence's unit: 10 of shadow scenes 0-11 were measured; the field is now fitted from
    # 1.5 %: all 12.
    vignetted = load_benchmark("scene_accuracy")._vignetted
    scenes = [scene_photo(**random_scene(seed, "shadow")) for seed in range(12)]
    assert all(m.ok for m in _read_within((vignetted(sc.image, 0.08), sc.truth)
                                          for sc in scenes))


def test_a_tiled_wall_is_a_pattern_of_the_bands_not_the_heap():
    # Tiles 4-7 % of the width across, each up to 3 % brighter or darker than the next,
    # between darker grout lines: the model carries each row's mean colour from the margins,
    # and the grout and the tiles departed from it ("the heap touches the top image border":
    # 1 of shadow scenes 0-11 measured). The margins show the same departures; the heap must
    # stand out more than they do there: all 12.
    scenes = [scene_photo(**{**random_scene(seed, "shadow"), "wall": "tiles",
                             "tile_frac": 0.04 + 0.015 * (seed % 3)}) for seed in range(12)]
    assert all(m.ok for m in _read_within((sc.image, sc.truth) for sc in scenes))


def test_tiles_wider_than_half_a_margin_strip_are_the_walls_pattern_too():
    # Tiles 8-10 % of the width across: a margin strip's outer half may hold no upright
    # grout line, and the pattern's floor, the least of the whole strip's and its outer
    # half's, stayed at 1 there (so that a toe in the strip's inner half is not taken for a
    # pattern): the grout lines above the heap differed from the bands and joined it. On
    # the wall no toe reaches the margins, and the whole strip counts: 4 of shadow scenes
    # 0-11 were measured, now all 12.
    scenes = [scene_photo(**{**random_scene(seed, "shadow"), "wall": "tiles",
                             "tile_frac": 0.08 + 0.01 * (seed % 3)}) for seed in range(12)]
    assert all(m.ok for m in _read_within((sc.image, sc.truth) for sc in scenes))


def test_a_heap_framed_wide_is_read_in_narrower_margin_strips():
    # Footprints reaching to 11 % of the width from either side, into the strips the bands
    # are read in (2-12 %): "the heap or its cast shadow reaches into the picture's margins"
    # for 10 of shadow scenes 0-11. The bands are then read in strips at 1-6 %, and it is
    # said: all 12.
    scenes = [scene_photo(**{**random_scene(seed, "shadow"), "radius_frac": 0.39,
                             "heap_x_frac": 0.0}) for seed in range(12)]
    ms = _read_within((sc.image, sc.truth) for sc in scenes)
    assert all(m.ok for m in ms)
    assert sum(any("narrower strips" in w for w in m.warnings) for m in ms) >= 10


def test_a_heap_framed_wider_than_the_narrower_strips_is_refused_saying_how_to_frame_it():
    # Footprints reaching to 4 % of the width from either side, into the narrower strips
    # too: no band is read clear of the heap, so the picture is refused, and the reason
    # says where the margins are and what to do.
    for seed in range(4):
        sc = scene_photo(**{**random_scene(seed, "shadow"), "radius_frac": 0.46,
                            "heap_x_frac": 0.0})
        m = measure(sc.image[:, :, ::-1])
        assert not m.ok and m.left_deg is None and m.right_deg is None
        assert "reaches into the picture's margins" in m.error
        assert "outer 12% of the width" in m.error and "more of the table" in m.error


def test_the_pattern_floor_is_the_margins_pattern_and_not_a_toe_in_one_margin():
    # Evidence of a plain background (noise under 1): the floor is 1 everywhere. Vertical
    # stripes of evidence 3 across the top half (grout, in both margins and between): the
    # floor there is raised above 3, and below stays 1. A blob of evidence 5 in the inner
    # half of the left margin only (a heap's toe reaching into it): the floor stays 1 there.
    from reposekit.imaging.scene import STRIP, LevelLines, _pattern_floor

    h, w = 200, 400
    rng = np.random.default_rng(0)
    ev = rng.uniform(0.0, 0.8, (h, w)).astype(np.float32)
    (a0, a1), (b0, b1) = ((int(a * w), int(b * w)) for a, b in STRIP)
    xl, xr = (a0 + a1) / 2, (b0 + b1) / 2
    args = ((a0, a1), (b0, b1), xl, xr, LevelLines(xl, 0.0), 2.0)
    assert np.all(_pattern_floor(ev, *args) == 1.0)
    tiled = ev.copy()
    tiled[:100, ::10] = 3.0
    floor = _pattern_floor(tiled, *args)
    assert floor[:90].min() > 3.0 and np.all(floor[110:] == 1.0)
    toe = ev.copy()
    toe[150:190, (a0 + a1) // 2:a1 + 20] = 5.0
    assert np.all(_pattern_floor(toe, *args) == 1.0)
    # Upright grout lines in the strips' inner halves only (tiles wider than half a strip):
    # above the wall's foot (row 100 in both strips) the whole strip counts, below it the
    # toe there still does not raise the floor.
    wide = ev.copy()
    for a, b in (((a0 + a1) // 2 + 2, a1), (b0, (b0 + b1) // 2 - 2)):
        wide[:100, a:b:8] = 3.0
    assert np.all(_pattern_floor(wide, *args) == 1.0)
    feet = {"wall_ends": (100.0, 100.0)}
    floor = _pattern_floor(wide, *args, **feet)
    assert floor[:90].min() > 3.0 and np.all(floor[110:] == 1.0)
    assert np.all(_pattern_floor(toe, *args, **feet) == 1.0)


def test_a_channel_the_model_has_clipped_is_left_out_of_the_shadows_ratio():
    # A pale table under a warm white balance: the model's red is at white (the true red
    # above it). A shadow darkening the table by 0.7 in every channel keeps red at 0.82 of
    # the clipped level: read over all three channels, its ratio departs from gray by 0.11
    # (the shadow was taken for the heap and a flank put 2.7 deg off with ok: true); with
    # the clipped channel left out, by under 0.01. A pixel darker in red than the others'
    # ratio is no shadow (its red is below what any level over white would give).
    from reposekit.imaging.scene import _gray_ratio

    model = np.array([[[100.0, 200.0, 255.0]]], np.float32)
    shadow = np.array([[[70.0, 140.0, 210.0]]], np.float32)   # 0.7 x (100, 200, 300)
    k, chroma = _gray_ratio(shadow, model)
    assert abs(k[0, 0] - 0.70) < 0.01 and chroma[0, 0] < 0.01
    heap = np.array([[[70.0, 140.0, 150.0]]], np.float32)
    assert _gray_ratio(heap, model)[1][0, 0] > 0.1
    # (no clipped channel: as before, the mean of the three)
    k, chroma = _gray_ratio(shadow, np.array([[[100.0, 200.0, 300.0]]], np.float32))
    assert abs(k[0, 0] - 0.70) < 0.01 and chroma[0, 0] < 0.01


def test_the_lights_field_is_recovered_under_a_heap_and_not_invented():
    # A wall and a table (two bands), lit by a pool of light off the middle, with a rough
    # green patch standing for the heap: the field found is the light's over the straight
    # line the band model draws between the margins (which it departs from by up to 15 %,
    # 8.5 % rms), to 0.5 % rms (2.5 % at worst, below the patch where the wall's rows end)
    # and to 1.5 % under the patch; the same scene evenly lit gives none.
    from reposekit.imaging.scene import STRIP, _illumination_gain

    h, w = 300, 480
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    bands = np.where(yy < 150, 200.0, 120.0)[..., None] * np.array([1.0, 0.95, 0.9])
    img = bands + rng.normal(0.0, 1.0, (h, w, 3))
    patch = (np.hypot(xx - 230, (yy - 170) * 1.5) < 70)
    img[patch] = [60.0, 150.0, 60.0] + rng.normal(0.0, 25.0, (int(patch.sum()), 3))
    tex_ratio = np.where(patch, 4.0, 1.0)
    (a0, a1), (b0, b1) = ((int(a * w), int(b * w)) for a, b in STRIP)
    xl, xr = (a0 + a1) / 2, (b0 + b1) / 2
    light = 0.8 + 0.25 * np.exp(-(((xx - 0.35 * w) / (0.4 * w)) ** 2
                                   + ((yy - 0.4 * h) / (0.5 * h)) ** 2))
    # (what the band model carries: each row's light at the strips, joined by a line)
    s = np.clip((xx - xl) / (xr - xl), 0, 1)
    line = light[:, [int(xl)]] * (1 - s) + light[:, [int(xr)]] * s
    assert _illumination_gain(bands.astype(np.float32), bands.astype(np.float32), tex_ratio,
                              (a0, a1), (b0, b1)) is None
    assert _illumination_gain(img.astype(np.float32), bands.astype(np.float32), tex_ratio,
                              (a0, a1), (b0, b1)) is None
    # (nor by a smooth patch of the bands' own hue, 40 % darker: no light makes that)
    flat = np.where(patch[..., None], 0.6 * bands, bands) + rng.normal(0.0, 1.0, (h, w, 3))
    assert _illumination_gain(flat.astype(np.float32), bands.astype(np.float32),
                              np.ones((h, w)), (a0, a1), (b0, b1)) is None
    gain = _illumination_gain((img * light[..., None]).astype(np.float32),
                              (bands * line[..., None]).astype(np.float32), tex_ratio,
                              (a0, a1), (b0, b1))
    assert gain is not None
    want = light / line
    mid = np.zeros((h, w), bool)
    mid[:h - 16, a1:b0] = True      # (the last rows, short of a block, are extrapolated)
    err = np.abs(gain / want - 1.0)
    assert np.abs(want[mid] - 1).max() > 0.1           # (a field worth finding)
    assert np.sqrt(np.mean(err[mid & ~patch] ** 2)) < 0.005
    assert err[mid & ~patch].max() < 0.025, err[mid & ~patch].max()
    assert err[patch].max() < 0.015, err[patch].max()


@pytest.mark.parametrize("left", [True, False])
def test_an_overexposed_margin_strip_is_given_the_colour_the_light_would_have_given(left):
    # A wall lit by a window beside it, 1.4 times brighter at that margin than the wall's
    # tone and 0.8 at the other, clipped at white there; a dark heap in the lower rows
    # takes a third of them. The clipped strip's colour over the other's is the light's
    # ratio between the two strips' centres, whatever the heap.
    from reposekit.imaging.scene import STRIP, _unclipped_ratio

    h, w = 200, 600
    rng = np.random.default_rng(5)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    (a0, a1), (b0, b1) = ((int(a * w), int(b * w)) for a, b in STRIP)
    xl, xr = (a0 + a1) / 2, (b0 + b1) / 2
    q = xx / (w - 1) if left else 1 - xx / (w - 1)
    light = 1.4 - 0.6 * q
    tone = np.array([190.0, 200.0, 210.0])
    img = np.clip(tone * light[..., None] + rng.normal(0, 2.0, (h, w, 3)), 0, 255)
    heap = (yy > 100) & (np.abs(xx - 300) < 100)
    img[heap] = 60.0
    sig_l, sig_r = img[:, a0:a1].mean(axis=1), img[:, b0:b1].mean(axis=1)
    clipped, other = (sig_l, sig_r) if left else (sig_r, sig_l)
    flat = clipped.min(axis=1) >= 245
    assert flat.all()
    r = _unclipped_ratio(img.astype(np.float32), flat, other, (a1, b0), (xl, xr), left)
    c_near, c_far = (xl, xr) if left else (xr, xl)
    want = (1.4 - 0.6 * (c_near / (w - 1) if left else 1 - c_near / (w - 1))) / (
        1.4 - 0.6 * (c_far / (w - 1) if left else 1 - c_far / (w - 1)))
    # (to 1.5 %: the pixels kept just short of white are those the noise made darker)
    assert r == pytest.approx(np.full(3, want), rel=0.015)
    # Nothing left to say: the whole near half clipped.
    assert _unclipped_ratio(np.full((h, w, 3), 255.0, np.float32), flat, other, (a1, b0),
                            (xl, xr), left) is None


def test_the_shaded_side_of_a_dark_heap_of_the_tables_hue_is_heap_not_shadow(
        load_benchmark, monkeypatch):
    # Scene 1063 of the independent generator (brown seeds on wood, lit from the left, its
    # shadow cast to the right): the heap's shaded side is dark and of the table's hue, as
    # a shadow is, and was cut from the heap with the shadow, its right side "ending high".
    # It keeps its grains' contrast as its light falls, which a shadow on the table does not.
    from reposekit.imaging import scene

    gen = load_benchmark("independent_scenes")
    bgr, truth = gen.make_scene(1063)
    _, img = gen._jpeg(bgr, truth["_jpeg_q"])
    rgb = np.ascontiguousarray(img[:, :, ::-1])
    m = measure(rgb)
    assert m.ok, m.error
    for side in ("left", "right"):
        assert abs(getattr(m, f"{side}_deg") - truth[f"{side}_deg"]) < 0.3, m.summary()
    assert any("cast shadow on the table beside the right toe" in w for w in m.warnings)
    monkeypatch.setattr(scene, "SHADOW_MAX_TEXTURE", float("inf"))
    before = measure(rgb)
    assert not before.ok and "right side of the heap" in before.error
    assert "ends high" in before.error
