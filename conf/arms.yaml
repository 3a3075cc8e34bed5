# The dataset generator: python -m arms dataset=<fixed|dynamic|multi_fixed|multi_dynamic|
#   multi3_fixed|multi4_fixed|scaling|stiff|spatial_fixed|spatial_dynamic> ...
# Every key below is a command-line override (e.g. episodes_per_structure=5 T=100 seed=3).
defaults:
  - dataset: fixed
  - camera: world           # or camera=tilted; any key: camera.enabled=true camera.tilt=[30,30]
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

paths:
  data_dir: data            # without out=, the file is <data_dir>/<dataset.name>.h5
out: null
overwrite: false            # replace an existing out file
seed: 0
workers: 0                  # processes; 0 = all cores. Results do not depend on it.
shard: null                 # "I/N": generate only share I (0-based) of N into out
chunk_size: 250             # episodes per task of a worker (and per resumable part)
batch: 100                  # episodes tracked in lockstep; results depend on neither
progress: true

# episodes per family (structure); a dataset config may set its own default, e.g. 25
episodes_per_structure: ${oc.select:dataset.episodes_per_structure,125}
T: 200                      # frames per episode
fps: 50                     # frame rate (Hz)
# sizes (link lengths, brackets, end-effector shapes): 'episode' draws them for every episode;
# 'substructure' once per family and sub-structure (every episode of one shares them)
dimensions: episode
link_length:                # spine link lengths (m), uniform
  min: 0.2
  max: 0.4
# rad; every hinge moves at least this much in an episode (a dataset config may set its own)
min_joint_range: ${oc.select:dataset.min_joint_range,0.3}
# rad; every hinge moves at most this much (null: no limit), for bodies that barely bend
max_joint_range: ${oc.select:dataset.max_joint_range,null}
# factor on the amplitudes of the tip path and the posture signals (arms/motion.py): below 1
# the joints move through smaller angles about the start posture
motion_scale: ${oc.select:dataset.motion_scale,1.0}
max_ik_error: 0.02          # largest tip tracking error, as a fraction of the arm's reach
slide_amplitude: [0.13, 0.18]  # dynamic: link length change, fraction of the longest link
# dynamic: how a sliding link changes its length: sine (the thesis: one periodic sine per link,
# one frequency, phases spread round the circle) | waves (three sines of its own per link)
slide_law: ${oc.select:dataset.slide_law,sine}
# dynamic, slide_law sine: periods of the length change per episode, uniform. [4, 8] (since
# 2026-12-18): above the motion's 0.5-1.5 and inside the Welch PSD's first bins (one bin is
# T / nperseg = 3.4 periods); [1, 2], the files before, share the motion's time scale
# (docs/results.md, "The slides' period")
slide_cycles: [4.0, 8.0]
# how the hinges move: track (inverse kinematics follows a random tip path, the thesis) | joints
# (each free hinge follows one sine of its own: 0.3-0.8 rad times motion_scale, 0.5-2 cycles)
drive: ${oc.select:dataset.drive,track}
permute: true               # shuffle the keypoint order of each episode
start_yaw: null             # rad: every base starts turned this way (null: uniform per arm)
free_base: false            # bases move in the plane (slides x, y and a yaw hinge) on a path
base_motion:                # free_base: how far the base moves from its start, at most
  amplitude: 0.3            # fraction of the arm's reach
  yaw: 0.5                  # rad

hydra:
  # --help lists this app's config groups only (conf/ holds the trainer's too)
  help:
    app_name: python -m arms
    template: |-
      ${hydra.help.header}
      == Configuration groups ==
      Compose your configuration from those groups (group=option)

      ${help_groups:dataset,camera}

      == Config ==
      Override anything in the config (foo.bar=value)

      $CONFIG

      ${hydra.help.footer}
  run:
    dir: .
  sweep:
    dir: multirun/arms/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
