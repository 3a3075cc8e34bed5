"""The relational model: invariances and symmetry; the corruption transforms do what they say."""

import numpy as np
import pytest
import torch

from structure_learning import transforms
from structure_learning.models.relational import Relational, RelationalConfig, pair_evidence
from structure_learning.synthetic import synthetic_episodes


@pytest.fixture(scope="module")
def scene():
    ep = synthetic_episodes(n_per_family=1, t=60, seed=3)
    i = int(np.argmax(ep["n_keypoints"]))
    n = int(ep["n_keypoints"][i])
    kp = ep["keypoints"][i, :, :n]  # [T, K, 2]
    return kp, ep["links"][i], ep["adjacency"][i, :n, :n]


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return Relational(RelationalConfig(hidden=16, message_layers=2)).eval()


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
    assert torch.allclose(lg, lg.T)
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
    dropped = transforms.drop_frames(kp, 0.5, np.random.default_rng(0))
    assert 30 < dropped.shape[0] < 70
    assert np.all(np.diff(dropped[:, 0, 0]) > 0)  # order kept
    half = transforms.resample_frames(kp, 50)
    assert half.shape == (50, 3, 2)
    assert half[0, 0, 0] == 0 and half[-1, 0, 0] == 99
    assert np.allclose(np.diff(half[:, 0, 0]), 99 / 49)
