"""Bodies that barely bend: `motion_scale` and `max_joint_range`, and `dataset=stiff`."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.arms import arms_config, make

from arms.dataset import content_config
from arms.episodes import Settings, Task, generate
from arms.schema import read_episodes
from structure_learning.models.rigidity import distance_cv


def test_motion_scale_shrinks_the_joint_excursions_of_the_same_draw():
    tasks = [Task(i, (("chain6", "tip"),), 50 + i) for i in range(4)]
    wide = generate(tasks, Settings(T=60, min_joint_range=0.0))
    small = generate(tasks, Settings(T=60, min_joint_range=0.0, motion_scale=0.05))
    for w, s in zip(wide, small):
        # the same arm and start posture (the scale changes amplitudes, not draws) ...
        np.testing.assert_allclose(w.link_length[0], s.link_length[0])
        np.testing.assert_allclose(w.keypoints[0], s.keypoints[0], atol=0.02)
        # ... moving through far smaller angles
        assert np.ptp(s.keypoints, axis=0).max() < 0.25 * np.ptp(w.keypoints, axis=0).max()
    st = Settings(T=60, min_joint_range=0.0, motion_scale=0.05, max_joint_range=1e-4,
                  max_attempts=2)  # fmt: skip
    with pytest.raises(RuntimeError, match="max_joint_range"):
        generate(tasks[:1], st)


def test_default_config_keeps_its_content_and_bad_keys_fail(tmp_path):
    d = content_config(arms_config("dataset=fixed"))
    assert "motion_scale" not in d and "max_joint_range" not in d and d["min_joint_range"] == 0.3
    d = content_config(arms_config("dataset=stiff"))
    assert d["motion_scale"] == 0.04 and d["max_joint_range"] == 0.15
    from arms.dataset import UserError, validate

    for bad, message in [
        (["max_joint_range=0.1", "min_joint_range=0.2"], "below min_joint_range"),
        (["motion_scale=0"], "must be positive"),
    ]:
        with pytest.raises(UserError, match=message):
            validate(arms_config("dataset=fixed", *bad))


def test_stiff_dataset_has_long_chains_that_move_a_few_degrees(tmp_path):
    path = make(tmp_path / "stiff.h5", "dataset=stiff", "episodes_per_structure=3", "T=60")
    ep = read_episodes(path)
    assert set(ep["structure"]) == {"chain10", "chain11", "chain12", "chain13", "chain15"}
    assert set(ep["n_links"][ep.split("unseen", "test")]) == {15}
    assert 15 not in set(ep["n_links"][ep.split("unseen", "train")])
    assert (ep["joint_range_min"] >= 0.01).all()
    n, kp = ep["n_keypoints"], ep["keypoints"]
    for i in range(len(kp)):
        k = n[i]
        cv = distance_cv(kp[i][:, :k])
        iu, ju = np.triu_indices(k, 1)
        linked = ep["adjacency"][i][iu, ju].astype(bool)
        assert cv[iu, ju][linked].max() < 1e-5  # rigid links
        # the whole body barely changes shape: most unlinked pairs keep their distance to 3 %
        assert np.median(cv[iu, ju][~linked]) < 0.03
