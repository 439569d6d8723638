"""Spatial sorting of the bodies in memory, and the maps between storage order and body ids.

The engine splits its loops over bodies, spheres and pairs into one contiguous block per
thread. When the storage order follows space, each block is a slab of the packing: a thread
then reads and writes mostly its own bodies, and only the slab faces are shared between cores
(a domain decomposition for free). Bodies inserted at random, or mixed by the flow, lose that
order, so the simulation re-sorts them every few hundred steps, as LAMMPS and LIGGGHTS do
(``atom_modify sort``). Users never see the storage order: bodies keep the ids they got when
they were added, and :class:`dem.Simulation`'s accessors return arrays in id order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dem.grid import KEY_SHIFT


@njit(cache=True)
def cell_order(x, cell):
    """Permutation (new -> old) sorting the points ``x (n, 3)`` by cells of width ``cell``.

    Cells are ordered with the longest extent of the points varying slowest, so a contiguous
    block of the result is a slab across that axis; ties keep their order (a stable counting
    sort), so sorting sorted points gives the identity.
    """
    n = x.shape[0]
    if n == 0:
        return np.zeros(0, np.int64)
    lo = x[0].copy()
    hi = x[0].copy()
    for i in range(n):
        for d in range(3):
            lo[d] = min(lo[d], x[i, d])
            hi[d] = max(hi[d], x[i, d])
    ext = hi - lo
    axes = np.argsort(-ext, kind="mergesort")  # slowest first
    nc = np.ones(3, np.int64)
    for d in range(3):
        nc[d] = max(1, min(int(ext[d] / cell) + 1, 1 << 20))
    total = nc[0] * nc[1] * nc[2]
    limit = max(4 * n, 64)
    if total > limit:  # a stray body far away: coarser cells instead of a huge count array
        f = (limit / total) ** (1.0 / 3.0)
        for d in range(3):
            nc[d] = max(1, int(nc[d] * f))
        total = nc[0] * nc[1] * nc[2]
    key = np.empty(n, np.int64)
    for i in range(n):
        k = 0
        for a in range(3):
            d = axes[a]
            c = int((x[i, d] - lo[d]) / ext[d] * nc[d]) if ext[d] > 0 else 0
            k = k * nc[d] + min(max(c, 0), nc[d] - 1)
        key[i] = k
    count = np.zeros(total + 1, np.int64)
    for i in range(n):
        count[key[i] + 1] += 1
    for c in range(total):
        count[c + 1] += count[c]
    perm = np.empty(n, np.int64)
    for i in range(n):
        perm[count[key[i]]] = i
        count[key[i]] += 1
    return perm


def sphere_permutation(perm, bfirst):
    """Sphere permutation (new -> old) and the new ``bfirst`` when bodies move by ``perm``.

    A body's spheres stay one contiguous block, in their order.
    """
    counts = np.diff(bfirst)[perm]
    first = np.zeros(len(perm) + 1, np.int64)
    np.cumsum(counts, out=first[1:])
    sperm = np.repeat(bfirst[:-1][perm] - first[:-1], counts) + np.arange(first[-1])
    return sperm, first


@njit(cache=True)
def remap_pair_history(keys, hist, sinv):
    """Pair keys and history after the spheres are renumbered by ``sinv`` (old -> new).

    Keys are ``i * 2**32 + j`` with ``i < j``; a pair whose ends swap order gets its history
    negated, since every history vector (tangential spring, rolling spring) is antisymmetric in
    the two spheres. Returns new keys, sorted, and their rows.
    """
    m = keys.shape[0]
    nk = np.empty(m, np.int64)
    sign = np.ones(m)
    for p in range(m):
        i = sinv[keys[p] // KEY_SHIFT]
        j = sinv[keys[p] % KEY_SHIFT]
        if i > j:
            i, j = j, i
            sign[p] = -1.0
        nk[p] = i * KEY_SHIFT + j
    srt = np.argsort(nk)
    nh = np.empty_like(hist)
    for q in range(m):
        p = srt[q]
        for h in range(hist.shape[1]):
            nh[q, h] = sign[p] * hist[p, h]
    return nk[srt], nh


def inverse(perm):
    """Inverse of a permutation array."""
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm), dtype=perm.dtype)
    return inv


def id_order(body_id, bfirst):
    """Storage indices of the bodies and of the spheres, both listed in body-id order.

    ``body_id[k]`` is the id of the body stored at ``k``; spheres of one body keep their order.
    """
    slots = inverse(body_id)
    sperm, _ = sphere_permutation(slots, bfirst)
    return slots, sperm
