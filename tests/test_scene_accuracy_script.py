"""``benchmarks/scene_accuracy.py``: the figures it prints are those of the scenes it measures."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("scene_accuracy")


def test_seed_ranges_are_read(script):
    assert script._seeds("0-2") == [0, 1, 2]
    assert script._seeds("5") == [5]
    assert script._seeds("0-1, 7-8") == [0, 1, 7, 8]


def test_summary_of_known_errors(script):
    rows = [{"seed": 1, "ok": True, "left_err": 0.4, "right_err": -0.2, "roll_err": 0.01},
            {"seed": 2, "ok": True, "left_err": -1.5, "right_err": 0.1, "roll_err": -0.03},
            {"seed": 3, "ok": True, "left_err": 0.1, "right_err": 2.5, "roll_err": 0.0},
            {"seed": 4, "ok": False, "reason": "no heap"}]
    s = script.summarize(rows)
    assert (s["scenes"], s["measured"]) == (4, 3)
    assert s["measured_share"] == pytest.approx(0.75)
    assert s["flank_error_mean_deg"] == pytest.approx(np.mean([0.4, 0.2, 1.5, 0.1, 0.1, 2.5]))
    assert (s["flank_error_worst_deg"], s["worst_seed"]) == (pytest.approx(2.5), 3)
    assert (s["antisymmetric_worst_deg"], s["antisymmetric_seed"]) == (pytest.approx(1.2), 3)
    assert s["roll_error_worst_deg"] == pytest.approx(0.03)
    assert s["over_1deg"] == [[2, 1.5], [3, 2.5]] and s["over_2deg"] == [[3, 2.5]]
    assert s["refused"] == [[4, "no heap"]]


def test_summary_against_the_drawn_outline_where_it_is_known(script):
    rows = [{"seed": 1, "ok": True, "left_err": 0.4, "right_err": -0.2, "roll_err": 0.0,
             "left_outline_err": 0.1, "right_outline_err": -0.3},
            {"seed": 2, "ok": True, "left_err": 0.2, "right_err": None, "roll_err": 0.0,
             "left_outline_err": 0.5, "right_outline_err": None}]
    s = script.summarize(rows)
    d = s["against_drawn_outline"]
    assert d["flank_error_mean_deg"] == pytest.approx(0.3)
    assert (d["flank_error_worst_deg"], d["worst_seed"]) == (pytest.approx(0.5), 2)
    assert (d["antisymmetric_worst_deg"], d["antisymmetric_seed"]) == (pytest.approx(0.2), 1)
    assert s["antisymmetric_worst_deg"] == pytest.approx(0.3)
    assert "against_drawn_outline" not in script.summarize([{**r, "left_outline_err": None,
                                                              "right_outline_err": None}
                                                             for r in rows])


def test_printed_figures_are_those_of_the_scenes(script, capsys, measure_scenes):
    assert script.main(["--kind", "shadow", "--seeds", "3-4", "--jobs", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    (s,) = out["sets"]
    errs = []
    for t, m in measure_scenes("shadow", [3, 4]):
        assert m.ok
        errs += [abs(m.left_deg - t["left_deg"]), abs(m.right_deg - t["right_deg"])]
    assert s["measured"] == 2 and s["flank_error_worst_deg"] == pytest.approx(max(errs))
    assert s["flank_error_mean_deg"] == pytest.approx(np.mean(errs))
    assert out["versions"]["reposekit"] and out["override"] == {}


def test_summary_counts_a_single_flank_and_a_spurious_one(script):
    # A slope against a box's wall has one flank: its error counts, it has no
    # antisymmetric part; a flank measured where the box stands is listed.
    rows = [{"seed": 5, "ok": True, "left_err": 0.3, "right_err": None, "roll_err": 0.0,
             "spurious": []},
            {"seed": 6, "ok": True, "left_err": None, "right_err": -0.9, "roll_err": 0.02,
             "spurious": ["left"]},
            {"seed": 7, "ok": True, "left_err": 0.2, "right_err": -0.4, "roll_err": 0.0}]
    s = script.summarize(rows)
    assert s["flank_error_mean_deg"] == pytest.approx(np.mean([0.3, 0.9, 0.2, 0.4]))
    assert (s["flank_error_worst_deg"], s["worst_seed"]) == (pytest.approx(0.9), 6)
    assert (s["antisymmetric_worst_deg"], s["antisymmetric_seed"]) == (pytest.approx(0.3), 7)
    assert s["spurious_flank"] == [[6, "left"]]


def test_box_scenes_with_the_flank_named(script, capsys):
    from reposekit.imaging import measure
    from reposekit.synth_scenes import random_scene, scene_photo

    assert script.main(["--kind", "bench", "--seeds", "100-101", "--box", "alternate",
                        "--flanks", "named", "--jobs", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    (s,) = out["sets"]
    errs = []
    for seed, box, flank in ((100, "right", "left"), (101, "left", "right")):
        sc = scene_photo(**{**random_scene(seed, "bench"), "box": box})
        m = measure(sc.image[:, :, ::-1], flanks=flank)
        assert m.ok and m.mode == flank
        errs.append(abs(getattr(m, f"{flank}_deg") - sc.truth[f"{flank}_deg"]))
    assert s["measured"] == 2 and s["flank_error_worst_deg"] == pytest.approx(max(errs))
    assert "antisymmetric_worst_deg" not in s and s["spurious_flank"] == []
    assert (out["box"], out["flanks"]) == ("alternate", "named")


def test_the_ideal_scenes_keep_each_heap_and_camera(script):
    from reposekit.synth_scenes import random_scene, scene_photo

    drawn = {**random_scene(7, "shadow"), "width": 240}
    plain, ideal = scene_photo(**drawn), scene_photo(**{**drawn, **script.IDEAL})
    for key in ("left_deg", "right_deg", "roll_deg", "toes_px", "apex_px"):
        assert ideal.truth[key] == plain.truth[key]
    assert plain.truth["shadow"] is not None and ideal.truth["shadow"] is None
    assert ideal.jpeg is None
    # black seeds on a white table: the heap is the darkest thing above the table's front
    ax, ay = (int(round(v)) for v in ideal.truth["apex_px"])
    assert ideal.image[ay + 6, ax].mean() < 80 < ideal.image[ay - 6, ax].mean()


def test_the_standard_errors_honesty_is_summarized(script):
    rows = [{"seed": 1, "ok": True, "left_err": 0.2, "right_err": -0.9, "roll_err": 0.0,
             "left_se": 0.1, "right_se": 0.3},
            {"seed": 2, "ok": True, "left_err": 0.5, "right_err": None, "roll_err": 0.0,
             "left_se": 0.1, "right_se": None}]
    s = script.summarize(rows)
    z = np.array([2.0, -3.0, 5.0])
    assert s["error_over_se_rms"] == pytest.approx(np.sqrt(np.mean(z * z)))
    assert s["within_2se_share"] == pytest.approx(1 / 3)


def test_side_views_are_those_of_synth(script, capsys):
    from reposekit.imaging import measure
    from reposekit.synth import random_params, synth_heap

    assert script.main(["--kind", "side", "--seeds", "5002-5003", "--jobs", "1"]) == 0
    (s,) = json.loads(capsys.readouterr().out)["sets"]
    errs, z = [], []
    for seed, kind in ((5002, "cone"), (5003, "wall")):
        h = synth_heap(**random_params(seed, megapixels=(0.5, 0.9), kind=kind))
        m = measure(h.image[:, :, ::-1])
        assert m.ok
        for side in ("left", "right"):
            if h.truth[f"{side}_deg"] is not None:
                e = getattr(m, f"{side}_deg") - h.truth[f"{side}_deg"]
                errs.append(abs(e))
                z.append(e / getattr(m, f"{side}_se_deg"))
    assert len(errs) == 3    # a cone's two flanks and the slope against the wall
    assert s["measured"] == 2 and s["flank_error_worst_deg"] == pytest.approx(max(errs))
    assert s["flank_error_mean_deg"] == pytest.approx(np.mean(errs))
    assert s["error_over_se_rms"] == pytest.approx(np.sqrt(np.mean(np.square(z))))
    assert s["spurious_flank"] == []


def test_bench_scene_options_are_refused_for_side_views(script):
    with pytest.raises(SystemExit):
        script.main(["--kind", "side", "--ideal", "--seeds", "5000"])
    with pytest.raises(SystemExit):
        script.main(["--kind", "side", "--loose", "10", "--seeds", "5000"])
    with pytest.raises(SystemExit):
        script.main(["--kind", "side", "--yaw", "4", "--seeds", "5000"])
    with pytest.raises(SystemExit):
        script.main(["--kind", "side", "--tube", "left", "--seeds", "5000"])


def test_a_turned_camera_is_measured_against_the_mapped_truth(script, capsys):
    from reposekit.imaging import measure
    from reposekit.synth_scenes import random_scene, scene_photo, turn_camera

    assert script.main(["--kind", "bench", "--seeds", "103", "--yaw", "4", "--jobs", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["yaw_deg"] == 4.0
    sc = turn_camera(scene_photo(**random_scene(103, "bench")), 4.0)
    m = measure(sc.image[:, :, ::-1])
    errs = [abs(getattr(m, f"{s}_deg") - sc.truth[f"{s}_deg"]) for s in ("left", "right")]
    assert out["sets"][0]["flank_error_worst_deg"] == pytest.approx(max(errs))


def test_strewn_seeds_are_those_of_the_scenes(script, capsys, measure_scenes):
    assert script.main(["--kind", "bench", "--seeds", "102", "--loose", "40", "--jobs", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["override"] == {"loose_seeds": 40}
    ((t, m),) = measure_scenes("bench", [102], loose_seeds=40)
    errs = [abs(getattr(m, f"{s}_deg") - t[f"{s}_deg"]) for s in ("left", "right")]
    assert out["sets"][0]["flank_error_worst_deg"] == pytest.approx(max(errs))


def test_perturbed_versions_are_measured_when_asked(script, capsys):
    import cv2

    from reposekit.imaging import measure
    from reposekit.synth_scenes import random_scene, scene_photo

    assert script.main(["--kind", "shadow", "--seeds", "3-4", "--perturb", "gray",
                        "--jobs", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    (s,) = out["sets"]
    errs = []
    for seed in (3, 4):
        sc = scene_photo(**random_scene(seed, "shadow"))
        m = measure(cv2.cvtColor(sc.image, cv2.COLOR_BGR2GRAY))
        errs += [abs(getattr(m, f"{k}_deg") - sc.truth[f"{k}_deg"]) for k in ("left", "right")
                 if getattr(m, f"{k}_deg") is not None]
    assert out["perturb"] == "gray" and s["flank_error_worst_deg"] == pytest.approx(max(errs))


def test_a_turned_camera_changes_the_true_roll_only(script, capsys):
    # The picture turned 4 deg anticlockwise: level lines then rise to the right, a roll of
    # -4 deg more than the scene's; the flank angles against the table stay.
    assert script.main(["--kind", "bench", "--seeds", "101", "--perturb", "rotate",
                        "--jobs", "1"]) == 0
    (s,) = json.loads(capsys.readouterr().out)["sets"]
    assert s["measured"] == 1
    assert s["roll_error_worst_deg"] < 0.2 and s["flank_error_worst_deg"] < 0.5


def test_the_independent_generators_summary_of_known_errors(load_benchmark):
    gen = load_benchmark("independent_scenes")
    rows = [{"seed": 1, "ok": True, "left_deg": 30.0, "right_deg": 32.0, "measured_left": 30.4,
             "measured_right": 31.8, "se_left": 0.2, "se_right": 0.2, "error": None},
            {"seed": 2, "ok": True, "left_deg": 30.0, "right_deg": 30.0, "measured_left": 31.5,
             "measured_right": None, "se_left": 0.5, "se_right": None, "error": None},
            {"seed": 3, "ok": False, "left_deg": 30.0, "right_deg": 30.0,
             "error": "no heap found (read as a heap standing on the table)"}]
    s = gen._summary(rows)
    assert (s["scenes"], s["measured"]) == (3, 2)
    assert s["flank_error_mean_deg"] == pytest.approx((0.4 + 0.2 + 1.5) / 3)
    assert s["flank_error_worst_deg"] == pytest.approx(1.5)
    assert s["over_1deg"] == [[2, "left", 1.5]] and s["over_2deg"] == []
    # (only seed 1 has both flanks: (0.4 - (-0.2)) / 2)
    assert s["antisymmetric_worst_deg"] == pytest.approx(0.3)
    assert s["antisymmetric_seed"] == 1
    assert s["error_over_se_rms"] == pytest.approx(np.sqrt((4 + 1 + 9) / 3))
    assert s["within_2se_share"] == pytest.approx(2 / 3)
    assert s["refused"] == [("no heap found", 1)]
