# @package _global_
# Thesis Table 5.1: the five models on seen topologies (test structures also in training),
# fixed and dynamic link lengths, 10 seeds each:
#
#   python train.py -m experiment=table_5_1                 # the thesis' 10 seeds
#   python train.py -m experiment=table_5_1 seed='range(3)' # fewer; any key can be overridden
#
# One table cell is one (model, kinematics); `make report` aggregates its seeds.
defaults:
  - override /data: seen

hydra:
  sweeper:
    params:
      model: lstm_baseline,lstm_jerk,lstm_freq_jerk,lstm_context,transformer
      kinematics: fixed,dynamic
      seed: range(10)
