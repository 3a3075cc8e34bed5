"""The free-base option: the base keypoint j0 moves on a path of its own, links stay rigid, the
tip still tracks its path, the file is reproducible and says how it was made."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from helpers.arms import file_hash, make

from arms.dataset import regenerate
from arms.families import LINK_TYPES
from arms.schema import read_episodes

# permute=false: keypoints stay in blueprint order, so j0 of an arm is its first keypoint
BASE = ["episodes_per_structure=1", "T=40", "permute=false"]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, object]:
    root = tmp_path_factory.mktemp("free_base")
    return {
        name: make(root / f"{name}.h5", *BASE, f"dataset={ds}", f"free_base={free}")
        for name, ds, free in [
            ("free", "fixed", "true"),
            ("anchored", "fixed", "false"),
            ("multi_free", "multi_fixed", "true"),
        ]
    }


def _bases(ep, i):
    """Per object: (j0 trajectory [T, 2], reach) of episode i of a file made with permute=false."""
    obj = ep["object_id"][i]
    links = ep["links"][i]
    arm = ep["link_type"][i] == LINK_TYPES.index("arm")
    out = []
    for o in np.unique(obj[obj >= 0]):
        j0 = int(np.flatnonzero(obj == o)[0])
        spine = arm & (obj[links[:, 0]] == o)
        reach = float(ep["link_length"][i][0, spine].sum())
        out.append((ep["keypoints"][i][:, j0].astype(np.float64), reach))
    return out


@pytest.mark.parametrize("name", ["free", "multi_free"])
def test_free_base_moves_j0_by_its_amplitude(files, name):
    ep = read_episodes(files[name])
    for i in range(len(ep)):
        for j0, reach in _bases(ep, i):
            away = np.linalg.norm(j0 - j0[0], axis=1)
            # the base path is scaled to reach exactly base_motion.amplitude (0.3) of the reach
            np.testing.assert_allclose(away.max(), 0.3 * reach, rtol=1e-4)
            assert j0.std(axis=0).sum() > 0.02 * reach, (i, j0.std(axis=0))


def test_anchored_base_stays_put(files):
    ep = read_episodes(files["anchored"])
    for i in range(len(ep)):
        for j0, _ in _bases(ep, i):
            assert np.ptp(j0, axis=0).max() == 0.0


def test_free_base_keeps_links_rigid_and_checks(files):
    for name in ("free", "multi_free"):
        ep = read_episodes(files[name])
        for i in range(len(ep)):
            links = ep["links"][i]
            links = links[links[:, 0] >= 0]
            p = ep["keypoints"][i].astype(np.float64)
            ll = np.linalg.norm(p[:, links[:, 0]] - p[:, links[:, 1]], axis=-1)
            assert ((ll.max(0) - ll.min(0)) / ll.mean(0)).max() < 1e-5, (name, i)
            assert max(r for _, r in _bases(ep, i)) * 0.02 >= ep["ik_error"][i]
        assert np.all(ep["loop_residual"] < 1e-9) and np.all(ep["joint_range_min"] >= 0.3)


def test_free_base_is_the_same_arm_moved(files):
    """Same seed: same structures and graphs, and (one arm) the same first frame."""
    free, anchored = read_episodes(files["free"]), read_episodes(files["anchored"])
    np.testing.assert_array_equal(free["adjacency"], anchored["adjacency"])
    np.testing.assert_array_equal(free["substructure"], anchored["substructure"])
    np.testing.assert_array_equal(free["keypoints"][:, 0], anchored["keypoints"][:, 0])
    assert not np.array_equal(free["keypoints"], anchored["keypoints"])


def test_free_base_is_reproducible_and_recorded(files, tmp_path):
    again = make(tmp_path / "again.h5", *BASE, "dataset=multi_fixed", "free_base=true")
    assert file_hash(again) == file_hash(files["multi_free"])
    assert file_hash(files["free"]) != file_hash(files["anchored"])
    ep = read_episodes(files["multi_free"])
    r = regenerate(files["multi_free"], 3)
    k = int(ep["n_keypoints"][3])
    np.testing.assert_array_equal(r.keypoints.astype(np.float32), ep["keypoints"][3][:, :k])
    cfg = yaml.safe_load(str(ep.attrs["config"]))
    assert cfg["free_base"] is True and cfg["base_motion"] == {"amplitude": 0.3, "yaw": 0.5}
    cfg = yaml.safe_load(str(read_episodes(files["anchored"]).attrs["config"]))
    assert cfg["free_base"] is False
