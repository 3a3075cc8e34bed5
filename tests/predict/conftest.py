"""Small keypoint arrays with known structure, made with numpy forward kinematics."""

import numpy as np
import pytest


def chain(n_links: int = 3, t: int = 120, seed: int = 0, base=(0.0, 0.0)) -> np.ndarray:
    """A planar serial chain whose joints all turn by tens of degrees: [T, n_links + 1, 2]."""
    rng = np.random.default_rng(seed)
    time = np.linspace(0, 1, t)[:, None]
    lengths = rng.uniform(0.5, 1.0, n_links)
    freq = rng.integers(1, 4, n_links)
    phase = rng.uniform(0, 2 * np.pi, n_links)
    rel = 0.9 * np.sin(2 * np.pi * freq * time + phase) + rng.uniform(-1, 1, n_links)
    angles = np.cumsum(rel, axis=1)  # [T, n_links], absolute link angles
    steps = lengths * np.stack([np.cos(angles), np.sin(angles)], -1).transpose(0, 2, 1)
    pos = np.concatenate([np.zeros((t, 1, 2)), np.cumsum(steps.transpose(0, 2, 1), 1)], 1)
    # a moving base, so no keypoint stands still
    drift = 0.3 * np.stack([np.sin(2 * np.pi * time[:, 0]), np.cos(3 * time[:, 0])], -1)
    return pos + np.asarray(base) + drift[:, None]


def chain_adjacency(n_links: int) -> np.ndarray:
    a = np.zeros((n_links + 1, n_links + 1), np.uint8)
    i = np.arange(n_links)
    a[i, i + 1] = a[i + 1, i] = 1
    return a


@pytest.fixture
def chain3():
    return chain(3)


TINY = {
    "transformer": dict(hidden=8, d_model=8, heads=2, encoder_layers=1, feedforward=16, head_dim=8),
    "lstm_freq_jerk": dict(hidden=8, layers=1, dense=8, dense_layers=1),
    "lstm_context": dict(
        k_max=8, hidden=8, layers=1, context_hidden=4, context_dense=8, dense=8, dense_layers=1
    ),
}


def make_packaged(path, name="transformer", n_frames=64, seed=0, features=None):
    """A randomly initialised model of the registry, saved as a packaged model file."""
    import torch

    from structure_learning.inference.packaged import PackagedModel, save_packaged
    from structure_learning.models import build_model

    torch.manual_seed(seed)
    net = build_model(name, **TINY[name])
    packaged = PackagedModel(
        model=name,
        model_kwargs=TINY[name],
        feature_config=features or {"nperseg": 16},
        state_dict=net.state_dict(),
        input={"n_frames": n_frames, "k_max": TINY[name].get("k_max")},
        train_command=f"python train.py model={name}",
        metrics={"f1": 0.5},
    )
    save_packaged(packaged, path)
    return path


@pytest.fixture
def tiny_packaged(tmp_path):
    return make_packaged(tmp_path / "tiny_transformer.pt")
