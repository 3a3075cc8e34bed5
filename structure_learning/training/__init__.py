"""Training: `run.train(cfg)` (the body of train.py), the LightningModule, the DataModules, and
the run directory a training run writes (`runs`).

Only this subpackage imports Lightning; `runs` does not, so reporting, robustness evaluation
and export read run directories without it: nothing but the structured configs (`configs`,
which Hydra needs before any compose of conf/train.yaml) is imported here, for that reason.
"""

from structure_learning.training.configs import register_configs

register_configs()
