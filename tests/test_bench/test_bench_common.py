"""bench.common: the fastest of repeated runs, growth exponents, pooled F1 and the test part of
a dataset file, as the bench scripts use them."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench import common
from structure_learning.data.synthetic import write_synthetic_datasets
from structure_learning.metrics import precision_recall_f1


def test_fastest_keeps_the_fastest_run_and_stops_at_its_budget():
    ticks = itertools.count()
    clock = lambda: float(next(ticks))  # noqa: E731  every call one second later
    calls = []
    seconds, out = common.fastest(lambda: calls.append(1) or len(calls), 5, clock, warmup=2)
    assert (seconds, out, len(calls)) == (1.0, 7, 7)  # two off the clock, then five
    calls.clear()
    seconds, out = common.fastest(lambda: calls.append(1) or len(calls), 10, clock, budget_s=3)
    assert (seconds, len(calls)) == (1.0, 3)
    assert common.fastest(lambda: 0, 0, clock)[1] == 0  # one run always


def test_growth_exponent_reads_the_power_of_k():
    ks = [10, 20, 40, 80]
    assert common.growth_exponent(ks, [3e-4 * k**2 for k in ks]) == pytest.approx(2.0)
    assert np.isnan(common.growth_exponent([50], [1.0]))


def test_pooled_scores_count_each_pair_of_every_scene_once():
    a = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    p = np.array([[0, 0.9, 0.6], [0.9, 0, 0.2], [0.6, 0.2, 0]])  # one false, one missed link
    b = np.array([[0, 1], [1, 0]])
    s = common.pooled_scores([p, b.astype(float)], [a, b])
    assert (s["tp"], s["fp"], s["fn"]) == (2, 1, 1)
    labels = np.array([1, 0, 1, 1], bool)
    assert s == precision_recall_f1(np.array([1, 1, 0, 1], bool), labels)
    assert common.pooled_scores([], [])["f1"] == 0.0


def test_test_parts_drop_padding_and_noise_is_seeded_per_episode(tmp_path):
    path = write_synthetic_datasets(tmp_path, n_per_family=2, t=40)["multi_fixed"]
    scenes = common.read_test_part(path, "unseen")
    every = [s.episode for s in common.read_test_part(path, "unseen", n=len(scenes) + 5)]
    assert scenes and [s.episode for s in scenes] == every
    s = scenes[0]
    k = len(s.adjacency)
    assert s.keypoints.shape[1:] == (k, 2) and np.isfinite(s.keypoints).all()
    assert (s.links >= 0).all() and (s.links < k).all()
    assert [s.episode for s in common.read_test_part(path, "unseen", n=1)] == every[:1]
    assert set(common.all_test_parts(path)) == {"seen", "unseen", "tiny"}
    held_out = [s.episode for s in common.read_test_part(path, "all")]
    assert held_out == list(range(len(held_out))) and len(held_out) > len(every)
    assert common.noisy(s, 0.0) is s.keypoints
    a, b = common.noisy(s, 0.01, seed=3), common.noisy(s, 0.01, seed=3)
    assert np.array_equal(a, b) and not np.array_equal(a, s.keypoints)
    assert not np.array_equal(common.noisy(scenes[1], 0.01, seed=3)[:, :1], a[:, :1])
    with pytest.raises(common.INPUT_ERRORS, match="split 'nope' does not exist"):
        common.read_test_part(path, "nope")
    with pytest.raises(common.INPUT_ERRORS):
        common.read_test_part(tmp_path / "missing.h5")


def test_usage_errors_are_one_line_and_exit_2(capsys):
    ap = common.parser("bench.example", "What it measures.\n\nMore.")
    ap.add_argument("--k", type=int)
    with pytest.raises(SystemExit) as exit_:
        ap.parse_args(["--k", "x"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bench.example: error:")
    assert ap.fail("no such file") == 2
    assert capsys.readouterr().err == "bench.example: no such file\n"
    assert ap.description == "What it measures."


def test_bench_files_lift_keeps_a_planar_scenes_distances_out_of_its_plane(tmp_path):
    from bench.files import lifted

    path = write_synthetic_datasets(tmp_path, n_per_family=2, t=40)["multi_fixed"]
    s = common.read_test_part(path, "unseen", n=1)[0]
    up = lifted(s, seed=0)
    assert up.keypoints.shape == s.keypoints.shape[:2] + (3,)
    assert np.ptp(up.keypoints[..., 2]) > 0  # turned out of the plane z = 0

    def dist(x):
        return np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)

    assert np.allclose(dist(up.keypoints), dist(s.keypoints))
    assert np.array_equal(lifted(s, seed=0).keypoints, up.keypoints)
    assert lifted(up, seed=1) is up  # 3-D already
