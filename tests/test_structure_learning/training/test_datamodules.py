import numpy as np
import pytest
import torch

from arms.schema import read_episodes
from structure_learning.data import DataError, EpochBatchSampler, pair_triples
from structure_learning.training.datamodules import ObjectDataModule, PairDataModule

FEATURES = {"nperseg": 16}


def test_pair_triples_cover_each_valid_pair_once():
    n = torch.tensor([3, 5, 4])
    t = pair_triples(n, np.array([0, 2]))
    assert len(t) == 3 + 6
    assert set(map(tuple, t.tolist())) == {(0, 0, 1), (0, 0, 2), (0, 1, 2)} | {
        (2, a, b) for a in range(4) for b in range(a + 1, 4)
    }


def test_pair_datamodule_labels_and_counts(data_dir):
    dm = PairDataModule(data_dir / "fixed.h5", "unseen", FEATURES, batch_size=32, context=True)
    dm.setup()
    eps = read_episodes(data_dir / "fixed.h5")
    n = eps["n_keypoints"].astype(int)
    for part in ("train", "val", "test"):
        idx = eps.split("unseen", part)
        assert dm.pair_counts[part] == int((n[idx] * (n[idx] - 1) // 2).sum())
    batch = next(iter(dm.train_dataloader()))
    ep, i, j = batch["episode"], batch["i"], batch["j"]
    assert torch.equal(batch["label"], torch.from_numpy(eps["adjacency"][ep, i, j]).float())
    assert bool((i < j).all())
    # the pair's own signals are the context rows of its episode
    assert torch.equal(batch["xy"][:, 0], batch["ctx_xy"][batch["ctx_index"], i])
    assert batch["ctx_xy"].shape[0] == len(torch.unique(ep))
    assert batch["psd"].shape[-2] == 9


def test_object_datamodule_pads_and_masks(data_dir):
    dm = ObjectDataModule(data_dir / "multi_fixed.h5", "unseen", FEATURES, batch_size=4)
    dm.setup()
    b = next(iter(dm.test_dataloader()))
    n = dm.tensors.n_keypoints[b["episode"]]
    assert b["xy"].shape[1] == dm.k_max
    assert torch.equal(b["mask"].sum(1), n)
    assert float(b["xy"][~b["mask"]].abs().sum()) == 0.0


def test_sampler_order_depends_on_seed_and_epoch_only():
    s = EpochBatchSampler(50, 8, shuffle=True, seed=3)
    s.set_epoch(2)
    a = list(s)
    s.set_epoch(5)
    b = list(s)
    s2 = EpochBatchSampler(50, 8, shuffle=True, seed=3)
    s2.set_epoch(2)
    assert a == list(s2) and a != b
    assert sorted(sum(a, [])) == list(range(50)) and len(a) == len(s) == 7


def test_grouped_batches_span_few_episodes():
    groups = torch.arange(10).repeat_interleave(10)  # 10 episodes x 10 pairs
    s = EpochBatchSampler(100, 20, shuffle=True, seed=0, groups=groups)
    batches = list(s)
    assert sorted(sum(batches, [])) == list(range(100))
    assert max(len(set(groups[b].tolist())) for b in batches) <= 3


def test_missing_file_and_unknown_split(data_dir, tmp_path):
    with pytest.raises(DataError, match=r"dynamic\.h5 does not exist.*make dataset"):
        PairDataModule(tmp_path / "dynamic.h5", "seen").setup()
    with pytest.raises(DataError, match="split 'nope' does not exist"):
        PairDataModule(data_dir / "fixed.h5", "nope", FEATURES).setup()
