"""Candidate edges of a large scene: each keypoint's nearest partners by mean distance,
found with a spatial index instead of by looking at every pair.

    nearest_by_mean_distance(x, seen, m) -> [K, m'] partner indices, m' = min(m, K - 1)
    candidate_pairs(x, seen, m) -> [P, 2] unordered pairs i < j (j among the m nearest of i,
                                   or i among the m nearest of j)

The mean distance D_ij = mean_t |x_i(t) - x_j(t)| is at least the distance between the mean
positions |mu_i - mu_j| (the norm of a mean is at most the mean of the norms), so a k-d tree
on the mean positions bounds it from below: the exact m nearest of i are among the keypoints
whose mean position lies within r_i of mu_i, where r_i is the m-th smallest exact D_ij among
any m candidates (those nearest in mean position). Only those get their exact D computed, so
the cost grows as K m' T (m' the keypoints in the ball), not K^2 T. A keypoint missing in some
frames has no such bound (its mean is over other frames): its distances to every keypoint are
computed exactly.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

EPS = 1e-6  # as in models.relational: d = sqrt(|x_i - x_j|^2 + EPS^2)
BLOCK = 4096  # pairs whose distances are computed at once ([BLOCK, T, 2] float64)


def mean_distances(x: np.ndarray, seen: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean distance over the frames where both are seen of the pairs (a[q], b[q]): [Q].

    x: [K, T, 2] (any value where unseen), seen: [K, T] bool."""
    out = np.empty(len(a))
    for s in range(0, len(a), BLOCK):
        i, j = a[s : s + BLOCK], b[s : s + BLOCK]
        d = np.sqrt(((x[i] - x[j]) ** 2).sum(-1) + EPS**2)  # [Q, T]
        both = seen[i] & seen[j]
        out[s : s + BLOCK] = (d * both).sum(-1) / np.maximum(both.sum(-1), 1)
    return out


def nearest_by_mean_distance(x: np.ndarray, seen: np.ndarray, m: int) -> np.ndarray:
    """The m keypoints nearest to each keypoint by exact mean distance, nearest first (ties by
    index): [K, min(m, K - 1)] indices. x: [K, T, 2], seen: [K, T] bool (every keypoint seen
    in at least one frame)."""
    k = x.shape[0]
    m = min(m, k - 1)
    if m <= 0:
        return np.zeros((k, 0), dtype=np.int64)
    full = seen.all(1)
    whole = np.flatnonzero(full)  # keypoints seen in every frame: the tree's points
    partial = np.flatnonzero(~full)
    mu = x[whole].mean(1)  # [Kf, 2]
    # candidate pairs (row keypoint, partner), exact distances known for each
    rows, cols = [], []
    if len(partial):  # a partly seen keypoint against every keypoint, both ways
        a = np.repeat(partial, k)
        b = np.tile(np.arange(k), len(partial))
        rows += [a, b]
        cols += [b, a]
    if len(whole) > 1:
        tree = cKDTree(mu)
        first = min(m + 1, len(whole))  # + 1: a point is its own nearest
        _, idx = tree.query(mu, k=first)
        a = np.repeat(whole, first)
        b = whole[idx.reshape(-1)]
        rows.append(a)
        cols.append(b)
        # the m-th smallest exact distance among these bounds the ball that holds the m nearest
        r, c = _unique_pairs(np.concatenate(rows), np.concatenate(cols))
        dist = mean_distances(x, seen, r, c)
        radius = _mth_smallest(r, dist, k, m)[whole]
        # a hair wider than the bound, against rounding of the distances
        balls = tree.query_ball_point(mu, radius * (1 + 1e-9) + 1e-12, return_sorted=False)
        sizes = np.fromiter((len(p) for p in balls), dtype=np.int64, count=len(balls))
        rows.append(np.repeat(whole, sizes))
        cols.append(whole[np.concatenate([np.asarray(p, dtype=np.int64) for p in balls])])
    r, c = _unique_pairs(np.concatenate(rows), np.concatenate(cols))
    dist = mean_distances(x, seen, r, c)
    order = np.lexsort((c, dist, r))  # by row, then distance, then partner index
    r, c = r[order], c[order]
    start = np.searchsorted(r, np.arange(k))
    rank = np.arange(len(r)) - start[r]
    keep = rank < m
    out = np.empty((k, m), dtype=np.int64)
    out[r[keep], rank[keep]] = c[keep]
    return out


def candidate_pairs(x: np.ndarray, seen: np.ndarray, m: int) -> np.ndarray:
    """Unordered pairs [P, 2] (i < j, sorted) where one end is among the m nearest of the other
    by mean distance (`nearest_by_mean_distance`)."""
    near = nearest_by_mean_distance(x, seen, m)
    i = np.repeat(np.arange(len(near)), near.shape[1])
    j = near.reshape(-1)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = np.unique(lo * len(near) + hi)
    return np.stack([key // len(near), key % len(near)], 1)


def _unique_pairs(r: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directed pairs (r, c) without repeats and without r == c."""
    k = int(max(r.max(), c.max())) + 1
    key = np.unique(r * k + c)
    r, c = key // k, key % k
    keep = r != c
    return r[keep], c[keep]


def _mth_smallest(r: np.ndarray, dist: np.ndarray, k: int, m: int) -> np.ndarray:
    """Per row keypoint, the m-th smallest of its distances (inf with fewer than m): [K]."""
    order = np.lexsort((dist, r))
    r, dist = r[order], dist[order]
    start = np.searchsorted(r, np.arange(k))
    rank = np.arange(len(r)) - start[r]
    out = np.full(k, np.inf)
    hit = rank == m - 1
    out[r[hit]] = dist[hit]
    return out
