"""LSTM with frequency and jerk signals (thesis 4.2.1.2).

A time-domain LSTM branch reads x-y and jerk of the pair, a frequency-domain LSTM branch reads
their Welch PSD (as a sequence over frequency bins); the two summaries are concatenated and
passed through dense layers to a link logit.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from structure_learning.models.blocks import PairBranches, mlp
from structure_learning.models.lstm_jerk import LSTMJerkConfig


@dataclass
class LSTMFreqJerkConfig(LSTMJerkConfig):
    """The fields of lstm_jerk's: hidden is the width of each LSTM branch (time, frequency)."""

    dense_layers: int = 2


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
