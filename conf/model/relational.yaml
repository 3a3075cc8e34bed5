# beyond the thesis: invariant pair evidence (distance statistics, radial/tangential relative
# velocity, spectra of the distance) -> edge MLP -> edge/node and triangle message passing ->
# one logit per pair (structure_learning/models/relational.py). Reads raw positions.
name: relational
net:
  hidden: 64
  message_layers: 3
  spectral_bands: 8
  distance_scale: pair    # pair (ends' nearest-neighbour distances) | local | scene
  aggregation: gated      # gated (learned gate per edge, summed) | mean
  triangle_neighbours: 6  # third keypoints per pair in the triangle layers (0 = all)
  node_neighbours: 5      # partners each keypoint gathers messages from, nearest first (0 = all)
  spectral_spacing: log   # widths of the spectral bands: log (lowest bins resolved) | linear
  # lags (fractions of T) of the linear-prediction residuals of each pair's length: about 0
  # where one harmonic drives it (a slide), large where several joints mix; [] = none
  prediction_lags: [0.03125, 0.0625, 0.125]
  dropout: 0.0
  # planar input: rectify (a camera may have filmed the plane of motion at a tilt or in
  # perspective: each scene is mapped back onto its plane first, structure_learning/views.py)
  # | plane (the positions are the plane of motion); 3-D input is used as it is
  view: rectify
batch_size: 32         # episodes
eval_batch_size: 64
group_by_episode: false
lr: 3.0e-3
weight_decay: 1.0e-4
scheduler: cosine
warmup_epochs: 1
pos_weight: null
threshold: 0.5
