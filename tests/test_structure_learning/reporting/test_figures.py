"""The report's figures: PNGs for every setting, embedded in results.md, numbers that add up."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from helpers.runs import fake_predictions, write_run

from structure_learning.reporting import report
from structure_learning.reporting.figures import (
    missed_by_length_figure,
    pair_psd_rmse,
    pick_episodes,
)

PNG = b"\x89PNG"


def test_report_draws_every_figure_and_embeds_it(tmp_path: Path):
    runs = tmp_path / "runs"
    for model in ("transformer", "lstm_freq_jerk"):
        for seed in range(2):
            write_run(runs, model=model, seed=seed)
    write_run(runs, model="transformer", data="multi", fp_rate=0.01)
    doc = report.build_report([runs], tmp_path / "out", n_samples=3)

    figures = doc["figures"]
    assert set(figures) == {"unseen/fixed", "multi/fixed"}
    for kind in ("samples", "psd_rmse", "missed_by_length", "val_f1"):
        png = tmp_path / "out" / figures["unseen/fixed"][kind]
        assert png.read_bytes()[:4] == PNG
        assert (
            f"]({figures['unseen/fixed'][kind]})" in (tmp_path / "out" / "results.md").read_text()
        )
    numbers = figures["unseen/fixed"]["missed_by_length_numbers"]
    assert set(numbers) == {"edges", "transformer", "lstm_freq_jerk"}


def test_missed_links_match_probabilities(tmp_path: Path):
    paths = [tmp_path / "p3.h5", tmp_path / "p4.h5"]
    for seed, path in zip((3, 4), paths):
        fake_predictions(path, seed=seed)
    expected = []
    for path in paths:
        with h5py.File(path) as f:
            links, probs = f["links"][()], f["probs"][()]
        n, e = np.nonzero(links[..., 0] >= 0)
        expected.append((probs[n, links[n, e, 0], links[n, e, 1]] < 0.5).mean())
    result = missed_by_length_figure([("m", paths)], tmp_path / "f.png", "t", n_bins=1)
    assert result is not None
    assert result[1]["m"]["miss_rate"][0] == pytest.approx(np.mean(expected))
    assert result[1]["m"]["n_links"][0] == 2 * len(n)


def test_psd_rmse_is_zero_for_identical_keypoints():
    rng = np.random.default_rng(0)
    kp = np.repeat(rng.normal(size=(1, 64, 1, 2)), 3, axis=2)  # three copies of one keypoint
    kp[0, :, 2] += rng.normal(size=(64, 2))  # the third one moves differently
    adj = np.zeros((1, 3, 3), np.uint8)
    adj[0, 0, 1] = adj[0, 1, 0] = 1
    rmse, linked = pair_psd_rmse(kp, adj, np.array([3]))
    assert rmse.shape == (3, 2) and linked.tolist() == [1, 0, 0]
    assert np.allclose(rmse[0], 0) and (rmse[1:] > 0).all()


def test_pick_episodes_prefers_different_structures():
    lists = [np.array([1, 2, 3, 4, 5]), np.array([5, 4, 3, 2, 1, 9])]
    kinds = {1: ("a", "x"), 2: ("a", "x"), 3: ("a", "y"), 4: ("b", "x"), 5: ("b", "x")}
    assert pick_episodes(lists, kinds, 2) == [1, 4]
    assert pick_episodes(lists, kinds, 3) == [1, 3, 4]
    assert pick_episodes(lists, kinds, 9) == [1, 2, 3, 4, 5]
    assert pick_episodes([np.array([1]), np.array([2])], {}, 2) == []


def test_report_survives_a_broken_predictions_file(tmp_path: Path):
    write_run(tmp_path / "runs", seed=0)
    broken = write_run(tmp_path / "runs", model="lstm_jerk", seed=0)
    (broken / "predictions.h5").write_bytes(b"not hdf5")  # e.g. a run still writing it
    doc = report.build_report([tmp_path / "runs"], tmp_path / "out")
    assert any("left out" in w for w in doc["warnings"])
    assert len(doc["tables"]["table_5_2"]["cells"]) == 2
    assert "val_f1" in doc["figures"]["unseen/fixed"]
