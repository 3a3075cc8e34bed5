"""Dataset files -> per-episode feature tensors, and the errors people see for bad input."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from arms.schema import SPLIT_PARTS, Episodes, SchemaError, read_episodes
from structure_learning.data.corruption import fill_missing
from structure_learning.features import cached_episode_features, feature_config, fit_ranges
from structure_learning.pairs import pairs_within, valid_keypoints

#: the command that makes each dataset file, for the missing-file message
MAKE_COMMAND = {
    "fixed.h5": "make dataset (or: python -m arms dataset=fixed)",
    "dynamic.h5": "make dataset (or: python -m arms dataset=dynamic)",
    "multi_fixed.h5": "make dataset (or: python -m arms dataset=multi_fixed)",
    "multi_dynamic.h5": "make dataset (or: python -m arms dataset=multi_dynamic)",
}


class DataError(ValueError):
    """Input data the pipeline cannot use; the message is one line for people."""


def load_episodes(path: str | Path) -> Episodes:
    """Read a dataset file; a missing file or a bad schema becomes a one-line DataError."""
    path = Path(path)
    if not path.is_file():
        make = MAKE_COMMAND.get(path.name, "make dataset")
        raise DataError(f"dataset file {path} does not exist; make it with `{make}`")
    try:
        return read_episodes(path)
    except SchemaError as err:
        raise DataError(str(err)) from None


@dataclass
class EpisodeTensors:
    """All episodes of a file as tensors (K = K_max, F = frequency bins).

    xy, jerk: float32 [N, K, T, 2]; psd: float32 [N, K, F, 2]; valid: bool [N, K];
    adjacency: uint8 [N, K, K]; n_keypoints: int64 [N]; keypoints: float32 [N, K, T_raw, 2],
    the raw positions at full frame rate (NaN in padding), for models that read geometry.
    """

    xy: torch.Tensor
    jerk: torch.Tensor
    psd: torch.Tensor
    valid: torch.Tensor
    adjacency: torch.Tensor
    n_keypoints: torch.Tensor
    keypoints: torch.Tensor | None = None

    @property
    def k_max(self) -> int:
        return int(self.xy.shape[1])


def _gaps_filled(keypoints: np.ndarray, n_keypoints: np.ndarray) -> np.ndarray:
    """keypoints [N, T, K, 2] with NaN gaps inside the valid keypoints interpolated in time
    (the array itself where there are none)."""
    inside = valid_keypoints(n_keypoints, keypoints.shape[2])[:, None, :, None]
    if np.isnan(np.where(inside, keypoints, 0)).any():
        return fill_missing(keypoints, n_keypoints)
    return keypoints


def episode_tensors(episodes: Episodes, features=None, path=None) -> EpisodeTensors:
    """Features of every episode (computed once, cached by content and config) as tensors."""
    n_kp = np.asarray(episodes["n_keypoints"], dtype=np.int64)
    raw = episodes["keypoints"]
    k = raw.shape[2]
    try:
        # missing positions (NaN inside the valid keypoints) stay NaN in `keypoints`; the
        # features are computed from a copy with the gaps interpolated in time
        feats = cached_episode_features(
            _gaps_filled(raw, n_kp), n_kp, feature_config(features), path
        )
    except ValueError as err:
        raise DataError(str(err)) from None
    return EpisodeTensors(
        xy=torch.from_numpy(feats["xy"]),
        jerk=torch.from_numpy(feats["jerk"]),
        psd=torch.from_numpy(feats["psd"]),
        valid=torch.from_numpy(valid_keypoints(n_kp, k)),
        adjacency=torch.from_numpy(np.asarray(episodes["adjacency"], dtype=np.uint8)),
        n_keypoints=torch.from_numpy(n_kp),
        keypoints=torch.from_numpy(
            np.ascontiguousarray(np.asarray(raw, dtype=np.float32).swapaxes(1, 2))
        ),
    )


def fit_feature_ranges(episodes: Episodes, parts: dict[str, np.ndarray], features) -> dict:
    """`features` with the ranges of `scaling: dataset` fitted on the training part (as they
    are when the scaling is another, or the ranges are given)."""
    config = feature_config(features)
    if config.scaling != "dataset" or config.fitted_ranges is not None:
        return dict(features or {})
    train = parts.get("train", np.zeros(0, dtype=np.int64))
    if len(train) == 0:
        raise DataError(
            "this split has no training part to fit the ranges of features.scaling=dataset on; "
            "it is for checkpoint=<file> runs, whose checkpoint carries them"
        )
    n_kp = np.asarray(episodes["n_keypoints"], dtype=np.int64)[train]
    try:
        ranges = fit_ranges(_gaps_filled(episodes["keypoints"][train], n_kp), n_kp, config)
    except ValueError as err:
        raise DataError(str(err)) from None
    return {**dict(features or {}), "fitted_ranges": ranges}


def pair_counts(n_keypoints, parts: dict[str, np.ndarray]) -> dict[str, int]:
    """Unordered keypoint pairs in each part: sum of n (n - 1) / 2 over its episodes."""
    n = np.asarray(n_keypoints, dtype=np.int64)
    return {p: int((n[idx] * (n[idx] - 1) // 2).sum()) for p, idx in parts.items()}


#: the pseudo-split that tests on every episode of a file (to evaluate a trained checkpoint)
ALL = "all"


def split_indices(episodes: Episodes, split: str) -> dict[str, np.ndarray]:
    """Episode indices of train, val and test of `split`; one-line DataError if unusable.
    Split `all`: every episode in test, train and val empty."""
    if split == ALL:
        empty = np.zeros(0, dtype=np.int64)
        return {"train": empty, "val": empty, "test": np.arange(len(episodes), dtype=np.int64)}
    try:
        parts = {
            part: np.asarray(episodes.split(split, part), dtype=np.int64) for part in SPLIT_PARTS
        }
    except SchemaError as err:
        raise DataError(str(err)) from None
    n = len(episodes)
    for part, idx in parts.items():
        if len(idx) and (idx.min() < 0 or idx.max() >= n):
            raise DataError(f"split '{split}/{part}' indexes episodes outside 0..{n - 1}")
        if part != "val" and len(idx) == 0:
            raise DataError(f"split '{split}' has no {part} episodes")
    if len(parts["val"]) == 0:
        raise DataError(f"split '{split}' has no val episodes; early stopping needs them")
    return parts


def pair_triples(n_keypoints: torch.Tensor, episodes: np.ndarray) -> torch.Tensor:
    """Every unordered pair (i < j) of the given episodes: int64 [P, 3] rows (episode, i, j)."""
    k = int(n_keypoints.max()) if len(n_keypoints) else 0
    i, j = torch.triu_indices(k, k, offset=1)  # all pairs of K_max slots, i < j
    ep = torch.as_tensor(episodes, dtype=torch.int64)
    n = n_keypoints[ep]  # [E]
    keep = pairs_within(n, i, j)  # [E, P_max]: pairs inside each episode's valid block
    e_idx, p_idx = keep.nonzero(as_tuple=True)
    return torch.stack([ep[e_idx], i[p_idx], j[p_idx]], dim=1)
