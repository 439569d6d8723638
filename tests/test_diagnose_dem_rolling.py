"""A hidden rolling law found with the real ``dem`` end to end (as ``test_diagnose_dem.py``,
whose helpers it uses; its own file, so that pytest-xdist runs it beside the other long
tests)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_diagnose_dem import ROLLING_MODEL, _measured

from reposekit.diagnose import diagnose
from reposekit.diagnose.readings import reading_of
from reposekit.runs import Ledger, LocalExecutor, run_specs


def _calibrated_on_first_condition(cfg, table, folder):
    """The base model with mu_s_pp solved so that its angle matches the first condition's
    measured mean: the base candidate's runs there (its refit levels, the diagnosis's seeds,
    so the diagnosis reads them back), a straight line through their angles, its root."""
    from reposekit.diagnose.candidates import BASE, Candidate
    from reposekit.diagnose.fitting import candidate_specs, free_params

    base = Candidate(BASE, "base", "the base model")
    first = table.iloc[[0]].assign(method="cylinder-lift", condition=0)
    specs = candidate_specs(cfg, cfg.params, first, base, timeout_s=None)
    with LocalExecutor(jobs=2) as ex:
        recs = run_specs([s for *_, s in specs], Ledger(folder), ex, progress=False)
    (mu,) = free_params(cfg, base)
    x = [mu.value(z[0]) for _, z, _ in specs]
    y = [reading_of(recs[s.key]["result"], "angle") for *_, s in specs]
    ok = [v is not None for v in y]
    slope, icpt = np.polyfit(np.array(x)[ok], np.array(y, float)[ok], 1)
    target = float(table.loc[table["mu_r"] == first["mu_r"].iloc[0], "aor_deg"].mean())
    solved = float(np.clip((target - icpt) / slope, mu.low, mu.high)) if slope > 0 else \
        float(np.array(x)[ok][np.argmin(np.abs(np.array(y, float)[ok] - target))])
    return cfg.params.with_factors(mu_s_pp=solved)


@pytest.mark.slow(cost_s=270)
def test_dem_hidden_rolling_law_over_a_mu_r_column(tmp_path):
    """The seeds were made with the elastic-plastic spring-dashpot rolling law (LIGGGHTS'
    epsd); the base model has EDEM's and is calibrated (mu_s_pp) on the first condition, the
    low rolling friction where the two laws nearly agree: at the high one the EDEM law's heap
    stands far steeper and higher. 200 soft spheres in a 14 mm tube. Besides the base model
    (mu_s_pp refitted) the candidates are the epsd law and the other readings of the angle
    (which reuse the base runs)."""
    from reposekit.diagnose import config_from_params
    from reposekit.params import loads_params

    cfg = config_from_params(loads_params(ROLLING_MODEL, source="rolling.toml"))

    def truth(p, ph):
        return p.replace("model", rolling="epsd")

    table = _measured(cfg, truth, [{"mu_r": m} for m in (0.05, 0.4)], (100, 101, 102),
                      tmp_path / "truth", [("aor_deg", "angle"), ("height_mm", "height")])
    table.to_csv(tmp_path / "measured.csv", index=False)
    base = _calibrated_on_first_condition(cfg, table, tmp_path / "diag")
    cfg = dataclasses.replace(cfg, params=base)
    d = diagnose(table, cfg, tmp_path / "diag", progress=False, report=True,
                 log=lambda *_: None)
    first = d.cells[(d.cells["mu_r"] == 0.05) & (d.cells["response"] == "aor_deg")]
    high = d.cells[(d.cells["mu_r"] == 0.4) & (d.cells["response"] == "aor_deg")]
    # right where it was calibrated, wrong where the law shows
    assert abs(float(first["resid"].iloc[0])) < 0.25 * abs(float(high["resid"].iloc[0]))
    assert d.discrepancy and d.test["p_value"] < 0.05
    assert d.cause == "rolling-epsd", d.ranking
    assert d.rmse_after <= 0.5 * d.rmse_before
    assert not d.failures
    # the extended model run again at fresh seeds: new runs, and the gain is real there too
    v = d.verification
    assert v["runs"] == 4 and min(v["seeds"]) >= cfg.seed + cfg.repeats
    assert {s.name for s in (tmp_path / "diag" / "runs").iterdir()} >= set(v["keys"])
    assert v["rmse_verified_deg"] <= 0.5 * d.rmse_before, v
