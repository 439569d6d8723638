"""Wall time of the virtual cylinder-lift test, with the angles it gives.

By default the reduced heap (300 soft equivalent spheres, ``scenarios.reduced_cylinder_lift``);
``--full`` also runs the paper's full case (2000 seeds, the paper's optimum parameters of its
section 3.6, ``docs/examples/paper_optimum.toml``, settling 1 s after the fill and after the
lift), which is not run in CI: with 5 spheres per seed and 0.5 s of settling it took 50
minutes on one core (``--spheres-per-clump 5 --settle 0.5``); ``--full-shape sphere`` runs it
with one equivalent sphere per seed (about 15 minutes).
Prints JSON: per case the wall seconds, simulated seconds, step count and the angle from the
particles, on the renders and by the LIGGGHTS peers' silhouette method.

    python benchmarks/bench_heap.py [--full] [--full-shape table1|sphere]
        [--spheres-per-clump N] [--settle S] [--threads N] [--save STATE.npz] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _report(phase, t, info):
    print(f"{time.strftime('%H:%M:%S')} {phase} t={t:.3f} s bodies={info['bodies']} "
          f"ke={info['kinetic_energy']:.3g} J", file=sys.stderr, flush=True)


def _case(name, vt, save=None):
    from reposekit import heap, scenarios

    t0 = time.perf_counter()
    run = vt.run(progress=_report)  # a line per 1 % of each phase on stderr
    wall = time.perf_counter() - t0
    if save is not None:  # the final state, to look at again without the hours of running
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        run.sim.save(save)
    views = [scenarios.render_and_measure(run.positions, run.radii, run.body, azimuth=az)[1]
             for az in (0.0, 45.0, 90.0, 135.0)]
    rendered = [v["mean_deg"] for v in views if v.get("mean_deg") is not None]
    lig = heap.liggghts_angles(run.positions, run.radii).to_dict()
    return {
        "case": name, "seeds": run.n_bodies, "spheres": int(len(run.radii)),
        "wall_s": round(wall, 1), "sim_time_s": round(run.sim_time, 3),
        "steps": int(run.sim.step_count), "dt_s": run.sim.dt,
        "sphere_steps_per_s": round(len(run.radii) * run.sim.step_count / wall),
        "angle_particles_deg": round(run.angle.mean, 2),
        "angle_particles_std_deg": round(run.angle.std, 2),
        "angle_render_deg": round(sum(rendered) / len(rendered), 2) if rendered else None,
        "render_views": [{"azimuth_deg": az, "mean_deg": v.get("mean_deg"),
                          "error": v.get("error")}
                         for az, v in zip((0.0, 45.0, 90.0, 135.0), views, strict=True)],
        "angle_liggghts_method": lig,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--full", action="store_true", help="also run the paper's full case")
    p.add_argument("--full-shape", choices=("table1", "sphere"), default="table1",
                   help="seed shape of the full case (default: the Table 1 clumps)")
    p.add_argument("--spheres-per-clump", type=int, default=None,
                   help="spheres filling each seed of the full case (default: the parameter "
                        "file's 10)")
    p.add_argument("--settle", type=float, default=1.0,
                   help="fixed settling time after the fill and after the lift, s (default 1)")
    p.add_argument("--threads", type=int, default=None,
                   help="threads (default: the parameter file's, \"auto\": chosen as it runs)")
    p.add_argument("--save", metavar="STATE.npz", help="save the full case's final state")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    from reposekit import scenarios
    from reposekit.params import load_params

    out = {"benchmark": "heap", "cases": []}
    # warm the numba cache outside the timing
    scenarios.reduced_cylinder_lift(seed=args.seed, count=20, max_time=0.01).run()
    out["cases"].append(_case("reduced", scenarios.reduced_cylinder_lift(seed=args.seed)))
    if args.full:
        params = load_params(REPO / "docs" / "examples" / "paper_optimum.toml")
        # fixed settling times, so the run has a known length: with 1 s after the fill and
        # after the lift, 4.8 s simulated, 1.6 million steps
        params = params.replace("cylinder_lift", settle_time=args.settle,
                                final_settle=args.settle)
        if args.full_shape == "sphere":
            params = params.replace("shape", model="sphere")
        elif args.spheres_per_clump is not None:
            params = params.replace("shape", spheres_per_clump=args.spheres_per_clump)
        if args.threads is not None:
            params = params.replace("run", threads=args.threads)
        case = _case(f"paper-optimum-{args.full_shape}",
                     scenarios.cylinder_lift(params, seed=args.seed), save=args.save)
        case["paper_angle_deg"] = 27.56
        case["settle_s"] = args.settle
        case["spheres_per_clump"] = params.shape.spheres_per_clump
        out["cases"].append(case)
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
