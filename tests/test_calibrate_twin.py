"""``reposekit calibrate`` end to end on the real ``dem``: a twin experiment (the target made
by DEM runs at known parameters). Its own file, so that pytest-xdist runs it beside the
other long tests rather than after the rest of ``test_calibrate.py``."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from reposekit.calibrate import calibrate, load_config
from reposekit.params import load_params
from reposekit.runs import Ledger, LocalExecutor, make_spec, run_specs

TWIN_TRUTH = {"mu_s_pp": 0.45, "mu_r_pp": 0.3}


@pytest.mark.slow(cost_s=260)
def test_twin_experiment_recovers_the_angle_and_says_what_is_pinned(tmp_path):
    """The target is made by DEM runs at known parameters; the calibration must find settings
    that reproduce it in fresh runs, and the truth must lie in the solution set."""
    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "docs" / "examples" / "twin_calibration.toml")
    # the example's design with one centre point, not three (9 runs, not 11: CI's time)
    cfg = dataclasses.replace(cfg, design={**cfg.design, "center": 1})
    # the "measurement": three runs at the truth, seeds the calibration never uses
    truth = cfg.search.apply(cfg.base_params().with_factors(TWIN_TRUTH), "cylinder-lift",
                             cfg.keep_G_p)
    led = Ledger(tmp_path / "truth")
    specs = [make_spec(truth, seed=s, views=(0.0,)) for s in (500, 501, 502)]
    with LocalExecutor(2) as ex:
        recs = run_specs(specs, led, ex, progress=False)
    angles = [recs[s.key]["result"]["angle_particles_deg"] for s in specs]
    target = float(np.mean(angles))
    t = cfg.targets[0]
    t.angle, t.sd, t.n = target, float(np.std(angles, ddof=1)), 3
    res = calibrate(cfg, tmp_path / "cal", progress=False, quiet=True, log=lambda m: None)
    v = res.verification[t.name]
    assert v["n"] == cfg.verify_seeds
    assert abs(v["mean"] - target) <= t.tolerance, (v, target)
    assert res.verified
    ident = res.identifiability["factors"]
    assert set(ident) == {"mu_s_pp", "mu_r_pp"}
    for name, value in TWIN_TRUTH.items():  # the truth is one of the solutions
        assert ident[name]["q05"] - 0.05 <= value <= ident[name]["q95"] + 0.05, ident
    report = (tmp_path / "cal" / "report.md").read_text()
    assert "pinned" in report and "Verification" in report
    again = load_params(tmp_path / "cal" / "calibrated.toml")
    for name in TWIN_TRUTH:
        assert getattr(again.parameters, name) == pytest.approx(res.optimum[name])
