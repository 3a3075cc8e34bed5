# @package _global_
# physics baseline, no training: a pair is linked when the coefficient of variation of its
# distance over time is below cv_threshold (structure_learning/models/rigidity.py)
model:
  name: rigidity
  cv_threshold: fit      # fit: the F1-best cut over the train and validation parts; or a number
  threshold: 0.5         # link probability threshold (0.5 is exactly cv = cv_threshold)
