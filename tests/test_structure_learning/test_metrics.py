import numpy as np
import pytest
import torch
from torchmetrics.functional.classification import binary_average_precision

from structure_learning import metrics as M


def _example():
    # one episode, 4 keypoints: chain 0-1-2-3
    adj = np.zeros((1, 4, 4), np.uint8)
    for a, b in [(0, 1), (1, 2), (2, 3)]:
        adj[0, a, b] = adj[0, b, a] = 1
    probs = np.zeros((1, 4, 4), np.float32)
    for (a, b), p in {(0, 1): 0.9, (1, 2): 0.4, (2, 3): 0.8, (0, 2): 0.7, (0, 3): 0.1}.items():
        probs[0, a, b] = probs[0, b, a] = p
    return probs, adj


def test_link_metrics_by_hand():
    probs, adj = _example()
    m = M.link_metrics(probs, adj, np.array([4]))
    # predicted links: (0,1) (2,3) (0,2); true: (0,1) (1,2) (2,3) -> tp 2, fp 1, fn 1
    assert (m["tp"], m["fp"], m["fn"], m["n_pairs"]) == (2, 1, 1, 6)
    assert m["precision"] == pytest.approx(2 / 3) and m["recall"] == pytest.approx(2 / 3)
    assert m["f1"] == pytest.approx(2 / 3)
    # ranking 0.9(+) 0.8(+) 0.7(-) 0.4(+) ...: AP = 1/3 * (1 + 1 + 3/4)
    assert m["ap"] == pytest.approx((1 + 1 + 0.75) / 3)


def test_average_precision_matches_torchmetrics_with_ties():
    rng = np.random.default_rng(0)
    scores = rng.integers(0, 5, 200) / 4  # many ties
    labels = rng.random(200) < 0.3
    ref = binary_average_precision(torch.tensor(scores), torch.tensor(labels).long())
    assert M.average_precision(scores, labels) == pytest.approx(float(ref), abs=1e-6)


def test_padding_is_not_counted():
    probs, adj = _example()
    probs[0, 3, :] = probs[0, :, 3] = 1.0  # keypoint 3 declared padding below
    m = M.link_metrics(probs, adj, np.array([3]))
    assert m["n_pairs"] == 3 and (m["tp"], m["fp"], m["fn"]) == (1, 1, 1)


def test_inter_structure_fp_rate():
    probs, adj = _example()
    assert M.inter_structure_fp_rate(probs, adj, np.array([4]), np.zeros((1, 4))) is None
    oid = np.array([[0, 0, 1, 1]])  # the false link (0, 2) joins objects 0 and 1
    assert M.inter_structure_fp_rate(probs, adj, np.array([4]), oid) == 1.0
    probs[0, 0, 2] = probs[0, 2, 0] = 0.0
    assert M.inter_structure_fp_rate(probs, adj, np.array([4]), oid) == 0.0


def test_per_family_f1_and_miss_rate_by_length():
    probs, adj = _example()
    probs2, adj2 = np.concatenate([probs, probs]), np.concatenate([adj, adj])
    probs2[1] = adj2[1]  # second episode perfect
    f = M.per_family_f1(probs2, adj2, np.array([4, 4]), np.array(["a", "b"]))
    assert f == {"a": pytest.approx(2 / 3), "b": 1.0}
    links = np.array([[[0, 1], [1, 2], [2, 3], [-1, -1]]])
    length = np.array([[0.1, 0.5, 0.9, np.nan]])
    rows = M.miss_rate_by_length(probs, links, length, bins=np.array([0.0, 0.3, 0.6, 1.0]))
    assert [r["n_links"] for r in rows] == [1, 1, 1]
    assert [r["miss_rate"] for r in rows] == [0.0, 1.0, 0.0]  # (1, 2) at 0.4 is missed
    ll = np.array([[[1.0, np.nan], [3.0, np.nan]]])
    assert M.link_mean_length(ll)[0, 0] == 2.0 and np.isnan(M.link_mean_length(ll)[0, 1])


def test_f1_best_threshold_is_the_best_cut_over_every_threshold():
    rng = np.random.default_rng(0)
    n, k = 30, 6
    adjacency = np.triu((rng.random((n, k, k)) < 0.3).astype(np.uint8), 1)
    adjacency = adjacency + adjacency.transpose(0, 2, 1)
    # linked pairs score higher on average, with overlap and ties (rounded to 0.05)
    probs = np.clip(0.35 * adjacency + rng.normal(0.35, 0.2, (n, k, k)), 0, 1).round(2)
    probs = np.triu(probs, 1) + np.triu(probs, 1).transpose(0, 2, 1)
    n_kp = rng.integers(3, k + 1, n)
    cut, f1 = M.f1_best_threshold(probs, adjacency, n_kp)
    assert M.link_metrics(probs, adjacency, n_kp, cut)["f1"] == pytest.approx(f1)
    grid = np.linspace(0, 1, 1001)
    brute = max(M.link_metrics(probs, adjacency, n_kp, t)["f1"] for t in grid)
    assert f1 == pytest.approx(brute)
    assert f1 > M.link_metrics(probs, adjacency, n_kp, 0.5)["f1"]  # 0.5 is not the best here
    # the cut lies strictly between two distinct scores: a pair at the cut is never ambiguous
    scores = np.unique(probs)
    assert not np.isclose(scores, cut).any()
    # no links: the plain 0.5
    assert M.f1_best_threshold(probs, np.zeros_like(adjacency), n_kp) == (0.5, 0.0)
