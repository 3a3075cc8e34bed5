# thesis 4.2.1.3: the lstm_freq_jerk pair branches + shared-weight LSTM branches over the
# other keypoints (padded to K_max, masked), flattened -> dense -> neighbour representation
name: lstm_context
net:
  k_max: null          # neighbour slots: null takes the dataset's K_max
  hidden: 32
  layers: 1
  context_hidden: 16
  context_layers: 1
  context_dense: 32
  dense: 32
  dense_layers: 2
  dropout: 0.0
  shuffle_slots: true  # training puts the neighbours in random slots, so every slot learns
  # each pair's neighbours in slots nearest first (summed mean distance to its two ends), its 4
  # nearest only: a slot says where a neighbour sits against the pair, whatever order the
  # keypoints come in (session 14; docs/results.md, "Neighbours nearest first").
  # slot_order=index nearest=0 is the reading before (slots in keypoint order, shuffled in training)
  slot_order: nearest  # index | nearest
  nearest: 4           # with slot_order=nearest: the neighbours that fill slots (0: all)
  count_norm: true     # scale the slots by (K_max - 2) / neighbours: the input does not grow with the object
  # the slotted neighbours' x-y and jerk measured from the target pair's midpoint in every frame
  # (session 15; docs/results.md, "Neighbours seen from the pair"); scene: the episode's frame,
  # one embedding per keypoint (the reading before). pair needs nearest > 0
  context_frame: pair  # scene | pair
batch_size: 256
eval_batch_size: 1024
# turned and mirrored copies of every training episode (a new draw of the training part each
# epoch, an epoch as long as before): docs/results.md, "Reproducing the thesis"
copies: 3
# batches of pairs from a few episodes, so each batch embeds few contexts
group_by_episode: true
lr: 3.0e-3
weight_decay: 1.0e-4
scheduler: cosine
warmup_epochs: 0
pos_weight: null       # BCE weight of the link-present class: null, a number, or auto (neg/pos of train)
threshold: 0.5
output_bias: prior     # initial bias of the link logit: null, a number, or prior (log-odds of the training share of links)
