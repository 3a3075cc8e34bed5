"""`runs.read_predictions`: the one reader of predictions.h5 (the report's figures use it)."""

from __future__ import annotations

import numpy as np

from structure_learning.training.runs import read_predictions, write_predictions


def test_read_predictions_gives_the_rows_asked_in_their_order(tmp_path):
    path = tmp_path / "predictions.h5"
    keypoints = np.arange(4 * 3 * 2 * 2, dtype=np.float32).reshape(4, 3, 2, 2)
    structure = np.array(["a", "b", "c", "d"], dtype=object)
    write_predictions(path, {"keypoints": keypoints, "structure": structure}, {"threshold": 0.4})

    every = read_predictions(path, ("keypoints", "structure"))
    assert np.array_equal(every["keypoints"], keypoints)
    assert every["structure"].tolist() == ["a", "b", "c", "d"]  # decoded, not bytes
    assert every["threshold"] == np.float64(0.4) and every["dataset"] == ""

    some = read_predictions(path, ("keypoints", "structure"), rows=[3, 0, 3])
    assert np.array_equal(some["keypoints"], keypoints[[3, 0, 3]])
    assert some["structure"].tolist() == ["d", "a", "d"]
    assert read_predictions(path, ("keypoints",), rows=[])["keypoints"].shape == (0, 3, 2, 2)
