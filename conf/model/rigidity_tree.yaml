# @package _global_
# physics baseline, no training: rigidity, then a minimum spanning tree over the distance cv
# per connected object (n - 1 links per object)
model:
  name: rigidity_tree
  cv_threshold: fit
  threshold: 0.5
