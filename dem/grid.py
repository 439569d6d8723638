"""Neighbour search: cell grid -> Verlet pair list with a skin, and contact-history transfer.

The list holds every sphere pair ``i < j`` of different bodies closer than ``r_i + r_j + skin``;
it stays valid until some sphere has moved ``0.4 skin`` (checked by the engine every step), so it
is rebuilt only every few tens of steps, in O(N) by a counting sort of the spheres into cells at
least ``2 r_max + skin`` wide. Pairs are keyed by ``i * 2**32 + j`` and sorted, so the contact
history (tangential spring, rolling spring) of the old list is found again by binary search.
Each sphere also gets a block of slots, one per pair it is in, in increasing pair order (CSR:
``sp_start``; ``pslot[p]`` the slots of pair ``p`` for its sphere i and its sphere j). The pair
loop writes each side's force and torque into its slot, and the gather sums a sphere's block in
order: contiguous reads, no atomics, results independent of the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import njit

KEY_SHIFT = np.int64(1) << np.int64(32)


@njit(cache=True)
def build_pairs(sx, sr, sbody, skin, old_keys, old_hist):
    """Pair list of spheres ``sx (n, 3)``, radii ``sr`` and body ids ``sbody``.

    Returns ``(pi, pj, keys, hist, sp_start, pslot)``.
    """
    n = sx.shape[0]
    nh = old_hist.shape[1]
    if n == 0:
        e = np.zeros(0, np.int64)
        return (e, e.copy(), e.copy(), np.zeros((0, nh)), np.zeros(1, np.int64),
                np.zeros((0, 2), np.int64))
    rmax = 0.0
    lo = sx[0].copy()
    hi = sx[0].copy()
    for i in range(n):
        if sr[i] > rmax:
            rmax = sr[i]
        for d in range(3):
            if sx[i, d] < lo[d]:
                lo[d] = sx[i, d]
            if sx[i, d] > hi[d]:
                hi[d] = sx[i, d]
    cs = 2.0 * rmax + skin
    nc = np.ones(3, np.int64)
    for d in range(3):
        nc[d] = max(1, int((hi[d] - lo[d]) / cs))
    limit = max(8 * n, 64)
    tot = nc[0] * nc[1] * nc[2]
    if tot > limit:  # a stray particle far away: coarser cells instead of a huge grid
        f = (limit / tot) ** (1.0 / 3.0)
        for d in range(3):
            nc[d] = max(1, int(nc[d] * f))
    inv = np.empty(3)
    for d in range(3):
        ext = hi[d] - lo[d]
        inv[d] = nc[d] / ext if ext > 0 else 0.0
    ncell = nc[0] * nc[1] * nc[2]
    cidx = np.empty((n, 3), np.int64)
    cell = np.empty(n, np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        for d in range(3):
            c = int((sx[i, d] - lo[d]) * inv[d])
            cidx[i, d] = min(max(c, 0), nc[d] - 1)
        cell[i] = (cidx[i, 0] * nc[1] + cidx[i, 1]) * nc[2] + cidx[i, 2]
        count[cell[i] + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    order = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1

    cap = 8 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        ri = sr[i]
        bi = sbody[i]
        for dx in range(-1, 2):
            cx = cidx[i, 0] + dx
            if cx < 0 or cx >= nc[0]:
                continue
            for dy in range(-1, 2):
                cy = cidx[i, 1] + dy
                if cy < 0 or cy >= nc[1]:
                    continue
                for dz in range(-1, 2):
                    cz = cidx[i, 2] + dz
                    if cz < 0 or cz >= nc[2]:
                        continue
                    c = (cx * nc[1] + cy) * nc[2] + cz
                    for k in range(count[c], count[c + 1]):
                        j = order[k]
                        if j <= i or sbody[j] == bi:
                            continue
                        a0 = sx[j, 0] - sx[i, 0]
                        a1 = sx[j, 1] - sx[i, 1]
                        a2 = sx[j, 2] - sx[i, 2]
                        cut = ri + sr[j] + skin
                        if a0 * a0 + a1 * a1 + a2 * a2 < cut * cut:
                            if m == cap:
                                cap *= 2
                                npi = np.empty(cap, np.int64)
                                npj = np.empty(cap, np.int64)
                                npi[:m] = pi[:m]
                                npj[:m] = pj[:m]
                                pi, pj = npi, npj
                            pi[m] = i
                            pj[m] = j
                            m += 1
    keys = pi[:m] * KEY_SHIFT + pj[:m]
    srt = np.argsort(keys)
    keys = keys[srt]
    pi = pi[:m][srt]
    pj = pj[:m][srt]
    hist = np.zeros((m, nh))
    if old_keys.shape[0] > 0:
        pos = np.searchsorted(old_keys, keys)
        for p in range(m):
            q = pos[p]
            if q < old_keys.shape[0] and old_keys[q] == keys[p]:
                for h in range(nh):
                    hist[p, h] = old_hist[q, h]
    sp_start = np.zeros(n + 1, np.int64)
    for p in range(m):
        sp_start[pi[p] + 1] += 1
        sp_start[pj[p] + 1] += 1
    for i in range(n):
        sp_start[i + 1] += sp_start[i]
    pslot = np.empty((m, 2), np.int64)
    fill2 = sp_start[:-1].copy()
    for p in range(m):
        pslot[p, 0] = fill2[pi[p]]
        fill2[pi[p]] += 1
        pslot[p, 1] = fill2[pj[p]]
        fill2[pj[p]] += 1
    return pi, pj, keys, hist, sp_start, pslot
