"""Graph isomorphism of small keypoint graphs (adjacency matrices), for the 'unseen' split.

Colour refinement (1-WL) gives a fast invariant; graphs with equal invariants are compared
by a backtracking search that only maps vertices of equal colour.
"""

from __future__ import annotations

import numpy as np


def _refine(adj: np.ndarray) -> list[int]:
    """Vertex colours after colour refinement, as integers that mean the same in every graph.

    Hashes of tuples of ints are not salted in Python, so colours are comparable across
    graphs (and runs); the round at which refinement stops is itself an invariant.
    """
    n = len(adj)
    nbrs = [np.flatnonzero(adj[i]).tolist() for i in range(n)]
    colours = [len(nb) for nb in nbrs]
    for r in range(n):
        new = [hash((colours[i], tuple(sorted(colours[j] for j in nbrs[i])))) for i in range(n)]
        if len(set(new)) == len(set(colours)):
            return [hash((r, c)) for c in colours]
        colours = new
    return colours


def invariant(adj: np.ndarray) -> tuple:
    """Equal for isomorphic graphs (not conversely)."""
    adj = np.asarray(adj) != 0
    colours = _refine(adj)
    return (len(adj), int(adj.sum()) // 2, tuple(sorted(colours)))


def isomorphic(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the graphs of adjacency matrices `a` and `b` are isomorphic."""
    a, b = np.asarray(a) != 0, np.asarray(b) != 0
    if invariant(a) != invariant(b):
        return False
    n = len(a)
    ca, cb = _refine(a), _refine(b)
    order = sorted(range(n), key=lambda i: (-int(a[i].sum()), ca[i]))
    mapping: dict[int, int] = {}
    used = [False] * n

    def extend(k: int) -> bool:
        if k == n:
            return True
        u = order[k]
        for v in range(n):
            if used[v] or cb[v] != ca[u]:
                continue
            if all(a[u, w] == b[v, mapping[w]] for w in mapping):
                mapping[u], used[v] = v, True
                if extend(k + 1):
                    return True
                del mapping[u]
                used[v] = False
        return False

    return extend(0)


def find_isomorphic_pair(adjacency, n_keypoints, train_idx, test_idx) -> tuple[int, int] | None:
    """A (train, test) episode pair with isomorphic graphs, or None.

    Graphs are grouped by a cheap invariant (size, edges, degree sequence); only a test graph
    whose group holds training graphs is compared, against one representative per
    isomorphism class of that group.
    """

    def graph(i):
        k = int(n_keypoints[i])
        return np.asarray(adjacency[i][:k, :k]) != 0

    def cheap(g):
        d = g.sum(axis=0)
        return len(g), int(d.sum()) // 2, tuple(np.sort(d).tolist())

    groups: dict[tuple, list[int]] = {}
    for i in train_idx:
        groups.setdefault(cheap(graph(i)), []).append(int(i))
    reps: dict[tuple, list[int]] = {}
    for i in test_idx:
        g = graph(i)
        key = cheap(g)
        if key not in groups:
            continue
        if key not in reps:
            reps[key] = []
            for j in groups[key]:
                if not any(isomorphic(graph(j), graph(r)) for r in reps[key]):
                    reps[key].append(j)
        for j in reps[key]:
            if isomorphic(g, graph(j)):
                return j, int(i)
    return None
