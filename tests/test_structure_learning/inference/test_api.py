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
