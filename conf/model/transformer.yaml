# thesis 4.2.2.1: shared LSTM embedding per keypoint (time + frequency branches), 3 masked
# self-attention encoder layers, inner-product head -> K_max x K_max link logits
name: transformer
net:
  hidden: 32
  layers: 1
  d_model: 64
  heads: 4
  encoder_layers: 3
  feedforward: 128
  head_dim: 64
  dropout: 0.0
  # the keypoint embedding: the LSTM branches' outputs at every step (25 time steps of the
  # stride-8 x-y and jerk, 30 PSD bins), flattened; `final` is each branch's last hidden state
  # (the recipe until 2026-12-19): docs/results.md, "The transformer's embedding"
  embed: sequence
  steps: 25
  bins: 30
  head_scale: 10.0     # initial scale of the inner-product head's logits (was 5)
  # each keypoint's projected embedding layer-normed before the encoder (session 10): at the
  # projection's scale the untrained encoder gave a scene's keypoints nearly one vector
  embed_norm: true
  # the encoder layers' layer norms before each sublayer (pre-norm); false: after each residual
  # sum, as in the thesis' Fig. 2.2 (session 16: -1.0 / +0.5 at seed 0, not taken)
  norm_first: true
  # learnt index embeddings for this many keypoint indices (0: none, permutation-equivariant);
  # the keypoint-order ablation of docs/results.md ("Keypoint order"), for body-order files
  positions: 0
# the model's reading of the input signals, over `features`: the PSD on a log scale (its
# min-max range over the training part otherwise leaves 99 % of the values in the lowest 6 %)
features:
  log_psd: true
batch_size: 16         # episodes
eval_batch_size: 64
group_by_episode: false
# each keypoint left out of a training scene with this probability (its pairs leave the loss, at
# least 3 stay; a fresh draw every batch): the same arms in other company (augment.remove)
remove: 0.2
# turned and mirrored copies of every training episode, as the LSTM models have had since the
# second pass (an epoch as long as before): with the embedding at every step (session 9) the
# transformer fits its training scenes better than its validation scenes, and the copies give it
# the same arms at other angles (session 12: docs/results.md, "The transformer's head and its
# training scenes")
copies: 3
lr: 1.0e-3
weight_decay: 1.0e-4
scheduler: cosine
warmup_epochs: 5       # epochs of linear learning-rate warm-up before the cosine (was 2: one seed in ten sat on a plateau until early stopping ended it; docs/results.md, Table 5.3)
pos_weight: null       # BCE weight of the link-present class: null, a number, or auto (neg/pos of train)
threshold: 0.5
output_bias: prior     # initial bias of the link logit: null, a number, or prior (log-odds of the training share of links)
