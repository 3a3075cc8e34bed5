"""Packaged model files: save and load, trained models at prediction, export from a run."""

import json

import numpy as np
import pytest
from helpers.packaged import TINY, make_packaged

from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.packaged import export_run, load_packaged, sha256_file
from structure_learning.inference.predictor import load_predictor
from structure_learning.inference.readers import InputError
from structure_learning.training.runs import CheckpointError


def test_save_and_load_round_trip(tiny_packaged):
    p = load_packaged(tiny_packaged)
    assert p.model == "transformer" and p.model_kwargs == TINY["transformer"]
    assert p.input["n_frames"] == 64 and p.metrics == {"f1": 0.5}
    assert p.sha256 == sha256_file(tiny_packaged)


def test_the_same_model_gives_the_same_bytes_under_any_name(tmp_path):
    # a rebuild of a packaged file from the same weights matches its recorded sha256
    a = make_packaged(tmp_path / "a.pt")
    b = make_packaged(tmp_path / "deeper" / "relational.pt")
    assert sha256_file(a) == sha256_file(b)
    assert sha256_file(make_packaged(tmp_path / "c.pt", seed=1)) != sha256_file(a)


@pytest.mark.parametrize("name", ["transformer", "lstm_freq_jerk", "lstm_context"])
def test_trained_models_give_symmetric_probabilities(tmp_path, name):
    predictor = load_predictor(checkpoint=make_packaged(tmp_path / f"{name}.pt", name))
    eps = [chain(3, t=64, seed=1), chain(5, t=64, seed=2)]
    probs = predictor.probabilities(eps)
    for e, p in zip(eps, probs):
        k = e.shape[1]
        assert p.shape == (k, k)
        np.testing.assert_allclose(p, p.T, atol=1e-6)
        assert np.all(np.diag(p) == 0) and np.all((p >= 0) & (p <= 1))
    # padding to the batch's K_max must not change an episode's result
    alone = predictor.probabilities([eps[0]])[0]
    np.testing.assert_allclose(alone, probs[0], atol=1e-5)


def test_long_inputs_are_windowed_and_short_ones_resampled(tiny_packaged):
    predictor = load_predictor(checkpoint=tiny_packaged)
    x = chain(3, t=200)
    w = predictor.windows(x)
    assert w.shape[1:] == (64, 4, 2) and 2 < w.shape[0] <= 8
    np.testing.assert_array_equal(w[0], x[:64])
    np.testing.assert_array_equal(w[-1], x[-64:])
    short = predictor.windows(x[:30])
    assert short.shape == (1, 64, 4, 2)
    np.testing.assert_allclose(short[0, [0, -1]], x[[0, 29]])
    for t in (30, 200):
        assert predictor.probabilities([x[:t]])[0].shape == (4, 4)


def test_context_model_refuses_more_keypoints_than_its_slots(tmp_path):
    predictor = load_predictor(checkpoint=make_packaged(tmp_path / "c.pt", "lstm_context"))
    with pytest.raises(InputError, match="at most 8 keypoints; the input has 10"):
        predictor.probabilities([chain(9, t=64)])


#: the tiny run's features: one range per episode (no fitted ranges to carry), in full
FEATURES = {"nperseg": 16, "scaling": "episode", "range": [-1.0, 1.0]}


def _lightning_run(run_dir):
    """A real training run folder: one Lightning epoch of StructureModule on two episodes."""
    import lightning as L
    import torch
    from torch.utils.data import DataLoader

    from structure_learning.features import episode_features
    from structure_learning.training.lightning_module import StructureModule

    kp = np.stack([chain(3, t=64, seed=s) for s in range(2)])
    feats = episode_features(kp, None, FEATURES)
    adj = np.zeros((2, 4, 4), np.float32)
    adj[:, [0, 1, 2], [1, 2, 3]] = adj[:, [1, 2, 3], [0, 1, 2]] = 1
    batches = [
        {
            "xy": torch.from_numpy(feats["xy"][n]),
            "jerk": torch.from_numpy(feats["jerk"][n]),
            "psd": torch.from_numpy(feats["psd"][n]),
            "mask": torch.ones(4, dtype=torch.bool),
            "adjacency": torch.from_numpy(adj[n]),
        }
        for n in range(2)
    ]
    module = StructureModule("transformer", TINY["transformer"], features=FEATURES)
    trainer = L.Trainer(
        max_epochs=1,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=0,
        default_root_dir=run_dir,
    )
    trainer.fit(module, DataLoader(batches, batch_size=2))
    (run_dir / "checkpoints").mkdir(parents=True)
    trainer.save_checkpoint(run_dir / "checkpoints" / "best.ckpt")
    (run_dir / "metrics.json").write_text(
        json.dumps(
            {
                "model": "transformer",
                "data": "unseen",
                "kinematics": "fixed",
                "seed": 0,
                "test": {"f1": 0.81, "precision": 0.8, "recall": 0.82},
            }
        )
    )
    (run_dir / ".hydra").mkdir()
    (run_dir / ".hydra" / "overrides.yaml").write_text("- model=transformer\n- data=unseen\n")
    import h5py

    with h5py.File(run_dir / "predictions.h5", "w") as f:
        f["keypoints"] = kp.astype(np.float32)
    return module


@pytest.fixture(scope="module")
def lightning_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("runs") / "run"
    return run_dir, _lightning_run(run_dir)


def test_export_a_training_run_and_predict_with_it(tmp_path, lightning_run):
    run_dir, module = lightning_run
    out, sha = export_run(run_dir, tmp_path / "model.pt")
    p = load_packaged(out)
    assert p.sha256 == sha and p.model == "transformer"
    assert p.train_command == "python train.py model=transformer data=unseen"
    assert p.metrics["f1"] == 0.81 and p.card["data"] == "unseen"
    assert p.input["n_frames"] == 64 and p.feature_config == FEATURES
    for k, v in module.net.state_dict().items():
        np.testing.assert_array_equal(p.state_dict[k].numpy(), v.numpy())
    # the exported file and a .ckpt path give the same weights
    out2, _ = export_run(run_dir / "checkpoints" / "best.ckpt", tmp_path / "model2.pt")
    assert load_packaged(out2).state_dict.keys() == p.state_dict.keys()
    probs = load_predictor(checkpoint=out).probabilities([chain(3, t=100)])[0]
    assert probs.shape == (4, 4)


def test_export_refuses_what_is_not_a_run(tmp_path):
    import torch

    with pytest.raises(CheckpointError, match="no Lightning checkpoint"):
        export_run(tmp_path, tmp_path / "m.pt")
    (tmp_path / "x.npz").write_bytes(b"")
    with pytest.raises(CheckpointError, match="neither a training run folder"):
        export_run(tmp_path / "x.npz", tmp_path / "m.pt")
    torch.save({"state_dict": {}}, tmp_path / "foreign.ckpt")
    with pytest.raises(CheckpointError, match="no 'structure_learning' entry"):
        export_run(tmp_path / "foreign.ckpt", tmp_path / "m.pt")
    with pytest.raises(CheckpointError, match="not found"):
        export_run(tmp_path / "nope", tmp_path / "m.pt")


def test_export_command_and_shipped_models(tmp_path, lightning_run, capsys, monkeypatch):
    from structure_learning.inference import packaged as checkpoints
    from structure_learning.inference.cli import main

    run_dir, _ = lightning_run
    shipped = tmp_path / "pretrained"
    assert main(["export", str(run_dir), "--out", str(shipped / "tiny.pt")]) == 0
    assert "sha256" in capsys.readouterr().out
    monkeypatch.setattr(checkpoints, "PRETRAINED_DIR", shipped)
    assert main(["models"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("rigidity")
    at = [n for n, line in enumerate(lines) if line.startswith("tiny ")]
    assert len(at) == 1 and lines[at[0]].split()[:2] == ["tiny", "packaged"]
    assert "not one of the shipped recommendations" in lines[at[0]]
    # its figures and what they were measured on: the run's data config (unseen, fixed arms)
    assert "test F1 0.810 (precision 0.800, recall 0.820" in lines[at[0] + 1]
    assert lines[at[0] + 1].endswith("on the test part of fixed.h5, split unseen")
    assert lines[at[0] + 2].strip() == "trained by: python train.py model=transformer data=unseen"
    np.save(tmp_path / "a.npy", chain(3, t=64))
    assert main(["predict", str(tmp_path / "a.npy"), "--model", "tiny"]) == 0
    assert "model tiny: 4 keypoints" in capsys.readouterr().out
    # refused: one line, exit code 2
    assert main(["export", str(tmp_path / "a.npy"), "--out", str(tmp_path / "m.pt")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "neither a training run folder" in err


def test_a_model_without_a_training_length_takes_any_length(tmp_path):
    predictor = load_predictor(checkpoint=make_packaged(tmp_path / "m.pt", n_frames=None))
    eps = [chain(3, t=40), chain(4, t=90), chain(2, t=40)]
    probs = predictor.probabilities(eps)
    assert [p.shape for p in probs] == [(4, 4), (5, 5), (3, 3)]
    np.testing.assert_allclose(probs[1], predictor.probabilities([eps[1]])[0], atol=1e-5)


def test_a_model_of_fitted_ranges_reads_positions_in_its_training_units(tmp_path):
    """`scaling: dataset` maps positions by the ranges fitted on the training data, so predict
    hands such a model the positions as they are (no centring and unit spread), and its
    probabilities are those of the training pipeline's features; a model of per-episode
    scaling is invariant to the units and reads them normalised."""
    import torch

    from structure_learning.features import episode_features, fit_ranges
    from structure_learning.models import build_model

    kp = chain(3, t=64, seed=3) * 0.5 + 2.0  # metres, off the origin
    config = {"nperseg": 16, "scaling": "dataset", "range": [-1.0, 1.0]}
    config["fitted_ranges"] = fit_ranges(np.stack([chain(4, t=64, seed=4)]), None, config)
    path = make_packaged(tmp_path / "d.pt", "lstm_freq_jerk", features=config)
    predictor = load_predictor(checkpoint=path)
    assert predictor.keeps_units
    probs = predictor.probabilities([kp])[0]
    torch.manual_seed(0)  # make_packaged's weights
    net = build_model("lstm_freq_jerk", **TINY["lstm_freq_jerk"]).eval()
    feats = episode_features(kp[None], None, config)
    pair = [torch.from_numpy(feats[name][0][[0, 1]][None]) for name in ("xy", "jerk", "psd")]
    with torch.no_grad():
        p01 = torch.sigmoid(net(*pair)).item()
    assert probs[0, 1] == pytest.approx(p01, abs=1e-5)
    episode = load_predictor(checkpoint=make_packaged(tmp_path / "e.pt", "lstm_freq_jerk"))
    assert not episode.keeps_units
