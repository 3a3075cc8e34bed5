"""The relational model: invariances and symmetry; the corruption transforms do what they say."""

import numpy as np
import pytest
import torch

from structure_learning.data import transforms
from structure_learning.data.synthetic import synthetic_episodes
from structure_learning.models.relational import Relational, RelationalConfig, pair_evidence


@pytest.fixture(scope="module")
def scene():
    ep = synthetic_episodes(n_per_family=1, t=60, seed=3)
    i = int(np.argmax(ep["n_keypoints"]))
    n = int(ep["n_keypoints"][i])
    kp = ep["keypoints"][i, :, :n]  # [T, K, 2]
    return kp, ep["links"][i], ep["adjacency"][i, :n, :n]


#: the first version and the current one (the RelationalConfig defaults), with few enough
#: triangle neighbours that the sparse path runs on the test scene; both on the plane of motion
FIRST = {
    "distance_scale": "scene",
    "aggregation": "mean",
    "triangle_neighbours": 0,
    "node_neighbours": 0,
    "spectral_spacing": "linear",
    "prediction_lags": (),
    "view": "plane",
}
VARIANTS = {
    "first": FIRST,
    "current": {
        "view": "plane",
        "distance_scale": "pair",
        "aggregation": "gated",
        "triangle_neighbours": 3,
        "node_neighbours": 4,
        "spectral_spacing": "log",
        "prediction_lags": (1 / 32, 1 / 16, 1 / 8),
    },
}


@pytest.fixture(scope="module", params=sorted(VARIANTS))
def model(request):
    torch.manual_seed(0)
    net = Relational(RelationalConfig(hidden=16, message_layers=2, **VARIANTS[request.param]))
    return net.eval()


def test_sparse_triangles_equal_dense_ones_when_every_third_keypoint_is_kept(scene):
    torch.manual_seed(0)
    dense = Relational(RelationalConfig(hidden=16, **{**FIRST, "aggregation": "gated"})).eval()
    sparse = Relational(RelationalConfig(hidden=16, **{**FIRST, "aggregation": "gated"})).eval()
    sparse.load_state_dict(dense.state_dict())
    k = scene[0].shape[1]
    sparse.config.triangle_neighbours = k - 3  # the sparse path, keeping all but one
    assert not torch.allclose(_logits(sparse, scene[0]), _logits(dense, scene[0]))
    # with every third keypoint the sum is the same as the dense einsum
    from structure_learning.models import relational as R

    kp = torch.tensor(scene[0], dtype=torch.float32).permute(1, 0, 2)[None]
    mask = torch.ones(1, k, dtype=torch.bool)
    pair_mask = mask[:, :, None] & mask[:, None, :] & ~torch.eye(k, dtype=torch.bool)
    ev, dist = R.pair_geometry(kp, mask)
    e = dense.embed(ev / R.FEATURE_SCALE)
    excess = R.excess_of(dist)
    layer = dense.triangles[0]
    with torch.no_grad():
        full = layer(e, pair_mask, excess)
        near = layer(e, pair_mask, excess, R.nearest_thirds(excess, pair_mask, k - 2))
    off = ~torch.eye(k, dtype=torch.bool)  # (i, i) is no pair: the dense path fills it anyway
    torch.testing.assert_close(near[0][off], full[0][off], atol=1e-5, rtol=1e-4)


def _logits(model, kp: np.ndarray, k_pad: int = 0) -> torch.Tensor:
    x = torch.tensor(kp, dtype=torch.float32).permute(1, 0, 2)[None]  # [1, K, T, 2]
    k = x.shape[1]
    if k_pad:
        x = torch.cat([x, torch.full((1, k_pad, x.shape[2], 2), float("nan"))], 1)
    mask = torch.arange(k + k_pad)[None] < k
    with torch.no_grad():
        return model(x, mask)[0]


def test_symmetric_and_padding_invariant(model, scene):
    kp, _, _ = scene
    lg = _logits(model, kp)
    assert torch.allclose(lg, lg.T, atol=1e-6)
    padded = _logits(model, kp, k_pad=5)
    k = kp.shape[1]
    assert torch.allclose(padded[:k, :k], lg, atol=1e-5)


def test_permutation_equivariant(model, scene):
    kp, _, _ = scene
    perm = np.random.default_rng(0).permutation(kp.shape[1])
    lg = _logits(model, kp)
    lg_perm = _logits(model, kp[:, perm])
    assert torch.allclose(lg_perm, lg[perm][:, perm], atol=1e-5)


def test_rotation_translation_scale_invariant(model, scene):
    kp, _, _ = scene
    moved = transforms.random_similarity(kp.astype(np.float64), np.random.default_rng(1))
    lg = _logits(model, kp)
    lg_moved = _logits(model, moved)
    # up to float32 rounding of the moved positions (rigid pairs have CVs near 1e-7)
    assert torch.allclose(lg_moved, lg, atol=1e-2)
    # and it is not invariant to everything: a shear changes the evidence
    sheared = kp @ np.array([[1.0, 0.8], [0.0, 1.0]])
    assert (_logits(model, sheared) - lg).abs().max() > 0.05


def test_missing_frames_are_left_out(scene):
    kp, _, _ = scene
    x = torch.tensor(kp, dtype=torch.float32).permute(1, 0, 2)[None]
    mask = torch.ones(1, x.shape[1], dtype=torch.bool)
    holes = x.clone()
    holes[0, 0, ::3] = float("nan")
    ev = pair_evidence(holes, mask)
    assert torch.isfinite(ev).all()
    # the fraction of frames where a pair is seen is the last statistic
    assert ev[0, 0, 1, 7] < 1.0 and ev[0, 1, 2, 7] == 1.0


def test_noise_has_the_asked_sigma(scene):
    kp, links, _ = scene
    scale = transforms.mean_link_length(kp, links)
    noisy = transforms.add_noise(kp.astype(np.float64), 0.02, scale, np.random.default_rng(0))
    assert np.std(noisy - kp) == pytest.approx(0.02 * scale, rel=0.1)
    assert np.array_equal(transforms.add_noise(kp, 0.0, scale, np.random.default_rng(0)), kp)


def test_drop_keypoints_rate_and_floor():
    kp = np.zeros((200, 6, 2))
    out = transforms.drop_keypoints(kp, 0.3, np.random.default_rng(0))
    lost = np.isnan(out).any(-1)
    assert lost.mean() == pytest.approx(0.3, abs=0.03)
    assert (~lost).sum(0).min() >= 2
    assert not np.isnan(kp).any()  # input untouched
    almost_all = transforms.drop_keypoints(kp, 0.999, np.random.default_rng(0))
    assert ((~np.isnan(almost_all).any(-1)).sum(0) >= 2).all()


def test_drop_and_resample_frames():
    kp = np.arange(100, dtype=float)[:, None, None] * np.ones((1, 3, 2))
    dropped = transforms.remove_frames(kp, 0.5, np.random.default_rng(0))
    assert 30 < dropped.shape[0] < 70
    assert np.all(np.diff(dropped[:, 0, 0]) > 0)  # order kept
    half = transforms.resample_frames(kp, 50)
    assert half.shape == (50, 3, 2)
    assert half[0, 0, 0] == 0 and half[-1, 0, 0] == 99
    assert np.allclose(np.diff(half[:, 0, 0]), 99 / 49)


def test_far_keypoints_do_not_reach_a_pair_through_the_local_gathering(scene):
    """With node_neighbours, a pair's logit does not move when a keypoint far from both of its
    ends moves (within the pair's own neighbourhoods and the message depth)."""
    from structure_learning.models import relational as R

    kp, _, _ = scene
    d = np.linalg.norm(kp[:, :, None] - kp[:, None, :], axis=-1).mean(0)  # [K, K]
    i, j = np.unravel_index(np.argmin(d + np.eye(len(d)) * 1e9), d.shape)  # nearest pair
    far = int(np.argmax(d[i] + d[j]))
    torch.manual_seed(0)
    net = R.Relational(
        R.RelationalConfig(hidden=16, message_layers=1, node_neighbours=2, triangle_neighbours=2)
    ).eval()
    moved = kp.copy()
    moved[:, far] += np.random.default_rng(0).normal(0, 0.01, moved[:, far].shape)
    a, b = _logits(net, kp), _logits(net, moved)
    near_i = np.argsort(d[i] + np.eye(len(d))[i] * 1e9)[:2]
    near_j = np.argsort(d[j] + np.eye(len(d))[j] * 1e9)[:2]
    if far in (*near_i, *near_j):
        pytest.skip("the scene has no keypoint far from both ends")
    assert (b - a).abs().max() > 1e-4  # the far keypoint's own pairs do change
    # the nearest-thirds of (i, j) may include `far` only if its excess is small: check it is not
    assert abs(float(b[i, j] - a[i, j])) < 1e-5


def test_log_bands_resolve_the_lowest_frequencies():
    from structure_learning.models.relational import band_edges

    log, linear = band_edges(101, 8, "log"), band_edges(101, 8, "linear")
    assert log[:3].tolist() == [1, 2, 3]  # 1 and 2 cycles per episode get bands of their own
    assert linear[:2].tolist() == [0, 12]  # the first linear band holds the 12 lowest bins
    assert (log[1:] >= log[:-1]).all() and int(log[-1]) < 101
    with pytest.raises(ValueError, match="spectral_spacing"):
        RelationalConfig(spectral_spacing="mel")


def test_prediction_residual_is_zero_for_one_harmonic_and_not_for_two():
    from structure_learning.models.relational import prediction_residual

    t = torch.arange(200, dtype=torch.float64) / 199
    w = torch.ones(200, dtype=torch.float64)
    # one harmonic of any frequency and phase (a slide's length), and a mix of two (a pair
    # whose distance follows two joints)
    one = [1 + 0.1 * torch.sin(2 * np.pi * f * t + p) for f, p in ((1.0, 0.0), (1.73, 2.0))]
    two = 1 + 0.1 * torch.sin(2 * np.pi * 0.8 * t) + 0.07 * torch.sin(2 * np.pi * 1.9 * t + 1)
    y = torch.stack([*one, two])
    for lag in (1 / 32, 1 / 16, 1 / 8):
        r = prediction_residual(y, w.expand_as(y), lag)
        assert (r[:2] < 1e-9).all() and r[2] > 1e-4
    # frames left out (weight 0, whatever their value) do not enter the fit
    holes = w.clone()
    holes[50:70] = 0
    spoiled = y.clone()
    spoiled[:, 50:70] = 7.0
    r = prediction_residual(spoiled, holes.expand_as(y), 1 / 16)
    assert (r[:2] < 1e-9).all() and r[2] > 1e-4
    # a constant has no variance to explain, and a clip too short for the lag has no triple
    flat = torch.ones(1, 200, dtype=torch.float64)
    assert prediction_residual(flat, torch.ones_like(flat), 1 / 16).item() == 1.0
    assert prediction_residual(y[:, :3], w[:3].expand(3, 3), 0.4).eq(1.0).all()


def test_prediction_lags_add_evidence_and_are_checked(scene):
    kp = torch.tensor(scene[0], dtype=torch.float32).permute(1, 0, 2)[None]
    mask = torch.ones(1, kp.shape[1], dtype=torch.bool)
    base = pair_evidence(kp, mask)
    more = pair_evidence(kp, mask, lags=(1 / 16, 1 / 8))
    assert more.shape[-1] == base.shape[-1] + 2 and torch.isfinite(more).all()
    torch.testing.assert_close(more[..., : base.shape[-1]], base)
    with pytest.raises(ValueError, match="prediction_lags"):
        RelationalConfig(prediction_lags=(0.6,))
