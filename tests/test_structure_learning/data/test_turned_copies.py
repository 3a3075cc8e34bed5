"""augment.copies: turned and mirrored copies of the training episodes, made at load time."""

import numpy as np
import pytest

from arms.schema import read_episodes
from structure_learning.data.augment import augment
from structure_learning.data.corruption import turned_copies
from structure_learning.training.datamodules import ObjectDataModule, PairDataModule

FEATURES = {"nperseg": 16}


def _distances(kp: np.ndarray, k: int) -> np.ndarray:
    x = kp[:, :k]
    return np.linalg.norm(x[:, :, None] - x[:, None, :], axis=-1)


def test_copies_keep_every_distance_and_label(data_dir):
    eps = read_episodes(data_dir / "fixed.h5")
    parts = {p: eps.split("unseen", p) for p in ("train", "val", "test")}
    out, new_parts = turned_copies(eps, parts, copies=2, seed=3)
    n, train = len(eps), parts["train"]
    assert len(out) == n + 2 * len(train)
    assert len(new_parts["train"]) == 3 * len(train)
    assert np.array_equal(new_parts["val"], parts["val"])
    assert np.array_equal(new_parts["test"], parts["test"])
    moved = False
    for row, src in enumerate(np.repeat(train, 2)):
        k = int(eps["n_keypoints"][src])
        a, b = eps["keypoints"][src], out["keypoints"][n + row]
        # a rigid motion of the plane (turn, maybe a mirror): every pairwise distance stays
        np.testing.assert_allclose(_distances(b, k), _distances(a, k), atol=1e-4)
        assert np.array_equal(out["adjacency"][n + row], eps["adjacency"][src])
        moved |= not np.allclose(a[:, :k], b[:, :k], atol=1e-3)
    assert moved  # the copies are not the episodes themselves
    again, _ = turned_copies(eps, parts, copies=2, seed=3)
    assert np.array_equal(again["keypoints"], out["keypoints"], equal_nan=True)  # seeded


def test_no_copies_is_the_same_object(data_dir):
    eps = read_episodes(data_dir / "fixed.h5")
    parts = {p: eps.split("unseen", p) for p in ("train", "val", "test")}
    assert turned_copies(eps, parts, 0) == (eps, parts)


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_bad_copies_are_refused_in_one_line(bad):
    with pytest.raises(ValueError, match="augment.copies"):
        augment({"copies": bad})


def test_datamodules_train_on_the_copies_and_keep_the_scaling(data_dir):
    plain = PairDataModule(data_dir / "fixed.h5", "unseen", {**FEATURES, "scaling": "dataset"})
    plain.setup()
    more = PairDataModule(
        data_dir / "fixed.h5",
        "unseen",
        {**FEATURES, "scaling": "dataset"},
        augment={"copies": 1},
    )
    more.setup()
    assert more.pair_counts["train"] == 2 * plain.pair_counts["train"]
    assert more.pair_counts["test"] == plain.pair_counts["test"]
    # the range is fitted on the file's own training part, before the copies
    assert more.features["fitted_ranges"] == plain.features["fitted_ranges"]
    obj = ObjectDataModule(data_dir / "fixed.h5", "unseen", FEATURES, augment={"copies": 2})
    obj.setup()
    assert len(obj.datasets["train"]) == 3 * len(plain.parts["train"])


def test_an_epoch_with_copies_is_as_long_as_one_without(data_dir):
    from structure_learning.data import EpochBatchSampler

    sampler = EpochBatchSampler(100, 10, shuffle=True, seed=0, per_epoch=3)
    first = list(sampler)
    assert len(first) == len(sampler) == 3
    sampler.set_epoch(1)
    assert list(sampler) != first  # a fresh share of the pool every epoch
    plain = ObjectDataModule(data_dir / "fixed.h5", "unseen", FEATURES, batch_size=4)
    plain.setup()
    more = ObjectDataModule(
        data_dir / "fixed.h5", "unseen", FEATURES, batch_size=4, augment={"copies": 3}
    )
    more.setup()
    n_plain, n_more = len(plain.train_dataloader()), len(more.train_dataloader())
    assert abs(n_more - n_plain) <= 1
    assert len(more.val_dataloader()) == len(plain.val_dataloader())


def test_copies_reach_the_datamodule(make_cfg):
    from structure_learning.training.run import build_datamodule

    cfg = make_cfg("lstm_baseline", "augment.copies=2")
    dm = build_datamodule(cfg)
    assert dm.augment.copies == 2
