"""Data options: `corrupt` (once, at load time) and `augment` (per training batch) do what they
say, reach the DataModules and train.py, and `checkpoint=` scores a trained model on them."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers.configs import compose_train

from arms.schema import read_episodes
from structure_learning.data import DataError
from structure_learning.data.augment import (
    Augment,
    augment_batch,
    merge_scenes,
)
from structure_learning.data.corruption import (
    Corruption,
    corrupt_episodes,
    corrupt_keypoints,
    corruption,
    episode_link_scale,
    fill_missing,
)
from structure_learning.data.synthetic import synthetic_episodes, write_synthetic_datasets
from structure_learning.training.datamodules import ObjectDataModule, PairDataModule
from structure_learning.training.run import train


@pytest.fixture(scope="module")
def episodes():
    return synthetic_episodes(n_per_family=3, t=64, seed=0)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("data")
    write_synthetic_datasets(d, n_per_family=3, t=60, seed=0)
    return d


def _valid(ep):
    k = ep["keypoints"].shape[2]
    return np.arange(k)[None, :] < ep["n_keypoints"][:, None]  # [N, K]


def test_noise_has_the_asked_sigma_relative_to_link_length(episodes):
    kp, n, links = episodes["keypoints"], episodes["n_keypoints"], episodes["links"]
    out = corrupt_keypoints(kp, n, links, Corruption(noise=0.02))
    scale = episode_link_scale(kp, links)
    valid = _valid(episodes)
    for e in range(len(kp)):
        delta = (out[e] - kp[e])[:, valid[e]] / scale[e]
        assert abs(delta.std() - 0.02) < 0.002
    # padding is untouched
    assert np.isnan(out[:, :, ~valid.any(0)]).all() or (~valid).sum() == 0
    assert np.array_equal(np.isnan(out), np.isnan(kp))


def test_only_the_listed_episodes_change_and_each_the_same_way(episodes):
    kp, n, links = episodes["keypoints"], episodes["n_keypoints"], episodes["links"]
    spec = Corruption(noise=0.01, missing=0.1)
    some = corrupt_keypoints(kp, n, links, spec, episodes=np.array([1, 4]))
    every = corrupt_keypoints(kp, n, links, spec)
    same = np.array([e not in (1, 4) for e in range(len(kp))])
    np.testing.assert_array_equal(some[same], kp[same])
    np.testing.assert_array_equal(some[[1, 4]], every[[1, 4]])  # by episode index, not order
    np.testing.assert_array_equal(every, corrupt_keypoints(kp, n, links, spec))  # deterministic
    other = corrupt_keypoints(kp, n, links, Corruption(noise=0.01, missing=0.1, seed=1))
    assert not np.array_equal(np.nan_to_num(other), np.nan_to_num(every))


def test_missing_keypoints_and_dropped_frames(episodes):
    kp, n, links = episodes["keypoints"], episodes["n_keypoints"], episodes["links"]
    valid = _valid(episodes)
    out = corrupt_keypoints(kp, n, links, Corruption(missing=0.2))
    holes = np.isnan(out[..., 0])[:, :, :][np.broadcast_to(valid[:, None], out.shape[:3])]
    assert 0.15 < holes.mean() < 0.25
    assert (np.isnan(out[..., 0]) == np.isnan(out[..., 1])).all()  # x and y go together
    assert (~np.isnan(out[..., 0])).sum(1)[valid].min() >= 2  # every keypoint keeps 2 frames
    frames = corrupt_keypoints(kp, n, links, Corruption(drop_frames=0.3))
    for e in range(len(kp)):
        lost = np.isnan(frames[e][:, valid[e], 0])
        assert (lost.all(1) | ~lost.any(1)).all()  # whole frames only
        assert 0.1 < lost.all(1).mean() < 0.5


def test_resampled_length_and_similarity_keep_distances_up_to_scale(episodes):
    kp, n, links = episodes["keypoints"], episodes["n_keypoints"], episodes["links"]
    short = corrupt_keypoints(kp, n, links, Corruption(n_frames=40, parts=("train", "val", "test")))
    assert short.shape == (kp.shape[0], 40, *kp.shape[2:])
    moved = corrupt_keypoints(kp, n, links, Corruption(similarity=True))
    k = int(n[0])
    d0 = np.linalg.norm(kp[0, :, :k, None] - kp[0, :, None, :k], axis=-1)
    d1 = np.linalg.norm(moved[0, :, :k, None] - moved[0, :, None, :k], axis=-1)
    ratio = d1[d0 > 0] / d0[d0 > 0]
    np.testing.assert_allclose(ratio, ratio.mean(), rtol=1e-4)


def test_bad_corruption_is_a_one_line_error():
    with pytest.raises(ValueError, match="corrupt.missing must be in"):
        corruption({"missing": 1.5})
    with pytest.raises(ValueError, match="unknown part 'dev'"):
        corruption({"parts": ["dev"]})
    with pytest.raises(ValueError, match="corruption"):
        corruption({"nosie": 0.1})


def test_fill_missing_interpolates_linearly_in_time():
    t = np.arange(10, dtype=np.float32)
    kp = np.stack([np.stack([t, 2 * t], -1), np.stack([-t, t], -1)], 1)[None]  # [1, 10, 2, 2]
    holes = kp.copy()
    holes[0, [2, 3, 7], 0] = np.nan
    holes[0, 0, 1] = np.nan  # the first frame: nearest value
    out = fill_missing(holes, np.array([2]))
    np.testing.assert_allclose(out[0, :, 0], kp[0, :, 0])
    np.testing.assert_allclose(out[0, 0, 1], kp[0, 1, 1])


def test_augment_batch_noise_missing_and_padding():
    g = torch.Generator().manual_seed(0)
    kp = torch.randn(4, 5, 30, 2)
    mask = torch.ones(4, 5, dtype=torch.bool)
    mask[0, 3:] = False
    kp[0, 3:] = torch.nan
    out, _ = augment_batch(kp, mask, torch.ones(4), Augment(noise=0.1, missing=0.3), g)
    assert torch.isnan(out[0, 3:]).all()  # padding stays padding
    delta = (out - kp)[mask[:, :, None, None].expand_as(kp) & ~torch.isnan(out)]
    assert 0 < delta.abs().max() < 1.0  # sigma at most 0.1 x link length 1
    assert torch.isnan(out[mask]).any()
    again, _ = augment_batch(kp, mask, torch.ones(4), Augment(noise=0.1, missing=0.3),
                          torch.Generator().manual_seed(0))  # fmt: skip
    assert torch.equal(torch.nan_to_num(out), torch.nan_to_num(again))


def test_datamodule_corrupts_the_test_part_only_and_features_stay_finite(data_dir):
    clean = read_episodes(data_dir / "fixed.h5")
    dm = ObjectDataModule(
        data_dir / "fixed.h5",
        "unseen",
        {"nperseg": 16},
        corrupt={"noise": 0.02, "missing": 0.1, "parts": ["test"]},
    )
    dm.setup()
    kp = dm.tensors.keypoints.numpy().swapaxes(1, 2)
    for part, changed in (("train", False), ("val", False), ("test", True)):
        idx = dm.parts[part]
        same = np.array_equal(
            np.nan_to_num(kp[idx]), np.nan_to_num(clean["keypoints"][idx].astype(np.float32))
        )
        assert same != changed, part
    test = dm.parts["test"]
    valid = np.broadcast_to(_valid(clean)[test][:, None, :, None], kp[test].shape)
    assert np.isnan(kp[test][valid]).any()  # missing positions inside the valid keypoints
    for name in ("xy", "jerk", "psd"):
        assert torch.isfinite(getattr(dm.tensors, name)).all()


def test_augment_changes_training_batches_only(data_dir):
    dm = ObjectDataModule(data_dir / "fixed.h5", "unseen", {"nperseg": 16}, augment={"noise": 0.05})
    dm.setup()
    train = dm.datasets["train"]
    batch = train[[0, 1]]
    ep = batch["episode"]
    assert not torch.equal(
        torch.nan_to_num(batch["keypoints"]), torch.nan_to_num(dm.tensors.keypoints[ep])
    )
    assert not torch.equal(
        torch.nan_to_num(train[[0, 1]]["keypoints"]), torch.nan_to_num(batch["keypoints"])
    )
    test = dm.datasets["test"][[0]]
    assert torch.equal(
        torch.nan_to_num(test["keypoints"]), torch.nan_to_num(dm.tensors.keypoints[test["episode"]])
    )
    with pytest.raises(DataError, match="needs a model that reads raw keypoints"):
        PairDataModule(data_dir / "fixed.h5", "unseen", augment={"noise": 0.05}).setup()


def _cfg(data_dir, out, *overrides):
    quick = ["trainer=quick", "trainer.max_epochs=2", "trainer.limit_train_batches=2"]
    return compose_train([*quick, *overrides], data_dir, out)


def test_checkpoint_is_scored_on_corrupted_and_whole_file_data(data_dir, tmp_path):
    small = ["model=relational", "model.net.hidden=8", "model.net.message_layers=1"]
    metrics, _ = train(_cfg(data_dir, tmp_path / "run", *small, "augment.noise=0.02"))
    ckpt = metrics["best_checkpoint"]
    clean, _ = train(_cfg(data_dir, tmp_path / "clean", *small, f"checkpoint={ckpt}"))
    assert clean["test"]["f1"] == pytest.approx(metrics["test"]["f1"])  # same weights, same data
    assert clean["epochs"] == 0 and clean["evaluated_checkpoint"] == str(Path(ckpt).resolve())
    noisy, _ = train(
        _cfg(data_dir, tmp_path / "noisy", *small, f"checkpoint={ckpt}", "corrupt.noise=0.5")
    )
    written = json.loads((tmp_path / "noisy" / "metrics.json").read_text())
    assert written["corrupt"] == "noise 0.5 on test"
    assert written["test"]["n_pairs"] == metrics["test"]["n_pairs"]
    assert noisy["test"]["ap"] != pytest.approx(metrics["test"]["ap"])
    every, _ = train(
        _cfg(data_dir, tmp_path / "all", *small, f"checkpoint={ckpt}", "data.split=all")
    )
    n = read_episodes(data_dir / "fixed.h5")["n_keypoints"]
    assert every["test"]["n_pairs"] == int((n * (n - 1) // 2).sum())
    with pytest.raises(DataError, match="has model.net="):
        train(_cfg(data_dir, tmp_path / "x", "model=relational", f"checkpoint={ckpt}"))
    with pytest.raises(DataError, match="no training part"):
        train(_cfg(data_dir, tmp_path / "y", *small, "data.split=all"))


def test_corrupted_episodes_object_is_a_copy(data_dir):
    ep = read_episodes(data_dir / "fixed.h5")
    parts = {"test": np.array([0, 1])}
    out = corrupt_episodes(ep, parts, Corruption(noise=0.1))
    assert out is not ep and not np.array_equal(out["keypoints"][:2], ep["keypoints"][:2])
    assert corrupt_episodes(ep, parts, Corruption()) is ep


def test_augment_remove_takes_keypoints_out_of_the_scene_and_the_loss():
    g = torch.Generator().manual_seed(1)
    kp = torch.randn(64, 6, 20, 2)
    mask = torch.ones(64, 6, dtype=torch.bool)
    mask[:, 5] = False  # one padded slot
    kp[:, 5] = torch.nan
    out, kept = augment_batch(kp, mask, torch.ones(64), Augment(remove=0.5), g)
    assert not (kept & ~mask).any()  # nothing comes back
    assert (kept.sum(1) >= 3).all() and (kept.sum(1) < 5).any()
    assert torch.isnan(out[~kept]).all() and torch.equal(out[kept], kp[kept])
    with pytest.raises(ValueError, match="augment.remove must be in"):
        Augment(remove=1.0)


def test_augment_merge_sets_a_second_scene_down_beside_the_first(episodes):
    ep = episodes
    b = 6
    n = torch.as_tensor(ep["n_keypoints"][:b].astype(np.int64))
    kp = torch.as_tensor(ep["keypoints"][:b]).permute(0, 2, 1, 3).double()  # [B, K, T, 2]
    k = kp.shape[1]
    mask = torch.arange(k)[None] < n[:, None]
    kp = torch.where(mask[:, :, None, None], kp, torch.nan)
    kp[0, 0, 3] = torch.nan  # a missing frame stays missing
    adj = torch.as_tensor(ep["adjacency"][:b]).double()
    g = torch.Generator().manual_seed(0)
    out, joined, a = merge_scenes(kp, mask, adj, 1.0, g)
    assert out.shape == (b, 2 * k, kp.shape[2], 2) and a.shape == (b, 2 * k, 2 * k)
    partner = (torch.arange(b) + 1) % b
    assert torch.equal(joined[:, :k], mask) and torch.equal(joined[:, k:], mask[partner])
    assert torch.equal(out[:, :k].nan_to_num(), kp.nan_to_num())  # the first scene unchanged
    assert torch.isnan(out[b - 1, k, 3]).all()  # scene 0's missing frame, now in scene b - 1
    # the second scene moved rigidly: its own distances and links kept; none across the two
    d = lambda x: (x[:, :, None] - x[:, None]).norm(dim=-1)  # noqa: E731
    for i in range(b):
        m, m2 = mask[i], mask[partner[i]]
        moved = d(out[i, k:][m2].transpose(0, 1))
        before = d(kp[partner[i]][m2].transpose(0, 1))
        torch.testing.assert_close(moved, before, equal_nan=True)
        assert torch.equal(a[i, k:, k:][m2][:, m2], adj[partner[i]][m2][:, m2])
        assert not a[i, :k, k:].any() and not a[i, k:, :k].any()
        cross = (out[i, :k][m][:, None] - out[i, k:][m2][None]).norm(dim=-1)
        assert cross.nan_to_num(nan=1e9).min() > 0.0  # the discs lie apart
    same = merge_scenes(kp, mask, adj, 1.0, torch.Generator().manual_seed(0))
    assert torch.equal(same[0].nan_to_num(), out.nan_to_num())  # one seed, one batch
    none = merge_scenes(kp, mask, adj, 0.0, g)
    assert not none[1][:, k:].any() and not none[2][:, k:].any()
    with pytest.raises(ValueError, match="augment.merge must be in"):
        Augment(merge=1.5)
