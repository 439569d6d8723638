"""``benchmarks/cohesion_sweep.py``: a sweep resumes only runs of its own setup."""

from __future__ import annotations

import json

import pytest


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("cohesion_sweep")


def _run(setup, seed=0, angle=30.0):
    return {"scenario": "pumping-plate", "moisture": 0.0, "seed": seed,
            "surface_tension": 0.072, "setup": setup, "angle_deg": angle,
            "angle_raw_deg": angle, "angle_error": None, "deposit": {"runout": 0.01},
            "sim_time_s": 1.0, "wall_s": 1.0, "n_bodies": 1200}


def test_the_setup_key_follows_the_box(script, tmp_path):
    base = script.setup_key(None, "pumping-plate")
    assert base == script.setup_key(None, "pumping-plate")
    assert base != script.setup_key(None, "cylinder-lift")
    wide = tmp_path / "wide.toml"
    wide.write_text("[scenario.pumping_plate]\nbox_width = 0.036\n")
    assert script.setup_key(wide, "pumping-plate") != base


def test_a_finished_sweep_of_the_same_setup_is_resumed_without_a_run(script, tmp_path,
                                                                     capsys):
    out = tmp_path / "sweep.json"
    key = script.setup_key(None, "pumping-plate")
    out.write_text(json.dumps({"runs": [_run(key, 0, 30.0), _run(key, 1, 32.0)]}))
    rc = script.main(["--out", str(out), "--moisture", "0", "--seeds", "0,1",
                      "--scenarios", "pumping-plate"])
    assert rc == 0
    row, = json.loads(capsys.readouterr().out)["summary"]
    assert (row["seeds"], row["angle_deg"]) == (2, 31.0)


@pytest.mark.parametrize("setup", [None, "0123456789abcdef"])
def test_runs_of_another_setup_are_refused_not_mixed(script, tmp_path, capsys, setup):
    out = tmp_path / "sweep.json"
    run = _run(setup)
    if setup is None:
        run.pop("setup")   # (a file written before setups were recorded)
    text = json.dumps({"runs": [run]})
    out.write_text(text)
    rc = script.main(["--out", str(out), "--moisture", "0,0.01", "--seeds", "0",
                      "--scenarios", "pumping-plate"])
    assert rc == 2
    assert "another setup" in capsys.readouterr().err
    assert out.read_text() == text   # nothing finished is lost or overwritten
