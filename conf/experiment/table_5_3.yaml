# @package _global_
# Thesis Table 5.3: the transformer on scenes of two arms (trained on pairs of 3- and 4-link
# arms, tested on pairs of 5-link arms), fixed and dynamic link lengths, 10 seeds each:
#
#   python train.py -m experiment=table_5_3 seed='range(10)'
#
# The report adds the inter-structure false-positive rate (false links between the two arms
# over all false links) to this table.
defaults:
  - override /data: multi
  - override /model: transformer

hydra:
  sweeper:
    params:
      kinematics: fixed,dynamic
      seed: range(10)
