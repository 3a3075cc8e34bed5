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
early_stopping:
  _target_: lightning.pytorch.callbacks.EarlyStopping
  monitor: val_f1_ap
  mode: max
  patience: 20
  min_delta: 0.0
