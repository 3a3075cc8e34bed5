"""A batch sampler whose order depends only on (seed, epoch), so resumed runs match."""

from __future__ import annotations

import torch
import torch.distributed as dist
from torch.utils.data import Sampler


class EpochBatchSampler(Sampler[list[int]]):
    """Yields lists of sample indices, reshuffled each epoch from `seed` and the epoch number.

    groups: optional [n] group id per sample (e.g. the episode of a pair); batches are then cut
    from the samples of shuffled groups in a row, so a batch spans few groups. Under
    torch.distributed each rank takes every world_size-th batch when `shard` is set (the
    trainer's profile must set use_distributed_sampler=false); the test loader does not
    shard, so every rank holds the predictions of the whole test split. per_epoch: at most
    this many of the shuffled batches make an epoch (a fresh draw every epoch; None: all).
    """

    def __init__(
        self,
        n: int,
        batch_size: int,
        shuffle: bool,
        seed: int = 0,
        groups: torch.Tensor | None = None,
        drop_last: bool = False,
        shard: bool = True,
        per_epoch: int | None = None,
    ):
        self.n = n
        self.batch_size = batch_size
        self.shuffle = shuffle
        self.seed = seed
        self.groups = groups
        self.drop_last = drop_last
        self.shard = shard
        self.per_epoch = None if per_epoch is None else max(1, int(per_epoch))
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def _batches(self) -> list[torch.Tensor]:
        if not self.shuffle:
            order = torch.arange(self.n)
            return list(order.split(self.batch_size))
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
        if self.groups is None:
            order = torch.randperm(self.n, generator=g)
            batches = list(order.split(self.batch_size))
        else:
            _, inverse = torch.unique(self.groups, return_inverse=True)
            rank = torch.randperm(int(inverse.max()) + 1, generator=g)[inverse]  # group order
            jitter = torch.randperm(self.n, generator=g)  # order inside a group
            order = torch.argsort(rank * self.n + jitter)
            batches = list(order.split(self.batch_size))
            batches = [batches[b] for b in torch.randperm(len(batches), generator=g)]
        if self.drop_last and batches and len(batches[-1]) < self.batch_size:
            batches = batches[:-1]
        if self.per_epoch is not None:
            batches = batches[: self.per_epoch]
        return batches

    def __iter__(self):
        batches = self._batches()
        if self.shard and dist.is_available() and dist.is_initialized():
            world, rank = dist.get_world_size(), dist.get_rank()
            batches = batches[: len(batches) - len(batches) % world] or batches[:world]
            batches = batches[rank::world]
        for b in batches:
            yield b.tolist()

    def __len__(self) -> int:
        full, rest = divmod(self.n, self.batch_size)
        n = full + (1 if rest and not self.drop_last else 0)
        if self.per_epoch is not None and self.shuffle:
            n = min(n, self.per_epoch)
        if self.shard and dist.is_available() and dist.is_initialized():
            world = dist.get_world_size()
            n = max(n - n % world, min(n, world)) // world
        return n
