"""LSTM with frequency and jerk signals plus neighbouring keypoints (thesis 4.2.1.3).

The target pair goes through the `lstm_freq_jerk` branches. Every keypoint of the episode goes
through a second pair of LSTM branches (time, frequency) whose weights are shared over
keypoints; each pair's `nearest` nearest neighbours (by their summed mean distance to the pair's
two ends, nearest first: the same slots whatever order the keypoints come in) are embedded with
their x-y and jerk measured from the pair's midpoint in every frame (their PSD their own),
scaled by (K_max - 2) / neighbours so that the input does not grow with the object, padded to
K_max slots and flattened -> dense -> neighbour representation, which is concatenated with the
pair representation -> dense -> link logit (docs/results.md, "What each choice did").

Context arrays come once per distinct episode of the batch (`ctx_*`, [U, K, ...]) with
`ctx_index` mapping each pair to its episode row, so no per-pair copies of the context exist.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from structure_learning.models.blocks import KeypointBranches, PairBranches, mlp


@dataclass
class LSTMContextConfig:
    k_max: int | None = None  # neighbour slots; None: the dataset's K_max (set by training)
    hidden: int = 32  # width of each target-pair LSTM branch
    layers: int = 1
    context_hidden: int = 16  # width of each shared neighbour LSTM branch
    context_layers: int = 1
    context_dense: int = 32  # size of the neighbour representation
    dense: int = 32
    dense_layers: int = 2
    dropout: float = 0.0
    nearest: int = 4  # the neighbours that fill slots, nearest first (1 to k_max)

    def __post_init__(self) -> None:
        if self.k_max is not None and not 0 < self.nearest <= self.k_max:
            raise ValueError(
                f"model.net.nearest must be 1 to k_max ({self.k_max}), got {self.nearest}"
            )


class LSTMContext(nn.Module):
    level = "pair"
    inputs = (
        "xy",
        "jerk",
        "psd",
        "ctx_xy",
        "ctx_jerk",
        "ctx_psd",
        "ctx_valid",
        "ctx_index",
        "i",
        "j",
    )

    def __init__(self, config: LSTMContextConfig):
        super().__init__()
        if config.k_max is None:
            raise ValueError("lstm_context needs k_max, its number of neighbour slots")
        self.config = config
        self.pair = PairBranches(config.hidden, config.layers, config.dropout)
        self.keypoint = KeypointBranches(
            config.context_hidden, config.context_layers, config.dropout
        )
        self.neighbours = nn.Sequential(
            nn.Linear(config.k_max * self.keypoint.out_features, config.context_dense), nn.ReLU()
        )
        self.head = mlp(
            self.pair.out_features + config.context_dense,
            config.dense,
            config.dense_layers,
            1,
            config.dropout,
        )

    def forward(
        self,
        xy: torch.Tensor,
        jerk: torch.Tensor,
        psd: torch.Tensor,
        ctx_xy: torch.Tensor,
        ctx_jerk: torch.Tensor,
        ctx_psd: torch.Tensor,
        ctx_valid: torch.Tensor,
        ctx_index: torch.Tensor,
        i: torch.Tensor,
        j: torch.Tensor,
    ) -> torch.Tensor:
        # xy, jerk: [B, 2, T, 2]; psd: [B, 2, F, 2] (the target pair)
        # ctx_xy, ctx_jerk: [U, K, T, 2]; ctx_psd: [U, K, F, 2]; ctx_valid: [U, K] bool
        # ctx_index: [B] row of each pair's episode in ctx_*; i, j: [B] target keypoints
        # -> logits [B]
        k = ctx_xy.shape[1]
        slots = torch.arange(k, device=xy.device)
        mask = ctx_valid[ctx_index] & (slots != i[:, None]) & (slots != j[:, None])  # [B, K]
        order = self._nearest_first(ctx_xy, ctx_index, i, j, mask)[:, : self.config.nearest]
        mask = mask.gather(1, order)  # [B, N]
        emb = self._from_pair(xy, jerk, ctx_xy, ctx_jerk, ctx_psd, ctx_index, order)
        n = mask.sum(1, keepdim=True).clamp(min=1).to(emb.dtype)  # [B, 1]
        emb = emb * mask[..., None] * ((self.config.k_max - 2) / n)[..., None]
        emb = F.pad(emb, (0, 0, 0, self.config.k_max - emb.shape[1]))  # [B, K_max, E]
        context = self.neighbours(emb.flatten(1))  # [B, context_dense]
        pair = self.pair(xy, jerk, psd)  # [B, 2 * hidden]
        return self.head(torch.cat([pair, context], -1)).squeeze(-1)

    def _from_pair(self, xy, jerk, ctx_xy, ctx_jerk, ctx_psd, ctx_index, order):
        """[B, N, E] embeddings of each pair's N slotted neighbours (`order` [B, N]): the time
        branch on their x-y and jerk minus the pair's midpoint's, the frequency branch on their
        own PSD (one per keypoint of each episode, gathered)."""
        rows = ctx_index[:, None]
        mid_xy = xy.mean(1, keepdim=True)  # [B, 1, T, 2]
        mid_jerk = jerk.mean(1, keepdim=True)
        rel = torch.cat([ctx_xy[rows, order] - mid_xy, ctx_jerk[rows, order] - mid_jerk], -1)
        b, n, t, c = rel.shape
        time = self.keypoint.time(rel.reshape(b * n, t, c)).reshape(b, n, -1)
        u, k, f, _ = ctx_psd.shape
        freq = self.keypoint.freq(ctx_psd.reshape(u * k, f, 2)).reshape(u, k, -1)
        return torch.cat([time, freq[rows, order]], -1)

    @staticmethod
    def _nearest_first(ctx_xy, ctx_index, i, j, mask):
        """[B, K] slot order: the neighbours of each pair by their mean distance to i plus that
        to j over the episode, nearest first; the pair itself and padding last, in index order."""
        # mean distance of every two keypoints of each episode, once per episode: [U, K, K]
        pos = ctx_xy.transpose(1, 2)  # [U, T, K, 2]
        d = torch.cdist(pos, pos, compute_mode="donot_use_mm_for_euclid_dist").mean(1)  # [U, K, K]
        dist = d[ctx_index, i] + d[ctx_index, j]  # [B, K]
        dist = torch.where(mask, dist, torch.full_like(dist, float("inf")))
        return torch.sort(dist, dim=1, stable=True).indices
