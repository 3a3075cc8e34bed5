# @package _global_
# thesis 4.2.2.1: shared LSTM embedding per keypoint (time + frequency branches), 3 masked
# self-attention encoder layers, inner-product head -> K_max x K_max link logits. The network's
# settings are TransformerConfig (structure_learning/models/transformer.py). The trainer is the
# default profile (60 epochs): its validation F1 levels off by epoch 30.
defaults:
  - /model/net@model.net: transformer
  - _self_

model:
  name: transformer
  # the model's reading of the input signals, over `features`: the PSD on a log scale (its
  # min-max range over the training part otherwise leaves 99 % of the values in the lowest 6 %)
  features:
    log_psd: true
  batch_size: 16         # episodes
  eval_batch_size: 64
  group_by_episode: false
  lr: 1.0e-3
  weight_decay: 1.0e-4
  scheduler: cosine
  # epochs of linear learning-rate warm-up before the cosine: with 2, one seed in ten sat on a
  # plateau until early stopping ended it
  warmup_epochs: 5
  pos_weight: null       # BCE weight of the link-present class: null, a number, or auto (neg/pos of train)
  threshold: 0.5
  output_bias: prior     # initial bias of the link logit: null, a number, or prior (log-odds of the training share of links)
augment:
  # each keypoint left out of a training scene with this probability (its pairs leave the loss,
  # at least 3 stay; a fresh draw every batch): the same arms in other company
  remove: 0.2
  # turned and mirrored copies of every training episode (an epoch as long as before): it fits
  # its training scenes better than its validation scenes, and the copies give it the same arms
  # at other angles
  copies: 3
