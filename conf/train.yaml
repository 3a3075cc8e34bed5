# python train.py model=<name> data=<seen|unseen|multi> kinematics=<fixed|dynamic> seed=<int>
defaults:
  - _self_
  - data: unseen
  - kinematics: fixed
  - model: transformer
  - trainer: default
  - callbacks: default
  - logger: csv
  - paths: default
  # a thesis table or another bundle of overrides (conf/experiment/*.yaml, `# @package _global_`)
  - optional experiment: null

task_name: train
seed: 0
# torch intra-op CPU threads; the small LSTMs gain little from more threads and lose badly when
# the cores are shared (null: torch's default, one per core)
threads: 1
# continue from <run dir>/checkpoints/last.ckpt (same command line, same run dir)
resume: false

# per-keypoint input signals (structure_learning.features.FeatureConfig)
features:
  nperseg: 58        # Welch segment length: 58 -> 30 frequency bins
  noverlap: null     # half a segment
  fs: 1.0
  jerk_order: 1      # numpy.gradient applied once, as in the thesis
  log_psd: false
  # the LSTMs read every stride-th frame of xy and jerk (T = 200 -> 50 steps); jerk and PSD
  # are computed from every frame first. 4x cheaper, and the LSTMs learn much sooner
  # (lstm_freq_jerk, unseen, 30 quick epochs: test F1 0.56 at stride 4 against 0.00 after
  # 8 epochs at stride 1); features.stride=1 gives the thesis' full-rate input
  stride: 4
  scaling: signal    # signal (each keypoint coordinate) | episode (keeps the geometry)
  cache: memory      # memory | file (an .npz next to the dataset) | none

loader:
  num_workers: 0
  pin_memory: false

# histogram bins of mean link length for the miss-rate table in metrics.json
miss_rate_bins: 5

hydra:
  job:
    config:
      override_dirname:
        exclude_keys: [resume, threads, loader.num_workers, hydra.launcher.n_jobs, paths.data_dir, paths.log_dir, paths.sweep_dir]
  # run dirs depend only on the command line, so `resume=true` finds the run again
  run:
    dir: ${paths.log_dir}/runs/${sl_dirname:${hydra.job.override_dirname}}
  sweep:
    dir: ${paths.sweep_dir}
    subdir: ${sl_dirname:${hydra.job.override_dirname}}
