"""Which keypoints and which pairs count: the masks the whole pipeline shares, written once.

Keypoint slots at and beyond an episode's `n_keypoints` are padding. A pair (i, j) counts when
both are real keypoints, in one of two senses, each with its own name:

    unordered   i < j: each pair once (labels, losses, metrics, pair-level samples)
    ordered     i != j: both directions (symmetric probability matrices, message passing)

    valid_keypoints(n_keypoints [N], k_max)   -> bool [N, K]
    unordered_pair_mask(valid [..., K])       -> bool [..., K, K], True at valid i < j
    ordered_pair_mask(valid [..., K])         -> bool [..., K, K], True at valid i != j
    pairs_within(n_keypoints [N], i [P], j [P]) -> bool [N, P], both ends real keypoints

Every function takes numpy arrays or torch tensors and returns the same kind (on the same
device); torch is never imported here.
"""

from __future__ import annotations

import sys

import numpy as np


def _torch_of(x):
    """The torch module when `x` is a tensor (torch already imported), else None."""
    torch = sys.modules.get("torch")
    return torch if torch is not None and isinstance(x, torch.Tensor) else None


def valid_keypoints(n_keypoints, k_max: int):
    """n_keypoints [N] -> bool [N, K]: True at the real keypoints of each episode."""
    torch = _torch_of(n_keypoints)
    if torch is not None:
        return torch.arange(k_max, device=n_keypoints.device)[None, :] < n_keypoints[:, None]
    return np.arange(k_max)[None, :] < np.asarray(n_keypoints)[:, None]


def _both(valid):
    return valid[..., :, None] & valid[..., None, :]


def unordered_pair_mask(valid):
    """valid [..., K] bool -> [..., K, K] bool, True at (i, j) with i < j both valid."""
    k = valid.shape[-1]
    torch = _torch_of(valid)
    if torch is not None:
        upper = torch.ones(k, k, dtype=torch.bool, device=valid.device).triu(1)
    else:
        upper = np.triu(np.ones((k, k), dtype=bool), 1)
    return _both(valid) & upper


def ordered_pair_mask(valid):
    """valid [..., K] bool -> [..., K, K] bool, True at (i, j) with i != j both valid."""
    k = valid.shape[-1]
    torch = _torch_of(valid)
    if torch is not None:
        off = ~torch.eye(k, dtype=torch.bool, device=valid.device)
    else:
        off = ~np.eye(k, dtype=bool)
    return _both(valid) & off


def pairs_within(n_keypoints, i, j):
    """n_keypoints [N], pair indices i, j [P] -> bool [N, P]: both ends are real keypoints."""
    torch = _torch_of(i)
    n = n_keypoints[:, None] if torch is not None else np.asarray(n_keypoints)[:, None]
    return (i[None] < n) & (j[None] < n)
