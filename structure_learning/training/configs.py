"""The one definition of every model's network settings and of the feature settings: the config
dataclasses (`structure_learning.models.MODELS`, `structure_learning.features.FeatureConfig`),
registered with Hydra's ConfigStore as structured configs.

conf/model/<name>.yaml takes its `model.net` from the node `model/net/<name>` stored here, and
conf/train.yaml its `features` from `features/default`, so `build_model(name)` and
`python train.py model=name` build the same network, and an override of a key that does not
exist is refused by Hydra. `register_configs()` runs when this subpackage is imported (train.py
and the tests import it before they compose); call it again after `register_model`.
"""

from __future__ import annotations

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from structure_learning.features import FeatureConfig
from structure_learning.models import MODELS


def register_configs() -> None:
    cs = ConfigStore.instance()
    for name, (_, config_cls) in MODELS.items():
        cs.store(group="model/net", name=name, node=config_cls)
    features = OmegaConf.structured(FeatureConfig)  # typed; frozen only as a Python object
    OmegaConf.set_readonly(features, False)
    cs.store(group="features", name="default", node=features)
