"""Issue 19: find the heap in an ordinary bench scene.

60 scenes from :mod:`reposekit.synth_scenes`: a light wall, a wooden or plastic table
seen from 0-20 deg above its top (the top a band of varied depth, its front edge and
face in view), a dark, checked or striped cloth or a floor below, seeds within 15 % of
the table's gray level (their hue and texture differ), a cast shadow in half of them.
Truth: the outline's angles to the table's edges (foreshortened for a raised camera:
see docs/measurement.md).
"""

from __future__ import annotations

import glob
import os

import cv2
import numpy as np
import pytest

from reposekit.imaging import measure, measure_image
from reposekit.imaging.overlay import draw_overlay
from reposekit.imaging.perspective import cone_angle_from_silhouette
from reposekit.imaging.pipeline import outline_floor_deg
from reposekit.imaging.scene import level_edges
from reposekit.synth import read_truth
from reposekit.synth_scenes import TABLES, random_scene, scene_photo

SEEDS = range(100, 160)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def results(measure_scenes):
    return measure_scenes("bench", SEEDS)


def test_every_scene_is_measured_or_refused_for_a_reason(results):
    measured = [m.ok for _, m in results]
    assert np.mean(measured) >= 0.85
    for _, m in results:
        if not m.ok:
            assert isinstance(m.error, str) and len(m.error) > 30
            assert m.left_deg is None and m.right_deg is None


def test_at_least_95_percent_of_scenes_are_measured(results):
    assert np.mean([m.ok for _, m in results]) >= 0.95


def _errors(results):
    """|measured - truth| of every flank measured (one alone where the other was refused)."""
    return np.abs([getattr(m, f"{s}_deg") - t[f"{s}_deg"] for t, m in results if m.ok
                   for s in ("left", "right") if getattr(m, f"{s}_deg") is not None])


def test_flank_errors_mean_within_acceptance(results):
    err = _errors(results)
    assert err.size >= 78
    assert err.mean() <= 0.3, f"mean {err.mean():.3f} deg"
    assert err.max() <= 1.5, f"worst {err.max():.3f} deg"


def test_flank_errors_worst_within_acceptance(results):
    err = _errors(results)
    assert err.max() <= 1.0, f"worst {err.max():.3f} deg"


def test_standard_errors_are_honest(results, se_honesty):
    # The bench scenes 100-159: error over standard error rms near 1 and about 95 % within two
    # standard errors (the line fit's own standard error alone: rms 1.66, 81 %).
    rms, within_2, n = se_honesty(results)
    assert n >= 100
    assert 0.75 <= rms <= 1.2 and within_2 >= 0.88


def test_seeds_strewn_around_the_heap_change_nothing_that_matters(measure_scenes):
    # Lifting a cylinder strews seeds on the table around the toes: 60 of them around each
    # heap of the test set, most within a fifth of the footprint's radius, touching it or
    # not. They are specks beside the heap, not its outline or the table's edges.
    results = measure_scenes("bench", SEEDS, loose_seeds=60)
    measured = sum(m.ok for _, m in results)
    assert measured >= 0.95 * len(results)
    err = _errors(results)
    assert err.mean() <= 0.3 and err.max() <= 1.0, (err.mean(), err.max())
    assert max(abs(m.roll_deg - t["roll_deg"]) for t, m in results if m.ok) <= 0.2


@pytest.mark.parametrize("extra,share,warning", [
    ({}, 0.95, "left out: the heap is read alone"),
    ({"loose_seeds": 40}, 0.85, "comes down to the table between them")])
def test_the_lifted_cylinder_standing_beside_the_heap_is_left_out(extra, share, warning):
    # The tube stands 2 % of the width beside the footprint, on alternate sides: the mask's
    # cleaning joins it to the heap, whose outline then "ends high" at its top (42 of these 60
    # measured before the heap's part was read alone). Seeds strewn between them join them
    # in the mask itself; the outline comes down to the table between them and is cut there
    # (34 of 60 measured before).
    results = []
    for s in SEEDS:
        sc = scene_photo(**random_scene(s, "bench"), tube="left" if s % 2 == 0 else "right",
                         **extra)
        results.append((sc.truth, measure(sc.image[:, :, ::-1])))
    assert all(t["tube_px"] is not None for t, _ in results[:10])
    ok = [(t, m) for t, m in results if m.ok]
    assert len(ok) >= share * len(results)
    err = _errors(ok)
    assert err.mean() <= 0.3 and err.max() <= 1.0, (err.mean(), err.max())
    assert sum(any(warning in w for w in m.warnings) for _, m in ok) >= 10
    # Where the outline still ends high on both sides, the reason names what it ran into
    # (it said "walls or the image border": there are neither).
    scene = [m.error.split("(read as a heap standing on the table)")[0] for _, m in results
             if not m.ok]
    high = [e for e in scene if "ends high on both sides" in e]
    assert all("something standing beside it" in e for e in high), high
    if extra:  # (the strewn seeds join the tube to the heap: such refusals are there)
        assert len(high) >= 3, high


def test_an_outline_is_cut_where_it_comes_down_to_the_table_between_two_things():
    from reposekit.imaging.pipeline import _beside_cut

    u = np.arange(300.0)
    heap = np.clip(60 - 0.6 * np.abs(u - 200), 0, None)           # toes at 100 and 300
    tube = np.where((u >= 20) & (u < 45), 90.0, 0.0)                # taller, narrow
    keep = _beside_cut(u, np.maximum(heap, tube) + 1.0)
    assert keep[95:].all() and not keep[:50].any()     # (cut mid-way along the gap)
    assert _beside_cut(u, heap + 1.0).all()                         # a heap alone
    wall = np.where(u < 200, 0.6 * u, 0.0)                          # a slope up to a wall
    assert _beside_cut(u, wall + 1.0).all()


def _wood_coloured_scenes(first: int, n: int) -> list[int]:
    """The first ``n`` bench seeds from ``first`` that draw a wooden table and seeds of a
    wood's colour (lentil, wheat, pepper, soy): chosen by what they draw, not how they read."""
    seeds, s = [], first
    while len(seeds) < n:
        p = random_scene(s, "bench")
        if TABLES[p["table"]][1] and p["seeds"] in ("lentil", "wheat", "pepper", "soy"):
            seeds.append(s)
        s += 1
    return seeds


def test_standard_errors_stay_honest_where_the_outline_barely_stands_out(measure_scenes):
    # Where a flank's outline steps up from the table by under 13 times the noise, the line
    # fit's standard error with the outline's floor erred 1.36 standard errors rms (85 %
    # within two) on these scenes: noise moves such an outline by stretches, which tilt the
    # line without scattering about it. The faint outline's term brings them to about 1.
    results = measure_scenes("bench", _wood_coloured_scenes(20000, 80))
    faint = [(m.flanks[s], m.height_px, f.deg - t[f"{s}_deg"]) for t, m in results if m.ok
             for s, f in m.flanks.items() if f.edge_step is not None and f.edge_step < 13]
    assert len(faint) >= 30
    err = np.array([e for _, _, e in faint])
    se = np.array([f.se_deg for f, _, _ in faint])
    old = np.array([np.hypot(f.fit_se_deg, outline_floor_deg(h)) for f, h, _ in faint])
    z, z_old = err / se, err / old
    assert np.sqrt(np.mean(z_old**2)) > 1.25      # (what the term is for)
    assert 0.8 <= np.sqrt(np.mean(z**2)) <= 1.2 and np.mean(np.abs(z) <= 2) >= 0.85
    assert all(f.se_deg > np.hypot(f.fit_se_deg, outline_floor_deg(h)) for f, h, _ in faint)


def test_refusals_say_the_heap_could_not_be_told_from_the_table(results):
    # The scenes refused are those where the heap's outline cannot be told from the
    # table and wall: each reason says so (a ragged outline, a weak step from the bands,
    # no straight flank), not that something else went wrong.
    reasons = ("too close to them in colour and texture", "the contour is not a slope",
               "ends high, with no flank")
    for t, m in results:
        if not m.ok:
            assert any(r in m.error for r in reasons), (t["seed"], m.error)


def test_a_heap_of_the_tables_colour_and_hue_is_refused_for_that_reason(hue_blind):
    # Soy on pine at the table's gray level: the same hue, the same brightness; only
    # the grains' texture differs, too little to trace the left flank's outline from
    # 15 deg above. Along most of the right flank the colour steps by under 4 times the
    # noise from the table and wall: the heap is told there by its texture alone, and
    # such outlines are a guess (over 1590 generated scenes, flanks like it erred 0.61 deg
    # on mean, three of them over 1 deg). Both are refused, each for its reason.
    p = random_scene(118, "bench")
    t_gray = float(np.dot((120, 180, 215), [0.114, 0.587, 0.299]))
    s_gray = float(np.dot((130, 195, 215), [0.114, 0.587, 0.299]))
    p.update(table="pine", seeds="soy", seed_gain=t_gray / s_gray, elevation_deg=15.0,
             shadow=False)
    sc = scene_photo(**p)
    m = measure(sc.image[:, :, ::-1])
    assert not m.ok
    assert "the left flank's outline could not be traced cleanly" in m.error
    assert ("the right flank's outline differs from the table and wall by its texture alone "
            "along 67%") in m.error
    # Lifting the gates shows why the left one was refused: it would be off (by 0.34 deg;
    # 0.57 before the heap's lit side, brighter than the table by one ratio and as rough as
    # the pine, was partly taken for more light on the table; 1.1 deg before the light's
    # field was fitted from 1.5 %, not 4 %).
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_rel_rms": 1.0,
                                                   "max_scene_se_deg": 9.0,
                                                   "max_scene_weak_edge": 1.0,
                                                   "max_scene_texture_only": 1.0})
    assert lifted.ok, lifted.error
    assert abs(lifted.left_deg - sc.truth["left_deg"]) > 0.3
    # The right one happens to be traced within 0.1 deg: what that gate costs.
    assert abs(lifted.right_deg - sc.truth["right_deg"]) < 0.1


@pytest.mark.parametrize("seed, side, share, off",
                         [(2053, "left", 79, 1.4), (4210, "left", 78, 1.0)])
def test_a_flank_told_by_its_texture_alone_is_refused(assert_flank_refused, seed, side, share,
                                                      off):
    # Lentil on oak (seeds 2053 and 4210, outside the test set), read with their hue: along
    # most of the left flank the heap's colour and hue step by under 4 times the noise from
    # the table's, and only the grains' texture tells it. Measured anyway, the flank is
    # 1.0-1.5 deg off and passes every other gate (2053's right flank is measured alone).
    # (Since part of 2053's lit side is taken for more light on the oak, its left flank's
    # standard error, 0.40 deg, refuses it first: that gate is lifted here.)
    sc = scene_photo(**random_scene(seed, "bench"))
    se_lifted = {"max_scene_se_deg": 9.0}
    m = measure(sc.image[:, :, ::-1], limits=se_lifted)
    assert_flank_refused(m, side, f"by its texture alone along {share}%", sc.truth)
    assert not measure(sc.image[:, :, ::-1]).flanks.get(side)
    lifted = measure(sc.image[:, :, ::-1], limits={**se_lifted, "max_scene_texture_only": 1.0})
    assert lifted.ok and lifted.mode == "both"
    assert abs(getattr(lifted, f"{side}_deg") - sc.truth[f"{side}_deg"]) > off


def test_a_heap_near_the_tables_gray_is_traced_by_its_hue(hide_hue):
    # Lentil on pine, 14 deg above the table, lit from one side (seed 1161, outside the test
    # set): the seeds are near the pine's gray and its streaks vary the table's brightness,
    # so along the right flank the heap barely steps up from the table in colour distance.
    # Its hue differs, and the streaks, the gradient and the shadow do not change hue: with
    # the chromaticity distance in the evidence both flanks are traced.
    sc = scene_photo(**random_scene(1161, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert m.ok and m.mode == "both", m.error
    for side in ("left", "right"):
        assert abs(getattr(m, f"{side}_deg") - sc.truth[f"{side}_deg"]) < 0.3
    # Colour distance and roughness alone: the right flank is a guess along most of it.
    hide_hue()
    alone = measure(sc.image[:, :, ::-1])
    why = alone.refused_flanks.get("right", "") if alone.ok else alone.error
    assert "the right flank's outline stands out from the table and wall by less than" in why


def test_an_outline_that_barely_stands_out_is_refused_not_reported_degrees_off(
        assert_flank_refused, hue_blind):
    # Lentil on oak, 14 deg above the table (seed 2053, outside the test set): along
    # its left flank the heap differs from the table by about the table's own noise. Its
    # outline there is a guess; measured anyway, the flank is 2.2 deg off, and the
    # ragged-outline gate alone lets it through.
    sc = scene_photo(**random_scene(2053, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert_flank_refused(m, "left", "stands out from the table and wall by less than 3 times",
                         sc.truth)
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_weak_edge": 1.0,
                                                   "max_scene_texture_only": 1.0})
    assert lifted.ok
    assert abs(lifted.left_deg - sc.truth["left_deg"]) > 1.5


def test_an_outline_mostly_faint_or_left_out_is_refused(assert_flank_refused, hue_blind):
    # Lentil on oak, 7 deg above the table (seed 4210, an unseen draw): along the left
    # flank's lower half the heap is of the table's colour. 37 % of the window barely steps
    # up from the table and 38 % left the line and was left out; together 60 % of the window
    # is not traced (limit 30 %): refused. The line through what remains is 1.3 deg off.
    # (Read earlier, seed 4236's 22 % and 40 % were each under the limit alone, and the line
    # came out 2.2 deg off with ok: true: they count together.)
    sc = scene_photo(**random_scene(4210, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert_flank_refused(m, "left", "was not traced along 60% of its fitted length",
                         sc.truth)
    said = m.refused_flanks.get("left", "") if m.ok else m.error
    assert "less than 3 times their noise along 37%" in said
    assert "left out of the fit) along 38%" in said
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_weak_edge": 1.0,
                                                   "max_scene_texture_only": 1.0})
    assert lifted.ok and lifted.mode == "both"
    assert abs(lifted.left_deg - sc.truth["left_deg"]) > 1.0


def test_a_threshold_reading_where_the_bands_hid_the_heap_must_be_as_certain(
        hide_hue, read_bands_as_before):
    # Mung on a green mat, 15 deg above it (seed 5115, an unseen draw). Read with its hue,
    # the heap's flanks are traced on the table (the right one was lost near the apex and
    # refused until the light's field was fitted from a 1.5 % departure, not 4 %: both are
    # now within 0.02 deg).
    sc = scene_photo(**random_scene(5115, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert m.ok and m.mode == "both"
    assert all(abs(getattr(m, f"{s}_deg") - sc.truth[f"{s}_deg"]) < 0.3
               for s in ("left", "right"))
    # Without it, and with the bands read as before (no pattern floor, the light's field
    # fitted from 4 %), the heap is not told from the mat, and the gray threshold found only
    # its top, above the table's back edge, standing on that edge. Its flanks' standard
    # errors are 0.75 and 0.77 deg (a heap read on the table must be within 0.4); reported,
    # they were 2.2 and 2.9 deg off with ok: true. (Read now, it is told: both within 0.06.)
    hide_hue()
    m = measure(sc.image[:, :, ::-1])
    assert m.ok and all(abs(getattr(m, f"{s}_deg") - sc.truth[f"{s}_deg"]) < 0.3
                        for s in ("left", "right"))
    read_bands_as_before()
    m = measure(sc.image[:, :, ::-1])
    assert not m.ok
    assert "read by the gray threshold where the heap could not be told" in m.error
    assert m.left_deg is None and m.right_deg is None
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_se_deg": 9.0})
    assert lifted.ok and min(f.fit_se_deg for f in lifted.flanks.values()) > 0.7
    assert any("could not be separated from them" in w for w in lifted.warnings)
    assert abs(lifted.right_deg - sc.truth["right_deg"]) > 2.0


def test_an_outline_that_leaves_its_angle_uncertain_is_refused(assert_flank_refused, hue_blind):
    # Lentil on oak, 9 deg above the table (seed 4037, an unseen draw): along the right
    # flank the heap is near the table's colour and the outline swings about its line, so
    # that the angle's standard error is 0.93 deg; reported, it is 2.4 deg off. Refused,
    # and the left flank (within 0.3 deg) is measured alone.
    sc = scene_photo(**random_scene(4037, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert_flank_refused(m, "right", "its angle is uncertain by 0.9", sc.truth)
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_se_deg": 9.0})
    assert lifted.ok and lifted.flanks["right"].fit_se_deg > 0.7
    assert abs(lifted.right_deg - sc.truth["right_deg"]) > 2.0


def test_one_slope_at_a_wall_that_is_not_there_is_read_as_the_heap_on_the_table():
    # Seed 3111 (outside the test set): a level camera, the table top edge-on, so one
    # level edge only, read first by the gray threshold. Where the heap is of the wall's
    # colour the threshold lost its left flank and reported one slope against a wall;
    # standing on the table edge, the heap has two flanks.
    sc = scene_photo(**random_scene(3111, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert m.ok and m.mode == "both" and m.base["method"] == "toes on level edges"
    assert any("where the picture shows none" in w for w in m.warnings)
    for side in ("left", "right"):
        assert abs(getattr(m, f"{side}_deg") - sc.truth[f"{side}_deg"]) < 0.5
    # A slope that does stand against a wall keeps its one flank (the accuracy set's
    # single slopes, tests/test_imaging_accuracy.py, are read so on their table edge).


def test_a_flank_whose_other_one_was_refused_is_measured_alone(results):
    # Seed 150: the right flank's outline is lost against the table (rms 9 % of the heap's
    # height); the left one is traced cleanly (standard error 0.15 deg) and the base's
    # direction comes from the table's edges, not from the heap: the left one is reported
    # alone, with the reason the right one was refused.
    (t, m), = [(t, m) for t, m in results if t["seed"] == 150]
    assert m.ok and m.mode == "left" and m.right_deg is None
    assert abs(m.left_deg - t["left_deg"]) < 0.5 and m.mean_deg == m.left_deg
    assert set(m.refused_flanks) == {"right"} and "right flank" in m.refused_flanks["right"]
    assert any(w.startswith("only the left flank was measured") for w in m.warnings)
    assert m.width_px > 0 and m.to_dict()["refused_flanks"] == m.refused_flanks
    assert m.row()["refused_flank"].startswith("right: ") and "refused" in m.summary()
    # Asked for both flanks, the picture is refused for the right one.
    sc = scene_photo(**random_scene(150, "bench"))
    both = measure(sc.image[:, :, ::-1], flanks="both")
    assert not both.ok and "right flank" in both.error and both.left_deg is None
    # On the heaps with two flanks measured, nothing is refused.
    assert all(not m.refused_flanks for _, m in results if m.ok and m.mode == "both")


def test_a_lone_flank_not_traced_more_certainly_than_the_gate_asks_is_refused():
    # Seed 1269 (outside the test set): the right flank refused (rms 8 % of the heap's
    # height), the left one passes the gates for a flank beside another (standard error
    # 0.33 deg, limit 0.4) but comes out 1.2 deg off: alone it must be certain within
    # 0.3 deg, and is refused.
    sc = scene_photo(**random_scene(1269, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert not m.ok and "not certain enough to stand for the heap" in m.error
    assert "the right flank's outline could not be traced cleanly" in m.error
    lifted = measure(sc.image[:, :, ::-1], limits={"max_scene_lone_se_deg": 0.7})
    assert lifted.ok and lifted.mode == "left" and lifted.flanks["left"].fit_se_deg > 0.3
    assert abs(lifted.left_deg - sc.truth["left_deg"]) > 1.0


def test_the_fitting_window_follows_how_the_toe_was_found(results):
    from reposekit.imaging.pipeline import FIT_RANGE, validate_options

    assert validate_options()["fit_range"] is None            # "auto"
    assert validate_options(fit_range="0.2,0.8")["fit_range"] == (0.2, 0.8)
    ok = [m for _, m in results if m.ok and m.base["method"] == "toes on level edges"]
    assert all(f.fit_range == FIT_RANGE["straight flank"] for m in ok
               for f in m.flanks.values())
    # A window asked for is the one fitted, in a scene too ...
    sc = scene_photo(**random_scene(100, "bench"))
    m = measure(sc.image[:, :, ::-1], fit_range=(0.2, 0.8))
    assert m.ok and all(f.fit_range == (0.2, 0.8) for f in m.flanks.values())
    # ... and a heap read above a base line (a side view) keeps the toe's fifth out.
    from reposekit.synth import synth_heap

    side = measure(synth_heap(megapixels=0.5, seed=3).image[:, :, ::-1])
    assert side.ok and side.base["method"] != "toes on level edges"
    assert all(f.fit_range == FIT_RANGE["base line"] == (0.2, 0.8)
               for f in side.flanks.values())


def test_no_angle_two_degrees_off_with_ok_true(results):
    bad = [(t["seed"], s) for t, m in results if m.ok for s in ("left", "right")
           if getattr(m, f"{s}_deg") is not None and abs(getattr(m, f"{s}_deg")
                                                         - t[f"{s}_deg"]) > 2.0]
    assert not bad
    # ... nor in the repository's sample images.
    truth = read_truth(os.path.join(ROOT, "images", "truth.csv"))
    for f in sorted(glob.glob(os.path.join(ROOT, "images", "*.jpg"))):
        row = truth.get(os.path.basename(f))
        m = measure(f)
        for s in ("left", "right"):
            if m.ok and row and row[f"{s}_deg"] is not None:
                assert abs(getattr(m, f"{s}_deg") - row[f"{s}_deg"]) <= 2.0, f


def test_a_line_resting_on_half_its_flank_is_refused(measure_scenes, assert_flank_refused,
                                                     hue_blind, read_bands_as_before):
    # Shadow seed 27 with 1 gray level of sensor noise (the set draws 1.5-5): the lower
    # half of its left flank's outline runs off the line and is left out, and the line on
    # the upper half alone came out 2.67 deg off with ok: true. Such a line measures half
    # a flank: the scene reading refuses it and says so, and nothing is reported 2 deg off.
    # (Its bands read as before, see the fixture: now its lower half is traced, 1.3 deg off
    # at a standard error of 0.84. Its angle is also uncertain by 0.67 deg, which
    # refuses it first since that gate's
    # limit is 0.4: lifted here to see this one.)
    read_bands_as_before()
    ((t, m),) = measure_scenes("shadow", [27], noise=1.0)
    assert_flank_refused(m, "left", "its angle is uncertain by 0.67 deg", t)
    sc = scene_photo(**{**random_scene(27, "shadow"), "noise": 1.0})
    se_lifted = {"max_scene_se_deg": 0.9}
    half = measure(sc.image[:, :, ::-1], limits=se_lifted)
    assert_flank_refused(half, "left", "left flank's line rests on only 0% of the points in "
                         "the lower half", t)
    # With the gate lifted the same reading is the one that was 2.67 deg off (3.2 now).
    # (the stretch left out is more than 30 % of the window, which the untraced gate
    # refuses too: lifted with it)
    lifted = measure(sc.image[:, :, ::-1], limits={**se_lifted, "min_scene_half_fitted": 0.0,
                                                   "max_scene_weak_edge": 1.0})
    assert lifted.ok and lifted.flanks["left"].fitted_share[0] < 0.05
    assert abs(lifted.left_deg - t["left_deg"]) > 2.0
    # On flanks of the test set measured at their drawn noise, both halves carry the line.
    assert all(min(f.fitted_share) >= 0.2 for _, r in measure_scenes("shadow", [29, 42])
               for f in r.flanks.values())


def test_a_camera_with_little_noise_gets_no_angle_two_degrees_off_with_ok_true(measure_scenes,
                                                                                hide_hue):
    # With less sensor noise than the sets draw (1 gray level, not 1.5-5), bench seed 102's
    # right flank, whose rim grains are of the table's colour, is traced 2-3 px inside the
    # heap without its hue; at the standard-error limit of 0.7 deg it came out 2.02 deg off
    # with ok: true. (Its outline now left its line along 28 % and is refused as not
    # traced; at that limit and with that gate lifted it is 1.9 deg off.)
    def bad():
        out = []
        for kind, seed in (("shadow", 27), ("bench", 102)):
            ((t, m),) = measure_scenes(kind, [seed], noise=1.0)
            out += [(kind, seed, s) for s in ("left", "right") if m.ok and getattr(
                m, f"{s}_deg") is not None and abs(getattr(m, f"{s}_deg") - t[f"{s}_deg"]) > 2.0]
        return out, t, m

    assert not bad()[0]
    hide_hue()
    found, t, m = bad()
    assert not found
    assert m.right_deg is None   # (seed 102's right flank: uncertain by over 0.4 deg)
    sc = scene_photo(**{**random_scene(102, "bench"), "noise": 1.0})
    old = measure(sc.image[:, :, ::-1], limits={"max_scene_se_deg": 0.7,
                                                "max_scene_weak_edge": 1.0,
                                                "max_scene_texture_only": 1.0})
    assert old.ok and abs(old.right_deg - t["right_deg"]) > 1.5


def test_roll_comes_from_the_table_edges_not_a_checked_cloth(results):
    # The rows of a checked cloth below the table are level lines too, but each margin sees
    # them at another phase of the pattern: paired across the picture they give a false
    # tilt (seed 128 read 2.0 deg of roll this way); the table's own edges give the roll.
    checked = 0
    for t, m in results:
        if m.ok and m.base["method"] == "toes on level edges":
            assert abs(m.roll_deg - t["roll_deg"]) < 0.2, (t["seed"], m.roll_deg, t["roll_deg"])
            checked += t["below"] == "check cloth"
    assert checked >= 8


def test_the_top_and_the_bottom_of_a_face_are_not_paired_across_the_picture(measure_scenes):
    # Bench seed 1190 (an unseen draw): in the left margin the strongest step is the foot of
    # the table's front face, in the right margin its top; paired, they read a roll of -1.5
    # deg (the truth +0.8) and the flanks came out -2.1 and +1.9 deg off with ok: true. Each
    # margin sees its step tilted 0.8-0.9 deg: the pair's tilt is not theirs.
    ((t, m),) = measure_scenes("bench", [1190])
    assert m.ok and abs(m.roll_deg - t["roll_deg"]) < 0.1, (m.roll_deg, t["roll_deg"])
    for s in ("left", "right"):
        assert abs(getattr(m, f"{s}_deg") - t[f"{s}_deg"]) < 1.0, s
    sc = scene_photo(**random_scene(1190, "bench"))
    rolls = [e.roll_deg for e in level_edges(sc.image[:, :, ::-1].copy())]
    assert rolls and all(abs(r - t["roll_deg"]) < 0.2 for r in rolls), rolls


def test_a_flank_bent_by_an_outline_lost_on_part_of_it_is_refused(
        measure_scenes, assert_flank_refused, hue_blind, read_bands_as_before):
    # Bench seeds 1236 and 2112 (unseen draws): part of a flank's outline is traced on the
    # table beside it, so its halves differ by 13-19 deg, and the line through the whole is
    # 2.6-10 deg off (read earlier, seeds 1240 and 2112 came out 2.2-2.5 deg off with ok:
    # true, a warning saying curved). Each is refused by other gates first (its rms, its
    # upper half left out): those are lifted here to see this one. (Their bands read as
    # before, see the fixture: now 2112's right flank bends by 2.9 deg only, and is refused
    # by its standard error, 0.42 deg.)
    others = {"max_scene_rel_rms": 1.0, "max_scene_se_deg": 9.0, "max_scene_weak_edge": 1.0,
              "min_scene_half_fitted": 0.0, "min_scene_upper_fitted": 0.0,
              "max_scene_lone_se_deg": 99.0, "max_scene_texture_only": 1.0}
    read_bands_as_before()
    for (t, m), seed, side in zip(measure_scenes("bench", [1236, 2112]), (1236, 2112),
                                  ("left", "right"), strict=True):
        assert getattr(m, f"{side}_deg") is None, seed
        sc = scene_photo(**random_scene(seed, "bench"))
        bend = measure(sc.image[:, :, ::-1], limits=others)
        assert_flank_refused(bend, side, f"{side} flank's outline bends by", t)
        lifted = measure(sc.image[:, :, ::-1], limits={**others, "max_scene_bend_deg": 90.0})
        assert lifted.ok and lifted.flanks[side].curved, seed
        assert abs(getattr(lifted, f"{side}_deg") - t[f"{side}_deg"]) > 2.0, seed


def test_the_heap_is_found_on_the_table_not_at_its_front_edge(results):
    def dist(line, p):  # signed distance of a point from a line through two points
        (x0, y0), (x1, y1) = line
        d = np.array([x1 - x0, y1 - y0]) / np.hypot(x1 - x0, y1 - y0)
        return float(d[0] * (p[1] - y0) - d[1] * (p[0] - x0))

    off, nearer = [], []
    ok = [m for _, m in results if m.ok]
    assert np.mean([m.base["method"] == "toes on level edges" for m in ok]) >= 0.95
    for t, m in results:
        if not m.ok or m.base["method"] != "toes on level edges":
            continue
        # The support line runs through the true toes, not along the table's front edge.
        mid = np.mean(t["toes_px"], axis=0)
        front = abs(dist(t["table_front_px"], mid))
        if front > 0.1 * m.height_px:
            nearer.append(abs(dist(m.base["points_px"], mid)) < 0.5 * front
                          or abs(dist(m.base["points_px"], mid)) < 0.1 * m.height_px)
        off += [abs(dist(m.base["points_px"], toe)) / m.height_px for toe in t["toes_px"]]
    # Typically within 5 % of the heap height of the true toes (a toe is found where
    # the outline has already turned down a little). In about one scene in twelve both
    # toes are found too early, up to a quarter of the height up the flanks (seed 111):
    # the angles stay right (the fitting window is still on the straight flank), the
    # heap's height comes out short.
    assert np.mean(nearer) >= 0.9 and len(nearer) >= 20
    assert np.median(off) < 0.07
    assert np.max(off) < 0.3


def test_overlay_shows_the_classes_and_the_support_line():
    sc = scene_photo(**random_scene(2, "shadow"))
    m, img = measure_image(sc.image[:, :, ::-1])
    assert m.ok
    labels = [e["label"] for e in m.base["level_edges"]]
    assert "background | support surface" in labels and "support front | below" in labels
    assert m.scene["classes"] == ["background", "support surface", "below support", "heap",
                                  "cast shadow"]
    assert 0.02 < m.scene["class_fractions"]["heap"] < 0.5
    ov = draw_overlay(img, m)
    # The level edges are drawn (cyan) across the margins, where the photo has none.
    (x0, y0), _ = m.base["level_edges"][0]["points_px"]
    patch = ov[int(round(y0)) - 1:int(round(y0)) + 2, int(x0) + 5:int(x0) + 15].reshape(-1, 3)
    assert np.any((patch[:, 0] > 180) & (patch[:, 1] > 160) & (patch[:, 2] < 120))


@pytest.mark.parametrize("elev", [5.0, 12.0, 18.0])
def test_perspective_correction_recovers_the_cone_angle(elev):
    # What a raised camera measures is the outline's angle (flatter than the cone); for a
    # cone standing upright the camera's elevation above the table turns it back.
    sc = scene_photo(width=800, cone_deg=36.0, skew=0.0, radius_frac=0.24,
                     elevation_deg=elev, shadow=False, table="white plastic", seeds="lentil",
                     seed=int(elev))
    m = measure(sc.image[:, :, ::-1])
    assert m.ok, m.error
    # The outline's angle is measured (foreshortened, flatter than the cone) ...
    assert abs(m.mean_deg - sc.truth["left_deg"]) < 0.6
    assert sc.truth["left_deg"] < 36.0 - 0.2
    # ... and the camera's elevation turns it back into the cone's slope.
    assert abs(float(cone_angle_from_silhouette(m.mean_deg, elev)) - 36.0) < 1.0


def _flank_image(h, w, slope, y0, table_row, wall, table, heap_on_wall, heap_on_table, blur,
                 noise, rng):
    """One straight flank: above the line ``y = y0 + slope x`` the background (``wall``
    above the row ``table_row``, ``table`` below it), the heap below the line (levels, or
    colours of any number of channels), exact coverage, the optical blur, sensor noise.
    Returns the image and the background without the heap."""
    ys, xs = np.mgrid[0:h, 0:w].astype(float)
    levels = [np.asarray(v, float) for v in (wall, table, heap_on_wall, heap_on_table)]
    upper = ys < table_row
    if levels[0].ndim:   # (colours: a channel axis)
        ys, xs, upper = ys[..., None], xs[..., None], upper[..., None]
    bg = np.where(upper, levels[0], levels[1])
    heap = np.where(upper, levels[2], levels[3])
    cover = np.clip(ys + 0.5 - (y0 + slope * xs), 0.0, 1.0)
    img = cv2.GaussianBlur((bg + (heap - bg) * cover).astype(np.float32), (0, 0), blur)
    return (img + rng.normal(0, noise, img.shape)).astype(np.float32), bg.astype(np.float32)


def _step_scene(h=360, w=400, slope=0.7, y0=40.0, wall=1.0, table_row=180, table=3.0,
                heap_on_wall=12.0, heap_on_table=30.0, blur=1.5, seed=0):
    """An evidence map (as :func:`segment_scene` gives it) of one straight flank
    (:func:`_flank_image`: the heap standing out more from the table than from the wall,
    noise 0.3); returns the map and the line."""
    ev, _ = _flank_image(h, w, slope, y0, table_row, wall, table, heap_on_wall,
                         heap_on_table, blur, 0.3, np.random.default_rng(seed))
    return ev, (y0, slope)


def test_refine_profile_finds_the_edge_from_a_boundary_several_grains_off():
    from reposekit.imaging.scene import refine_profile

    ev, (y0, slope) = _step_scene()
    x = np.arange(40, 360).astype(float)
    true = y0 + slope * x
    # The coarse boundary of a threshold on a blurred map: far outside the edge where the
    # heap stands out strongly, with bumps of a few grains (JPEG ringing, wall blotches).
    g = 3.0
    coarse = true - 4.5 * g + 3 * g * (np.sin(x / 9.0) > 0.7)
    y = refine_profile(x, coarse, ev, g)
    # The edge is where a pixel is half covered, on the line. Found within a few tenths
    # of a pixel, and parallel to it, where the coarse boundary was 13 px off.
    assert np.median(np.abs(y - true)) < 0.3
    fit = np.polyfit(x, y, 1)
    assert abs(np.degrees(np.arctan(fit[0])) - np.degrees(np.arctan(slope))) < 0.1
    # Not the larger step further inside (the heap against the table, lower down), nor
    # the wall-to-table boundary.
    assert np.percentile(np.abs(y - true), 95) < 1.5


def test_refined_edge_does_not_move_with_the_contrast_along_a_flank():
    # A heap standing out 40 times the noise against the wall and 30 against the table:
    # read with its levels next to the step, the edge lay 1.3 px outside the line against
    # the wall and 0.9 px against the table, a tilt of a flank crossing both; read clear
    # of the step, it lies at the same place on both.
    from reposekit.imaging.scene import refine_profile

    ev, (y0, slope) = _step_scene(heap_on_wall=40.0)
    x = np.arange(40, 360).astype(float)
    true = y0 + slope * x
    y = refine_profile(x, true - 13.5 + 9 * (np.sin(x / 9.0) > 0.7), ev, 3.0)
    on_wall = true < 180
    assert abs(np.median((y - true)[on_wall]) - np.median((y - true)[~on_wall])) < 0.1
    assert abs(np.median(y - true)) < 0.3


def _colour_step_scene(h=300, w=400, y0=60.0, slope=0.5, table_row=180.0, noise=3.0, seed=0):
    """A dark heap below a straight edge against a light wall above ``table_row`` and a
    table of nearly its colour below (BGR, :func:`_flank_image` at 1 px blur).

    Returns the evidence (residual norm over its noise, as a scene reads it), the
    residual from the background model, that model (the background as blurred as the
    image), the residual's noise and the line ``(y0, slope)``.
    """
    rng = np.random.default_rng(seed)
    img, bg = _flank_image(h, w, slope, y0, table_row, (210.0, 212.0, 215.0),
                           (92.0, 146.0, 190.0), (60.0, 100.0, 130.0), (80.0, 134.0, 174.0),
                           1.0, noise, rng)
    bg = cv2.GaussianBlur(bg, (0, 0), 1.0)
    res = img - bg
    n = float(np.median(np.linalg.norm(rng.normal(0, noise, (5000, 3)), axis=1)))
    return (np.linalg.norm(res, axis=2) / n).astype(np.float32), res, bg, n, (y0, slope)


@pytest.mark.parametrize("seed", [0, 1])
def test_edge_placed_by_colour_does_not_move_where_the_heap_nears_the_tables_colour(seed):
    # Against the wall the heap stands out 50 times the noise, against the table 8 times.
    # The norm of a noisy residual does not rise linearly with the heap's share of a
    # pixel, so its half-way crossing lay 0.2-0.25 px further inside against the table
    # than against the wall (a tilt of a flank crossing both). The colour, projected on
    # the step between the levels either side, mixes linearly: the same place on both.
    from reposekit.imaging.scene import refine_profile

    ev, res, bg, noise, (y0, slope) = _colour_step_scene(seed=seed)
    x = np.arange(40, 360).astype(float)
    true = y0 + slope * x
    coarse = true - 6 + 4 * (np.sin(x / 9.0) > 0.7)
    y = refine_profile(x, coarse, ev, 3.0, residual=res, background=bg, residual_noise=noise)
    on_wall = true < 180
    off = y - true
    assert abs(np.median(off[on_wall]) - np.median(off[~on_wall])) < 0.1
    assert abs(np.median(off)) < 0.1


@pytest.mark.parametrize("seed", [0, 1])
def test_edge_just_above_the_tables_back_edge_is_placed_where_it_is(seed):
    # A heap that differs from a green table mostly in red, and from the light wall in
    # every channel, its edge running a few pixels above the table's back edge: the
    # residual below the edge first steps by the heap's difference from the wall, then
    # by its difference from the table. On one step between two levels the half-way
    # crossing lay 0.47-0.51 px (median) outside the edge there, 1.2 px at worst; only the
    # part of the colour that the band boundary does not change is projected on now (median
    # within 0.05 px, 0.5 at worst).
    from reposekit.imaging.scene import refine_profile

    rng = np.random.default_rng(seed)
    y0, slope, table_row, noise = 150.0, 0.12, 180.0, 2.0
    img, bg = _flank_image(300, 400, slope, y0, table_row, (175.0, 172.0, 170.0),
                           (80.0, 140.0, 65.0), (70.0, 105.0, 125.0), (70.0, 105.0, 125.0),
                           1.0, noise, rng)
    bg = cv2.GaussianBlur(bg, (0, 0), 1.0)
    res = img - bg
    n = float(np.median(np.linalg.norm(rng.normal(0, noise, (5000, 3)), axis=1)))
    x = np.arange(40, 360).astype(float)
    true = y0 + slope * x
    coarse = true - 6 + 4 * (np.sin(x / 9.0) > 0.7)
    y = refine_profile(x, coarse, np.linalg.norm(res, axis=2) / n, 3.0, residual=res,
                       background=bg, residual_noise=n,
                       band_rows=np.full((1, x.size), table_row))
    off = y - true
    above_band = (true > table_row - 7) & (true < table_row - 1)
    assert abs(np.median(off[above_band])) < 0.15, np.median(off[above_band])
    assert abs(np.median(off[true < table_row - 20])) < 0.1


def test_front_edge_is_not_a_line_of_the_tables_pattern_under_the_heap():
    from reposekit.imaging.scene import LevelEdge, _front_edge

    h, w, g = 300, 400, 3.0
    edges = [LevelEdge(y, y, 20.0, 380.0, 50.0, 0.0) for y in (100.0, 150.0, 220.0, 240.0)]
    differs = np.zeros((h, w), bool)
    differs[60:200, 150:250] = True          # the heap: across the grain line at 150
    assert _front_edge(differs, edges, g, 48, 352) == 2
    differs[60:200] = False
    differs[60:140, 150:250] = True          # a heap ending above it: 150 is the front
    assert _front_edge(differs, edges, g, 48, 352) == 1
    differs[152:260, 48:352] = True          # a patterned cloth under the front edge
    assert _front_edge(differs, edges, g, 48, 352) == 1


def test_a_heap_seen_level_with_the_table_is_read_by_the_bands_colours():
    # The camera level with the table: its top is seen edge-on, one level edge. The gray
    # threshold read such pictures first, one level for the whole picture, and the light
    # across the heap moved its outline: seen level, bench 4086 came out 1.05 deg off, 1162
    # 0.56, 1173 0.43, 105 0.37 (the 25 of 299 scenes read so: 0.14-0.19 deg mean). Read as
    # heaps standing on the edge, their outlines placed by the colours on either side: all
    # within 0.3 deg.
    for seed in (4086, 1162, 1173, 105):
        sc = scene_photo(**{**random_scene(seed, "bench"), "elevation_deg": 0.0})
        m = measure(sc.image[:, :, ::-1])
        assert m.ok and m.base["method"] == "toes on level edges", (seed, m.error)
        assert len(m.base["level_edges"]) == 1
        for side in ("left", "right"):
            assert abs(getattr(m, f"{side}_deg") - sc.truth[f"{side}_deg"]) < 0.3, (seed, side)


def test_a_crop_that_leaves_one_level_edge_reads_the_same_heap():
    # Bench scene 156, the camera level with the table, cropped by 4 % on the left and 2 %
    # at the top: a check cloth's row, a level edge in the full picture, no longer steps in
    # every third of the margin strip, and one level edge is left. Read by the gray
    # threshold, the flanks came out 1.18 and -0.82 deg off (0.27 and -0.30 uncropped).
    sc = scene_photo(**random_scene(156, "bench"))
    img = sc.image[:, :, ::-1]
    h, w = img.shape[:2]
    full = measure(img)
    crop = measure(np.ascontiguousarray(img[int(0.02 * h):, int(0.04 * w):]))
    assert len(full.base["level_edges"]) == 2 and len(crop.base["level_edges"]) == 1
    assert crop.ok and crop.base["method"] == "toes on level edges"
    assert abs(crop.left_deg - full.left_deg) < 0.1 and abs(crop.right_deg - full.right_deg) < 0.1


def _lined_bands(lines_every=40, line_rows=2, mat_line_at=None, seed=0):
    """A wall (rows 0-299) ruled by darker lines, a table (300-499), a dark cloth below,
    with a little noise; ``mat_line_at``: a light line that many rows below the table's
    back edge (the first ruled line of a cutting mat)."""
    rng = np.random.default_rng(seed)
    h, w = 600, 800
    img = np.empty((h, w, 3), np.float32)
    img[:300] = (200, 205, 210)
    img[300:500] = (150, 175, 190)
    img[500:] = (30, 30, 35)
    for y in range(lines_every // 2, 300 - lines_every // 2, lines_every):
        img[y:y + line_rows] -= 60.0
    if mat_line_at is not None:
        img[300 + mat_line_at:300 + mat_line_at + line_rows] += 40.0
    img += rng.normal(0.0, 2.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("line_rows", [1, 2, 3])
def test_thin_lines_across_a_band_bound_no_band(line_rows, monkeypatch):
    # A tiled wall's grout between two rows of tiles is a line, with the wall's colour on
    # both sides: no band ends there. Seven of them, each stepping more than the wall's
    # foot does, were taken for the table's edges (independent scenes 2019 and 2091:
    # "no heap found", the table's front put at the second line from the top); only the
    # table's back edge and front are band boundaries (without the rule, LINE_WIDTH 0,
    # the lines bound bands again).
    from reposekit.imaging import scene

    img = _lined_bands(line_rows=line_rows)
    edges = level_edges(img)
    rows = [e.y_left for e in edges if not e.line]
    assert len(rows) == 2 and np.allclose(rows, [299.5, 499.5], atol=1.0), rows
    # (the lines are level references all the same, each by one of its sides or both)
    lines = [e.y_left for e in edges if e.line]
    centres = 20 + 40 * np.arange(7) + 0.5 * line_rows
    assert all(np.abs(centres - y).min() < 3.0 for y in lines) and len(lines) >= 7
    monkeypatch.setattr(scene, "LINE_WIDTH", 0)
    assert len([e for e in level_edges(img) if not e.line]) > 2


def test_a_ruled_line_beside_a_band_boundary_is_no_boundary_of_its_own():
    # A cutting mat's first ruled line 6 rows below the wall's foot: it steps back to the
    # mat's colour, so it bounds no band (independent scene 2013: it was taken for the
    # table's front, 5 px under its back edge, and no heap was found on so thin a table).
    rows = [e.y_left for e in level_edges(_lined_bands(mat_line_at=6)) if not e.line]
    assert len(rows) == 2 and np.allclose(rows, [299.5, 499.5], atol=1.0), rows


def _independent_scene(load_benchmark, seed):
    """Scene ``seed`` of the independent generator (``benchmarks/independent_scenes.py``),
    JPEG-encoded as its benchmark encodes it: the RGB picture and its truth."""
    gen = load_benchmark("independent_scenes")
    bgr, truth = gen.make_scene(seed)
    _, img = gen._jpeg(bgr, truth["_jpeg_q"])
    return np.ascontiguousarray(img[:, :, ::-1]), truth


def _assert_both_flanks_within(m, truth, tol):
    assert m.ok, m.error
    for side in ("left", "right"):
        assert abs(getattr(m, f"{side}_deg") - truth[f"{side}_deg"]) < tol, m.summary()


def test_the_grout_between_rows_of_tiles_is_not_the_tables_edge(load_benchmark, monkeypatch):
    # Independent scene 2091: a gray heap on a white table before a tiled wall. With the
    # grout lines taken for band boundaries, the table's front was put at the second one
    # from the top, and the whole table was "below the support".
    from reposekit.imaging import scene

    rgb, truth = _independent_scene(load_benchmark, 2091)
    _assert_both_flanks_within(measure(rgb), truth, 0.3)
    monkeypatch.setattr(scene, "LINE_WIDTH", 0)
    before = measure(rgb)
    assert not before.ok and "no heap found on the table" in before.error


def test_upright_grout_lines_the_margins_outer_halves_miss_are_the_walls_pattern(
        load_benchmark, monkeypatch):
    # Independent scene 2000: tiles wider than half a margin strip, so that the strip's
    # outer half may hold no upright grout line, and the floor the wall's pattern sets was
    # not raised there: the grout lines above the heap were taken for it, and its outline
    # climbed them. On the wall, where neither the heap's toe nor its shadow reach the
    # margins, the whole strip says what the pattern is.
    from reposekit.imaging import scene

    rgb, truth = _independent_scene(load_benchmark, 2000)
    _assert_both_flanks_within(measure(rgb), truth, 0.3)
    floor = scene._pattern_floor
    monkeypatch.setattr(scene, "_pattern_floor",
                        lambda *a, **k: floor(*a, **{**k, "wall_ends": None}))
    assert not measure(rgb).ok


def test_a_patch_of_more_light_on_the_table_is_not_the_heap(load_benchmark, monkeypatch):
    # Independent scene 2019: a dark heap on a white table, its lamp brightening the table
    # by 3 % beside the right flank more than the light's smooth field says. The patch
    # differed from the bands and joined the heap, and the right flank was refused. It is
    # brighter by one ratio in every channel, and no rougher than that light makes it.
    from reposekit.imaging import scene

    rgb, truth = _independent_scene(load_benchmark, 2019)
    _assert_both_flanks_within(measure(rgb), truth, 0.3)
    monkeypatch.setattr(scene, "LIT_MAX_TEXTURE", 0.0)
    before = measure(rgb)
    assert before.ok and before.right_deg is None and before.refused_flanks


def test_a_band_boundary_out_of_focus_is_still_a_level_edge(monkeypatch):
    # A table's back edge seen from near its front is out of focus: the wall's colour turns
    # into the table's over a dozen rows, and over the five rows the step is read across it
    # changed by under the least step (independent scene 3035: the back edge not found, the
    # table and the wall one band, the shadow on the table not cut from the heap, whose
    # right flank came out 1.33 deg off). Read over six rows either side as well, it is
    # found where it is; the sharp edges below are found as before.
    import cv2

    from reposekit.imaging import scene

    rng = np.random.default_rng(1)
    h, w = 600, 800
    img = np.empty((h, w, 3), np.float32)
    img[:300] = (184, 207, 203)
    img[300:] = (200, 202, 212)
    img = cv2.GaussianBlur(img, (1, 0), sigmaX=0.1, sigmaY=4.0)
    img[500:540] = (150, 160, 170)
    img[540:] = (30, 30, 35)
    img = np.clip(img + rng.normal(0.0, 1.5, img.shape), 0, 255).astype(np.uint8)
    rows = [e.y_left for e in level_edges(img) if not e.line]
    assert len(rows) == 3 and np.allclose(rows, [299.5, 499.5, 539.5], atol=1.0), rows
    monkeypatch.setattr(scene, "SOFT_HALF", 2)
    rows = [e.y_left for e in level_edges(img) if not e.line]
    assert len(rows) == 2 and np.allclose(rows, [499.5, 539.5], atol=1.0), rows


def test_an_edge_bounding_bands_that_looks_a_line_in_the_narrower_strips_still_bounds_them(
        load_benchmark, monkeypatch):
    # Independent scene 3064: a heap framed wide, its toe in the right margin strip, is read
    # again in the narrower strips. There the table's front edge, its highlight between a top
    # and a face of one colour, looks a thin line: counted so, the narrower strips had a band
    # fewer than the wider ones and were not read ("reaches into the picture's margins").
    # An edge that bounds bands in the wider strips bounds them in the narrower ones too.
    from reposekit.imaging import pipeline

    rgb, truth = _independent_scene(load_benchmark, 3064)
    m = measure(rgb)
    _assert_both_flanks_within(m, truth, 0.3)
    assert any("narrower strips" in w for w in m.warnings)
    monkeypatch.setattr(pipeline, "_same_edge", lambda e, other, tol=3.0: False)
    before = measure(rgb)
    assert not before.ok and "reaches into the picture's margins" in before.error


@pytest.mark.parametrize("seed, side", [(67, "left"), (111, "right")])
def test_an_outline_shifted_where_the_flank_crosses_the_back_edge_is_fitted_as_one_line(
        load_benchmark, monkeypatch, seed, side):
    # Independent scenes 67 (cork) and 111 (wood): the flank is traced against the wall above
    # the table's back edge and the table below it, its outline 2.6-3.8 px further in on the
    # table (its rim grains blend with cork and wood). One line through both turned towards
    # the shift: that flank was read 0.98 and 0.76 deg steep.
    from reposekit.imaging import pipeline

    rgb, truth = _independent_scene(load_benchmark, seed)
    m = measure(rgb)
    _assert_both_flanks_within(m, truth, 0.3)
    # (recorded: the outline on the table lay 2.6-3.8 px further in, and was moved out)
    assert 2.0 < abs(m.flanks[side].to_dict()["band_shift_px"]) < 5.0
    monkeypatch.setattr(pipeline, "MIN_BAND_PART", 1.1)  # (no band holds 110 % of a window)
    before = measure(rgb)
    assert getattr(before, f"{side}_deg") - truth[f"{side}_deg"] > 0.6, before.summary()


def test_no_shift_is_read_into_an_outline_only_wiggling_across_the_back_edge(measure_scenes,
                                                                             monkeypatch):
    # Shadow scene 0: across the back edge its left flank's outline moves by 0.27 grain, 4
    # standard errors, but one line through it lies on the drawn outline (0.09 deg). Shifted
    # by gates as loose as 3 standard errors with no floor in grains, it was 0.56 deg off.
    from reposekit.imaging import pipeline

    ((truth, m),) = measure_scenes("shadow", [0])
    assert abs(m.left_deg - truth["left_outline_deg"]) < 0.2, m.summary()
    monkeypatch.setattr(pipeline, "MIN_SHIFT_T", 3.0)
    monkeypatch.setattr(pipeline, "MIN_SHIFT_GRAINS", 0.0)
    ((_, loose),) = measure_scenes("shadow", [0])
    assert abs(loose.left_deg - truth["left_outline_deg"]) > 0.4, loose.summary()


def test_a_shift_across_the_back_edge_does_not_make_a_scattered_outline_pass():
    # Bench scene 1146: a heap close to the table's colour, its left outline shallow on both
    # sides of the back edge (28 deg for 30.3) and scattered: refused for its standard error.
    # Shifted onto one line, its scatter fell under the gate's 0.4 deg, and it was reported
    # 2.0 deg off with ok: true; the outline as traced still sets the standard error's floor.
    from reposekit.synth_scenes import random_scene, scene_photo

    sc = scene_photo(**random_scene(1146, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert m.left_deg is None, m.summary()
    said = m.refused_flanks.get("left", "") if m.ok else m.error
    assert "uncertain by" in said, said


def test_a_dent_of_the_outline_beside_the_back_edge_is_no_shift(monkeypatch):
    # Bench scene 20146 (drawn after the shift was written): its right flank's outline dents
    # in by up to 5 px just above the table's back edge. Fitted as two parallel lines the
    # dent looked a 4 px shift between wall and table (6.6 standard errors, the two parts'
    # slopes within 1.4 of theirs), and the flank was read 1.9 deg shallow; one line through
    # the outline so shifted scatters more than through it as traced, so it is not shifted.
    from reposekit.imaging import pipeline
    from reposekit.synth_scenes import random_scene, scene_photo

    sc = scene_photo(**random_scene(20146, "bench"))
    m = measure(sc.image[:, :, ::-1])
    assert m.ok and abs(m.right_deg - sc.truth["right_deg"]) < 0.3, m.summary()
    assert m.flanks["right"].band_shift_px == 0.0
    monkeypatch.setattr(pipeline, "MAX_SHIFTED_RMS", np.inf)
    shifted = measure(sc.image[:, :, ::-1])
    assert sc.truth["right_deg"] - shifted.right_deg > 1.5, shifted.summary()
