"""Wall time of the virtual cylinder-lift test, with the angles it gives.

By default the reduced heap (300 soft equivalent spheres, ``scenarios.reduced_cylinder_lift``);
``--full`` also runs the paper's full case (2000 seeds, the paper's optimum parameters of its
section 3.6, ``docs/examples/paper_optimum.toml``, settling 1 s after the fill and after the
lift), which is not run in CI: with 5 spheres per seed and 0.5 s of settling it took 50
minutes on one core (``--spheres-per-clump 5 --settle 0.5``); ``--full-shape sphere`` runs it
with one equivalent sphere per seed (about 15 minutes).
Prints JSON: per case the wall seconds, simulated seconds, step count and the angle from the
particles, on the renders and by the LIGGGHTS peers' silhouette method.

``--checkpoint DIR`` runs the full case alone in resumable pieces: the state is saved to
``DIR/state`` every ``--piece`` simulated seconds (atomically), a rerun with the same DIR goes
on from the last piece, and the finished result is kept in ``DIR/result.json`` (a finished
DIR is never rerun). The heap is then also read the four ways of
``reposekit.heap.angle_readings`` (flank window, top edge to toe chord, whole boundary, cone).

    python benchmarks/bench_heap.py [--full] [--full-shape table1|sphere]
        [--spheres-per-clump N] [--settle S] [--threads N] [--save STATE.npz] [--seed 0]
        [--rolling edem-literal] [--checkpoint DIR [--piece 0.05]]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _report(phase, t, info):
    print(f"{time.strftime('%H:%M:%S')} {phase} t={t:.3f} s bodies={info['bodies']} "
          f"ke={info['kinetic_energy']:.3g} J", file=sys.stderr, flush=True)


def _case(name, vt, save=None):
    from reposekit.virtual import heap, scenarios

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


def _full_in_pieces(params, seed, folder, piece):
    """The full case run in pieces of ``piece`` s, saved after each: resumes from ``folder``.

    The fill and its settling, the lift and the final settling have fixed lengths, so the
    tube's motion is set once at the start (zero until the lift) and the saved state alone
    says how far the run has got."""
    import dem
    from reposekit.io import atomic_write_json
    from reposekit.virtual import heap, scenarios

    folder = Path(folder)
    done = folder / "result.json"
    if done.exists():  # finished: never rerun
        return json.loads(done.read_text())
    s = params.scenario.cylinder_lift
    if s.settle_time is None or s.final_settle is None or s.fill != "factory":
        raise ValueError("--checkpoint needs the factory fill and fixed settling times")
    t_lift = s.count / s.rate + s.settle_time
    t_top = t_lift + s.lift_distance / s.lift_speed
    t_end = t_top + s.final_settle
    vt = scenarios.cylinder_lift(params, seed=seed)
    state = folder / "state"
    progress = folder / "progress.json"
    if state.with_suffix(".npz").exists():
        sim = dem.Simulation.load(state)
        wall_before = json.loads(progress.read_text())["wall_s"]
        print(f"{time.strftime('%H:%M:%S')} resumed at t={sim.time:.3f} s", file=sys.stderr)
    else:
        sim = vt.sim
        sim.set_wall_motion(vt.walls["cylinder"], dem.LinearMotion(
            (0.0, 0.0, s.lift_speed), start=t_lift, stop=t_top))
        wall_before = 0.0
    n_end = int(round(t_end / sim.dt))
    per = max(1, int(round(piece / sim.dt)))
    t0 = time.perf_counter()
    while sim.step_count < n_end:
        sim.run(min(per, n_end - sim.step_count) * sim.dt)
        sim.save(state)
        wall = wall_before + time.perf_counter() - t0
        atomic_write_json(progress, {"t_s": sim.time, "step": int(sim.step_count),
                                     "t_end_s": t_end, "wall_s": wall})
        _report("full", sim.time, {"bodies": sim.n_bodies,
                                    "kinetic_energy": sim.kinetic_energy()})
    wall = wall_before + time.perf_counter() - t0
    x, r = sim.sphere_positions(), sim.sphere_radii()
    flank = vt.measure(x, r)
    out = {
        "case": f"paper-optimum-{params.shape.model}-{params.model.rolling}",
        "random_seed": seed,
        "seeds": sim.n_bodies, "spheres": int(len(r)), "wall_s": round(wall, 1),
        "sim_time_s": round(sim.time, 3), "steps": int(sim.step_count), "dt_s": sim.dt,
        "sphere_steps_per_s": round(len(r) * sim.step_count / wall) if wall > 0 else None,
        "rolling": params.model.rolling,
        "spheres_per_clump": (None if params.shape.model == "sphere"
                              else params.shape.spheres_per_clump),
        "settle_s": s.settle_time, "lift": {"start_s": t_lift, "stop_s": t_top},
        "angle_particles_deg": round(flank.mean, 2),
        "angle_particles_std_deg": round(flank.std, 2),
        "readings": {k: (round(v, 4) if isinstance(v, float) and math.isfinite(v) else v)
                     for k, v in heap.angle_readings(x, r).items()},
        "angle_liggghts_method": heap.liggghts_angles(x, r).to_dict(),
        "paper_angle_deg": 27.56,
    }
    atomic_write_json(done, out)
    return out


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
    p.add_argument("--rolling", default=None,
                   help="rolling model of the full case (default: the parameter file's)")
    p.add_argument("--checkpoint", metavar="DIR",
                   help="run the full case alone, resumably, saving its state in DIR")
    p.add_argument("--piece", type=float, default=0.05,
                   help="simulated seconds between saved states with --checkpoint")
    args = p.parse_args(argv)

    from reposekit.params import load_params
    from reposekit.virtual import scenarios

    out = {"benchmark": "heap", "cases": []}
    # warm the numba cache outside the timing
    scenarios.reduced_cylinder_lift(seed=args.seed, count=20, max_time=0.01).run()
    if args.checkpoint is None:
        out["cases"].append(_case("reduced", scenarios.reduced_cylinder_lift(seed=args.seed)))
    if args.full or args.checkpoint is not None:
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
        if args.rolling is not None:
            params = params.replace("model", rolling=args.rolling)
        if args.checkpoint is not None:
            out["cases"].append(_full_in_pieces(params, args.seed, args.checkpoint, args.piece))
            json.dump(out, sys.stdout, indent=2)
            print()
            return 0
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
