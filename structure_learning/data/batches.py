"""Batches gathered from per-episode tensors by indexing: pair-level (one sample per keypoint
pair) and object-level (one sample per episode), as torch Datasets indexed by a whole batch of
sample numbers (see `sampling.EpochBatchSampler`). The DataModules that serve them to Lightning
are `structure_learning.training.datamodules`."""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import Dataset

from structure_learning.data.augment import augment_batch, merge_scenes
from structure_learning.data.episodes import EpisodeTensors


class PairBatches(Dataset):
    """Indexed by a list of sample numbers; returns the whole batch as a dict of tensors.

    Keys: xy, jerk [B, 2, T, 2]; psd [B, 2, F, 2] (2-D data only); label float [B]; episode, i, j int64 [B];
    with context also ctx_xy, ctx_jerk [U, K, T, 2], ctx_psd [U, K, F, 2], ctx_valid [U, K]
    and ctx_index [B] for the U distinct episodes of the batch.
    """

    def __init__(self, tensors: EpisodeTensors, triples: torch.Tensor, context: bool):
        self.t = tensors
        self.triples = triples
        self.context = context

    def __len__(self) -> int:
        return len(self.triples)

    def __getitem__(self, idx: list[int]) -> dict[str, torch.Tensor]:
        ep, i, j = self.triples[torch.as_tensor(idx)].unbind(1)
        pair = torch.stack([i, j], 1)  # [B, 2]
        row = ep[:, None]
        batch = {
            "xy": self.t.xy[row, pair],
            "jerk": self.t.jerk[row, pair],
            "psd": self.t.psd[row, pair],
            "label": self.t.adjacency[ep, i, j].float(),
            "episode": ep,
            "i": i,
            "j": j,
        }
        if self.context:
            uniq, inverse = torch.unique(ep, return_inverse=True)
            batch.update(
                ctx_xy=self.t.xy[uniq],
                ctx_jerk=self.t.jerk[uniq],
                ctx_psd=self.t.psd[uniq],
                ctx_valid=self.t.valid[uniq],
                ctx_index=inverse,
            )
        return batch


class ObjectBatches(Dataset):
    """Indexed by a list of sample numbers (episodes of the part); returns a batch dict:
    xy, jerk [B, K, T, D]; psd [B, K, F, D]; mask bool [B, K]; adjacency float [B, K, K];
    episode int64 [B]; keypoints [B, K, T_raw, D], raw positions (NaN in padding; [.., 2]
    when augment.camera views the training scenes)."""

    def __init__(
        self,
        tensors: EpisodeTensors,
        episodes: np.ndarray,
        augment=None,
        scale=None,
    ):
        self.t = tensors
        self.episodes = torch.as_tensor(episodes, dtype=torch.int64)
        # fresh noise / missing keypoints per batch (training part only), from one generator
        self.augment = augment if augment is not None and augment.active else None
        self.scale = scale  # [N] mean link length of every episode of the file
        self.generator = None
        if self.augment is not None:
            self.generator = torch.Generator().manual_seed(int(self.augment.seed))

    def __len__(self) -> int:
        return len(self.episodes)

    def __getitem__(self, idx: list[int]) -> dict[str, torch.Tensor]:
        ep = self.episodes[torch.as_tensor(idx)]
        keypoints, mask = self.t.keypoints[ep], self.t.valid[ep]
        adjacency = self.t.adjacency[ep].float()
        xy, jerk, psd = self.t.xy[ep], self.t.jerk[ep], self.t.psd[ep]
        if self.augment is not None:
            keypoints, mask = augment_batch(
                keypoints, mask, self.scale[ep], self.augment, self.generator
            )
            if self.augment.merge:  # keypoints, mask, adjacency get 2K slots (xy etc. do not)
                keypoints, mask, adjacency = merge_scenes(
                    keypoints, mask, adjacency, self.augment.merge, self.generator
                )
        batch = {
            "xy": xy,
            "jerk": jerk,
            "psd": psd,
            "mask": mask,
            "adjacency": adjacency,
            "episode": ep,
        }
        if keypoints is not None:
            batch["keypoints"] = keypoints
        return batch
