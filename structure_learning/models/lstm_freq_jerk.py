"""LSTM with frequency and jerk signals (thesis 4.2.1.2).

A time-domain LSTM branch reads x-y and jerk of the pair, a frequency-domain LSTM branch reads
their Welch PSD (as a sequence over frequency bins); the two summaries are concatenated and
passed through dense layers to a link logit.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from structure_learning.models.blocks import LSTMEncoder, mlp, pair_channels


@dataclass
class LSTMFreqJerkConfig:
    hidden: int = 32  # width of each LSTM branch
    layers: int = 1
    dense: int = 32
    dense_layers: int = 1
    dropout: float = 0.0


class PairBranches(nn.Module):
    """Time branch (x-y, jerk) and frequency branch (PSD) of a pair, concatenated."""

    def __init__(self, hidden: int, layers: int, dropout: float):
        super().__init__()
        self.time = LSTMEncoder(8, hidden, layers, dropout)
        self.freq = LSTMEncoder(4, hidden, layers, dropout)
        self.out_features = 2 * hidden

    def forward(self, xy: torch.Tensor, jerk: torch.Tensor, psd: torch.Tensor) -> torch.Tensor:
        # xy, jerk: [B, 2, T, 2]; psd: [B, 2, F, 2] -> [B, 2 * hidden]
        return torch.cat([self.time(pair_channels(xy, jerk)), self.freq(pair_channels(psd))], -1)


class LSTMFreqJerk(nn.Module):
    level = "pair"
    inputs = ("xy", "jerk", "psd")

    def __init__(self, config: LSTMFreqJerkConfig):
        super().__init__()
        self.config = config
        self.branches = PairBranches(config.hidden, config.layers, config.dropout)
        self.head = mlp(
            self.branches.out_features, config.dense, config.dense_layers, 1, config.dropout
        )

    def forward(self, xy: torch.Tensor, jerk: torch.Tensor, psd: torch.Tensor) -> torch.Tensor:
        # xy, jerk: [B, 2, T, 2]; psd: [B, 2, F, 2] -> logits [B]
        return self.head(self.branches(xy, jerk, psd)).squeeze(-1)
