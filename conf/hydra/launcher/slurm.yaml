# Slurm clusters (hydra-submitit-launcher), one job per sweep point:
#   python train.py -m hydra/launcher=slurm hydra.launcher.partition=gpu trainer=gpu ...
# The plugin's own `submitit_slurm` config, with the room one training job needs over its
# defaults (a file named like the plugin's entry would shadow it and Hydra warns on every run).
# Local parallel sweeps use the plugin's `joblib` as it is: hydra/launcher=joblib
# hydra.launcher.n_jobs=2 (its default, -1, takes every core).
defaults:
  - submitit_slurm
  - _self_

timeout_min: 120
cpus_per_task: 4
mem_gb: 16
