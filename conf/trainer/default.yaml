_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
max_epochs: 60
max_steps: -1
min_epochs: 1
gradient_clip_val: 1.0
deterministic: true
log_every_n_steps: 10
check_val_every_n_epoch: 1
fast_dev_run: false
limit_train_batches: null
limit_val_batches: null
num_sanity_val_steps: 0
# null: Lightning's progress bar on a terminal, else one line per epoch (training.EpochLine)
enable_progress_bar: null
enable_model_summary: false
