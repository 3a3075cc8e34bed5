# @package _global_
# beyond the thesis: invariant pair evidence (distance statistics, radial/tangential relative
# velocity, spectra of the distance) -> edge MLP -> edge/node and triangle message passing ->
# one logit per pair. Reads raw positions. The network's settings are RelationalConfig
# (structure_learning/models/relational.py).
defaults:
  - /model/net@model.net: relational
  - _self_

model:
  name: relational
  batch_size: 32         # episodes
  eval_batch_size: 64
  group_by_episode: false
  lr: 3.0e-3
  weight_decay: 1.0e-4
  scheduler: cosine
  warmup_epochs: 1
  pos_weight: null
  threshold: 0.5
