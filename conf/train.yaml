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
# evaluate a trained checkpoint instead of training: the test part of data= is scored with its
# weights (e.g. under corrupt.noise=0.02, or data.file=scaling.h5 data.split=all)
checkpoint: null

# data options (structure_learning/data/corruption.py, data/augment.py). `corrupt` changes the keypoints of the listed
# parts once, at load time; `augment` draws fresh noise and missing keypoints for every training
# batch of the models that read raw keypoints (relational). Keypoints may be 2-D or 3-D (spatial
# files); noise, rotations and link lengths follow their dimension.
corrupt:
  noise: 0.0        # Gaussian sigma as a fraction of the episode's mean link length
  missing: 0.0      # probability that a keypoint is missing (NaN) in a frame
  drop_frames: 0.0  # probability that a whole frame is missing
  n_frames: null    # resample every episode of the file to this many frames (T)
  similarity: false # random rotation (3-D for x-y-z), scale (0.5x..2x) and translation of each scene
  # a camera per listed episode (arms.camera.sample_view, from [seed, episode]), looking at the
  # middle of the scene: the keypoints become its image [.., 2] (planar scenes are the plane
  # z = 0; spatial ones are projected in 3-D; a 3-D file's other episodes keep their x-y)
  camera:
    enabled: false
    tilt: [0, 0]          # degrees between image plane and plane of motion, uniform
    azimuth: [0, 360]     # degrees, direction in the plane of the axis the camera tilts about
    perspective: [0, 0]   # object extent / camera distance, uniform; 0 = orthographic
    roll: [0, 360]        # degrees, turn of the image (with any azimuth: a turn of the scene)
  parts: [test]     # which of train, val, test
  seed: 0           # the same corruption for every training seed
augment:
  noise: 0.0        # per episode, sigma uniform in [0, noise] x mean link length
  missing: 0.0      # per episode, missing rate uniform in [0, missing]
  similarity: false
  remove: 0.0       # each keypoint taken out of the scene with this probability (>= 3 stay)
  merge: 0.0        # probability that the next scene of the batch is set down beside one
                    # (the transformer too: moved beside it in its x-y features)
  # a fresh camera view per training episode and batch (keys as corrupt.camera), before the
  # noise: the model trains on images [.., 2]; val and test stay as corrupt leaves them
  camera:
    enabled: false
    tilt: [0, 0]
    azimuth: [0, 360]
    perspective: [0, 0]
    roll: [0, 360]

# per-keypoint input signals (structure_learning.features.FeatureConfig; its dataclass defaults
# are the first, literal reading: per-signal scaling to [0, 1], stride 4)
features:
  nperseg: 58        # Welch segment length: 58 -> 30 frequency bins
  noverlap: null     # half a segment
  fs: 1.0
  jerk_order: 1      # numpy.gradient applied once, as in the thesis
  log_psd: false
  # the LSTMs read every stride-th frame of xy and jerk (T = 200 -> 25 steps); jerk and PSD
  # are computed from every frame first. Cheaper, and the LSTMs learn sooner (docs/results.md,
  # "Reproducing the thesis"); features.stride=1 gives the thesis' full-rate input
  stride: 8
  # dataset: one min-max range of each signal over all training keypoints, frames and both
  # coordinates (fitted on the training part, kept in fitted_ranges and in checkpoints), so a
  # pair's distance keeps its metric scale: a link is as long in a 5-link arm as in a 3-link
  # one. episode: one range per episode (keeps the geometry, not the scale). signal: each
  # keypoint coordinate on its own (bends every link: the pair models learnt next to nothing)
  scaling: dataset   # dataset | episode | signal | none
  range: [-1.0, 1.0] # (min, max) of the scaled signals, thesis eq. 3.2: centred on zero
  fitted_ranges: null  # scaling=dataset: {xy, jerk, psd: [min, max]}; null: fit on train
  cache: memory      # memory | file (an .npz next to the dataset) | none

loader:
  num_workers: 0
  pin_memory: false

# histogram bins of mean link length for the miss-rate table in metrics.json
miss_rate_bins: 5

hydra:
  # --help lists this app's config groups only (conf/ holds the generator's too)
  help:
    app_name: train.py
    template: |-
      ${hydra.help.header}
      == Configuration groups ==
      Compose your configuration from those groups (group=option)

      ${help_groups:data,kinematics,model,trainer,callbacks,logger,paths,experiment}

      == Config ==
      Override anything in the config (foo.bar=value)

      $CONFIG

      ${hydra.help.footer}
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
