"""Lightning DataModules (the one place of `data` that needs Lightning): pair-level (one sample per keypoint pair) and object-level (one per
episode). Both read train, val and test of one split of one dataset file; features are
computed once per file and batches are gathered from the per-episode tensors by indexing.

Keypoints are [.., D] with D = 2 (planar files, camera images) or 3 (spatial files). `dims`
says which D the model reads: the thesis feature models (x-y, jerk, PSD; every pair-level
model and the transformer) read 2-D only and get a one-line DataError for a 3-D file, checked
after `corrupt` (a camera makes a 3-D file 2-D); models of raw keypoints (relational) read
both."""

from __future__ import annotations

import logging
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from arms.schema import SPLIT_PARTS, Episodes
from structure_learning.data.augment import augment as augment_spec
from structure_learning.data.batches import ObjectBatches, PairBatches
from structure_learning.data.corruption import (
    corrupt_episodes,
    corruption,
    episode_link_scale,
    turned_copies,
)
from structure_learning.data.episodes import (
    DataError,
    EpisodeTensors,
    episode_tensors,
    fit_feature_ranges,
    load_episodes,
    pair_counts,
    pair_triples,
    split_indices,
)
from structure_learning.data.sampling import EpochBatchSampler

log = logging.getLogger(__name__)


class EpisodeDataModule(L.LightningDataModule):
    """Shared part: file, split, features, loaders. Subclasses say what a sample is."""

    level = ""

    def __init__(
        self,
        path: str | Path,
        split: str,
        features: dict | None = None,
        batch_size: int = 64,
        eval_batch_size: int | None = None,
        num_workers: int = 0,
        pin_memory: bool = False,
        seed: int = 0,
        corrupt: dict | None = None,
        augment: dict | None = None,
        dims: tuple[int, ...] = (2,),
    ):
        super().__init__()
        self.dims = tuple(int(d) for d in dims)  # keypoint dimensions the model reads
        self.path = Path(path)
        self.split = split
        self.features = dict(features or {})
        self.batch_size = batch_size
        self.eval_batch_size = eval_batch_size or batch_size
        self.num_workers = num_workers
        self.pin_memory = pin_memory
        self.seed = seed
        try:
            self.corrupt = corruption(corrupt)
            self.augment = augment_spec(augment, seed=seed) if augment else augment_spec()
        except ValueError as err:
            raise DataError(str(err)) from None
        self.episodes: Episodes | None = None
        self.tensors: EpisodeTensors | None = None
        self.parts: dict[str, np.ndarray] = {}
        self.datasets: dict[str, Dataset] = {}

    def setup(self, stage: str | None = None) -> None:
        if self.tensors is not None:
            return
        self.episodes = load_episodes(self.path)
        self.parts = split_indices(self.episodes, self.split)
        if self.corrupt.active:
            self.episodes = corrupt_episodes(self.episodes, self.parts, self.corrupt)
            log.info("corrupted the keypoints: %s", self.corrupt.describe())
        self._check_dim(self.episodes["keypoints"].shape[-1])
        # the scaling is fitted on the training part as the file holds it, before any copies
        self.features = fit_feature_ranges(self.episodes, self.parts, self.features)
        if self.augment.copies:
            self.episodes, self.parts = turned_copies(
                self.episodes, self.parts, self.augment.copies, self.seed
            )
            log.info("training part: %d turned copies of each episode", self.augment.copies)
        self.tensors = episode_tensors(self.episodes, self.features, self.path)
        self.datasets = {part: self._dataset(part) for part in SPLIT_PARTS}
        counts = self.pair_counts
        log.info(
            "%s split '%s': pairs train %d, val %d, test %d; episodes train %d, val %d, test %d",
            self.path.name,
            self.split,
            *(counts[p] for p in SPLIT_PARTS),
            *(len(self.parts[p]) for p in SPLIT_PARTS),
        )

    def _check_dim(self, dim: int) -> None:
        if dim in self.dims:
            return
        raise DataError(
            f"{self.path.name} holds {dim}-D keypoints [T, K, {dim}]; this model reads the "
            f"thesis' {'/'.join(map(str, self.dims))}-D features (x-y, jerk, PSD): train "
            f"model=relational (or rigidity) on it, or view it through a camera "
            f"(corrupt.camera.enabled=true corrupt.parts=[train,val,test])"
        )

    def _dataset(self, part: str) -> Dataset:
        raise NotImplementedError

    def _groups(self, part: str) -> torch.Tensor | None:
        return None

    @property
    def k_max(self) -> int:
        return self.tensors.k_max

    @property
    def n_frames(self) -> int:
        return int(self.tensors.xy.shape[2])

    @property
    def pair_counts(self) -> dict[str, int]:
        return pair_counts(
            self.tensors.n_keypoints.numpy(), {p: self.parts[p] for p in SPLIT_PARTS}
        )

    def _loader(self, part: str, shuffle: bool) -> DataLoader:
        ds = self.datasets[part]
        size = self.batch_size if part == "train" else self.eval_batch_size
        per_epoch = None
        if part == "train" and self.augment.copies:
            # an epoch stays as long as one pass over the file's own training part: a fresh
            # share of the episodes and their turned copies every epoch
            per_epoch = -(-len(ds) // size) // (self.augment.copies + 1) or 1
        sampler = EpochBatchSampler(
            len(ds),
            size,
            shuffle,
            self.seed,
            self._groups(part),
            shard=part != "test",
            per_epoch=per_epoch,
        )
        return DataLoader(
            ds,
            sampler=sampler,
            batch_size=None,  # the sampler yields whole batches; the dataset gathers them
            num_workers=self.num_workers,
            pin_memory=self.pin_memory,
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False)


class PairDataModule(EpisodeDataModule):
    """One sample per unordered keypoint pair (i < j) of each episode, label adjacency[i, j].

    context=True adds the episode's other keypoints (for lstm_context); group_by_episode=True
    cuts training batches from the pairs of a few episodes at a time, so the context of a batch
    is computed for few episodes.
    """

    level = "pair"

    def __init__(self, *args, context: bool = False, group_by_episode: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.context = context
        self.group_by_episode = group_by_episode
        self.triples: dict[str, torch.Tensor] = {}

    def setup(self, stage: str | None = None) -> None:
        if self.augment.active:
            raise DataError(
                "augment (fresh noise per training batch) needs a model that reads raw "
                "keypoints, such as relational; for pair-level models corrupt the training "
                "part once instead: corrupt.parts=[train,val,test]"
            )
        super().setup(stage)

    def _dataset(self, part: str) -> Dataset:
        self.triples[part] = pair_triples(self.tensors.n_keypoints, self.parts[part])
        return PairBatches(self.tensors, self.triples[part], self.context)

    def _groups(self, part: str) -> torch.Tensor | None:
        return self.triples[part][:, 0] if self.group_by_episode else None


class ObjectDataModule(EpisodeDataModule):
    """One sample per episode, padded to K_max, with a key-padding mask."""

    level = "object"

    def _dataset(self, part: str) -> Dataset:
        if part != "train" or not self.augment.active:
            return ObjectBatches(self.tensors, self.parts[part])
        arrays = self.episodes.arrays
        scale = episode_link_scale(arrays["keypoints"], arrays["links"])
        return ObjectBatches(
            self.tensors,
            self.parts[part],
            self.augment,
            torch.as_tensor(scale).float(),
        )
