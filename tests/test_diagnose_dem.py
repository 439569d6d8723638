"""Hidden-effect diagnoses with the real ``dem`` end to end, on tiny reduced heaps.

The "measured" rows are ``dem`` runs of a truth model (other random seeds than the
diagnosis's), the base model lacks the mechanism, and ``diagnose`` must flag the table, name
the mechanism and at least halve the held-out RMSE. (The rolling law's case, the longest,
is in ``test_diagnose_dem_rolling.py``.)
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import pandas as pd
import pytest

from reposekit.diagnose import diagnose, load_diagnose_config
from reposekit.diagnose.fitting import condition_params
from reposekit.diagnose.readings import reading_of
from reposekit.runs import Ledger, LocalExecutor, make_spec, run_specs

pytestmark = pytest.mark.slow

#: 100 soft spheres in an 11 mm tube (as tests/test_calibrate.py), one render view; the
#: base model has no cohesion; two responses, the heap's height and its base radius.
EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "diagnose_moisture.toml"


def _measured(cfg, truth, conditions, seeds, folder, readings):
    """Rows of "measured" readings: ``dem`` runs of ``truth(params, physical)``."""
    specs, where = [], []
    for cond in conditions:
        p, ph = condition_params(cfg, cfg.params, {"method": "cylinder-lift", **cond})
        for s in seeds:
            specs.append(make_spec(truth(p, ph), s, views=cfg.views))
            where.append(cond)
    with LocalExecutor(jobs=2) as ex:
        recs = run_specs(specs, Ledger(folder), ex, progress=False)
    rows = []
    for spec, cond in zip(specs, where, strict=True):
        res = recs[spec.key]
        assert res["status"] == "ok", res.get("error")
        rows.append({**cond, **{col: reading_of(res["result"], r) for col, r in readings}})
    return pd.DataFrame(rows)


@pytest.mark.slow(cost_s=85)
def test_dem_hidden_cohesion_over_a_moisture_column(tmp_path):
    """Liquid bridges from half the moisture hold the wet heaps up (a 100-sphere heap stands
    as the cylinder left it from 0.02 % free water on, docs/cohesion.md): higher and narrower
    than the dry base model says. The base model is right on the dry condition. (No
    verification runs: the rolling test below verifies with the real engine.)"""
    cfg = dataclasses.replace(load_diagnose_config(EXAMPLE), verify=0)

    def truth(p, ph):
        return p.replace("cohesion", model="capillary", moisture=0.5 * ph["moisture"])

    table = _measured(cfg, truth, [{"water_pct": w} for w in (0.0, 0.1, 0.2)], (100, 101),
                      tmp_path / "truth", [("height_mm", "height"), ("runout_mm", "runout")])
    table.to_csv(tmp_path / "measured.csv", index=False)  # the table of docs/examples
    d = diagnose(table, cfg, tmp_path / "diag", progress=False, report=True,
                 log=lambda *_: None)
    assert d.discrepancy and d.test["p_value"] < 0.01
    assert d.pattern is not None and d.pattern["variable"] == "water_pct"
    assert d.cause == "cohesion", d.ranking
    assert d.rmse_after <= 0.5 * d.rmse_before
    assert not d.failures


ROLLING_MODEL = """
[parameters]
mu_s_pp = 0.4
[model]
rolling = "edem"
[diagnose]
repeats = 2
refit = { mu_s_pp = [0.32, 0.6] }
candidates = ["rolling-epsd", "reading-*"]
views = [0.0]
[diagnose.conditions]
mu_r = { key = "parameters.mu_r_pp" }
[diagnose.responses]
aor_deg = "angle"
height_mm = "height"
[diagnose.fidelity]
reduced = true
count = 200
inner_diameter = 0.014
[diagnose.executor]
jobs = 2
"""


# --------------------------------------------------------------------------- the machinery

#: A tiny diagnosis for the machinery (not for accuracy): the heaps of the rolling test (200
#: soft spheres in a 14 mm tube, 100 collapse too often at low rolling friction), two
#: conditions of two repeats: four runs. The measured angles are 10 deg above what such heaps
#: give (19.7 and 31.7 deg, above), so the table is discrepant and the candidates are scored;
#: the reading candidates use the base runs (no runs of their own), so four runs make the
#: whole diagnosis (no verification runs: the machinery's test, and CI's time).
TINY_MODEL = (ROLLING_MODEL.replace("refit = { mu_s_pp = [0.32, 0.6] }\n", "verify = 0\n")
              .replace('["rolling-epsd", "reading-*"]', '["reading-*"]')
              .replace('height_mm = "height"\n', ""))
TINY_TABLE = "mu_r,aor_deg\n0.05,30.2\n0.05,31.0\n0.05,29.1\n0.4,42.5\n0.4,41.1\n0.4,43.3\n"


def _numbers(out: Path) -> dict:
    """What a diagnosis found (not where or how long it ran)."""
    d = json.loads((out / "diagnosis.json").read_text())
    keep = ("discrepancy", "p_value", "test", "pattern", "patterns", "cause", "equally",
            "rmse_before_deg", "rmse_before_ci_deg", "rmse_after_deg", "rmse_after_ci_deg",
            "noise", "runs_used")
    return {k: d[k] for k in keep} | {"ranking": sorted(d["ranking"], key=lambda r: r["name"])}


@pytest.fixture(scope="module")
def tiny_killed_and_resumed(tmp_path_factory, kill_then_resume):
    """The tiny diagnosis on local processes (the CLI), killed with SIGKILL once a run has
    finished, then resumed to the end."""
    tmp = tmp_path_factory.mktemp("tiny")
    (tmp / "model.toml").write_text(TINY_MODEL)
    (tmp / "measured.csv").write_text(TINY_TABLE)
    out = tmp / "local"
    cmd = [sys.executable, "-m", "reposekit", "diagnose", str(tmp / "measured.csv"),
           "--params", str(tmp / "model.toml"), "--out", str(out), "--quiet"]
    return {"tmp": tmp, **kill_then_resume(cmd, out, 1)}


def test_killed_diagnosis_resumes_without_rerunning_finished_runs(tiny_killed_and_resumed):
    s = tiny_killed_and_resumed
    assert s["second"].returncode == 0, s["second"].stderr
    assert 1 <= len(s["finished_before"]) < 4
    started_after = [r["key"] for r in s["ledger"].started()[s["n_started_before"]:]]
    assert started_after and not set(started_after) & s["finished_before"]
    d = json.loads((s["out"] / "diagnosis.json").read_text())
    assert d["runs_used"] == 4 and len(s["ledger"].keys()) == 4 and not d["failed_runs"]
    assert d["discrepancy"] is True
    assert {r["name"] for r in d["ranking"]} == {"base", "reading-cone", "reading-render",
                                                 "reading-liggghts"}


def test_dask_local_cluster_gives_the_same_diagnosis(tiny_killed_and_resumed):
    pytest.importorskip("dask.distributed")  # the [cluster] extra, installed by `make`
    s = tiny_killed_and_resumed
    out = s["tmp"] / "dask"
    diagnose(s["tmp"] / "measured.csv", s["tmp"] / "model.toml", out, scheduler="local",
             progress=False, quiet=True, report=False, log=lambda *_: None)
    assert set(Ledger(out).keys()) == set(s["ledger"].keys())
    assert _numbers(out) == _numbers(s["out"])
