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
