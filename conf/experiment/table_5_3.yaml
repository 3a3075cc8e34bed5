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

# Two-arm scenes start the transformer's head at scale 5 (the recipe's 10 elsewhere): there the
# start at s = 10, every pair near logit s + b, lasted 30 epochs and ended 9 points lower
# (fixed seed 0: 69.86 against 78.56; docs/results.md, "The transformer's embedding")
model:
  net:
    head_scale: 5.0

hydra:
  sweeper:
    params:
      kinematics: fixed,dynamic
      seed: range(10)
