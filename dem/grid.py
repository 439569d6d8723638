"""Neighbour search: cell grid -> Verlet pair list with a skin, and contact-history transfer.

The list holds every sphere pair ``i < j`` of different bodies closer than ``r_i + r_j + skin``;
it stays valid until some sphere has moved ``skin / 2`` (the engine rebuilds it earlier), so it
is rebuilt only every few tens of steps, in O(N) by a counting sort of the spheres into cells at
least ``2 r_max + skin`` wide, searched in parallel blocks of spheres. Pairs are keyed by
``i * 2**32 + j`` and sorted, so the contact history (tangential spring, rolling spring) of the
old list is found again by one walk through both sorted key lists.
Each sphere also gets a block of slots, one per pair it is in, in increasing pair order (CSR:
``sp_start``; ``pslot[p]`` the slots of pair ``p`` for its sphere i and its sphere j). The pair
loop writes each side's force and torque into its slot, and the gather sums a sphere's block in
order: contiguous reads, no atomics, results independent of the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

KEY_SHIFT = np.int64(1) << np.int64(32)


@njit(cache=True)
def _search_block(i0, i1, sx, sr, sbody, skin, cidx, nc, count, order, out_i, out_j):
    """Pairs ``(i, j > i)`` of different bodies within ``r_i + r_j + skin`` for ``i`` in
    ``[i0, i1)``, written to ``out_i``/``out_j`` while they have room; returns how many."""
    m = 0
    cap = out_i.shape[0]
    for i in range(i0, i1):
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
                            if m < cap:
                                out_i[m] = i
                                out_j[m] = j
                            m += 1
    return m


@njit(parallel=True, cache=True)
def _search_blocks(start, cap, sx, sr, sbody, skin, cidx, nc, count, order):
    """:func:`_search_block` over the blocks ``start[b]:start[b + 1]`` in parallel, each into
    its own rows of ``cap`` pairs; returns the rows and the number each block found."""
    nblock = start.shape[0] - 1
    blk_i = np.empty((nblock, cap), np.int64)
    blk_j = np.empty((nblock, cap), np.int64)
    found = np.zeros(nblock, np.int64)
    for blk in prange(nblock):
        found[blk] = _search_block(start[blk], start[blk + 1], sx, sr, sbody, skin, cidx, nc,
                                   count, order, blk_i[blk], blk_j[blk])
    return blk_i, blk_j, found


@njit(cache=True)
def build_pairs(sx, sr, sbody, skin, old_keys, old_hist, nblocks=1):
    """Pair list of spheres ``sx (n, 3)``, radii ``sr`` and body ids ``sbody``.

    ``nblocks``: spheres searched in that many parallel blocks (the result does not depend on
    it). Returns ``(pi, pj, keys, hist, sp_start, pslot)``.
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

    # The search runs over contiguous blocks of spheres in parallel, each block into its own
    # buffer; joined in block order the pairs come ordered by i, and the sort by key below
    # makes the list independent of the number of blocks.
    nblock = max(1, min(nblocks, n // 64))
    start = (np.arange(nblock + 1) * n) // nblock
    cap = 8 * (n // nblock + 1) + 16
    while True:
        blk_i, blk_j, found = _search_blocks(start, cap, sx, sr, sbody, skin, cidx, nc, count,
                                             order)
        if found.max() <= cap:
            break
        cap = found.max()  # a crowded block: search again with room for all its pairs
    m = found.sum()
    pi = np.empty(m, np.int64)
    pj = np.empty(m, np.int64)
    k = 0
    for blk in range(nblock):
        for a in range(found[blk]):
            pi[k] = blk_i[blk, a]
            pj[k] = blk_j[blk, a]
            k += 1
    # Pairs come grouped by i, in increasing i: sorting each group by j (a few pairs, in
    # insertion sort) sorts the keys.
    g0 = 0
    while g0 < m:
        g1 = g0 + 1
        while g1 < m and pi[g1] == pi[g0]:
            g1 += 1
        for a in range(g0 + 1, g1):
            v = pj[a]
            b = a - 1
            while b >= g0 and pj[b] > v:
                pj[b + 1] = pj[b]
                b -= 1
            pj[b + 1] = v
        g0 = g1
    keys = pi * KEY_SHIFT + pj
    # contact history: one walk through both sorted key lists
    hist = np.zeros((m, nh))
    nold = old_keys.shape[0]
    q = 0
    for p in range(m):
        while q < nold and old_keys[q] < keys[p]:
            q += 1
        if q < nold and old_keys[q] == keys[p]:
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
