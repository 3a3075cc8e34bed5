"""LSTM baseline (thesis 4.2.1.1): x-y of a keypoint pair -> stacked LSTM -> dense -> link logit."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from structure_learning.models.blocks import LSTMEncoder, mlp, pair_channels


@dataclass
class LSTMBaselineConfig:
    hidden: int = 32  # LSTM width
    layers: int = 1  # stacked LSTM layers
    dense: int = 32  # width of the dense layer before the logit
    dense_layers: int = 1
    dropout: float = 0.0


class LSTMBaseline(nn.Module):
    level = "pair"
    inputs = ("xy",)

    def __init__(self, config: LSTMBaselineConfig):
        super().__init__()
        self.config = config
        self.encoder = LSTMEncoder(4, config.hidden, config.layers, config.dropout)
        self.head = mlp(config.hidden, config.dense, config.dense_layers, 1, config.dropout)

    def forward(self, xy: torch.Tensor) -> torch.Tensor:
        # xy: [B, 2, T, 2] (pair member, time, x-y) -> logits [B]
        return self.head(self.encoder(pair_channels(xy))).squeeze(-1)
