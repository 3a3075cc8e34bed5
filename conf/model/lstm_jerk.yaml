# @package _global_
# thesis Table 5.1 row 2: x-y and jerk of the pair -> stacked LSTM -> dense -> link logit. The
# network's settings are LSTMJerkConfig (structure_learning/models/lstm_jerk.py).
defaults:
  - /model/net@model.net: lstm_jerk
  # 100 epochs: in 100-epoch runs the validation F1 of the LSTM models peaks past epoch 60
  - override /trainer: long
  - _self_

model:
  name: lstm_jerk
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
augment:
  # turned and mirrored copies of every training episode (a new draw of the training part each
  # epoch, an epoch as long as before): the same arms at other angles
  copies: 3
