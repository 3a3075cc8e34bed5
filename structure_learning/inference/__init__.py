"""Inference without Lightning: a user's keypoint file (`readers`) -> clean keypoints and a
model (`predictor`, `packaged`) -> link probabilities (`api.infer_structure`, the
`structure-learning` console script in `cli`, many files in `files`, a picture in `plot`)."""
