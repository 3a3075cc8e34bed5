# thesis Table 5.1 row 2: x-y and jerk of the pair -> stacked LSTM -> dense -> link logit
name: lstm_jerk
net:
  hidden: 32
  layers: 1
  dense: 32
  dense_layers: 1
  dropout: 0.0
batch_size: 256        # pairs
eval_batch_size: 1024
# turned and mirrored copies of every training episode (a new draw of the training part each
# epoch, an epoch as long as before): docs/results.md, "Reproducing the thesis"
copies: 3
group_by_episode: false
lr: 3.0e-3
weight_decay: 1.0e-4
scheduler: cosine      # cosine | plateau | none
warmup_epochs: 0
pos_weight: null       # BCE weight of the link-present class: null, a number, or auto (neg/pos of train)
threshold: 0.5
output_bias: prior     # initial bias of the link logit: null, a number, or prior (log-odds of the training share of links)
