"""Fixtures for the learning-pipeline tests: tiny synthetic dataset files and composed configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from helpers.configs import CONF_DIR, SMALL_NETS, compose_train
from helpers.packaged import make_packaged
from hydra import compose, initialize_config_dir

from arms.schema import write_episodes
from structure_learning.data.synthetic import (
    planar_chain,
    synthetic_episodes,
    write_synthetic_datasets,
)

torch.set_num_threads(1)  # the tiny test models run fastest on one thread of a shared machine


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


@pytest.fixture
def chain3():
    return planar_chain(3)


@pytest.fixture
def tiny_packaged(tmp_path):
    return make_packaged(tmp_path / "tiny_transformer.pt")
