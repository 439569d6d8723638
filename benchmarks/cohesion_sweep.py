"""Moisture sweep of the reduced virtual tests with liquid-bridge cohesion.

For each scenario (reduced cylinder lift: 300 spheres; reduced pumping plate: 1200 in a 24 mm
box), each free water content (mass fraction) and each random seed: the angle from the
particles and the run-out (:func:`reposekit.scenarios.deposit_of`: the heap's base radius,
or the deposit's reach beyond the gate). Results go to ``--out`` (JSON, written after every
run; runs already there are not repeated, so an interrupted sweep resumes), and a summary per
scenario and moisture (mean and standard deviation over the seeds) is printed as JSON. Each
run records its ``setup``, a key of what else decides it (the parameter file after the
reduced test's changes, the box or cylinder dimensions, the engine's version): a file holding
runs of another setup is refused rather than resumed, so two boxes are never averaged together.

``--surface-tension`` sweeps the liquid's surface tension too (N/m, default water's 0.072):
at a fixed moisture it sets the granular Bond number, the contact pull over the seed's weight.

    python benchmarks/cohesion_sweep.py --out sweep.json [--moisture 0,0.01,0.02,0.03,0.05]
        [--seeds 0,1] [--scenarios cylinder-lift,pumping-plate] [--params FILE]
        [--surface-tension 0.072] [--plot FIGURE.png]

``--plot`` draws the summary (angle and run-out against the Bond number ``2 pi R gamma /
(m g)`` of each run's surface tension, and against the free water at water's surface tension)
into a PNG.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from reposekit.io import atomic_write_json
from reposekit.params import load_params
from reposekit.runs.spec import canonical, engine_version
from reposekit.virtual import scenarios


def setup_key(params_file, scenario: str) -> str:
    """16 hex digits naming what decides a run besides its moisture, surface tension and
    seed: the reduced test's parameter set and dimensions, and the engine's version."""
    import hashlib

    p = scenarios.reduced_params(load_params(params_file).replace("scenario", name=scenario))
    params = {k: v for k, v in p.to_dict().items() if k not in ("run", "cohesion")}
    ident = canonical({"params": params, "dims": scenarios._reduced_dims(p, scenario, {}),
                       "engine": engine_version()})
    text = json.dumps(ident, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def one_run(params_file, scenario: str, moisture: float, seed: int,
            surface_tension: float = 0.072) -> dict:
    p = load_params(params_file).replace("scenario", name=scenario)
    p = p.replace("cohesion", model="capillary" if moisture > 0 else "none", moisture=moisture,
                  surface_tension=surface_tension)
    t0 = time.perf_counter()
    vt = scenarios.build(p, seed=seed, reduced=True)
    run = vt.run()
    return {"scenario": scenario, "moisture": moisture, "seed": seed,
            "surface_tension": surface_tension, "setup": setup_key(params_file, scenario),
            "angle_deg": run.angle.angle_deg, "angle_raw_deg": run.angle.mean,
            "angle_error": run.angle.angle_error, "deposit": scenarios.deposit_of(vt, run),
            "sim_time_s": run.sim_time, "wall_s": round(time.perf_counter() - t0, 1),
            "n_bodies": run.n_bodies}


def _floats(values):
    """An array of the values, NaN for None (a missing angle; NaN reads back as null)."""
    return np.array([np.nan if v is None else float(v) for v in values])


def _group(r):
    return r["scenario"], r["moisture"], r.get("surface_tension", 0.072)


def summary(runs: list[dict]) -> list[dict]:
    out = []
    for sc, w, gam in sorted({_group(r) for r in runs}):
        rs = [r for r in runs if _group(r) == (sc, w, gam)]
        ang = _floats(r["angle_deg"] for r in rs)
        raw = _floats(r.get("angle_raw_deg") for r in rs)
        ro = np.array([r["deposit"]["runout"] for r in rs]) * 1e3
        many = len(rs) > 1
        out.append({"scenario": sc, "moisture": w, "surface_tension": gam, "seeds": len(rs),
                    "angles_measured": int(np.isfinite(ang).sum()),
                    "angle_deg": round(float(np.nanmean(ang)), 2) if np.isfinite(ang).any()
                    else None,
                    "angle_sd_deg": round(float(np.nanstd(ang, ddof=1)), 2)
                    if np.isfinite(ang).sum() > 1 else None,
                    "angle_raw_deg": round(float(np.nanmean(raw)), 2) if np.isfinite(raw).any()
                    else None,
                    "runout_mm": round(float(ro.mean()), 2),
                    "runout_sd_mm": round(float(ro.std(ddof=1)), 2) if many else None})
    return out


def plot(rows: list[dict], path: Path, bond_per_tension: float) -> None:
    """Angle and run-out of the summary ``rows`` against moisture and against the Bond
    number (``bond_per_tension`` times the surface tension)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(9, 6.5), constrained_layout=True)
    for sc, mark in (("cylinder-lift", "o"), ("pumping-plate", "s")):
        rs = [r for r in rows if r["scenario"] == sc]
        water = sorted((r for r in rs if r["surface_tension"] == 0.072 or r["moisture"] == 0),
                       key=lambda r: r["moisture"])
        bond = sorted((r for r in rs if r["moisture"] in (0.0, 0.02)),
                      key=lambda r: (r["moisture"] > 0) * r["surface_tension"])
        for col, series, xs in ((0, water, [100 * r["moisture"] for r in water]),
                                (1, bond, [(r["moisture"] > 0) * r["surface_tension"]
                                           * bond_per_tension for r in bond])):
            gated = [np.nan if r["angle_deg"] is None else r["angle_deg"] for r in series]
            raw = [np.nan if r["angle_raw_deg"] is None else r["angle_raw_deg"]
                   for r in series]
            if sc == "cylinder-lift":  # the reduced box's wet fill has no slope to read
                ax[0, col].plot(xs, gated, mark + "-", label=f"{sc} (quality-gated)")
                ax[0, col].plot(xs, raw, mark + ":", alpha=0.6, label=f"{sc} (raw mean)")
            ax[1, col].plot(xs, [r["runout_mm"] for r in series], mark + "-", label=sc)
    ax[0, 0].set_ylabel("angle from the particles (deg)")
    ax[1, 0].set_ylabel("run-out (mm)")
    ax[1, 0].set_xlabel("free water (% of seed mass), water's surface tension")
    ax[1, 1].set_xlabel("Bond number 2 pi R gamma / (m g), 2 % free water")
    for a in ax.flat:
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    ax[1, 0].legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--moisture", default="0,0.01,0.02,0.03,0.05")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--scenarios", default="cylinder-lift,pumping-plate")
    ap.add_argument("--params", default=None, help="parameter file (default: paper centre)")
    ap.add_argument("--surface-tension", default="0.072", help="N/m, comma-separated")
    ap.add_argument("--plot", type=Path, default=None, help="write the summary figure (PNG)")
    args = ap.parse_args(argv)
    done = json.loads(args.out.read_text())["runs"] if args.out.exists() else []
    setups = {sc: setup_key(args.params, sc) for sc in args.scenarios.split(",")}
    setups.update({sc: setup_key(args.params, sc) for sc in {r["scenario"] for r in done}
                   if sc not in setups})
    stale = sorted({r["scenario"] for r in done if r.get("setup") != setups[r["scenario"]]})
    if stale:
        print(f"error: {args.out} holds {', '.join(stale)} runs of another setup (another "
              "parameter file, box or cylinder dimensions, or engine version, or runs made "
              "before setups were recorded): resuming would average them with new ones. "
              "Give another --out, or move that file away.", file=sys.stderr)
        return 2
    key = {(r["scenario"], r["moisture"], r.get("surface_tension", 0.072), r["seed"])
           for r in done}
    tensions = [float(g) for g in args.surface_tension.split(",")]
    combos = [(sc, float(w), g) for sc in args.scenarios.split(",") for g in tensions
              for w in args.moisture.split(",")
              if float(w) > 0.0 or g == tensions[0]]  # dry: the surface tension plays no part
    for sc, w, g in combos:
        for s in (int(x) for x in args.seeds.split(",")):
            if (sc, w, g, s) not in key:
                done.append(one_run(args.params, sc, w, s, g))
                atomic_write_json(args.out, {"runs": done})
                print(json.dumps(done[-1]), file=sys.stderr, flush=True)
    rows = summary(done)
    if args.plot is not None:
        p = load_params(args.params)
        r = p.shape.radius or 1.11e-3
        weight = p.materials.rho_p * 4.0 / 3.0 * np.pi * r**3 * p.model.gravity
        plot(rows, args.plot, 2.0 * np.pi * r / weight)
    json.dump({"benchmark": "cohesion_sweep", "summary": rows}, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
