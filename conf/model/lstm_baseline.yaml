# @package _global_
# thesis 4.2.1.1: x-y of the pair -> stacked LSTM -> dense -> link logit. The network's settings
# are LSTMBaselineConfig (structure_learning/models/lstm_baseline.py), its one definition.
defaults:
  - /model/net@model.net: lstm_baseline
  # 100 epochs: in 100-epoch runs the validation F1 of the LSTM models peaks past epoch 60
  - override /trainer: long
  - _self_

model:
  name: lstm_baseline
  batch_size: 256        # pairs
  eval_batch_size: 1024
  group_by_episode: false
  lr: 3.0e-3
  weight_decay: 1.0e-4
  scheduler: cosine      # cosine | plateau | none
  warmup_epochs: 0
  pos_weight: null       # BCE weight of the link-present class: null, a number, or auto (neg/pos of train)
  threshold: 0.5
  output_bias: prior     # initial bias of the link logit: null, a number, or prior (log-odds of the training share of links)
