"""Acceptance: angles of generated photo-like heaps against their exact truth.

62 images: flank angles 18-40 deg (left != right), camera roll up to 3 deg, noise,
blur, JPEG quality 60-95; 0.5-0.9 megapixels for most, plus 6 and 12 megapixels.
A quarter are single slopes against a wall. Issue acceptance: mean absolute error
per flank <= 0.3 deg and the largest <= 1.0 deg.
"""

from __future__ import annotations

import numpy as np
import pytest

from reposekit.imaging import measure
from reposekit.synth import random_params, synth_heap

N_SMALL = 60
LARGE = (6.0, 12.0)


def _cases():
    cases = []
    for s in range(N_SMALL):
        kind = "wall" if s % 4 == 3 else "cone"
        cases.append(random_params(1000 + s, megapixels=(0.5, 0.9), kind=kind))
    for k, mp in enumerate(LARGE):
        cases.append(random_params(2000 + k, megapixels=mp, kind="cone"))
    return cases


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = []
    folder = tmp_path_factory.mktemp("synth")
    for p in _cases():
        h = synth_heap(**p)
        if p["megapixels"] > 3:
            # Large photos go through the file path (reduced-size JPEG decoding).
            path = folder / f"heap_{p['seed']}.jpg"
            path.write_bytes(h.jpeg)
            m = measure(path)
        else:
            m = measure(h.image[:, :, ::-1])  # the decoded JPEG, as RGB
        out.append((p, h.truth, m))
    return out


def test_parameters_cover_the_acceptance_ranges():
    cases = _cases()
    angles = [c[k] for c in cases for k in ("left_deg", "right_deg")]
    assert min(angles) >= 18 and max(angles) <= 40
    assert all(abs(c["left_deg"] - c["right_deg"]) >= 1.5 for c in cases)
    rolls = [abs(c["roll_deg"]) for c in cases]
    assert max(rolls) <= 3.0 and max(rolls) > 2.5
    q = [c["jpeg_quality"] for c in cases]
    assert min(q) >= 60 and max(q) <= 95 and max(q) - min(q) > 25
    mps = [c["megapixels"] for c in cases]
    assert min(mps) >= 0.5 and max(mps) == 12.0
    assert len(cases) >= 60


def test_every_generated_photo_is_measured(results):
    failed = [(p["seed"], m.error) for p, _, m in results if not m.ok]
    assert not failed


def test_flank_angles_within_acceptance(results):
    errors = []
    for _, truth, m in results:
        for side in ("left", "right"):
            t = truth[f"{side}_deg"]
            got = getattr(m, f"{side}_deg")
            if t is None:
                assert got is None, "a wall side was reported as a flank"
                continue
            errors.append(got - t)
    err = np.abs(errors)
    assert len(err) >= 100
    assert err.mean() <= 0.3, f"MAE {err.mean():.3f} deg"
    assert err.max() <= 1.0, f"max error {err.max():.3f} deg"


def test_single_slopes_are_detected(results):
    for p, truth, m in results:
        if truth["kind"] == "wall":
            expected = "left" if truth["wall_side"] == "right" else "right"
            assert m.mode == expected, (p["seed"], m.mode)
        else:
            assert m.mode == "both", (p["seed"], m.mode)


def test_roll_is_measured_against_the_base(results):
    # The base line recovers the camera roll, so the angles are not image-row angles.
    d = [m.roll_deg - t["roll_deg"] for _, t, m in results]
    assert np.max(np.abs(d)) < 0.5
    big = [(t, m) for _, t, m in results if abs(t["roll_deg"]) > 2.0 and t["kind"] == "cone"]
    assert big
    for t, m in big:
        # Image-row angles would be off by the roll: ours are not.
        assert abs(m.left_deg - t["left_deg"]) < abs(t["roll_deg"]) - 0.5


def test_straight_flanks_are_not_flagged_curved(results):
    curved = [p["seed"] for p, _, m in results if m.curved]
    assert len(curved) <= 0.1 * len(results)


def test_standard_errors_are_honest(results, se_honesty):
    # Error over standard error scatters like a standard normal: rms near 1, about 95 %
    # within two (here 1.16 and 90 %). The line fit's own standard error alone gave rms
    # 1.34 and 87 %: a flank's error does not shrink below a floor with more outline points.
    rms, within_2, n = se_honesty([(t, m) for _, t, m in results])
    assert n >= 100
    assert 0.75 <= rms <= 1.2 and within_2 >= 0.88


def _side_view(seed):
    kind = "wall" if seed % 4 == 3 else "cone"
    return synth_heap(**random_params(seed, megapixels=(0.5, 0.9), kind=kind))


def test_a_flank_crossing_a_margin_strip_is_not_taken_for_a_level_edge():
    # Side views 6000-6099 (unseen draws). Where a heap's toe stands in a margin strip, its
    # flank steps there in one third of the strip only; the other thirds' strongest change
    # near that row was noise, read as the same step, and the flank paired with a step in
    # the other strip as a "level edge" through the heap's body, tilted up to 3.6 deg
    # (6025, 6042, 6086, 6089). Every edge found must now be level with the ground.
    from reposekit.imaging.scene import level_edges

    off, found = [], 0
    for seed in range(6000, 6100):
        h = _side_view(seed)
        for e in level_edges(h.image):
            found += 1
            off.append((seed, round(e.roll_deg - h.truth["roll_deg"], 2)))
    assert found >= 15
    assert all(abs(d) < 1.0 for _, d in off), [o for o in off if abs(o[1]) >= 1.0]


def test_a_base_line_that_joined_a_shadow_on_the_wall_is_refused():
    # Side view 5162 (an unseen draw): a shadow on the wall right of the heap is darker than
    # the threshold, so the region runs on into it and never comes down to the floor there;
    # the base line then joins the floor on the left to the shadow's foot, tilted -2.9 deg
    # (the floor's edge across the picture: -0.9; the truth -0.25), and the flanks came out
    # 2.5 and 2.2 deg off with ok: true and a warning. A single level edge is level within
    # a degree (above): a threshold line leaning 2 deg from it is not what the heap stands on.
    h = _side_view(5162)
    m = measure(h.image[:, :, ::-1])
    assert not m.ok and m.left_deg is None
    assert "base line under the heap leans -2.0 deg from the long straight edge" in m.error
    lifted = measure(h.image[:, :, ::-1], limits={"max_base_edge_lean_deg": 99.0})
    assert lifted.ok
    assert abs(lifted.left_deg - h.truth["left_deg"]) > 2.0
    assert abs(lifted.roll_deg - h.truth["roll_deg"]) > 2.0


def test_a_slope_against_a_wall_is_read_with_the_camera_rolled_5_deg():
    # Single slopes against a wall, the camera rolled 4.5-6 deg (beyond the test set's 3).
    # The wall's face falls within one image column; in the base line's frame that
    # column's two samples lie apart by the fall times the roll's sine (19 px for a heap
    # rolled 5 deg), which the wall test read as a slope's run: the wall side was taken for
    # a flank, and the picture refused as "the left flank has only 1 contour points" (5 of
    # these 26). The run is now read between the crossings.
    cases = [p for p in (random_params(s, megapixels=(0.5, 0.9), kind="wall", max_roll_deg=6.0)
                         for s in range(8000, 8100)) if abs(p["roll_deg"]) > 4.5]
    assert len(cases) >= 15
    for p in cases:
        h = synth_heap(**p)
        m = measure(h.image[:, :, ::-1])
        side = "left" if p["wall_side"] == "right" else "right"
        assert m.ok and m.mode == side, (p["seed"], m.error)
        assert abs(getattr(m, f"{side}_deg") - h.truth[f"{side}_deg"]) < 1.0, p["seed"]
        assert abs(m.roll_deg - p["roll_deg"]) < 0.3, p["seed"]


def test_an_outline_run_out_into_a_shadow_on_the_wall_is_refused():
    # Side view 5376 (an unseen draw): a soft shadow on the wall beside the right flank,
    # with the background's gradient, falls below the Otsu level (172: set between the
    # wall and the floor with the heap, three tones in two classes), and the region runs
    # 10-25 px out into it near the toe. The flank came out 3.7 deg off with ok: true and a
    # warning that it is curved. There the outline lies where the image barely changes
    # (under 7 % of the contrast per pixel along 56 % of the fitted flank; at most 2 % on
    # the other 1395 flanks of 800 such views). The gray threshold's outline is refused
    # where it runs so along more than 30 %.
    h = _side_view(5376)
    m = measure(h.image[:, :, ::-1])
    assert not m.ok
    assert "right flank's outline at the gray threshold runs where the image barely" in m.error
    lifted = measure(h.image[:, :, ::-1], limits={"max_threshold_off_edge": 1.0})
    assert lifted.ok and lifted.flanks["right"].curved
    assert abs(lifted.right_deg - h.truth["right_deg"]) > 2.0
    assert abs(lifted.left_deg - h.truth["left_deg"]) < 0.3


def test_loose_grains_in_a_row_beside_a_toe_do_not_tilt_the_base_line():
    # Side view 5009 (an unseen draw, 4 loose seeds) and 9600 (25 of them): seeds lying in a
    # row beside a toe make a second flat edge a grain above the table's. The line resting
    # on them and on the table at the other side held as many points as the table's own,
    # with the table beside the toe below it (under the 5 % of the profile that rejects
    # lines through the apex: 4.9 % for 9600), and won: 0.5 and 0.8 deg of false roll, the
    # flanks off by as much. A side's points below a line now count against it.
    for seed, loose in ((5009, 4), (9600, 25)):
        p = random_params(seed, megapixels=(0.5, 0.9), kind="cone")
        h = synth_heap(**{**p, "loose_seeds": loose})
        m = measure(h.image[:, :, ::-1])
        assert m.ok and m.base["method"] == "ground", seed
        assert abs(m.roll_deg - h.truth["roll_deg"]) < 0.1, (seed, m.roll_deg)
        for side in ("left", "right"):
            assert abs(getattr(m, f"{side}_deg") - h.truth[f"{side}_deg"]) < 0.6, (seed, side)
