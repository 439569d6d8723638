"""``reposekit calibrate``: the config, resumption after SIGKILL, the same runs on a Dask
LocalCluster, the strategies on a stand-in (the twin experiment end to end is in
``test_calibrate_twin.py``)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reposekit.calibrate import ConfigMismatch, calibrate, load_config
from reposekit.params import ParamError, load_params
from reposekit.runs import Ledger, LocalExecutor, make_spec, run_specs

# A heap small enough for tests about the machinery (not about accuracy): 100 soft spheres in
# an 11 mm tube, one render view, a 1-factor design of 5 points and 2 verification seeds.
SMALL = """
[parameters]
mu_s_pp = 0.4
[run]
random_seed = 0
[calibrate]
strategy = "design"
views = [0.0]
[[calibrate.targets]]
scenario = "cylinder-lift"
angle = 30.0
tolerance = 6.0
[calibrate.factors]
mu_r_pp = [0.1, 0.6]
[calibrate.design]
kind = "lhs"
runs = 5
[calibrate.search]
reduced = true
count = 100
inner_diameter = 0.011
[calibrate.verify]
reduced = true
count = 100
inner_diameter = 0.011
seeds = 2
[calibrate.executor]
jobs = 2
"""


def _write(tmp_path, text, name="cal.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# --------------------------------------------------------------------------- the config


def test_config_errors_name_the_file_and_the_key(tmp_path):
    bad = _write(tmp_path, SMALL.replace('kind = "lhs"', 'kind = "lhs"\nfoo = 1'))
    with pytest.raises(ParamError, match=r"cal\.toml: \[calibrate\]\.design: unknown key"):
        load_config(bad)
    bad = _write(tmp_path, SMALL.replace("mu_r_pp = [0.1, 0.6]", "mu_x = [0.1, 0.6]"))
    with pytest.raises(ParamError, match=r"factors\.mu_x: not a calibration parameter"):
        load_config(bad)
    bad = _write(tmp_path, SMALL.replace("angle = 30.0", 'photos = "nowhere/"'))
    with pytest.raises(ParamError, match="nowhere does not exist"):
        load_config(bad)
    bad = _write(tmp_path, SMALL.replace("inner_diameter = 0.011\n[calibrate.verify]",
                                         "inner_diameter = -1.0\n[calibrate.verify]"))
    with pytest.raises(ParamError, match="inner_diameter"):
        load_config(bad)


def test_a_plain_parameter_file_ignores_the_calibrate_section(tmp_path):
    p = load_params(_write(tmp_path, SMALL))
    assert p.parameters.mu_s_pp == 0.4 and "calibrate" in p.tools
    assert "calibrate" not in p.to_toml()


def test_reduced_search_keeps_a_calibrated_or_explicit_G_p(tmp_path):
    cfg = load_config(_write(tmp_path, SMALL))
    p = cfg.search.apply(cfg.base_params(), "cylinder-lift", cfg.keep_G_p)
    assert p.parameters.G_p == 4e6 and p.model.dt is None
    assert p.scenario.cylinder_lift.count == 100 and p.scenario.cylinder_lift.fill == "pack"
    cfg = load_config(_write(tmp_path, SMALL.replace("mu_s_pp = 0.4", "G_p = 50e6")))
    p = cfg.search.apply(cfg.base_params(), "cylinder-lift", cfg.keep_G_p)
    assert p.parameters.G_p == 50e6


def test_a_lab_measurement_becomes_a_factor_range(tmp_path):
    root = Path(__file__).resolve().parents[1]
    inc = root / "docs" / "examples" / "lab" / "incline.csv"
    text = SMALL.replace("mu_r_pp = [0.1, 0.6]",
                         f'mu_r_pp = [0.1, 0.6]\nmu_s_ps = {{ lab = "{inc}" }}')
    cfg = load_config(_write(tmp_path, text))
    f = {x.name: x for x in cfg.factors}["mu_s_ps"]
    assert f.low < 0.43 < f.high and f.high - f.low < 0.05  # tan of the paper's incline


# --------------------------------------------------------------------------- the machinery


def _points(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "points.csv")


@pytest.fixture(scope="module")
def small_local(tmp_path_factory, kill_then_resume):
    """The small calibration on local processes, killed with SIGKILL midway and resumed."""
    tmp = tmp_path_factory.mktemp("small")
    cfg = _write(tmp, SMALL)
    out = tmp / "run"
    cmd = [sys.executable, "-m", "reposekit", "calibrate", str(cfg), "--out", str(out),
           "--quiet"]
    return {"cfg": cfg, **kill_then_resume(cmd, out, 2)}


def test_resume_after_sigkill_recomputes_nothing_finished(small_local):
    s = small_local
    assert s["second"].returncode in (0, 1), s["second"].stderr
    started_after = [r["key"] for r in s["ledger"].started()[s["n_started_before"]:]]
    assert not set(started_after) & s["finished_before"]
    runs = pd.read_csv(s["out"] / "runs.csv")
    assert len(runs) == 7 and runs["key"].is_unique  # 5 design points + 2 verifications
    assert set(runs["key"]) == set(s["ledger"].keys())
    pts = _points(s["out"])
    assert len(pts) == 5 and pts["aor_cylinder_lift"].notna().all()
    rec = json.loads((s["out"] / "calibration.json").read_text())
    assert rec["runs_used"] == 7 and set(rec["per_factor"]) == {"mu_r_pp"}
    # a third run reads everything back: nothing starts
    n = len(s["ledger"].started())
    calibrate(s["cfg"], s["out"], progress=False, quiet=True, log=lambda m: None)
    assert len(s["ledger"].started()) == n


def test_another_config_is_refused_in_the_same_folder(small_local, tmp_path):
    other = _write(tmp_path, SMALL.replace("tolerance = 6.0", "tolerance = 5.0"))
    with pytest.raises(ConfigMismatch, match="tolerance|targets"):
        calibrate(other, small_local["out"], progress=False)


def test_dask_local_cluster_gives_the_same_runs_table(small_local, tmp_path):
    pytest.importorskip("dask.distributed")  # the [cluster] extra, installed by `make`
    out = tmp_path / "dask"
    calibrate(small_local["cfg"], out, scheduler="local", progress=False, quiet=True,
              log=lambda m: None)
    a = _points(small_local["out"])
    b = _points(out)
    pd.testing.assert_frame_equal(a, b)
    ra = pd.read_csv(small_local["out"] / "runs.csv").sort_values("key")
    rb = pd.read_csv(out / "runs.csv").sort_values("key")
    assert list(ra["key"]) == list(rb["key"])
    np.testing.assert_array_equal(ra["response_deg"], rb["response_deg"])


# --------------------------------------------------------------------------- strategies on a
# stand-in simulator (same ledger and loop, answers in milliseconds)

FOUR = SMALL.replace("mu_r_pp = [0.1, 0.6]", """mu_s_pp = [0.2, 0.6]
mu_r_pp = [0.1, 0.6]
mu_s_ps = [0.2, 0.6]
C_p = [0.1, 0.7]""").replace("mu_s_pp = 0.4\n", "").replace(
    'kind = "lhs"\nruns = 5', 'kind = "bbd"').replace("seeds = 2", "seeds = 3").replace(
    "tolerance = 6.0", "tolerance = 1.0")


def _response(params):
    """A heap whose angle rises with both frictions and ignores the rest."""
    p = params["parameters"]
    return 18.0 + 22.0 * p["mu_r_pp"] + 15.0 * p["mu_s_pp"] + 4.0 * p["mu_s_pp"] ** 2


@pytest.mark.parametrize("strategy", ["design", "adaptive"])
def test_strategies_reach_a_known_target_on_a_stand_in(tmp_path, strategy):
    from reposekit.runs.standin import StandInExecutor

    text = FOUR.replace('strategy = "design"', f'strategy = "{strategy}"').replace(
        "angle = 30.0", "angle = 30.5")
    ex = StandInExecutor(_response, noise_sd=0.3)
    res = calibrate(_write(tmp_path, text), tmp_path / "out", executor=ex, progress=False,
                    log=lambda m: None)
    t = res.config.targets[0]
    assert abs(_response({"parameters": {**res.optimum}}) - 30.5) <= t.tolerance
    assert res.verified and abs(res.verification[t.name]["mean"] - 30.5) <= t.tolerance
    status = {k: v["status"] for k, v in res.identifiability["factors"].items()}
    assert status["mu_s_ps"] == "free" and status["C_p"] == "free"  # the angle ignores them
    if strategy == "design":
        from reposekit.rsm import box_behnken

        assert res.n_runs == len(box_behnken(4)) + 3  # the design and the verification
    else:
        assert res.n_runs <= 20  # fewer than the 29 + 3 of the design
        assert res.fits[t.name].noise_sd == pytest.approx(0.3, abs=0.25)


def test_a_timed_out_run_is_recorded_as_failed(tmp_path):
    p = load_params(None).replace("cylinder_lift", count=50, inner_diameter=0.01, fill="pack",
                                  fill_z=(0.002, 0.02), height=0.03, lift_distance=0.01)
    s = make_spec(p.with_factors(G_p=4e6).replace("model", dt=None), seed=0, views=(0.0,),
                  timeout_s=1e-3)
    with LocalExecutor(1) as ex:
        rec = run_specs([s], Ledger(tmp_path), ex, progress=False)[s.key]
    assert rec["status"] == "failed" and "timed out" in rec["error"]


def _two_tests(params):
    """The cylinder lift sees rolling friction; the pumping plate also the wall friction."""
    p, name = params["parameters"], params["scenario"]["name"]
    if name == "cylinder-lift":
        return 20.0 + 30.0 * p["mu_r_pp"]
    return 15.0 + 10.0 * p["mu_r_pp"] + 30.0 * p["mu_s_ps"]


def test_a_second_target_pins_what_one_angle_leaves_free(tmp_path):
    from reposekit.runs.standin import StandInExecutor

    base = SMALL.replace("mu_r_pp = [0.1, 0.6]", "mu_r_pp = [0.1, 0.6]\nmu_s_ps = [0.2, 0.6]"
                         ).replace('kind = "lhs"\nruns = 5', 'kind = "ccd"\nalpha = 1.0\n'
                                   'center = 2').replace("tolerance = 6.0", "tolerance = 0.5")
    one = calibrate(_write(tmp_path, base.replace("angle = 30.0", "angle = 29.0")),
                    tmp_path / "one", executor=StandInExecutor(_two_tests, 0.1),
                    progress=False, report=False, log=lambda m: None)
    st = {k: v["status"] for k, v in one.identifiability["factors"].items()}
    assert st == {"mu_r_pp": "pinned", "mu_s_ps": "free"}
    two_text = base.replace("angle = 30.0", "angle = 29.0") + """
[[calibrate.targets]]
scenario = "pumping-plate"
angle = 30.0
tolerance = 0.5
"""
    # TOML: the second [[calibrate.targets]] must follow the first; rebuild the file in order
    head, _, tail = two_text.partition("[calibrate.factors]")
    extra = tail[tail.index("[[calibrate.targets]]"):]
    tail = tail[:tail.index("[[calibrate.targets]]")]
    text = head + extra + "[calibrate.factors]" + tail
    two = calibrate(_write(tmp_path, text, "two.toml"), tmp_path / "two",
                    executor=StandInExecutor(_two_tests, 0.1), progress=False, report=False,
                    log=lambda m: None)
    st = {k: v["status"] for k, v in two.identifiability["factors"].items()}
    assert st == {"mu_r_pp": "pinned", "mu_s_ps": "pinned"}
    assert two.optimum["mu_r_pp"] == pytest.approx(0.3, abs=0.03)  # 20 + 30 x = 29
    assert two.optimum["mu_s_ps"] == pytest.approx(0.4, abs=0.03)  # 15 + 3 + 30 y = 30
    assert two.verified


def test_ctrl_c_stops_cleanly_and_keeps_the_finished_runs(tmp_path):
    cfg = _write(tmp_path, SMALL)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "reposekit", "calibrate", str(cfg), "--out",
                             str(out), "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, MPLBACKEND="Agg"),
                            # as from a terminal: a suite started in the background (or by a
                            # CI runner) hands its children SIGINT ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    led = Ledger(out)
    deadline = time.monotonic() + 600
    while not led.keys() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "rerun" in err or "run the same command again" in err
    assert "Traceback" not in err
    assert len(led.keys()) >= 1  # kept
    time.sleep(0.5)
    n = len(led.started())
    time.sleep(1.0)
    assert len(led.started()) == n  # no worker goes on after the stop


def test_a_verification_at_another_size_that_misses_is_explained(tmp_path):
    from reposekit.runs.standin import StandInExecutor

    def scale_dependent(params):  # the larger heap stands 8 deg steeper
        big = params["scenario"]["cylinder_lift"]["count"] > 100
        return 20.0 + 30.0 * params["parameters"]["mu_r_pp"] + (8.0 if big else 0.0)

    text = SMALL.replace("[calibrate.verify]\nreduced = true\ncount = 100",
                         "[calibrate.verify]\nreduced = true\ncount = 400")
    res = calibrate(_write(tmp_path, text), tmp_path / "out", progress=False,
                    executor=StandInExecutor(scale_dependent, 0.1), log=lambda m: None)
    v = res.verification[res.config.targets[0].name]
    assert not res.verified and v["mean"] - 30.0 == pytest.approx(8.0, abs=1.0)
    assert "another size than the search runs" in (tmp_path / "out" / "report.md").read_text()
