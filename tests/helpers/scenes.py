"""Scenes the view tests share: a chain moving in 3-D and a random rotation."""

import numpy as np


def chain3d(n_links: int = 4, t: int = 150, seed: int = 0) -> np.ndarray:
    """A serial chain moving in 3-D (every link turns out of any one plane): [T, K, 3]."""
    rng = np.random.default_rng(seed)
    time = np.linspace(0, 1, t)[:, None]
    lengths = rng.uniform(0.5, 1.0, n_links)
    polar = 1.2 + 0.6 * np.sin(2 * np.pi * rng.integers(1, 3, n_links) * time + rng.uniform(0, 6))
    azim = np.cumsum(rng.uniform(-1, 1, n_links) + np.sin(2 * np.pi * time + rng.uniform(0, 6)), 1)
    steps = lengths[:, None] * np.stack(
        [np.sin(polar) * np.cos(azim), np.sin(polar) * np.sin(azim), np.cos(polar)], -1
    )  # [T, n_links, 3]
    pos = np.concatenate([np.zeros((t, 1, 3)), np.cumsum(steps, 1)], 1)
    drift = 0.3 * np.stack([np.sin(2 * np.pi * time[:, 0]), np.cos(3 * time[:, 0]), time[:, 0]], -1)
    return pos + drift[:, None]


def random_rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q
