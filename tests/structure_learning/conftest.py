"""Fixtures for the learning-pipeline tests: tiny synthetic dataset files and composed configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from arms.schema import write_episodes
from structure_learning.data.synthetic import synthetic_episodes, write_synthetic_datasets

torch.set_num_threads(1)  # the tiny test models run fastest on one thread of a shared machine

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"

#: tiny networks, so a test run takes a fraction of a second
SMALL_NETS = {
    "lstm_baseline": ["model.net.hidden=8", "model.net.layers=1", "model.net.dense=8"],
    "lstm_jerk": ["model.net.hidden=8", "model.net.layers=1", "model.net.dense=8"],
    "lstm_freq_jerk": ["model.net.hidden=8", "model.net.layers=1", "model.net.dense=8"],
    "lstm_context": [
        "model.net.hidden=8",
        "model.net.layers=1",
        "model.net.dense=8",
        "model.net.context_hidden=4",
        "model.net.context_dense=8",
    ],
    "transformer": [
        "model.net.hidden=8",
        "model.net.d_model=16",
        "model.net.feedforward=16",
        "model.net.head_dim=8",
        "model.net.heads=2",
    ],
    "relational": ["model.net.hidden=8", "model.net.message_layers=1"],
}
MODEL_NAMES = tuple(SMALL_NETS)


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory) -> Path:
    """fixed.h5, dynamic.h5, multi_fixed.h5, multi_dynamic.h5 with splits seen, unseen, tiny:
    2 episodes of each of 6 substructures, 32 frames."""
    d = tmp_path_factory.mktemp("sl_data")
    write_synthetic_datasets(d, n_per_family=2, t=32, seed=0)
    return d


@pytest.fixture(scope="session")
def tiny_dir(tmp_path_factory) -> Path:
    """fixed.h5 with 6 plain chains (2 each of 3, 4, 5 links), 32 frames, for overfitting."""
    d = tmp_path_factory.mktemp("sl_tiny")
    write_episodes(d / "fixed.h5", synthetic_episodes(2, 32, seed=0, forks=False))
    return d


def compose_train(overrides: list[str], data_dir: Path, out_dir: Path):
    """The real train config, composed with `overrides`, on CPU, writing into `out_dir`."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(
            "train",
            overrides=[
                f"paths.data_dir={data_dir}",
                f"paths.output_dir={out_dir}",
                "features.nperseg=16",
                "loader.num_workers=0",
                "trainer.accelerator=cpu",
                *overrides,
            ],
        )


@pytest.fixture
def make_cfg(data_dir, tmp_path):
    def make(model: str, *overrides: str, out: str = "run", data: Path | None = None):
        return compose_train(
            [f"model={model}", *SMALL_NETS.get(model, []), *overrides],
            data or data_dir,
            tmp_path / out,
        )

    return make


@pytest.fixture(scope="session")
def spatial_dir(tmp_path_factory) -> Path:
    """spatial_fixed.h5 from the generator itself: 3-D arms, 2 episodes per sub-structure of
    the eight spatial families, 48 frames, splits seen and unseen (a second or two)."""
    from arms.dataset import generate_dataset

    d = tmp_path_factory.mktemp("sl_spatial")
    overrides = ["dataset=spatial_fixed", "episodes_per_structure=2", "T=48", "workers=1",
                 "progress=false", f"out={d / 'spatial_fixed.h5'}"]  # fmt: skip
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        generate_dataset(compose("arms", overrides=overrides), quiet=True)
    return d
