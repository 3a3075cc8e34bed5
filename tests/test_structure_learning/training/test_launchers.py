"""Hydra launchers: the plugins' own configs (no file of ours shadows one, which Hydra warns
about on every run) and `slurm`, the plugin's Slurm config with a training job's resources."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

CONF_DIR = Path(__file__).resolve().parents[3] / "conf"


def _launcher(name: str):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose("train", overrides=[f"hydra/launcher={name}"], return_hydra_config=True)
    return cfg.hydra.launcher, [str(w.message) for w in caught]


@pytest.mark.parametrize(
    "name, target",
    [("joblib", "JoblibLauncher"), ("submitit_slurm", "SlurmLauncher"), ("slurm", "SlurmLauncher")],
)
def test_launchers_compose_without_the_schema_warning(name, target):
    launcher, messages = _launcher(name)
    assert launcher._target_.endswith(target)
    assert not [m for m in messages if "ConfigStore schema" in m], messages


def test_slurm_sets_only_what_differs_from_the_plugin():
    ours, _ = _launcher("slurm")
    plugin, _ = _launcher("submitit_slurm")
    differ = {k for k in plugin if ours[k] != plugin[k]}
    assert differ == {"timeout_min", "cpus_per_task", "mem_gb"}
    assert (ours.timeout_min, ours.cpus_per_task, ours.mem_gb) == (120, 4, 16)
