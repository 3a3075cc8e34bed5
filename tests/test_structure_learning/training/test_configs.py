"""One definition of every default: the config dataclasses are the networks' and the features'
settings, and `python train.py model=name` builds the network `build_model(name)` builds."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from helpers.configs import CONF_DIR
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from structure_learning.features import FeatureConfig
from structure_learning.models import MODELS, PHYSICS_MODELS, build_model, model_config
from structure_learning.training.run import model_kwargs

K_MAX = 12


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("train", overrides=list(overrides))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_train_py_builds_the_network_build_model_builds(name):
    cfg = _compose(f"model={name}")
    kwargs = model_kwargs(cfg, K_MAX)
    extra = {"k_max": K_MAX} if "k_max" in kwargs else {}
    assert model_config(name, **kwargs) == model_config(name, **extra)
    torch.manual_seed(0)
    a = build_model(name, **kwargs)
    torch.manual_seed(0)
    b = build_model(name, **extra)
    sa, sb = a.state_dict(), b.state_dict()
    assert list(sa) == list(sb)
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_every_model_config_names_a_registered_model():
    names = {p.stem for p in (CONF_DIR / "model").glob("*.yaml")}
    assert names == set(MODELS) | set(PHYSICS_MODELS)
    for name in names:
        assert _compose(f"model={name}").model.name == name


def test_the_feature_settings_are_the_dataclass():
    features = OmegaConf.to_container(_compose().features)
    assert FeatureConfig(**features) == FeatureConfig()


def test_a_setting_the_network_does_not_have_is_refused():
    with pytest.raises(ConfigCompositionException, match="model.net.hiddn"):
        _compose("model=lstm_baseline", "model.net.hiddn=3")


@pytest.mark.parametrize(
    "name, epochs", [("lstm_baseline", 100), ("lstm_context", 100), ("transformer", 60)]
)
def test_each_model_names_its_trainer_and_the_command_line_wins(name, epochs):
    assert _compose(f"model={name}").trainer.max_epochs == epochs
    assert _compose(f"model={name}", "trainer=quick").trainer.max_epochs == 20


def test_no_experiment_overrides_a_models_recipe():
    """A table's cell is the model's own recipe: the experiment files set data and sweeps only."""
    for table in ("table_5_1", "table_5_2", "table_5_3"):
        for name in ("lstm_freq_jerk", "transformer"):
            plain = _compose(f"model={name}")
            cell = _compose(f"experiment={table}", f"model={name}")
            for key in ("model", "augment", "trainer", "features"):
                assert cell[key] == plain[key], (table, name, key)


def test_the_dataclasses_hold_no_mutable_defaults_hydra_cannot_read():
    for _, config_cls in MODELS.values():
        for f in dataclasses.fields(config_cls):
            assert f.default is not dataclasses.MISSING, f"{config_cls.__name__}.{f.name}"
