"""LSTM with jerk signals (thesis Table 5.1 row 2): x-y and jerk of a pair -> LSTM -> logit."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from structure_learning.models.blocks import LSTMEncoder, mlp, pair_channels


@dataclass
class LSTMJerkConfig:
    hidden: int = 32
    layers: int = 1
    dense: int = 32
    dense_layers: int = 1
    dropout: float = 0.0


class LSTMJerk(nn.Module):
    level = "pair"
    inputs = ("xy", "jerk")

    def __init__(self, config: LSTMJerkConfig):
        super().__init__()
        self.config = config
        self.encoder = LSTMEncoder(8, config.hidden, config.layers, config.dropout)
        self.head = mlp(config.hidden, config.dense, config.dense_layers, 1, config.dropout)

    def forward(self, xy: torch.Tensor, jerk: torch.Tensor) -> torch.Tensor:
        # xy, jerk: [B, 2, T, 2] -> logits [B]
        return self.head(self.encoder(pair_channels(xy, jerk))).squeeze(-1)
