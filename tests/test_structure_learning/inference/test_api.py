"""`infer_structure`: one episode, batches, warnings, the result object, a cheap import."""

import subprocess
import sys

import numpy as np
import pytest

from structure_learning import infer_structure
from structure_learning.data.synthetic import chain_adjacency
from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.api import StructureResult, StructureWarning
from structure_learning.inference.readers import InputError


def test_one_episode():
    r = infer_structure(chain(4), threshold=0.5)
    assert isinstance(r, StructureResult)
    np.testing.assert_array_equal(r.adjacency, chain_adjacency(4))
    assert r.probabilities.shape == (5, 5) and r.names == ["0", "1", "2", "3", "4"]
    assert sorted((i, j) for i, j, _ in r.edges) == [(0, 1), (1, 2), (2, 3), (3, 4)]
    # the default is the shipped relational model, its weights identified by their checksum
    assert r.model == "relational" and len(r.checkpoint_sha256) == 64
    d = r.to_dict()
    assert d["adjacency"] == chain_adjacency(4).tolist()


def test_physics_model_has_no_checkpoint():
    r = infer_structure(chain(4), model="rigidity")
    np.testing.assert_array_equal(r.adjacency, chain_adjacency(4))
    assert r.model == "rigidity" and r.checkpoint_sha256 is None


def test_batch_is_a_list_and_matches_single_calls():
    eps = [chain(3, seed=s) for s in range(3)] + [chain(5, t=90, seed=9)]
    batch = infer_structure(eps, model="rigidity_tree")
    assert isinstance(batch, list) and len(batch) == 4
    for e, r in zip(eps, batch):
        np.testing.assert_allclose(
            r.probabilities, infer_structure(e, "rigidity_tree").probabilities
        )
    arr = infer_structure(np.stack(eps[:3]))
    assert len(arr) == 3
    assert infer_structure([]) == []


def test_batch_errors_name_the_episode():
    with pytest.raises(InputError, match="episode 1: need at least 2 keypoints"):
        infer_structure([chain(3), chain(3)[:, :1]])


def test_warnings_are_python_warnings_and_kept_on_the_result():
    x = chain(3)
    x[2, 2] = np.nan
    with pytest.warns(StructureWarning, match="interpolated 1 missing"):
        r = infer_structure(x)
    assert len(r.warnings) == 1


def test_threshold_must_be_a_probability():
    with pytest.raises(InputError, match="threshold"):
        infer_structure(chain(3), threshold=1.5)


def test_uncertain_pairs_are_closest_to_the_threshold():
    p = np.array([[0, 0.9, 0.45], [0.9, 0, 0.02], [0.45, 0.02, 0]])
    r = StructureResult(names=list("abc"), probabilities=p, threshold=0.5, model="m")
    assert r.uncertain_pairs() == [(0, 2, 0.45), (0, 1, 0.9)]
    assert "a - c  p=0.450" in r.summary()


def test_package_import_stays_cheap():
    code = (
        "import sys, structure_learning; "
        "heavy = [m for m in ('torch', 'numpy', 'scipy', 'matplotlib') if m in sys.modules]; "
        "assert not heavy, heavy; "
        "f = structure_learning.infer_structure; assert callable(f)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_short_clips_are_read_as_they_are_by_the_default_model():
    # 40 frames of a 4-link chain: the relational model reads positions only, so nothing is
    # resampled (interpolated frames would make rigid links look elastic)
    x = chain(4, t=40, seed=1)
    r = infer_structure(x)
    np.testing.assert_array_equal(r.adjacency, chain_adjacency(4))


def test_the_default_model_keeps_two_objects_of_one_scene_apart():
    # two chains side by side: a model trained on single arms only (without augment.merge)
    # links keypoints of different chains here; the shipped one finds both chains exactly
    truth = np.zeros((9, 9), np.uint8)
    truth[:4, :4], truth[4:, 4:] = chain_adjacency(3), chain_adjacency(4)
    for s in range(4):
        scene = np.concatenate([chain(3, seed=s), chain(4, seed=s + 20, base=(6.0, 0.0))], 1)
        np.testing.assert_array_equal(infer_structure(scene).adjacency, truth)


def _still_points(dim=2, seed=0):
    """Six points that stand still under 1 % jitter (of the scene's size), 200 frames."""
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 1, (1, 6, dim)) + rng.normal(0, 0.01, (200, 6, dim))


@pytest.mark.parametrize("model", ["relational", "rigidity", "rigidity_tree"])
def test_a_scene_without_motion_warns_and_claims_no_link(model):
    with pytest.warns(StructureWarning, match="too little motion to tell anything"):
        r = infer_structure(_still_points(), model=model)
    assert len(r.warnings) == 1 and "too little motion" in r.warnings[0]
    assert r.probabilities.max() < 0.9 and r.edges == [] and r.adjacency.sum() == 0
    assert "warning: too little motion to tell anything" in r.summary()
    doc = r.to_dict()
    assert doc["warnings"] == r.warnings and doc["still_keypoints"] == r.names
    # no link at any threshold: the motion shows nothing for or against one
    with pytest.warns(StructureWarning, match="too little motion"):
        low = infer_structure(_still_points(), model=model, threshold=0.01)
    assert low.adjacency.sum() == 0


def test_the_default_model_would_link_still_points_without_the_motion_check():
    """What the check prevents: the network itself, handed the six still points, is sure of
    links that nothing in their motion supports."""
    from structure_learning.inference.predictor import load_predictor, prepare_keypoints

    x, _ = prepare_keypoints(_still_points())
    assert load_predictor().probabilities([x])[0].max() >= 0.9


def test_a_still_scene_in_3d_and_in_other_units_warns_too():
    for x in (_still_points(dim=3, seed=1), 1000 * _still_points(seed=2) + 5):
        with pytest.warns(StructureWarning, match="too little motion"):
            r = infer_structure(x, model="rigidity")
        assert r.edges == []


def test_a_moving_chain_keeps_its_links_and_gets_no_motion_warning():
    x = chain(3, t=200) + np.random.default_rng(0).normal(0, 0.01, (200, 4, 2))
    for model in ("relational", "rigidity_tree"):
        r = infer_structure(x, model=model)
        assert r.warnings == [] and r.to_dict()["still_keypoints"] == []
        np.testing.assert_array_equal(r.adjacency, chain_adjacency(3))


def test_a_still_pivot_keeps_its_link_to_the_moving_arm():
    # a pendulum's pivot stands still within its noise; the link to the first joint rests on
    # that joint's motion and is kept
    x = chain(3, t=200, seed=3)
    x = x - x[:, :1]  # seen from its base: the base stays at 0, the arm swings about it
    x = x + np.random.default_rng(1).normal(0, 0.003, x.shape)
    with pytest.warns(StructureWarning, match="stands still"):
        r = infer_structure(x, model="rigidity_tree")
    assert r.still.tolist() == [True, False, False, False]
    assert len(r.warnings) == 1 and r.warnings[0].startswith("keypoint '0' stands still")
    np.testing.assert_array_equal(r.adjacency, chain_adjacency(3))


def test_the_motion_check_costs_little_next_to_the_model():
    import time

    from structure_learning.data.synthetic import side_by_side_chains
    from structure_learning.inference.predictor import load_predictor
    from structure_learning.models.rigidity import still_keypoints

    x = side_by_side_chains(100, 200, per_chain=10)  # ten chains on fixed bases
    predictor = load_predictor()
    with pytest.warns(StructureWarning, match="and 5 more stand still"):
        infer_structure(x, predictor=predictor)  # warm up
        start = time.process_time()
        infer_structure(x, predictor=predictor)
        whole = time.process_time() - start
    start = time.process_time()
    for _ in range(10):
        still_keypoints(x)
    check = (time.process_time() - start) / 10
    assert check < 0.05 * whole, (check, whole)


@pytest.mark.parametrize("kind", ["iid_noise", "random_walks", "smooth_paths", "single_keypoints"])
def test_the_default_model_claims_no_link_between_independent_movers_in_3d(kind):
    """3-D keypoints that do not lie in one plane go through the weights trained with
    independent movers (`spatial`); the planar weights link such scenes as one object."""
    from structure_learning.data.synthetic import STRUCTURELESS_SCENES

    for seed in range(3):
        x, _ = STRUCTURELESS_SCENES[kind](k=6, t=200, dim=3, seed=seed)
        r = infer_structure(x)
        assert r.edges == [], (kind, seed, r.edges)


def test_the_default_model_keeps_independent_rigid_bodies_in_3d_apart():
    """Small rigid bodies that move each on its own in 3-D (not in one plane) go through the
    spatial weights: each body's links are found and no link joins two bars; a keypoint left
    alone beside the bodies may get a doubtful link, never a confident one."""
    from structure_learning.data.synthetic import rigid_bars_scene, rigid_bodies_scene

    for seed in range(3):
        x, a = rigid_bars_scene(k=6, t=200, dim=3, seed=seed)
        np.testing.assert_array_equal(infer_structure(x).adjacency, a, err_msg=f"seed {seed}")
        x, a = rigid_bodies_scene(k=6, t=200, dim=3, seed=seed)
        p = infer_structure(x).probabilities
        assert (p[a > 0] >= 0.9).all() and (p[a == 0] < 0.9).all(), seed


def test_the_default_model_keeps_independent_rigid_bars_in_an_image_apart():
    """2-D bars that move each on its own have a rigid part, so the planar weights read them,
    which link everything in a scene as one object; with the projected weights beside them
    (trained with independent movers) each bar's link is found, no link joining two bars is
    sure (p < 0.9) and at most two in the five scenes are claimed (the planar weights alone
    claim two or three in each)."""
    from structure_learning.data.synthetic import rigid_bars_scene

    claimed = 0
    for seed in range(5):
        x, a = rigid_bars_scene(k=6, t=200, dim=2, seed=seed)
        p = infer_structure(x).probabilities
        assert (p[a > 0] >= 0.99).all() and (p[a == 0] < 0.9).all(), seed
        claimed += int(np.triu(p * (a == 0) >= 0.5, 1).sum())
    assert claimed <= 2


@pytest.mark.parametrize("seed", range(3))
def test_the_default_model_takes_no_pair_across_a_swinging_joint_for_a_link(seed):
    """Chains whose joints each swing by one sine, through straight: the distance across such a
    joint changes as a sliding link's would, but two rigid links and a hinge set it."""
    from structure_learning.data.synthetic import (
        crowded_scene,
        side_by_side_adjacency,
        side_by_side_chains,
    )

    x = side_by_side_chains(10, 200, seed=seed)  # one 10-link chain
    np.testing.assert_array_equal(infer_structure(x).adjacency, side_by_side_adjacency(10))
    x, a = crowded_scene(20, 200, seed=seed)  # two of them side by side
    np.testing.assert_array_equal(infer_structure(x).adjacency, a)
