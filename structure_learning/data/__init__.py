"""Dataset files -> features -> pair-level or object-level batches, and the data options
(`corruption`, numpy, once per file; `augment`, torch, per training batch). No Lightning here:
the DataModules are `structure_learning.training.datamodules`."""

from structure_learning.data.batches import ObjectBatches, PairBatches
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
    "EpisodeTensors",
    "EpochBatchSampler",
    "ObjectBatches",
    "PairBatches",
    "episode_tensors",
    "load_episodes",
    "pair_triples",
    "split_indices",
]
