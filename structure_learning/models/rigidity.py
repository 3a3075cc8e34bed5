"""A physics baseline that needs no training: linked keypoints keep their distance.

For every pair (i, j) the distance d_ij(t) is measured in every frame; its coefficient of
variation cv_ij = std_t(d_ij) / mean_t(d_ij) is near zero for two keypoints on one rigid link
and large for keypoints joined through a moving joint or on different objects. A pair is
linked when cv_ij is below a threshold (`fit_threshold` picks the one with the best F1 on
training episodes; `DEFAULT_CV_THRESHOLD` otherwise).

Tracking noise makes a rigid link's distance jitter: `jitter_variance` estimates each
keypoint's own frame-to-frame noise from its fourth differences in time (a smooth motion's are
far smaller), and `noise_excess` is the variance of a pair's distance in units of what the two
keypoints' noise alone gives it (about 1 for a rigid pair, whatever the units, T or D; far
above for a pair across a moving joint).

`rigidity_tree_*` is the spanning-tree variant. Its objects are the connected components of the
graph of pairs that are rigid by the threshold (cv below it) or rigid within their noise
(`noise_excess` below `NOISE_RIGID`), so noise that lifts a link's cv over the threshold does not
break its object apart; each object gets the minimum spanning tree over its cv values, so an
object of n keypoints gets exactly n - 1 links.

A keypoint stands still (`still_keypoints`) when it moves no more than its own jitter
(`motion_to_jitter` at most `STILL_RATIO`) or not at all; a pair of two still keypoints keeps
its distance without showing a link, and gets cv = inf (no link).

A limit of the measure: cv divides by the mean distance, so two objects far apart compared
with how far they move can look rigidly joined; the fitted threshold and the tree variant's
per-object trees do not change that.

Every function works on one episode [T, K, D] or a batch [N, T, K, D] (D = 2 planar, 3
spatial); NaN keypoints (padding) are ignored frame by frame, and pairs with a padded keypoint
get cv = inf.
"""

from __future__ import annotations

import warnings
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
#: ... and so does one whose motion (the variance of its position about its mean, per
#: coordinate) is at most this many times its jitter variance: white noise alone gives 1, so 2
#: means "moving no more than its own noise" ...
STILL_RATIO = 2.0
#: ... give or take the sampling error of the two estimates from n = T x D values: the limit
#: is STILL_RATIO x exp(STILL_SPREAD / sqrt(n)), 4.4 at T = 20 in 2-D, 2.6 at T = 200 (the
#: log ratio of a still keypoint under white noise has a standard deviation of about
#: 3 / sqrt(n), so about 1 in 400 such keypoints counts as moving at T = 20, fewer at longer T)
STILL_SPREAD = 5.0
#: the spanning-tree variant counts a pair as rigid within its noise when the variance of its
#: distance is below this many times what the two keypoints' jitter gives (1 for a rigid pair)
NOISE_RIGID = 3.0
#: the spanning-tree variant scales the probability of pairs off the tree by this (< 0.5)
NON_TREE_FACTOR = 0.49
#: the median of chi-squared with one degree of freedom (squared fourth differences of white
#: noise of variance sigma^2 are 70 sigma^2 times such a variable)
_CHI2_MEDIAN = 0.454936423119572
#: fewest frames for a jitter estimate (one fourth difference needs five)
JITTER_FRAMES = 8


def _batch(keypoints) -> tuple[np.ndarray, bool]:
    x = np.asarray(keypoints, dtype=np.float64)
    single = x.ndim == 3
    if single:
        x = x[None]
    if x.ndim != 4 or x.shape[-1] not in (2, 3):
        raise ValueError(f"keypoints must be [T, K, D] or [N, T, K, D], D = 2 or 3, got {x.shape}")
    return x, single


def jitter_variance(keypoints: np.ndarray) -> np.ndarray:
    """Each keypoint's frame-to-frame noise: the variance of white noise on one coordinate that
    its fourth differences in time show. [T, K, D] -> [K] (or [N, T, K, D] -> [N, K]).

    The median of the squared fourth differences over frames and coordinates, over 70 x 0.4549
    (white noise of variance sigma^2 gives 70 sigma^2 times a chi-squared variable of one degree
    of freedom, whose median is 0.4549); a smooth motion's fourth differences are far smaller, so
    they hardly count. Where that median is 0 (positions held on a grid, say) the mean over 70.
    NaN where a keypoint has fewer than `JITTER_FRAMES` frames in a row to difference."""
    x, single = _batch(keypoints)
    d4 = x[:, 4:] - 4 * x[:, 3:-1] + 6 * x[:, 2:-2] - 4 * x[:, 1:-3] + x[:, :-4]
    sq = np.moveaxis(d4 * d4, 1, -2).reshape(x.shape[0], x.shape[2], -1)  # [N, K, (T-4) D]
    if np.isnan(sq).any():
        count = (~np.isnan(sq)).sum(axis=-1)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: NaN, as documented
            med, mean = np.nanmedian(sq, axis=-1), np.nanmean(sq, axis=-1)
    else:
        count = np.full(sq.shape[:2], sq.shape[-1])
        med = np.median(sq, axis=-1) if sq.shape[-1] else np.full(sq.shape[:2], np.nan)
        mean = sq.mean(axis=-1) if sq.shape[-1] else med
    out = np.where(med > 0, med / (70.0 * _CHI2_MEDIAN), mean / 70.0)
    out = np.where(count >= (JITTER_FRAMES - 4) * x.shape[-1], out, np.nan)
    return out[0] if single else out


def _motion(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """[N, T, K, D] -> (variance of each keypoint's position about its mean per coordinate,
    its largest distance from that mean, its count of valid values (frames x D): [N, K] each;
    the RMS spread of each scene [N]); NaN frames ignored."""
    ok = ~np.isnan(x).any(axis=-1)  # [N, T, K]
    if ok.all():
        centre = x.mean(axis=1)  # [N, K, D]
        sq = ((x - centre[:, None]) ** 2).sum(axis=-1)  # [N, T, K]
        n = np.full(ok.shape[::2], float(x.shape[1]))
    else:
        n = ok.sum(axis=1).astype(np.float64)  # [N, K]
        filled = np.where(ok[..., None], x, 0.0)
        centre = filled.sum(axis=1) / np.maximum(n, 1.0)[..., None]
        sq = np.where(ok, ((filled - centre[:, None]) ** 2).sum(axis=-1), 0.0)
    motion = sq.sum(axis=1) / np.maximum(n, 1.0) / x.shape[-1]
    largest = np.sqrt(sq.max(axis=1))
    seen = n > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        middle = (centre * seen[..., None]).sum(axis=1) / seen.sum(axis=1)[:, None]  # [N, D]
        spread2 = ((x.shape[-1] * motion + ((centre - middle[:, None]) ** 2).sum(-1)) * seen).sum(
            axis=1
        ) / seen.sum(axis=1)
    motion = np.where(seen, motion, np.nan)
    return motion, largest, n * x.shape[-1], np.sqrt(np.nan_to_num(spread2, nan=0.0))


def _ratio(motion: np.ndarray, jitter: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(jitter > 0, motion / np.where(jitter > 0, jitter, 1.0), np.inf)
    ratio = np.where(motion > 0, ratio, 0.0)
    return np.where(np.isnan(jitter) & (motion > 0), np.inf, ratio)


def motion_to_jitter(keypoints: np.ndarray) -> np.ndarray:
    """How far each keypoint moves against its own noise: the variance of its position about
    its mean over its `jitter_variance`, both per coordinate. [T, K, D] -> [K] (or batched).

    About 1 for a keypoint that stands still under white noise (any units, T or D); 1 + A^2 /
    (2 sigma^2) for one that swings by an amplitude A under noise sigma; inf for a motion with
    no noise at all; 0 for a keypoint that never moves. inf where the jitter cannot be
    estimated (too few frames), so such a keypoint counts as moving."""
    x, single = _batch(keypoints)
    ratio = _ratio(_motion(x)[0], jitter_variance(x))
    return ratio[0] if single else ratio


def still_limit(n_values) -> np.ndarray:
    """The `motion_to_jitter` at or below which a keypoint of `n_values` valid coordinates
    (frames x D) stands still: STILL_RATIO x exp(STILL_SPREAD / sqrt(n))."""
    n = np.maximum(np.asarray(n_values, dtype=np.float64), 1.0)
    return STILL_RATIO * np.exp(STILL_SPREAD / np.sqrt(n))


def still_keypoints(keypoints: np.ndarray) -> np.ndarray:
    """Keypoints that stand still: moving no more than their own jitter (`motion_to_jitter` at
    most `still_limit`) or less than `STILL` of the scene's size. [T, K, D] -> bool [K]."""
    x, single = _batch(keypoints)
    still = _still(x)
    return still[0] if single else still


def _still(x: np.ndarray, size: np.ndarray | None = None, jitter=None) -> np.ndarray:
    """[N, T, K, D] -> bool [N, K]; `size`: the scene sizes that STILL is a fraction of (the
    RMS spread of the positions by default); `jitter`: `jitter_variance(x)` if known."""
    motion, largest, n_values, spread = _motion(x)
    size = spread if size is None else size
    ratio = _ratio(motion, jitter_variance(x) if jitter is None else jitter)
    return (largest <= STILL * size[:, None]) | (ratio <= still_limit(n_values))


def distance_cv(keypoints: np.ndarray) -> np.ndarray:
    """Coefficient of variation of every pairwise distance over time.

    keypoints: [T, K, D] or [N, T, K, D]. Returns [K, K] or [N, K, K], symmetric, zero
    diagonal; inf where a keypoint has fewer than two valid frames and between two keypoints
    that both stand still (`still_keypoints`).
    """
    x, single = _batch(keypoints)
    cv = _pair_statistics(x)[0]
    return cv[0] if single else cv


def noise_excess(keypoints: np.ndarray) -> np.ndarray:
    """The variance of every pairwise distance over time in units of what the two keypoints'
    own jitter gives it (`jitter_variance`: sigma_i^2 + sigma_j^2 for a rigid pair).

    keypoints: [T, K, D] or [N, T, K, D] -> [K, K] or [N, K, K]. About 1 (or below) for a pair
    that is rigid up to its noise, in any units and dimension; far above 1 across a moving
    joint; 0 on the diagonal and for exactly rigid noise-free pairs; inf where the cv is inf and
    where a pair's distance varies but its keypoints show no noise at all.
    """
    x, single = _batch(keypoints)
    excess = _pair_statistics(x)[1]
    return excess[0] if single else excess


def _excess(var: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """A distance's variance in units of its keypoints' jitter `floor`: inf where the distance
    varies but the keypoints show no noise, 0 where it does not vary."""
    with np.errstate(invalid="ignore", divide="ignore"):
        excess = np.where(floor > 0, var / np.where(floor > 0, floor, 1.0), np.inf)
    return np.where(var > 0, excess, 0.0)


def _pair_statistics(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[N, T, K, D] -> (cv [N, K, K], noise excess [N, K, K]) from one pass over the distances."""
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
    # two keypoints that both stand still (two fixed bases, or points that move no more than
    # their own noise) keep their distance without being linked: such a pair shows nothing
    jitter = jitter_variance(x)
    still = _still(x, scale, jitter)
    cv = np.where(still[:, :, None] & still[:, None, :], np.inf, cv)
    jitter = np.nan_to_num(jitter, nan=0.0)  # no estimate: no noise allowance
    excess = _excess(std * std, jitter[:, :, None] + jitter[:, None, :])
    excess = np.where(np.isfinite(cv), excess, np.inf)
    k = x.shape[2]
    cv[:, np.arange(k), np.arange(k)] = 0.0
    excess[:, np.arange(k), np.arange(k)] = 0.0
    return cv, excess


#: `hinge_chords`: a side of a triangle counts as rigid below NOISE_RIGID (or a cv of
#: CHORD_CV), and the third side as swinging across the hinge above CHORD_EXCESS times what its
#: keypoints' noise gives (and a cv above CHORD_CV, what any tracker resolves)
CHORD_EXCESS = 30.0
CHORD_CV = 1e-3


def _pair_excess(x: np.ndarray, i: np.ndarray, j: np.ndarray, jitter: np.ndarray):
    """[T, K, D], pairs (i, j) [P], jitter [K] -> (cv [P], noise excess [P]) over the frames
    where both ends are seen."""
    d = np.linalg.norm(x[:, i] - x[:, j], axis=-1)  # [T, P]
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean, var = np.nanmean(d, axis=0), np.nanvar(d, axis=0)
        cv = np.sqrt(var) / mean
    return np.nan_to_num(cv, nan=np.inf), _excess(var, np.nan_to_num(jitter[i] + jitter[j]))


def hinge_chords(probs: np.ndarray, keypoints: np.ndarray, claim: float = 0.5) -> np.ndarray:
    """A pair whose distance a hinge sets is no link of its own: where (i, j) and (j, k) are
    links (p >= `claim`), both rigid within their noise, and (i, k) is not rigid (its distance
    swings as the hinge at j turns), the probability of (i, k) becomes p_ik (1 - p_ij p_jk), the
    chance that (i, k) is a link because one of the other two is not. A mechanism closes no
    triangle of two rigid links with a third that changes length (it would lock the hinge),
    unless the third is driven: a slide across a hinge (a hydraulic cylinder between the
    hinge's two links) reads as no link. Triangles of three rigid or of two changing sides keep
    their probabilities.

    probs [K, K] symmetric, keypoints [T, K, D] (NaN where missing) -> a copy of probs. Only
    the claimed links and the pairs with p >= 0.1 that two of them join are measured, so the
    cost is that of the claimed links (any K)."""
    p = np.array(probs, dtype=np.float64, copy=True)
    k = p.shape[0]
    claimed = np.triu(p >= claim, 1)
    if k < 3 or not claimed.any():
        return p
    x = np.asarray(keypoints, dtype=np.float64)
    jitter = jitter_variance(x)
    li, lj = np.nonzero(claimed)
    cv, ex = _pair_excess(x, li, lj, jitter)
    keep = (ex < NOISE_RIGID) | (cv < CHORD_CV)  # the claimed links rigid within their noise
    rigid = csr_matrix((np.ones(keep.sum()), (li[keep], lj[keep])), shape=(k, k))
    rigid = rigid + rigid.T
    # pairs that two rigid claimed links join through a third keypoint
    ci, cj = (rigid @ rigid).multiply(np.triu(p >= 0.1, 1)).nonzero()
    if not len(ci):
        return p
    cv, ex = _pair_excess(x, ci, cj, jitter)
    swings = (ex > CHORD_EXCESS) & (cv > CHORD_CV)
    for a, b in zip(ci[swings], cj[swings]):
        hinges = np.intersect1d(rigid[a].indices, rigid[b].indices, assume_unique=True)
        both = (p[a, hinges] * p[hinges, b]).max()
        p[a, b] = p[b, a] = p[a, b] * (1.0 - both)
    return p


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


def rigid_ratio(
    cv: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD, excess: np.ndarray | None = None
) -> np.ndarray:
    """How far each pair is from rigid, in units of what counts as rigid: cv / threshold or,
    where the pairs' `noise_excess` is given, the smaller of that and excess / `NOISE_RIGID`.
    Below 1 for a pair that is rigid by the threshold or within the two keypoints' noise.
    [.., K, K], 0 on the diagonal."""
    w = np.asarray(cv, dtype=np.float64) / threshold
    if excess is not None:
        with np.errstate(invalid="ignore"):
            w = np.where(np.isfinite(w), np.minimum(w, np.asarray(excess) / NOISE_RIGID), w)
    return w


def _ratio_probability(w: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        p = 1.0 / (1.0 + w**SHARPNESS)
    p = np.where(np.isfinite(w), p, 0.0)
    k = p.shape[-1]
    p[..., np.arange(k), np.arange(k)] = 0.0
    return p


def spanning_tree_adjacency(
    cv: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD, excess: np.ndarray | None = None
) -> np.ndarray:
    """Minimum spanning forest of the graph of rigid pairs (`rigid_ratio` below 1: cv below
    `threshold` or, where the pairs' `noise_excess` is given, a distance that varies no more
    than the two keypoints' own noise allows).

    cv, excess: [K, K]. Each connected component (one object) gets a spanning tree over its
    `rigid_ratio` (cv / threshold where no excess is given), so the most rigid pairs are kept
    and loop-closing or redundant pairs are dropped: n - 1 links for an object of n keypoints.
    Returns [K, K] uint8, symmetric.
    """
    w = rigid_ratio(cv, threshold, excess)
    k = w.shape[0]
    below = w < 1.0
    below[np.arange(k), np.arange(k)] = False
    # csgraph reads 0 as "no edge": shift weights so a perfectly rigid pair (w = 0) stays
    weights = np.where(below, w + 1e-12, 0.0)
    tree = minimum_spanning_tree(csr_matrix(weights)).toarray() > 0
    tree = tree | tree.T
    a = tree.astype(np.uint8)
    a[np.arange(k), np.arange(k)] = 0
    return a


def object_labels(
    cv: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD, excess: np.ndarray | None = None
) -> np.ndarray:
    """Which object each keypoint belongs to: connected components of the rigid pairs
    (`rigid_ratio` below 1). [K]."""
    w = rigid_ratio(cv, threshold, excess)
    below = w < 1.0
    below[np.arange(w.shape[0]), np.arange(w.shape[0])] = False
    _, labels = connected_components(csr_matrix(below), directed=False)
    return labels


def rigidity_tree_probs(
    keypoints: np.ndarray, threshold: float = DEFAULT_CV_THRESHOLD
) -> np.ndarray:
    """Spanning-tree variant of `rigidity_probs`: [T, K, D] -> [K, K] (or batched).

    A pair's own probability is 1 / (1 + w^4) of its `rigid_ratio` w (with the noise excess),
    so it is at least 0.5 for every pair of an object's graph and equals the `rigidity` one
    where the noise allows less than the threshold. Tree links keep theirs; every other pair
    gets NON_TREE_FACTOR times its own, so it stays below 0.5 and keeps its order among them.
    """
    x, single = _batch(keypoints)
    cv, excess = _pair_statistics(x)
    out = np.stack([_tree_probs(c, e, threshold) for c, e in zip(cv, excess)])
    return out[0] if single else out


def _tree_probs(cv: np.ndarray, excess: np.ndarray, threshold: float) -> np.ndarray:
    p = _ratio_probability(rigid_ratio(cv, threshold, excess))
    tree = spanning_tree_adjacency(cv, threshold, excess).astype(bool)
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


def link_f1(
    cv: np.ndarray,
    adjacency: np.ndarray,
    n_keypoints,
    threshold: float,
    tree: bool,
    excess: np.ndarray | None = None,
):
    """(precision, recall, F1) of the link class over all valid pairs of N episodes.

    cv: [N, K, K]; adjacency: [N, K, K]; n_keypoints: [N]; excess: the episodes'
    `noise_excess` [N, K, K], which the tree variant's objects take into account (as
    `rigidity_tree_probs` does) where it is given.
    """
    k_max = cv.shape[-1]
    iu, ju = np.triu_indices(k_max, 1)
    valid = pairs_within(n_keypoints, iu, ju)
    if tree:
        noise = [None] * len(cv) if excess is None else excess
        pred = np.stack([spanning_tree_adjacency(c, threshold, e) for c, e in zip(cv, noise)])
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
    stats = [_pair_statistics(_batch(kp[s : s + 64])[0]) for s in range(0, len(kp), 64)]
    cv = np.concatenate([c for c, _ in stats])
    excess = np.concatenate([e for _, e in stats])
    train, test = ep.split(args.split, "train"), ep.split(args.split, "test")
    n_kp = np.asarray(ep["n_keypoints"])
    fitted = fit_threshold([(ep["keypoints"][e, :, : n_kp[e]], ep["adjacency"][e]) for e in train])
    print(f"{args.dataset} split {args.split}: {len(train)} train, {len(test)} test episodes")
    print(f"{'variant':<14} {'threshold':>10} {'precision':>10} {'recall':>8} {'F1':>7}")
    for name, thr in (("default", DEFAULT_CV_THRESHOLD), ("fitted", fitted)):
        for tree in (False, True):
            p, r, f = link_f1(cv[test], ep["adjacency"][test], n_kp[test], thr, tree, excess[test])
            label = ("rigidity_tree" if tree else "rigidity") + ("" if name == "default" else "*")
            print(f"{label:<14} {thr:>10.4g} {p:>10.3f} {r:>8.3f} {f:>7.3f}")
    print("* threshold fitted on the train part (fit_threshold)")


if __name__ == "__main__":
    main()
