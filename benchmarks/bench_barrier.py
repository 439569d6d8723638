"""What a phase boundary costs: a ``prange`` region against a spin barrier of ``dem.threads``.

Both run the same small work per phase (2000 multiply-adds split over the threads), 4 phases
a step for ``--steps`` steps: once as a ``prange`` loop per phase (a region started and
joined each time), once inside one region with :func:`dem.threads.barrier` between phases, as
``dem.engine.run_chunk`` does. Prints JSON: microseconds per phase for 1 and 2 threads, and
the overhead of each way over the work alone (the one-thread barrier time halved).

    python benchmarks/bench_barrier.py [--steps 5000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np
from numba import njit, prange

import dem
from dem.threads import barrier, handshake, new_sync

N, PHASES = 2000, 4


@njit(parallel=True, cache=True)
def _regions(x, nsteps):
    for _ in range(nsteps):
        for _ in range(PHASES):
            for i in prange(x.shape[0]):
                x[i] = x[i] * 0.999 + 1e-3


@njit(parallel=True, cache=True)
def _barriers(x, nsteps, nblocks, sync):
    n = x.shape[0]
    for k in prange(nblocks):
        if not handshake(sync, nblocks):
            continue
        lo, hi = np.uint64(n * k // nblocks), np.uint64(n * (k + 1) // nblocks)
        passed = 0
        for _ in range(nsteps):
            for _ in range(PHASES):
                for i in range(lo, hi):
                    x[i] = x[i] * 0.999 + 1e-3
                passed += 1
                barrier(sync, nblocks, passed)


def _best(fn, repeats):
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    x = np.zeros(N)
    out = {"work_items": N, "phases_per_step": PHASES, "steps": args.steps,
           "threading_layer": None, "versions": {"dem": dem.__version__,
                                                 "numba": numba.__version__}}
    phases = args.steps * PHASES
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        sync = new_sync(0)
        _regions(x, 2)
        _barriers(x, 2, threads, sync)

        def barriers(threads=threads, sync=sync):
            sync[:] = 0
            _barriers(x, args.steps, threads, sync)

        out[str(threads)] = {
            "prange_region_us": _best(lambda: _regions(x, args.steps), args.repeats) / phases * 1e6,
            "barrier_us": _best(barriers, args.repeats) / phases * 1e6,
        }
    out["threading_layer"] = numba.threading_layer()
    if "2" in out:
        work = out["1"]["barrier_us"] / 2  # the work of one phase split over two threads
        out["2"]["prange_overhead_us"] = out["2"]["prange_region_us"] - work
        out["2"]["barrier_overhead_us"] = out["2"]["barrier_us"] - work
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
