"""Masked LSTM + multi-head self-attention transformer (thesis 4.2.2.1), an object-level model.

Each keypoint is embedded by shared LSTM branches (time: x-y and jerk; frequency: PSD), the two
branches' outputs are concatenated and projected, three self-attention encoder layers with a
key-padding mask contextualise them (no positional encoding, so the model is
permutation-equivariant), and an inner product of projected embeddings gives a symmetric
K x K logit matrix.

Each keypoint's embedding is its LSTM branches' outputs at every step, flattened (time steps
averaged into `steps` bins, frequency into `bins`): the attention compares two keypoints through
their embeddings only, and a last hidden state keeps too little of where a keypoint was when.
The projected embedding is layer-normed before the encoder, so that the untrained encoder does
not wash a scene's keypoints into one vector (docs/results.md, "What each choice did").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from structure_learning.models.blocks import KeypointBranches


@dataclass
class TransformerConfig:
    hidden: int = 32  # width of each LSTM embedding branch
    layers: int = 1  # stacked LSTM layers per branch
    d_model: int = 64
    heads: int = 4
    encoder_layers: int = 3
    feedforward: int = 128
    head_dim: int = 64  # size of the vectors whose inner products are the logits
    dropout: float = 0.0
    steps: int = 25  # time steps of the embedding (the LSTM outputs averaged into this many)
    bins: int = 30  # frequency bins of the embedding (the same)

    def __post_init__(self) -> None:
        if self.steps < 1 or self.bins < 1:
            raise ValueError(
                f"model.net.steps and bins must be at least 1, got {self.steps}, {self.bins}"
            )


#: initial scale s of the inner-product head's logits
HEAD_SCALE = 10.0


class InnerProductHead(nn.Module):
    """logits[i, j] = s * <u_i, u_j> + b with u = W h / |W h|: an inner product of unit vectors
    with a learnt scale s and bias b, symmetric by construction.

    Unit vectors keep the head away from the flat spot of a raw inner product at W h = 0
    (where every gradient vanishes), which training otherwise falls into when it first
    pushes all logits down from their all-positive start.
    """

    def __init__(self, d_model: int, head_dim: int, scale: float):
        super().__init__()
        self.proj = nn.Linear(d_model, head_dim)
        self.log_scale = nn.Parameter(torch.tensor(math.log(scale)))
        self.bias = nn.Parameter(torch.zeros(()))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        # h: [B, K, D] -> [B, K, K]
        u = F.normalize(self.proj(h), dim=-1)
        sim = u @ u.transpose(1, 2)
        sim = 0.5 * (sim + sim.transpose(1, 2))  # exact symmetry
        return self.log_scale.exp() * sim + self.bias


class Transformer(nn.Module):
    level = "object"
    inputs = ("xy", "jerk", "psd", "mask")

    def __init__(self, config: TransformerConfig):
        super().__init__()
        self.config = config
        self.embed = KeypointBranches(
            config.hidden, config.layers, config.dropout, config.steps, config.bins
        )
        self.proj = nn.Linear(self.embed.out_features, config.d_model)
        self.embed_norm = nn.LayerNorm(config.d_model)
        layer = nn.TransformerEncoderLayer(
            config.d_model,
            config.heads,
            config.feedforward,
            config.dropout,
            batch_first=True,
            norm_first=True,
        )
        # encoder_layers=0 leaves the LSTM embedding as it is (the ablation of the attention)
        self.encoder = (
            nn.TransformerEncoder(layer, config.encoder_layers, enable_nested_tensor=False)
            if config.encoder_layers > 0
            else None
        )
        self.norm = nn.LayerNorm(config.d_model)
        self.head = InnerProductHead(config.d_model, config.head_dim, HEAD_SCALE)

    def forward(
        self, xy: torch.Tensor, jerk: torch.Tensor, psd: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        # xy, jerk: [B, K, T, 2]; psd: [B, K, F, 2]; mask: [B, K] bool, True = real keypoint
        # -> logits [B, K, K]; entries outside the valid block mean nothing
        h = self.embed_norm(self.proj(self.embed(xy, jerk, psd)))  # [B, K, D]
        if self.encoder is not None:
            h = self.encoder(h, src_key_padding_mask=~mask)
        return self.head(self.norm(h))
