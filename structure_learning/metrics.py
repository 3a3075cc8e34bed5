"""Link-prediction metrics on probability matrices, as plain numpy functions.

Inputs share the dataset's padding: probs float [N, K, K] (symmetric), adjacency {0, 1}
[N, K, K], n_keypoints [N]. Only the upper triangle of each episode's valid block counts
(each unordered pair once). The link-present class is positive; `threshold` cuts probabilities.
"""

from __future__ import annotations

import numpy as np

from structure_learning.pairs import unordered_pair_mask, valid_keypoints


def _unordered_pairs(n_keypoints: np.ndarray, k_max: int) -> np.ndarray:
    """bool [N, K, K]: True at (i, j) with i < j < n_keypoints."""
    return unordered_pair_mask(valid_keypoints(n_keypoints, k_max))


def selection_score(val_f1, val_ap):
    """The score that picks a run's best epoch (checkpointing, early stopping, the reported
    best epoch): validation F1 with ties broken by AP, so epochs of F1 = 0 (every pair below
    the threshold, common early on) still show progress. Floats or tensors."""
    return val_f1 + 1e-3 * val_ap


def precision_recall_f1(pred: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """Precision, recall, F1 of the positive class; 0 where undefined (no predictions/links)."""
    pred = np.asarray(pred, bool)
    labels = np.asarray(labels, bool)
    tp = int((pred & labels).sum())
    fp = int((pred & ~labels).sum())
    fn = int((~pred & labels).sum())
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 0.0
    return {"precision": precision, "recall": recall, "f1": f1, "tp": tp, "fp": fp, "fn": fn}


def average_precision(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the precision-recall step curve, sum_n (R_n - R_{n-1}) P_n over the
    distinct score thresholds (the definition of scikit-learn and torchmetrics)."""
    scores = np.asarray(scores, np.float64).ravel()
    labels = np.asarray(labels, bool).ravel()
    n_pos = int(labels.sum())
    if n_pos == 0:
        return 0.0
    order = np.argsort(-scores, kind="stable")
    s, y = scores[order], labels[order]
    last = np.r_[np.nonzero(np.diff(s))[0], len(s) - 1]  # last index of each distinct score
    tp = np.cumsum(y)[last]
    predicted = last + 1
    precision = tp / predicted
    recall = tp / n_pos
    return float(np.sum(np.diff(np.r_[0.0, recall]) * precision))


def f1_best_threshold(
    probs: np.ndarray, adjacency: np.ndarray, n_keypoints: np.ndarray
) -> tuple[float, float]:
    """(threshold, F1 at it): the probability cut that maximises link F1 over all valid pairs
    (a pair is a link when its probability is at least the threshold), the midpoint between
    the best cut's score and the next lower distinct score; (0.5, 0) when there are no links."""
    m = _unordered_pairs(n_keypoints, probs.shape[-1])
    s = np.asarray(probs[m], np.float64)
    y = np.asarray(adjacency[m] > 0)
    if s.size == 0 or not y.any():
        return 0.5, 0.0
    order = np.argsort(-s, kind="stable")
    s, y = s[order], y[order]
    tp = np.cumsum(y)
    f1 = 2 * tp / (np.arange(1, s.size + 1) + y.sum())  # the first m + 1 pairs called links
    f1 = np.where(np.r_[s[1:] != s[:-1], True], f1, -1.0)  # cuts between distinct scores only
    best = int(np.argmax(f1))
    lower = s[best + 1] if best + 1 < s.size else 0.0
    return float(0.5 * (s[best] + lower)), float(f1[best])


def link_metrics(
    probs: np.ndarray, adjacency: np.ndarray, n_keypoints: np.ndarray, threshold: float = 0.5
) -> dict[str, float]:
    """precision, recall, f1, ap, n_pairs (and tp, fp, fn) over all valid pairs."""
    m = _unordered_pairs(n_keypoints, probs.shape[-1])
    scores, labels = probs[m], adjacency[m] > 0
    out = precision_recall_f1(scores >= threshold, labels)
    out["ap"] = average_precision(scores, labels)
    out["n_pairs"] = int(m.sum())
    return out


def per_family_f1(
    probs: np.ndarray,
    adjacency: np.ndarray,
    n_keypoints: np.ndarray,
    family: np.ndarray,
    threshold: float = 0.5,
) -> dict[str, float]:
    """F1 over the episodes of each family (e.g. the dataset's `structure` names)."""
    family = np.asarray(family)
    out = {}
    for name in sorted(set(family.tolist())):
        sel = family == name
        out[str(name)] = link_metrics(probs[sel], adjacency[sel], n_keypoints[sel], threshold)["f1"]
    return out


def inter_structure_fp_rate(
    probs: np.ndarray,
    adjacency: np.ndarray,
    n_keypoints: np.ndarray,
    object_id: np.ndarray,
    threshold: float = 0.5,
) -> float | None:
    """False links between keypoints of different objects / all false links.

    None for single-object data (every object_id the same); 0.0 when there are no false links.
    """
    m = _unordered_pairs(n_keypoints, probs.shape[-1])
    oid = np.asarray(object_id)
    valid = valid_keypoints(n_keypoints, oid.shape[1])
    if all(len(set(oid[e][valid[e]].tolist())) <= 1 for e in range(len(oid))):
        return None
    false = m & (probs >= threshold) & (adjacency == 0)
    between = oid[:, :, None] != oid[:, None, :]
    n_false = int(false.sum())
    return float((false & between).sum() / n_false) if n_false else 0.0


def link_mean_length(link_length: np.ndarray) -> np.ndarray:
    """[N, T, E] per-frame link lengths -> [N, E] mean over time (NaN in padding)."""
    ll = np.asarray(link_length, np.float64)
    valid = ~np.isnan(ll)
    count = valid.sum(1)
    total = np.where(valid, ll, 0.0).sum(1)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan).astype(np.float32)


def miss_rate_by_length(
    probs: np.ndarray,
    links: np.ndarray,
    mean_length: np.ndarray,
    bins: np.ndarray | int = 5,
    threshold: float = 0.5,
) -> list[dict[str, float]]:
    """Fraction of true links predicted absent, per bin of mean link length.

    links: [N, E, 2] keypoint pairs (-1 padding); mean_length: [N, E]. `bins` is a number of
    equal-width bins over the observed lengths or their edges. Returns one dict per bin:
    lo, hi, n_links, miss_rate (None for an empty bin).
    """
    links = np.asarray(links)
    ok = links[..., 0] >= 0
    ep = np.nonzero(ok)[0]
    a, b = links[ok, 0], links[ok, 1]
    length = np.asarray(mean_length)[ok]
    missed = probs[ep, a, b] < threshold
    if isinstance(bins, int):
        if len(length) == 0:
            return []
        lo, hi = float(np.nanmin(length)), float(np.nanmax(length))
        edges = np.linspace(lo, hi if hi > lo else lo + 1e-9, bins + 1)
    else:
        edges = np.asarray(bins, np.float64)
    which = np.clip(np.searchsorted(edges, length, side="right") - 1, 0, len(edges) - 2)
    out = []
    for q in range(len(edges) - 1):
        sel = which == q
        n = int(sel.sum())
        out.append(
            {
                "lo": float(edges[q]),
                "hi": float(edges[q + 1]),
                "n_links": n,
                "miss_rate": float(missed[sel].mean()) if n else None,
            }
        )
    return out


def reliability_bins(probs, labels, bins: int = 10) -> list[dict]:
    """Equal-width probability bins over [0, 1] (the last one closed at 1): per bin lo, hi,
    count, mean_prob (the mean predicted probability) and frac_pos (the share of positives);
    mean_prob and frac_pos are None for an empty bin. probs and labels: any shape, flattened
    together (e.g. the upper-triangle pairs of every episode)."""
    p = np.asarray(probs, np.float64).ravel()
    y = np.asarray(labels, np.float64).ravel()
    if p.shape != y.shape:
        raise ValueError(f"{p.size} probabilities for {y.size} labels")
    if bins < 1:
        raise ValueError(f"bins must be at least 1; got {bins}")
    if p.size and (np.nanmin(p) < 0 or np.nanmax(p) > 1 or np.isnan(p).any()):
        raise ValueError("probabilities must lie in [0, 1]")
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.floor(p * bins).astype(np.int64), 0, bins - 1)
    out = []
    for b in range(bins):
        sel = which == b
        n = int(sel.sum())
        out.append(
            {
                "lo": float(edges[b]),
                "hi": float(edges[b + 1]),
                "count": n,
                "mean_prob": float(p[sel].mean()) if n else None,
                "frac_pos": float(y[sel].mean()) if n else None,
            }
        )
    return out


def expected_calibration_error(probs, labels, bins: int = 10, return_bins: bool = False):
    """ECE = sum over equal-width bins of (count / total) * |mean_prob - frac_pos|
    (`reliability_bins`); 0.0 for no pairs. With return_bins, (ece, bins)."""
    table = reliability_bins(probs, labels, bins)
    total = sum(b["count"] for b in table)
    ece = 0.0
    if total:
        ece = float(
            sum(
                b["count"] / total * abs(b["mean_prob"] - b["frac_pos"])
                for b in table
                if b["count"]
            )
        )
    return (ece, table) if return_bins else ece
