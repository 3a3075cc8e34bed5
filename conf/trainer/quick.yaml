# A short honest CPU run, about a minute or two per model on a free 2-core machine: up to 20
# epochs of at most 50 training batches each (reshuffled every epoch), the full validation
# split every epoch (early stopping as in callbacks/), the full test split once with the best
# checkpoint.
defaults:
  - default

max_epochs: 20
limit_train_batches: 50
log_every_n_steps: 5
