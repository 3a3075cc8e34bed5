"""The edge-list (sparse) inference path of `relational`: the same answers as the dense path."""

import numpy as np
import pytest
import torch

from structure_learning.data.synthetic import crowded_scene
from structure_learning.models.candidates import candidate_pairs, nearest_by_mean_distance
from structure_learning.models.relational import NOT_LINKED, Relational, RelationalConfig

CURRENT = dict(
    distance_scale="pair",
    aggregation="gated",
    triangle_neighbours=6,
    node_neighbours=5,
    spectral_spacing="log",
    prediction_lags=(1 / 32, 1 / 16, 1 / 8),
)


def _brute_nearest(x, seen, m):
    k = len(x)
    d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1) + 1e-12)  # [K, K, T]
    both = seen[:, None] & seen[None]
    mean = (d * both).sum(-1) / np.maximum(both.sum(-1), 1)
    mean[np.arange(k), np.arange(k)] = np.inf
    return np.argsort(mean, axis=1, kind="stable")[:, :m]


@pytest.mark.parametrize("holes", [False, True])
def test_nearest_by_mean_distance_is_exact(holes):
    rng = np.random.default_rng(1)
    k, t = 60, 40
    # points drifting and circling with radii as large as their spacing: the mean position
    # is a loose bound here, and still a bound
    centre = rng.uniform(0, 6, (k, 1, 2))
    phase = np.linspace(0, 2 * np.pi, t)[None, :, None] + rng.uniform(0, 6, (k, 1, 1))
    x = centre + rng.uniform(0.1, 1.0, (k, 1, 1)) * np.concatenate(
        [np.cos(phase), np.sin(phase)], -1
    )
    seen = np.ones((k, t), bool)
    if holes:
        seen[rng.choice(k, 5, replace=False), 10:20] = False
    near = nearest_by_mean_distance(x, seen, 7)
    np.testing.assert_array_equal(near, _brute_nearest(x, seen, 7))
    pairs = candidate_pairs(x, seen, 7)
    assert (pairs[:, 0] < pairs[:, 1]).all() and len(np.unique(pairs, axis=0)) == len(pairs)


def _both(net, x, mask):
    """The first set of weights through the dense path and through the edge list (a joined
    file reads a small 2-D scene with a rigid part by two sets, a crowded one by the first)."""
    with torch.inference_mode():
        saved = net.sparse_from, net.projected
        net.projected = None
        net.sparse_from = None
        dense = net(x, mask)
        net.sparse_from = 0
        sparse = net(x, mask)
        net.sparse_from, net.projected = saved
    return dense, sparse


def test_edge_list_with_every_pair_equals_the_dense_path():
    torch.manual_seed(0)
    net = Relational(RelationalConfig(hidden=16, message_layers=2, **CURRENT)).eval()
    net.candidates = 40  # every pair a candidate
    x = torch.from_numpy(crowded_scene(24, 60)[0].swapaxes(0, 1).astype(np.float32))[None]
    x[0, 3, 10:15] = float("nan")  # a keypoint missing in a few frames
    x = torch.cat([x, torch.full_like(x[:, :4], float("nan"))], 1)  # 4 padding slots
    mask = torch.arange(28)[None] < 24
    dense, sparse = _both(net, x, mask)
    off = ~torch.eye(24, dtype=torch.bool)
    torch.testing.assert_close(
        sparse[0, :24, :24][off], dense[0, :24, :24][off], atol=2e-4, rtol=1e-4
    )
    assert (sparse[0, 24:] == NOT_LINKED).all()


def test_training_and_small_scenes_take_the_dense_path():
    net = Relational(RelationalConfig(hidden=8, message_layers=1, **CURRENT))
    assert not net.uses_edge_list(1000)  # training mode
    net.eval()
    assert not net.uses_edge_list(net.sparse_from - 1) and net.uses_edge_list(net.sparse_from)
    first = Relational(
        RelationalConfig(hidden=8, message_layers=1, triangle_neighbours=0, node_neighbours=0)
    ).eval()
    assert not first.uses_edge_list(1000)  # no neighbour limits: every pair matters


def test_crowded_scene_same_predictions_as_dense_and_exact():
    from structure_learning.inference.predictor import load_predictor

    net = load_predictor("relational").network
    kp, truth = crowded_scene(80, 200)
    x = torch.from_numpy(kp.swapaxes(0, 1).astype(np.float32))[None]
    dense, sparse = _both(net, x, torch.ones(1, 80, dtype=torch.bool))
    off = ~torch.eye(80, dtype=torch.bool)
    assert torch.equal((dense[0] > 0)[off], (sparse[0] > 0)[off])
    # every link found; the few false ones (the shipped model takes a handful of pairs across a
    # joint that swings by one harmonic for sliding links, docs/results.md) join keypoints two
    # links apart on one chain
    pred = (sparse[0] > 0).numpy() & off.numpy()
    assert not (~pred & (truth > 0)).any()
    false = pred & ~(truth > 0)
    hops = np.linalg.matrix_power(truth.astype(np.int64), 2) > 0
    assert (hops[false]).all()
    iu = np.triu_indices(80, 1)
    f1 = 2 * (truth > 0)[iu].sum() / (2 * (truth > 0)[iu].sum() + false[iu].sum())
    assert f1 >= 0.98
    left_out = sparse[0] == NOT_LINKED
    assert left_out[off].float().mean() > 0.5  # most pairs are never looked at
    assert dense[0][left_out & off].max() < -5  # and the dense path finds them far from linked
