"""`python train.py model=rigidity`: a physics baseline scored through the training path."""

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from arms.schema import read_episodes
from structure_learning.data.synthetic import write_synthetic_datasets
from structure_learning.models import rigidity
from structure_learning.training.run import train

CONF_DIR = Path(__file__).resolve().parents[3] / "conf"


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("data")
    write_synthetic_datasets(d, n_per_family=4, t=60, seed=0)
    return d


@pytest.mark.parametrize("model", ["rigidity", "rigidity_tree"])
def test_physics_run_scores_like_the_baseline(model, data_dir, tmp_path):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[
                f"model={model}",
                "data=unseen",
                f"paths.data_dir={data_dir}",
                f"paths.output_dir={tmp_path}",
            ],
        )
    metrics, _ = train(cfg)
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written["model"] == model and written["epochs"] == 0
    # the same threshold and F1 as the baseline's own functions on the same split
    ep = read_episodes(data_dir / "fixed.h5")
    fit_on = np.concatenate([ep.split("unseen", "train"), ep.split("unseen", "val")])
    test = ep.split("unseen", "test")
    cut = rigidity.fit_threshold(
        {k: ep[k][fit_on] for k in ("keypoints", "adjacency", "n_keypoints")}
    )
    assert written["cv_threshold"] == pytest.approx(cut)
    cv = rigidity.distance_cv(ep["keypoints"][test])
    _, _, f1 = rigidity.link_f1(
        cv, ep["adjacency"][test], ep["n_keypoints"][test], cut, tree=model == "rigidity_tree"
    )
    assert written["test"]["f1"] == pytest.approx(f1)
    with h5py.File(tmp_path / "predictions.h5") as f:
        assert f["probs"].shape[0] == len(test)
        assert f.attrs["model"] == model


def test_a_run_directory_holds_exactly_what_training_runs_names(data_dir, tmp_path):
    from structure_learning.training import runs

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[f"paths.data_dir={data_dir}", f"paths.output_dir={tmp_path}",
                       "model=rigidity", "data=unseen", "features.nperseg=16"],
        )  # fmt: skip
    train(cfg)
    metrics = json.loads((tmp_path / runs.METRICS).read_text())
    keys = list(runs.METRICS_KEYS)
    at = keys.index("episode_counts") + 1
    assert list(metrics) == keys[:at] + list(runs.TRAINING_KEYS["physics"]) + keys[at:]
    assert all(k in metrics for k in runs.RUN_KEYS) and (tmp_path / runs.CONFIG).is_file()
    with h5py.File(tmp_path / runs.PREDICTIONS) as f:
        assert tuple(f) == tuple(sorted(runs.PREDICTION_ARRAYS))  # h5py lists names sorted
        assert set(f.attrs) == set(runs.PREDICTION_ATTRS)
