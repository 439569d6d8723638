"""Hidden-effect and null tests of ``diagnose`` over many random draws, with the stand-in heap
(:mod:`reposekit.diagnose.standin`) behind the executor interface.

Each draw makes "measured" rows from a truth model: the base model with one mechanism the base
lacks switched on (the test's choice), plus measurement noise, over conditions where it shows;
the base model is calibrated on one condition (its mu_s_pp solved so that it matches the truth
there). Rates are asserted against binomial bounds: the right cause in >= 95 % of draws (the
count must not be improbably low for a 95 % rate: below the 0.1 % quantile of
Binomial(n, 0.95)), false alarms <= 5 % (not above the 99.9 % quantile of Binomial(n, 0.05)).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps
from scipy.optimize import brentq

from reposekit.diagnose import config_from_params, diagnose
from reposekit.diagnose.fitting import condition_params
from reposekit.diagnose.standin import heap_response
from reposekit.params import loads_params
from reposekit.runs.standin import StandInExecutor

SIM_SD = 0.6
MEAS_SD = 0.7
NOISE = {"angle": SIM_SD, "left_deg": SIM_SD, "right_deg": SIM_SD, "cone_deg": SIM_SD,
         "liggghts_deg": SIM_SD, "angle_render_deg": SIM_SD, "height_mm": 0.1 * SIM_SD,
         "runout_mm": 0.1 * SIM_SD}

#: mechanism -> (condition column spec, condition values, truth switch, right cause name,
#: response columns)
_MOIST = ('moisture_pct = { condition = "moisture", scale = 0.01 }', [0, 3, 6, 9, 12])
_MUR = ('mu_r = { key = "parameters.mu_r_pp" }', [0.03, 0.08, 0.15, 0.3, 0.6])
_CYL = ('cyl_mm = { key = "scenario.cylinder_lift.inner_diameter", scale = 1e-3 }',
        [50, 36, 24, 16, 12])
_COUNT = ('seeds = { key = "scenario.cylinder_lift.count" }', [250, 500, 1000, 2000, 4000])

#: mechanism -> the refitted friction's range where its signature lies in the heap's size: a
#: quadratic surrogate over the whole [0.05, 1.5] misses the heights by more than their noise
_REFIT = {"size-spread": "[0.25, 0.65]"}

#: mechanism -> the base model's lines where the hidden mechanism needs another base (the
#: EDEM law and equivalent spheres otherwise)
_BASE = {"rolling-edem": '[model]\nrolling = "epsd"\n',
         "shape-sphere": '[shape]\nmodel = "table1"\n'}


def _truth(mechanism: str):
    """(conditions, switch(params, physical) -> params, reading map, roll, right cause)."""
    if mechanism == "cohesion":
        return _MOIST, lambda p, ph: p.replace("cohesion", model="capillary",
                                               moisture=0.3 * ph["moisture"]), {}, 0.0
    if mechanism.startswith("rolling-"):
        law = mechanism.split("-", 1)[1]
        return _MUR, lambda p, ph: p.replace("model", rolling=law), {}, 0.0
    if mechanism.startswith("shape-"):
        model = mechanism.split("-", 1)[1]
        return _MUR, lambda p, ph: p.replace("shape", model=model), {}, 0.0
    if mechanism == "size-spread":  # it shows in the packing: the heap's size
        return _COUNT, lambda p, ph: p.replace("shape", size_spread=0.25), {}, 0.0
    if mechanism.startswith("reading-"):
        alt = mechanism.split("-", 1)[1]
        return (_CYL if alt == "render" else _MUR), lambda p, ph: p, {"angle": alt}, 0.0
    if mechanism == "camera-roll":
        return _MUR, lambda p, ph: p, {}, 1.5
    if mechanism.startswith("none"):  # the base model itself, over one of the columns
        cols = {"none": _MUR, "none-moisture": _MOIST, "none-cyl": _CYL}[mechanism]
        return cols, lambda p, ph: p, {}, 0.0
    raise ValueError(mechanism)


_READ_KEY = {"angle": "angle", "left": "left_deg", "right": "right_deg", "cone": "cone_deg",
             "liggghts": "liggghts_deg", "render": "angle_render_deg", "height": "height_mm",
             "runout": "runout_mm"}


def _responses(mechanism: str) -> list[str]:
    """The readings where a mechanism shows: the flanks for a tilted camera; the height
    beside the angle where a physical change and a reading of the angle would look alike."""
    if mechanism == "camera-roll":
        return ["left", "right"]
    if mechanism == "size-spread":  # a denser heap: lower and narrower at the same angle
        return ["height", "runout"]
    if mechanism.startswith(("shape-", "reading-")):
        return ["angle", "height"]
    return ["angle"]


def make_case(mechanism: str, seed: int, *, rows_per_condition: int = 3, effect: float = 1.0,
              responses=None):
    """The base model (calibrated on the first condition) and the measured table."""
    (cond_spec, levels), switch, reading_map, roll = _truth(mechanism)
    readings = responses or _responses(mechanism)
    responses = "\n".join(f'{r} = "{r}"' for r in readings)
    text = f"""{_BASE.get(mechanism, "")}
[parameters]
mu_r_pp = 0.1
[diagnose]
repeats = 3
refit = {{ mu_s_pp = {_REFIT.get(mechanism, "[0.05, 1.5]")} }}
[diagnose.conditions]
{cond_spec}
[diagnose.responses]
{responses}
"""
    params = loads_params(text)
    cfg = config_from_params(params)
    col = cfg.conditions[0].column
    rng = np.random.default_rng(seed)

    def truth_reading(p0, value, reading):
        p, ph = condition_params(cfg, p0, {"method": "cylinder-lift", col: value})
        r = heap_response(switch(p, ph).to_dict())
        read = _READ_KEY[reading_map.get(reading, reading)]
        base = heap_response(p.to_dict())[_READ_KEY[reading]]
        side = {"left": 1.0, "right": -1.0}.get(reading, 0.0)
        return base + effect * (r[read] - base + side * roll)

    # the base model calibrated on the first condition (on the first response)
    mid = levels[0]
    first = readings[0]
    target = truth_reading(params, mid, first)

    def gap(mu_s):
        p = params.with_factors(mu_s_pp=mu_s)
        pc, _ = condition_params(cfg, p, {"method": "cylinder-lift", col: mid})
        return heap_response(pc.to_dict())[_READ_KEY[first]] - target

    base = params.with_factors(mu_s_pp=brentq(gap, 0.01, 5.0))
    rows = []
    for v in levels:
        for _ in range(rows_per_condition):
            row = {col: v}
            for r in readings:
                sd = MEAS_SD * (0.1 if r in ("height", "runout") else 1.0)  # mm
                row[r] = truth_reading(params, v, r) + sd * rng.standard_normal()
            rows.append(row)
    return config_from_params(base), pd.DataFrame(rows)


def run_case(mechanism, seed, tmp_path, **kw):
    cfg, df = make_case(mechanism, seed, **kw)
    return diagnose(df, cfg, tmp_path / f"{mechanism}_{seed}", executor=StandInExecutor(
        heap_response, NOISE), progress=False, report=False, log=lambda *_: None)


def _min_right(n, rate=0.95):
    return int(sps.binom.ppf(0.001, n, rate))


def _max_false(n, rate=0.05):
    return int(sps.binom.ppf(0.999, n, rate))


@pytest.fixture
def fast_ledger(monkeypatch):
    """The many draws write thousands of ledger records into a temporary folder: skip the
    fsync of each (what the ledger's crash-safety needs is tested in test_runs)."""
    import os

    monkeypatch.setattr(os, "fsync", lambda fd: None)


#: Every candidate of the library, hidden in turn: those a base model of equivalent spheres
#: and the EDEM rolling law can take, and ``rolling-edem`` (base: epsd) and ``shape-sphere``
#: (base: the Table 1 clumps).
HIDDEN = ["cohesion", "rolling-epsd", "rolling-cdt", "rolling-epsd2", "rolling-edem-literal",
          "shape-table1", "size-spread", "reading-cone", "reading-render", "reading-liggghts",
          "camera-roll", "rolling-edem", "shape-sphere"]
DRAWS = 6


@pytest.mark.slow(cost_s=160)
def test_hidden_mechanism_is_named_and_halves_the_heldout_rmse(tmp_path, fast_ledger):
    right = {m: 0 for m in HIDDEN}
    halved = 0
    for m in HIDDEN:
        for seed in range(DRAWS):
            d = run_case(m, seed, tmp_path)
            assert d.discrepancy or d.cause is None
            if d.cause == m:
                right[m] += 1
                halved += d.rmse_after <= 0.5 * d.rmse_before
    n = DRAWS * len(HIDDEN)
    total = sum(right.values())
    assert total >= _min_right(n), right
    assert min(right.values()) >= _min_right(DRAWS), right
    assert halved >= _min_right(n), (halved, n)


def test_hidden_cohesion_named_over_draws(tmp_path, fast_ledger):
    """The fast member of the hidden-effect family (the others are marked slow)."""
    got = [run_case("cohesion", seed, tmp_path).cause for seed in range(DRAWS)]
    assert got.count("cohesion") >= _min_right(DRAWS), got


@pytest.mark.slow
def test_null_tables_are_rarely_flagged(tmp_path, fast_ledger):
    """The base model itself plus noise, over three kinds of condition column."""
    n, flagged, named = 0, 0, 0
    for m in ("none", "none-moisture", "none-cyl"):
        for seed in range(50):
            d = run_case(m, 1000 + seed, tmp_path)
            n += 1
            flagged += d.discrepancy
            named += d.cause is not None
    assert flagged <= _max_false(n), (flagged, n)
    assert named <= flagged


@pytest.mark.slow
def test_effect_smaller_than_the_noise_is_not_misnamed(tmp_path, fast_ledger):
    """Liquid bridges at a tenth of the strength: at most 0.7 deg at the wettest condition,
    against 0.7 deg of measurement noise per row. Flagged or not, no other mechanism may be
    named more often than a 5 % false alarm would allow."""
    n, misnamed = 60, 0
    for seed in range(n):
        d = run_case("cohesion", 2000 + seed, tmp_path, effect=0.08)
        misnamed += d.cause not in (None, "cohesion")
    assert misnamed <= _max_false(n), misnamed
