"""Scenes of three and four arms (size-generalisation test sets) and the long-chain setting."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.arms import arms_config, make

from arms.dataset import regenerate
from arms.episodes import GAP, _placements
from arms.schema import read_episodes


@pytest.mark.parametrize("n_objects", [2, 3, 4])
def test_placements_keep_every_pair_of_workspaces_apart(n_objects):
    rng = np.random.default_rng(0)
    for _ in range(200):
        reaches = rng.uniform(0.6, 2.0, size=n_objects)
        xy = _placements(rng, list(reaches))[:, :2]
        d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        need = reaches[:, None] + reaches[None] + GAP
        off = ~np.eye(n_objects, dtype=bool)
        assert np.all(d[off] >= need[off] - 1e-12)


def test_scene_settings_default_to_small_evaluation_sets():
    for name, n in (("multi3_fixed", 3), ("multi4_fixed", 4)):
        cfg = arms_config(f"dataset={name}")
        assert cfg.dataset.n_objects == n and cfg.dataset.kinematics == "fixed"
        assert cfg.episodes_per_structure == 25 and len(cfg.dataset.families) == 8
    assert arms_config(f"dataset={name}", "episodes_per_structure=3").episodes_per_structure == 3
    assert arms_config("dataset=fixed").episodes_per_structure == 125


def test_three_arm_scenes_have_three_objects_and_no_link_across(tmp_path):
    path = make(tmp_path / "m3.h5", "dataset=multi3_fixed", "episodes_per_structure=1", "T=24")
    ep = read_episodes(path)
    assert len(ep) == 8 and ep["keypoints"].shape[2] <= 33
    for i in range(len(ep)):
        k = int(ep["n_keypoints"][i])
        obj = ep["object_id"][i][:k]
        assert sorted(np.unique(obj)) == [0, 1, 2]
        a = ep["adjacency"][i][:k, :k]
        assert not a[obj[:, None] != obj[None, :]].any()  # block-diagonal by object
        assert all(a[np.ix_(obj == o, obj == o)].any() for o in range(3))
        arms = str(ep["substructure"][i]).split("+")
        assert len(arms) == 3 and arms[0].split("/")[0] == ep["structure"][i]
    test = ep.splits["unseen"]["test"]
    assert len(test) and set(ep["n_links"][test]) == {5}
    assert all(s.count("parallel5/") == 3 for s in ep["substructure"][test])
    r = regenerate(path, 5)
    k = len(r.object_id)
    np.testing.assert_array_equal(r.adjacency, ep["adjacency"][5][:k, :k])
    np.testing.assert_array_equal(r.keypoints.astype(np.float32), ep["keypoints"][5][:, :k])


def test_long_chains_generate(tmp_path):
    ep = read_episodes(
        make(tmp_path / "s.h5", "dataset=scaling", "episodes_per_structure=1", "T=24")
    )
    assert sorted(ep["n_links"]) == list(range(6, 13)) and "unseen" not in ep.splits
    assert np.all(ep["joint_range_min"] >= 0.3)
