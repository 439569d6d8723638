"""``benchmarks/scene_accuracy.py``: the figures it prints are those of the scenes it measures."""

from __future__ import annotations

import importlib.util
import json
import os

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location(
        "scene_accuracy", os.path.join(ROOT, "benchmarks", "scene_accuracy.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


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
