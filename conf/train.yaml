# python train.py model=<name> data=<seen|unseen|multi> kinematics=<fixed|dynamic> seed=<int>
defaults:
  - _self_
  # the per-keypoint input signals: structure_learning.features.FeatureConfig, their one
  # definition (structure_learning/training/configs.py); a model reads them its own way
  # through model.features (e.g. the transformer's log PSD)
  - features: default
  - data: unseen
  - kinematics: fixed
  # before the model: a model's config names its trainer profile (`override /trainer`)
  - trainer: default
  - model: transformer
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
# a folder of run records (make sweep: docs/results/records): each finished run leaves its
# resolved config and metrics.json in <records>/<data>-<kinematics>-<model>-<config id>/seed<n>,
# and a run whose record exists there is skipped, so a sweep resumes where it stopped
records: null
# evaluate a trained checkpoint instead of training: the test part of data= is scored with its
# weights (e.g. under corrupt.noise=0.02, or data.file=scaling.h5 data.split=all)
checkpoint: null
# start training from a packaged model file's weights (fine-tuning, docs/own_data.md), e.g.
# init=structure_learning/pretrained/relational.pt; its model and model.net must be the run's
init: null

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
  # turned and mirrored copies of every training episode, made once at load time (the feature
  # models too); a model's config sets its own (conf/model/*.yaml)
  copies: 0
  # a fresh camera view per training episode and batch (keys as corrupt.camera), before the
  # noise: the model trains on images [.., 2]; val and test stay as corrupt leaves them
  camera:
    enabled: false
    tilt: [0, 0]
    azimuth: [0, 360]
    perspective: [0, 0]
    roll: [0, 360]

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

      ${help_groups:features,data,kinematics,trainer,model,callbacks,logger,paths,experiment}

      == Config ==
      Override anything in the config (foo.bar=value)

      $CONFIG

      ${hydra.help.footer}
  job:
    config:
      override_dirname:
        exclude_keys: [resume, records, threads, loader.num_workers, hydra.launcher.n_jobs, paths.data_dir, paths.log_dir, paths.sweep_dir]
  # run dirs depend only on the command line, so `resume=true` finds the run again
  run:
    dir: ${paths.log_dir}/runs/${sl_dirname:${hydra.job.override_dirname}}
  sweep:
    dir: ${paths.sweep_dir}
    subdir: ${sl_dirname:${hydra.job.override_dirname}}
