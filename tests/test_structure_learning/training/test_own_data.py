"""Training on people's own labelled tracks (docs/own_data.md): an NPZ archive or an HDF5 file
with just `keypoints` and `adjacency`, and fine-tuning a packaged model's weights (`init=`)."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from helpers.configs import SMALL_NETS, compose_train
from helpers.packaged import TINY, make_packaged

from structure_learning.data.episodes import (
    DataError,
    labelled_episodes,
    load_episodes,
    random_split,
    split_indices,
)
from structure_learning.data.synthetic import synthetic_episodes
from structure_learning.inference.packaged import load_packaged
from structure_learning.training.run import feature_settings, train

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def tracks():
    """keypoints [10, 32, K_max, 2] (NaN beyond each chain) and adjacency of 10 chains."""
    ep = synthetic_episodes(2, 32, seed=0, forks=False)
    idx = np.arange(10) % len(ep)
    return ep["keypoints"][idx], ep["adjacency"][idx], ep["n_keypoints"][idx]


def _cfg(tmp_path, file, *overrides, model="relational"):
    return compose_train(
        [f"model={model}", *SMALL_NETS[model], f"data.file={file}", "trainer.max_epochs=1",
         "logger=none", "callbacks=none", *overrides],
        tmp_path,
        tmp_path / "run",
    )  # fmt: skip


def test_an_npz_of_keypoints_and_adjacency_trains_on_a_random_split(tracks, tmp_path, caplog):
    kp, adj, n_kp = tracks
    np.savez(tmp_path / "mine.npz", keypoints=kp, adjacency=adj)
    episodes = load_episodes(tmp_path / "mine.npz")
    assert np.array_equal(episodes["n_keypoints"], n_kp)  # up to the last slot with positions
    assert not episodes.splits
    with caplog.at_level(logging.WARNING):
        metrics, objects = train(_cfg(tmp_path, "mine.npz"))  # data.split is 'unseen'
    assert "split 'unseen' is split 'random'" in caplog.text
    assert metrics["episode_counts"] == {"train": 8, "val": 1, "test": 1}
    assert objects["datamodule"].parts["test"].tolist() == random_split(10)["test"].tolist()
    assert 0.0 <= metrics["test"]["f1"] <= 1.0 and (tmp_path / "run" / "metrics.json").is_file()


def test_the_rigidity_baseline_scores_an_npz_too(tracks, tmp_path):
    kp, adj, _ = tracks
    np.savez(tmp_path / "mine.npz", keypoints=kp, adjacency=adj)
    cfg = compose_train(["model=rigidity", "data.file=mine.npz", "data.split=random"],
                        tmp_path, tmp_path / "run")  # fmt: skip
    metrics, _ = train(cfg)
    assert metrics["episode_counts"] == {"train": 8, "val": 1, "test": 1}


def test_a_minimal_hdf5_with_its_own_split_trains_a_feature_model(tracks, tmp_path):
    kp, adj, _ = tracks
    with h5py.File(tmp_path / "mine.h5", "w") as f:
        f["keypoints"] = kp
        f["adjacency"] = adj
        for part, idx in {"train": range(6), "val": [6, 7], "test": [8, 9]}.items():
            f[f"splits/mine/{part}"] = np.asarray(idx)
    metrics, _ = train(_cfg(tmp_path, "mine.h5", "data.split=mine", model="lstm_baseline"))
    assert metrics["episode_counts"] == {"train": 6, "val": 2, "test": 2}
    assert metrics["per_family_f1"].keys() == {"mine"}  # the file's name is its one family
    # a file with splits of its own is not split at random: a split it lacks is an error
    with pytest.raises(DataError, match="split 'unseen' does not exist .*it has: mine"):
        split_indices(load_episodes(tmp_path / "mine.h5"), "unseen")


def test_the_schema_arrays_training_does_not_need_are_derived(tmp_path):
    t = np.linspace(0, 1, 8)
    kp = np.zeros((8, 5, 2))  # one episode [T, K, D]: two bars 0-1 and 2-3, keypoint 4 alone
    kp[:, 1, 0] = 1.0 + t
    kp[:, 3, 1] = 2.0
    adj = np.zeros((5, 5), np.uint8)
    adj[0, 1] = adj[1, 0] = adj[2, 3] = adj[3, 2] = 1
    ep = labelled_episodes({"keypoints": kp, "adjacency": adj}, {}, "bars.npz")
    assert ep["keypoints"].shape == (1, 8, 5, 2) and ep.attrs["dim"] == 2
    assert ep["links"][0].tolist() == [[0, 1], [2, 3]]
    assert ep["object_id"][0].tolist() == [0, 0, 1, 1, 2]
    assert np.allclose(ep["link_length"][0, :, 0], 1.0 + t)
    assert np.allclose(ep["link_length"][0, :, 1], 2.0)
    assert ep["structure"].tolist() == ["bars"] and ep["n_links"].tolist() == [1]


@pytest.mark.parametrize(
    "arrays, message",
    [
        ({"keypoints": np.zeros((3, 8, 4, 2))}, "has no array 'adjacency'"),
        ({"adjacency": np.zeros((4, 4))}, "has no array 'keypoints'"),
        ({"keypoints": np.zeros((3, 8, 4)), "adjacency": np.zeros((4, 4))}, "D = 2"),
        ({"keypoints": np.zeros((3, 8, 4, 2)), "adjacency": np.eye(4, k=1)}, "not symmetric"),
        ({"keypoints": np.zeros((3, 8, 4, 2)), "adjacency": np.zeros((2, 4, 4))}, "shape"),
        (
            {"keypoints": np.zeros((3, 8, 4, 2)), "adjacency": np.ones((4, 4)),
             "n_keypoints": np.array([4, 4, 3])},
            "beyond its n_keypoints 3",
        ),
    ],
)  # fmt: skip
def test_a_wrong_file_is_one_line_naming_what_is_wrong(arrays, message, tmp_path):
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(DataError, match=message) as err:
        load_episodes(tmp_path / "bad.npz")
    assert "\n" not in str(err.value)


def test_train_py_on_a_file_without_adjacency_exits_2_with_one_line(tmp_path):
    np.savez(tmp_path / "mine.npz", keypoints=np.zeros((3, 8, 4, 2)))
    done = subprocess.run(
        [sys.executable, "train.py", f"paths.data_dir={tmp_path}", "data.file=mine.npz",
         f"hydra.run.dir={tmp_path / 'run'}"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr[-2000:]
    errors = [x for x in done.stderr.splitlines() if x.startswith("error:")]
    assert len(errors) == 1 and "no array 'adjacency'" in errors[0], done.stderr[-2000:]
    assert "Traceback" not in done.stderr


def _tiny_transformer(tmp_path, tracks):
    """A tiny packaged transformer whose features are those of the runs below."""
    kp, adj, _ = tracks
    np.savez(tmp_path / "mine.npz", keypoints=kp, adjacency=adj)
    net = [f"model.net.{k}={v}" for k, v in TINY["transformer"].items()]
    features = feature_settings(_cfg(tmp_path, "mine.npz", *net, model="transformer"))
    # seed 7: not the weights a run of seed 0 draws for itself
    return make_packaged(tmp_path / "tiny.pt", "transformer", seed=7, features=features), net


def test_init_starts_training_from_a_packaged_models_weights(tracks, tmp_path):
    path, net = _tiny_transformer(tmp_path, tracks)
    # learning rate 0: the weights after an epoch are the ones the training started from
    cfg = _cfg(tmp_path, "mine.npz", *net, f"init={path}", "model.lr=0", model="transformer")
    _, objects = train(cfg)
    weights = load_packaged(path).state_dict
    trained = objects["module"].net.state_dict()
    assert trained.keys() == weights.keys()
    assert all(torch.equal(trained[k], weights[k]) for k in weights)


@pytest.mark.parametrize(
    "model, change, message",
    [
        ("transformer", ["model.net.hidden=16"], r"model\.net\.hidden=8 \(this run: 16\)"),
        ("lstm_baseline", [], "holds model transformer; pass model=transformer"),
        ("transformer", ["features.nperseg=8"], r"features\.nperseg=16 \(this run: 8\)"),
    ],
)
def test_init_from_a_file_of_another_model_or_net_is_one_line(
    tracks, tmp_path, model, change, message
):
    path, net = _tiny_transformer(tmp_path, tracks)
    net = net if model == "transformer" else []
    cfg = _cfg(tmp_path, "mine.npz", *net, f"init={path}", *change, model=model)
    with pytest.raises(DataError, match=message) as err:
        train(cfg)
    assert "\n" not in str(err.value)


def test_init_from_the_shipped_joined_relational_file_starts_its_planar_weights(tracks, tmp_path):
    kp, adj, _ = tracks
    np.savez(tmp_path / "mine.npz", keypoints=kp, adjacency=adj)
    shipped = ROOT / "structure_learning" / "pretrained" / "relational.pt"
    cfg = compose_train(
        ["model=relational", "data.file=mine.npz", f"init={shipped}", "model.lr=0",
         "trainer.max_epochs=1", "logger=none", "callbacks=none"],
        tmp_path, tmp_path / "run",
    )  # fmt: skip
    _, objects = train(cfg)
    state = load_packaged(shipped).state_dict
    planar = {k: v for k, v in state.items() if not k.startswith(("projected.", "spatial."))}
    trained = objects["module"].net.state_dict()
    assert trained.keys() == planar.keys()
    assert all(torch.equal(trained[k], planar[k]) for k in planar)


def test_a_fine_tuned_run_has_its_own_config_id_from_the_files_content(tracks, tmp_path):
    from structure_learning.training.runs import config_id

    path, net = _tiny_transformer(tmp_path, tracks)
    copy = tmp_path / "elsewhere" / "tiny.pt"
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    other = make_packaged(tmp_path / "other.pt", "transformer", seed=8)

    def cid(*overrides):
        return config_id(_cfg(tmp_path, "mine.npz", *net, *overrides, model="transformer"))

    assert cid(f"init={path}") == cid(f"init={copy}") != cid()
    assert cid(f"init={other}") not in (cid(), cid(f"init={path}"))
