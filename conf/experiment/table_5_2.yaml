# @package _global_
# Thesis Table 5.2: the five models on unseen topologies (trained on the 3- and 4-link
# structures, tested on the 5-link one), fixed and dynamic link lengths, 10 seeds each:
#
#   python train.py -m experiment=table_5_2 seed='range(10)'
#
# One table cell is one (model, kinematics); `make report` aggregates its seeds.
defaults:
  - override /data: unseen

hydra:
  sweeper:
    params:
      model: lstm_baseline,lstm_jerk,lstm_freq_jerk,lstm_context,transformer
      kinematics: fixed,dynamic
      seed: range(10)
