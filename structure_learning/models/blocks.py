"""Building blocks shared by the models: a stacked LSTM that summarises a sequence, an MLP, and
the thesis' LSTM branches (time: x-y and jerk; frequency: PSD) of a pair and of one keypoint."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class LSTMEncoder(nn.Module):
    """Stacked LSTM over a sequence; returns the last layer's final hidden state, or with
    `steps` its outputs at every step, averaged into `steps` equal bins (so other sequence
    lengths give the same size) and flattened."""

    def __init__(
        self, in_channels: int, hidden: int, layers: int, dropout: float = 0.0, steps=None
    ):
        super().__init__()
        self.lstm = nn.LSTM(
            in_channels,
            hidden,
            num_layers=layers,
            batch_first=True,
            dropout=dropout if layers > 1 else 0.0,
        )
        self.steps = steps
        self.out_features = hidden * (steps or 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # x: [N, L, C] -> [N, hidden] (or [N, hidden * steps])
        out, (h, _) = self.lstm(x)
        if self.steps is None:
            return h[-1]
        if out.shape[1] != self.steps:  # the mean over each of `steps` equal bins
            out = F.adaptive_avg_pool1d(out.transpose(1, 2), self.steps).transpose(1, 2)
        return out.flatten(1)


def mlp(in_features: int, hidden: int, layers: int, out_features: int, dropout: float = 0.0):
    """`layers` hidden ReLU layers of width `hidden`, then a linear layer to `out_features`."""
    mods: list[nn.Module] = []
    width = in_features
    for _ in range(layers):
        mods += [nn.Linear(width, hidden), nn.ReLU()]
        if dropout > 0:
            mods.append(nn.Dropout(dropout))
        width = hidden
    mods.append(nn.Linear(width, out_features))
    return nn.Sequential(*mods)


def pair_channels(*signals: torch.Tensor) -> torch.Tensor:
    """Stack the signals of both pair members as channels of one sequence.

    Each signal is [B, 2, L, C] (pair member, sequence, channel); the result is
    [B, L, 2 * C * len(signals)].
    """
    x = torch.cat(signals, dim=-1)  # [B, 2, L, C']
    b, p, length, c = x.shape
    return x.permute(0, 2, 1, 3).reshape(b, length, p * c)


class _Branches(nn.Module):
    """A time branch (x-y and jerk, `members` keypoints' channels) and a frequency branch (PSD)."""

    members = 1

    def __init__(self, hidden: int, layers: int, dropout: float, steps=None, bins=None):
        super().__init__()
        # steps, bins: keep each branch's outputs at every step (LSTMEncoder), not its last state
        self.time = LSTMEncoder(4 * self.members, hidden, layers, dropout, steps)
        self.freq = LSTMEncoder(2 * self.members, hidden, layers, dropout, bins)
        self.out_features = self.time.out_features + self.freq.out_features


class PairBranches(_Branches):
    """Time branch (x-y, jerk) and frequency branch (PSD) of a pair, concatenated."""

    members = 2

    def forward(self, xy: torch.Tensor, jerk: torch.Tensor, psd: torch.Tensor) -> torch.Tensor:
        # xy, jerk: [B, 2, T, 2]; psd: [B, 2, F, 2] -> [B, 2 * hidden]
        return torch.cat([self.time(pair_channels(xy, jerk)), self.freq(pair_channels(psd))], -1)


class KeypointBranches(_Branches):
    """Shared-weight LSTM branches applied to each keypoint on its own."""

    def forward(self, xy: torch.Tensor, jerk: torch.Tensor, psd: torch.Tensor) -> torch.Tensor:
        # xy, jerk: [U, K, T, 2]; psd: [U, K, F, 2] -> [U, K, 2 * hidden]
        u, k, t, _ = xy.shape
        time = self.time(torch.cat([xy, jerk], -1).reshape(u * k, t, 4))
        freq = self.freq(psd.reshape(u * k, psd.shape[2], 2))
        return torch.cat([time, freq], -1).reshape(u, k, -1)
