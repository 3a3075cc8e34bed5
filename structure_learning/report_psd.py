"""RMSE between the Welch PSDs of keypoint pairs, the quantity of thesis Fig. 5.3."""

from __future__ import annotations

import dataclasses

import numpy as np

from structure_learning.features import FeatureConfig, episode_features


def pair_psd_rmse(
    keypoints: np.ndarray,
    adjacency: np.ndarray,
    n_keypoints: np.ndarray,
    config: FeatureConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """RMSE over frequency between the PSD signals of every valid pair i < j of every episode.

    The PSDs are the models' frequency inputs (`structure_learning.features`, default config,
    the Welch segment shortened to the episode where it is longer).
    keypoints [N, T, K_max, 2], adjacency [N, K_max, K_max], n_keypoints [N]
    -> rmse [P, 2] (x and y coordinate) and linked [P] (adjacency of the pair, 0 or 1).
    """
    config = config or FeatureConfig()
    t = keypoints.shape[1]
    config = dataclasses.replace(config, nperseg=min(config.nperseg, t), cache="none")
    psd = episode_features(keypoints, n_keypoints, config)["psd"]  # [N, K, F, 2]
    rmse, linked = [], []
    for n in range(keypoints.shape[0]):
        k = int(n_keypoints[n])
        i, j = np.triu_indices(k, 1)
        rmse.append(np.sqrt(np.mean((psd[n, i] - psd[n, j]) ** 2, axis=1)))  # [P_n, 2]
        linked.append(adjacency[n, i, j].astype(np.int8))
    if not rmse:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int8)
    return np.concatenate(rmse), np.concatenate(linked)
