"""expected_calibration_error and reliability_bins against a hand-computed case."""

from __future__ import annotations

import numpy as np
import pytest

from structure_learning.metrics import expected_calibration_error, reliability_bins


def test_hand_computed_case():
    # 4 bins of width 0.25. bin 0: p 0.1, 0.2 (labels 0, 0): mean 0.15, positives 0;
    # bin 1: empty; bin 2: p 0.5, 0.6, 0.7 (1, 0, 1): mean 0.6, positives 2/3;
    # bin 3: p 0.9, 1.0 (1, 1) with 1.0 in the last bin: mean 0.95, positives 1.
    p = [0.1, 0.2, 0.5, 0.6, 0.7, 0.9, 1.0]
    y = [0, 0, 1, 0, 1, 1, 1]
    ece, bins = expected_calibration_error(p, y, bins=4, return_bins=True)
    expected = (2 * 0.15 + 3 * abs(0.6 - 2 / 3) + 2 * 0.05) / 7
    assert ece == pytest.approx(expected)
    assert [b["count"] for b in bins] == [2, 0, 3, 2]
    assert bins[1]["mean_prob"] is None and bins[1]["frac_pos"] is None
    assert bins[2]["mean_prob"] == pytest.approx(0.6)
    assert bins[2]["frac_pos"] == pytest.approx(2 / 3)
    assert (bins[3]["lo"], bins[3]["hi"]) == (0.75, 1.0)
    assert expected_calibration_error(p, y, bins=4) == pytest.approx(expected)


def test_edges_go_to_the_upper_bin_and_shapes_flatten():
    bins = reliability_bins(np.array([[0.0, 0.5], [0.4999, 1.0]]), np.array([[0, 1], [0, 1]]), 2)
    assert [b["count"] for b in bins] == [2, 2]


def test_calibrated_and_confidently_wrong():
    rng = np.random.default_rng(0)
    p = rng.random(200_000)
    y = rng.random(p.size) < p  # labels drawn at their probability: calibrated
    assert expected_calibration_error(p, y) < 0.01
    assert expected_calibration_error(np.ones(10), np.zeros(10)) == pytest.approx(1.0)
    assert expected_calibration_error([], []) == 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="labels"):
        expected_calibration_error([0.1, 0.2], [1])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        expected_calibration_error([1.5], [1])
    with pytest.raises(ValueError, match="bins"):
        reliability_bins([0.5], [1], bins=0)
