"""Datasets and DataModules: dataset files -> features -> pair-level or object-level batches."""

from structure_learning.data.datamodules import (
    EpisodeDataModule,
    ObjectBatches,
    ObjectDataModule,
    PairBatches,
    PairDataModule,
)
from structure_learning.data.episodes import (
    DataError,
    EpisodeTensors,
    episode_tensors,
    load_episodes,
    pair_triples,
    split_indices,
)
from structure_learning.data.sampling import EpochBatchSampler

__all__ = [
    "DataError",
    "EpisodeDataModule",
    "EpisodeTensors",
    "EpochBatchSampler",
    "ObjectBatches",
    "ObjectDataModule",
    "PairBatches",
    "PairDataModule",
    "episode_tensors",
    "load_episodes",
    "pair_triples",
    "split_indices",
]
