"""A physics baseline that needs no training: linked keypoints keep their distance.

For every pair (i, j) the distance d_ij(t) is measured in every frame; its coefficient of
variation cv_ij = std_t(d_ij) / mean_t(d_ij) is near zero for two keypoints on one rigid link
and large for keypoints joined through a moving joint or on different objects. A pair is
linked when cv_ij is below a threshold (`fit_threshold` picks the one with the best F1 on
training episodes; `DEFAULT_CV_THRESHOLD` otherwise).

`rigidity_tree_*` is the spanning-tree variant: per connected object (a connected component
of the thresholded graph) it keeps only the minimum spanning tree over the cv matrix, so an
object of n keypoints gets exactly n - 1 links.

A limit of the measure: cv divides by the mean distance, so two objects far apart compared
with how far they move can look rigidly joined; the fitted threshold and the tree variant's
per-object trees do not change that.

Every function works on one episode [T, K, D] or a batch [N, T, K, D] (D = 2 planar, 3
spatial); NaN keypoints (padding) are ignored frame by frame, and pairs with a padded keypoint
get cv = inf.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from structure_learning.pairs import pairs_within

#: cv below which a pair counts as linked when no threshold was fitted: a rigid link keeps
#: cv ~ 0 up to tracking noise, a pair across a joint that turns by tens of degrees far more.
DEFAULT_CV_THRESHOLD = 0.02
#: steepness of the cv -> probability map; p = 0.5 exactly at the threshold.
SHARPNESS = 4.0
#: a keypoint that moves less than this fraction of the scene's size stands still
STILL = 1e-6
#: the spanning-tree variant scales the probability of pairs off the tree by this (< 0.5)
NON_TREE_FACTOR = 0.49


def distance_cv(keypoints: np.ndarray) -> np.ndarray:
    """Coefficient of variation of every pairwise distance over time.

    keypoints: [T, K, D] or [N, T, K, D]. Returns [K, K] or [N, K, K], symmetric, zero
    diagonal; inf where a keypoint has fewer than two valid frames and between two keypoints
    that both stand still.
    """
    x = np.asarray(keypoints, dtype=np.float64)
    single = x.ndim == 3
    if single:
        x = x[None]
    if x.ndim != 4 or x.shape[-1] not in (2, 3):
        raise ValueError(f"keypoints must be [T, K, D] or [N, T, K, D], D = 2 or 3, got {x.shape}")
    # d: [N, T, K, K]; coordinates apart, which keeps the temporaries at [N, T, K, K]
    d = np.hypot(x[..., :, None, 0] - x[..., None, :, 0], x[..., :, None, 1] - x[..., None, :, 1])
    if x.shape[-1] == 3:  # spatial keypoints: z as well
        d = np.hypot(d, x[..., :, None, 2] - x[..., None, :, 2])
    if np.isnan(d).any():  # padding or missing frames: statistics over valid frames only
        n = (~np.isnan(d)).sum(axis=1)  # [N, K, K]
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.nansum(d, axis=1) / n
            std = np.sqrt(np.nansum((d - mean[:, None]) ** 2, axis=1) / n)
    else:
        n = np.full(d.shape[:1] + d.shape[2:], d.shape[1])
        mean, std = d.mean(axis=1), d.std(axis=1)
    # the scene's size per episode keeps coincident keypoints (mean ~ 0) from dividing by 0
    scale = np.nanmax(np.where(n >= 2, mean, np.nan), axis=(1, 2), initial=0.0)
    eps = 1e-9 * np.maximum(scale, 1e-12)[:, None, None]
    cv = std / np.maximum(mean, eps)
    cv = np.where(n >= 2, cv, np.inf)
    # two keypoints that both stand still (two fixed bases) keep their distance without
    # being linked: such a pair shows nothing
    ok = ~np.isnan(x).any(axis=-1)  # [N, T, K]
    centre = np.where(ok[..., None], x, 0.0).sum(axis=1) / np.maximum(ok.sum(axis=1), 1)[..., None]
    motion = np.where(ok, np.linalg.norm(x - centre[:, None], axis=-1), 0.0).max(axis=1)  # [N, K]
    still = motion <= STILL * scale[:, None]
    cv = np.where(still[:, :, None] & still[:, None, :], np.inf, cv)
    k = x.shape[2]
    cv[:, np.arange(k), np.arange(k)] = 0.0
    return cv[0] if single else cv


def cv_to_probability(cv: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD) -> np.ndarray:
    """Map cv to a link probability: 1 at cv = 0, 0.5 at the threshold, -> 0 beyond it."""
    cv = np.asarray(cv, dtype=np.float64)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        p = 1.0 / (1.0 + (cv / threshold) ** SHARPNESS)
    p = np.where(np.isfinite(cv), p, 0.0)
    k = p.shape[-1]
    p[..., np.arange(k), np.arange(k)] = 0.0
    return p


def rigidity_probs(keypoints: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD) -> np.ndarray:
    """Link probabilities from distance rigidity: [T, K, 2] -> [K, K] (or batched)."""
    return cv_to_probability(distance_cv(keypoints), threshold)


def rigidity_adjacency(
    keypoints: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD
) -> np.ndarray:
    """0/1 adjacency: pairs whose distance cv is below `threshold`. [.., K, K] uint8."""
    return _threshold_adjacency(distance_cv(keypoints), threshold)


def _threshold_adjacency(cv: np.ndarray, threshold: float) -> np.ndarray:
    a = (cv < threshold).astype(np.uint8)
    k = a.shape[-1]
    a[..., np.arange(k), np.arange(k)] = 0
    return a


def spanning_tree_adjacency(cv: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD) -> np.ndarray:
    """Minimum spanning forest of the graph of pairs with cv below `threshold`.

    cv: [K, K]. Each connected component (one object) gets a spanning tree over its cv
    values, so the most rigid pairs are kept and loop-closing or redundant pairs are dropped.
    Returns [K, K] uint8, symmetric.
    """
    cv = np.asarray(cv, dtype=np.float64)
    below = _threshold_adjacency(cv, threshold).astype(bool)
    k = cv.shape[0]
    # csgraph reads 0 as "no edge": shift weights so a perfectly rigid pair (cv = 0) stays
    weights = np.where(below, cv + 1e-12, 0.0)
    graph = csr_matrix(weights)
    tree = minimum_spanning_tree(graph).toarray() > 0
    tree = tree | tree.T
    a = tree.astype(np.uint8)
    a[np.arange(k), np.arange(k)] = 0
    return a


def object_labels(cv: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD) -> np.ndarray:
    """Which object each keypoint belongs to: connected components of cv < threshold. [K]."""
    graph = csr_matrix(_threshold_adjacency(np.asarray(cv), threshold))
    _, labels = connected_components(graph, directed=False)
    return labels


def rigidity_tree_probs(
    keypoints: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD
) -> np.ndarray:
    """Spanning-tree variant of `rigidity_probs`: [T, K, 2] -> [K, K] (or batched).

    Tree links keep their rigidity probability (> 0.5); every other pair gets
    NON_TREE_FACTOR times its own, so it stays below 0.5 and keeps its order among them.
    """
    cv = distance_cv(keypoints)
    p = cv_to_probability(cv, threshold)
    if cv.ndim == 2:
        return _tree_probs(cv, p, threshold)
    return np.stack([_tree_probs(c, q, threshold) for c, q in zip(cv, p)])


def _tree_probs(cv: np.ndarray, p: np.ndarray, threshold: float) -> np.ndarray:
    tree = spanning_tree_adjacency(cv, threshold).astype(bool)
    return np.where(tree, p, NON_TREE_FACTOR * p)


def _pairs_of(episodes) -> tuple[np.ndarray, np.ndarray]:
    """cv and label of every valid pair (i < j) over `episodes`."""
    cvs, labels = [], []
    if isinstance(episodes, dict) or hasattr(episodes, "arrays"):
        kp = np.asarray(episodes["keypoints"])
        adj = np.asarray(episodes["adjacency"])
        n_kp = np.asarray(episodes["n_keypoints"]) if _has(episodes, "n_keypoints") else None
        items = [
            (kp[e, :, : n_kp[e]] if n_kp is not None else kp[e], adj[e]) for e in range(len(kp))
        ]
    else:
        items = episodes
    for keypoints, adjacency in items:
        keypoints = np.asarray(keypoints)
        k = keypoints.shape[1]
        iu = np.triu_indices(k, 1)
        cvs.append(distance_cv(keypoints)[iu])
        labels.append(np.asarray(adjacency)[:k, :k][iu])
    return np.concatenate(cvs), np.concatenate(labels).astype(bool)


def _has(episodes, name: str) -> bool:
    try:
        episodes[name]
    except (KeyError, IndexError):
        return False
    return True


def fit_threshold(episodes: Iterable | dict) -> float:
    """The cv threshold that maximises link F1 over training episodes.

    episodes: an iterable of (keypoints [T, K, 2], adjacency [K, K]) pairs, or a mapping /
    `arms.schema.Episodes` with arrays `keypoints` [N, T, K_max, 2], `adjacency` and
    optionally `n_keypoints` (padding is cut off). Returns the midpoint between the best
    cut's cv and the next larger one, so a predicted link is any pair with cv below it.
    """
    cv, y = _pairs_of(episodes)
    finite = np.isfinite(cv)
    cv, y = cv[finite], y[finite]
    if y.sum() == 0 or cv.size == 0:
        return DEFAULT_CV_THRESHOLD
    order = np.argsort(cv, kind="stable")
    cv, y = cv[order], y[order]
    # predicting the first m+1 pairs (cv <= cv[m]) as links, for every m at once
    tp = np.cumsum(y)
    predicted = np.arange(1, cv.size + 1)
    f1 = 2 * tp / (predicted + y.sum())
    # a cut only makes sense between distinct cv values
    last_of_run = np.r_[cv[1:] != cv[:-1], True]
    f1 = np.where(last_of_run, f1, -1.0)
    best = int(np.argmax(f1))
    upper = cv[best + 1] if best + 1 < cv.size else cv[best] * 2 + 1e-9
    return float(0.5 * (cv[best] + upper))


def link_f1(cv: np.ndarray, adjacency: np.ndarray, n_keypoints, threshold: float, tree: bool):
    """(precision, recall, F1) of the link class over all valid pairs of N episodes.

    cv: [N, K, K]; adjacency: [N, K, K]; n_keypoints: [N].
    """
    k_max = cv.shape[-1]
    iu, ju = np.triu_indices(k_max, 1)
    valid = pairs_within(n_keypoints, iu, ju)
    if tree:
        pred = np.stack([spanning_tree_adjacency(c, threshold) for c in cv])
    else:
        pred = _threshold_adjacency(cv, threshold)
    p = pred[:, iu, ju].astype(bool) & valid
    y = np.asarray(adjacency)[:, iu, ju].astype(bool) & valid
    tp = (p & y).sum()
    precision = tp / max(p.sum(), 1)
    recall = tp / max(y.sum(), 1)
    f1 = 2 * tp / max(p.sum() + y.sum(), 1)
    return float(precision), float(recall), float(f1)


def main(argv: list[str] | None = None) -> None:
    """python -m structure_learning.models.rigidity DATASET.h5 [--split unseen]: fit the
    threshold on the train part, print test precision, recall and F1 of both variants."""
    import argparse

    from arms.schema import read_episodes

    ap = argparse.ArgumentParser(prog="python -m structure_learning.models.rigidity")
    ap.add_argument("dataset", help="a dataset file of `python -m arms`")
    ap.add_argument("--split", default="unseen")
    args = ap.parse_args(argv)
    ep = read_episodes(args.dataset)
    kp = ep["keypoints"]
    # in chunks: the distances of a whole dataset at once would take gigabytes
    cv = np.concatenate([distance_cv(kp[s : s + 64]) for s in range(0, len(kp), 64)])
    train, test = ep.split(args.split, "train"), ep.split(args.split, "test")
    n_kp = np.asarray(ep["n_keypoints"])
    fitted = fit_threshold([(ep["keypoints"][e, :, : n_kp[e]], ep["adjacency"][e]) for e in train])
    print(f"{args.dataset} split {args.split}: {len(train)} train, {len(test)} test episodes")
    print(f"{'variant':<14} {'threshold':>10} {'precision':>10} {'recall':>8} {'F1':>7}")
    for name, thr in (("default", DEFAULT_CV_THRESHOLD), ("fitted", fitted)):
        for tree in (False, True):
            p, r, f = link_f1(cv[test], ep["adjacency"][test], n_kp[test], thr, tree)
            label = ("rigidity_tree" if tree else "rigidity") + ("" if name == "default" else "*")
            print(f"{label:<14} {thr:>10.4g} {p:>10.3f} {r:>8.3f} {f:>7.3f}")
    print("* threshold fitted on the train part (fit_threshold)")


if __name__ == "__main__":
    main()
