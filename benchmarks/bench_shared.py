"""The settling bed of ``bench_dem`` on a machine it shares: several runs at once.

A threaded step waits at its barriers for the slowest thread, so a run that shares its cores
with other runs (a calibration running jobs side by side, or anything else busy) can lose
more than its share. Runs the bed alone and as ``--copies`` processes started together, on 1
thread, on ``--threads`` and on the count the simulation chooses (``threads=None``,
:mod:`dem.tuning`), and alone beside a process that keeps one core busy. Prints JSON: the
seconds of each run and the runs' total particle-steps per second in each setting.

    python benchmarks/bench_shared.py [--steps 20000] [--copies 2] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import bench_dem  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--copies", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    out = {"particles": bench_dem.N, "steps": args.steps, "copies": args.copies,
           "cpu_count": os.cpu_count(),
           "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY")}
    for th in (1, args.threads, None):  # None: the simulation chooses (dem.tuning)
        for copies in (1, args.copies):
            secs = bench_dem.run_side_by_side(th, args.steps, copies)
            out[f"{copies}_runs_{th or 'auto'}_threads"] = {
                "seconds": secs,
                "total_particle_steps_per_s": copies * bench_dem.N * args.steps / max(secs)}
        # one run beside a process that only keeps a core busy (the user's other work)
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            secs = bench_dem.run_side_by_side(th, args.steps, 1)
        finally:
            busy.kill()
            busy.wait()
        out[f"1_run_{th or 'auto'}_threads_beside_a_busy_core"] = {
            "seconds": secs, "total_particle_steps_per_s": bench_dem.N * args.steps / secs[0]}
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
