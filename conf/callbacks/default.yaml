# checkpoint and stop on validation F1 of the link-present class; val_f1_ap is val_f1 plus
# 0.001 x val_ap, so that ties (e.g. F1 = 0 while every probability is still below 0.5) go
# to the epoch with the better ranking
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: val_f1_ap
  mode: max
  save_top_k: 1
  save_last: true
  auto_insert_metric_name: false
  enable_version_counter: false
# patience as long as the default profile's 60 epochs: early stopping no longer ends a run
# before its budget is spent (with 20, runs that sat on a plateau for 20 epochs were ended
# before they left it: docs/results.md, "Early stopping ended runs on a plateau"); the best
# validation epoch is still the one tested, and longer runs still stop after 60 idle epochs
early_stopping:
  _target_: lightning.pytorch.callbacks.EarlyStopping
  monitor: val_f1_ap
  mode: max
  patience: 60
  min_delta: 0.0
