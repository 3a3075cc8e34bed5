# @package _global_
# thesis 4.2.1.3: the lstm_freq_jerk pair branches + shared-weight LSTM branches over each pair's
# nearest neighbours -> dense -> neighbour representation. The network's settings are
# LSTMContextConfig (structure_learning/models/lstm_context.py); its k_max (neighbour slots)
# null takes the dataset's K_max.
defaults:
  - /model/net@model.net: lstm_context
  # 100 epochs: in 100-epoch runs the validation F1 of the LSTM models peaks past epoch 60
  - override /trainer: long
  - _self_

model:
  name: lstm_context
  batch_size: 256
  eval_batch_size: 1024
  # batches of pairs from a few episodes, so each batch embeds few contexts
  group_by_episode: true
  lr: 3.0e-3
  weight_decay: 1.0e-4
  scheduler: cosine
  warmup_epochs: 0
  pos_weight: null       # BCE weight of the link-present class: null, a number, or auto (neg/pos of train)
  threshold: 0.5
  output_bias: prior     # initial bias of the link logit: null, a number, or prior (log-odds of the training share of links)
augment:
  copies: 3              # turned and mirrored copies of every training episode
