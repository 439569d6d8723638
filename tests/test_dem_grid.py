"""The neighbour list against a brute-force search, and the contact history it carries."""

from __future__ import annotations

import numpy as np
import pytest

from dem.grid import KEY_SHIFT, build_pairs


def _brute(x, r, body, skin):
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    near = (d < r[:, None] + r[None] + skin) & (body[:, None] != body[None])
    i, j = np.nonzero(np.triu(near, 1))
    return i * KEY_SHIFT + j


@pytest.mark.parametrize("skin", [2e-4, 3e-3])  # 3 mm: dozens of pairs per sphere, so the
def test_pair_list_is_the_brute_force_one_in_any_number_of_blocks(skin):  # blocks overflow
    rng = np.random.default_rng(1)
    n = 400
    x = rng.uniform(0, 0.02, (n, 3)) * [1.0, 0.6, 0.3]
    r = rng.uniform(0.4e-3, 1.0e-3, n)
    body = np.arange(n) // 2  # pairs of spheres share a body: never a pair
    want = _brute(x, r, body, skin)
    old = np.zeros((0, 6))
    ref = build_pairs(x, r, body, skin, np.zeros(0, np.int64), old, 1)
    assert np.array_equal(ref[2], want)
    for nblocks in (2, 5):
        got = build_pairs(x, r, body, skin, np.zeros(0, np.int64), old, nblocks)
        for a, b in zip(ref, got, strict=True):
            assert np.array_equal(a, b)
    pi, pj, keys, _, sp_start, pslot = ref
    assert np.array_equal(pi * KEY_SHIFT + pj, keys) and np.all(pi < pj)
    # every sphere's slots: one per pair it is in, pair order inside its block
    assert sp_start[-1] == 2 * len(pi)
    assert np.all(pslot[:, 0] >= sp_start[pi]) and np.all(pslot[:, 0] < sp_start[pi + 1])
    assert np.all(pslot[:, 1] >= sp_start[pj]) and np.all(pslot[:, 1] < sp_start[pj + 1])
    assert len(np.unique(pslot)) == 2 * len(pi)


def test_history_follows_its_pair_into_the_new_list():
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 0.01, (200, 3))
    r = np.full(200, 0.5e-3)
    body = np.arange(200)
    old_keys = build_pairs(x, r, body, 1e-3, np.zeros(0, np.int64), np.zeros((0, 6)))[2]
    old_hist = np.arange(len(old_keys) * 6, dtype=float).reshape(-1, 6) + 1.0
    x2 = x + rng.normal(0, 1e-4, x.shape)  # moved: some pairs gone, some new
    pi, pj, keys, hist, _, _ = build_pairs(x2, r, body, 1e-3, old_keys, old_hist, 2)
    where = {k: h for k, h in zip(old_keys.tolist(), old_hist, strict=True)}
    kept = 0
    for k, h in zip(keys.tolist(), hist, strict=True):
        if k in where:
            assert np.array_equal(h, where[k])
            kept += 1
        else:
            assert not h.any()
    assert 0 < kept < len(keys)
