import json
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from structure_learning import metrics as M
from structure_learning.data import DataError
from structure_learning.models import MODELS
from structure_learning.training.run import train
from structure_learning.training.runs import load_net

ROOT = Path(__file__).resolve().parents[3]
CONF_DIR = ROOT / "conf"
MODEL_NAMES = tuple(MODELS)


def test_config_tree_composes():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        combos = [(m, "unseen", "fixed") for m in MODEL_NAMES]
        combos += [("transformer", d, k) for d in ("seen", "multi") for k in ("fixed", "dynamic")]
        for model, data, kin in combos:
            cfg = compose(
                "train", overrides=[f"model={model}", f"data={data}", f"kinematics={kin}"]
            )
            assert cfg.model.name == model and cfg.data.name == data
            assert cfg.data.file == f"{'multi_' if data == 'multi' else ''}{kin}.h5"
            assert cfg.data.split == ("seen" if data == "seen" else "unseen")
        for trainer in ("default", "gpu", "ddp", "quick"):
            cfg = compose("train", overrides=[f"trainer={trainer}"])
            assert cfg.trainer._target_ == "lightning.pytorch.Trainer"
        assert cfg.trainer.accelerator == "cpu"  # quick stays on the CPU
        for launcher, target in [("joblib", "JoblibLauncher"), ("submitit_slurm", "SlurmLauncher")]:
            cfg = compose(
                "train", overrides=[f"hydra/launcher={launcher}"], return_hydra_config=True
            )
            assert cfg.hydra.launcher._target_.endswith(target)
        cfg = compose("train", overrides=["logger=none", "callbacks=none"])
        assert not cfg.logger and not cfg.callbacks


@pytest.mark.parametrize("data", ["seen", "unseen", "multi"])
@pytest.mark.parametrize("model", MODEL_NAMES)
def test_fast_dev_run(make_cfg, model, data, tmp_path):
    cfg = make_cfg(model, f"data={data}", "trainer.fast_dev_run=true")
    metrics, objects = train(cfg)
    assert 0.0 <= metrics["test"]["f1"] <= 1.0 and metrics["model"] == model
    assert set(metrics["pair_counts"]) == {"train", "val", "test"}
    with h5py.File(tmp_path / "run" / "predictions.h5") as f:
        probs = f["probs"][()]
        assert probs.shape[0] == len(objects["datamodule"].parts["test"])
        assert np.array_equal(probs, probs.transpose(0, 2, 1))
        n = f["n_keypoints"][()]
        r = np.arange(probs.shape[1])
        pad = r[None, :] >= n[:, None]  # [N, K]
        outside = pad[:, :, None] | pad[:, None, :] | (r[:, None] == r[None, :])
        assert not probs[outside].any()  # padding and diagonal
        assert probs[~outside].min() > 0
    if data == "multi":
        assert metrics["test"]["inter_structure_fp_rate"] is not None
    else:
        assert metrics["test"]["inter_structure_fp_rate"] is None


OVERFIT = [
    "data.split=tiny",  # train = val = test
    "features.stride=1",  # the tiny episodes have only 32 frames
    "callbacks.early_stopping.patience=1000",
    "model.scheduler=none",
    "logger=none",
    "trainer.check_val_every_n_epoch=10",
]


@pytest.mark.parametrize(
    "model, extra",
    [
        (
            "lstm_freq_jerk",
            [
                "trainer.max_epochs=200",
                "model.lr=0.01",
                "model.batch_size=16",
                "model.net.hidden=32",
                "model.net.dense=32",
                "augment.copies=0",  # memorise the scenes as they are, not turned copies
            ],
        ),
        (
            "transformer",
            [
                "trainer.max_epochs=120",
                "model.lr=0.005",
                "model.batch_size=2",
                "model.warmup_epochs=0",
                "augment.copies=0",  # memorise the scenes as they are, not turned copies
            ],
        ),
    ],
)
def test_overfits_a_tiny_dataset(make_cfg, tiny_dir, model, extra):
    metrics, _ = train(make_cfg(model, *OVERFIT, *extra, data=tiny_dir))
    assert metrics["test"]["f1"] == 1.0, [h["val_f1"] for h in metrics["history"]]


def test_same_seed_same_metrics_and_resume_matches(make_cfg, tmp_path):
    common = ["data=seen", "trainer.max_epochs=4", "logger=none"]
    a, objects = train(make_cfg("lstm_baseline", *common, out="a"))
    b, _ = train(make_cfg("lstm_baseline", *common, out="b"))
    # the checkpoint alone rebuilds the plain model, which reproduces predictions.h5
    net, info = load_net(a["best_checkpoint"])
    assert info["model"] == "lstm_baseline" and info["features"]["nperseg"] == 16
    batch = next(iter(objects["datamodule"].test_dataloader()))
    with torch.no_grad():
        p = torch.sigmoid(net(*(batch[k] for k in info["inputs"]))).numpy()
    with h5py.File(tmp_path / "a" / "predictions.h5") as f:
        row = {int(e): r for r, e in enumerate(f["episode"][()])}
        probs = f["probs"][()]
    rows = [row[int(e)] for e in batch["episode"]]
    assert np.allclose(probs[rows, batch["i"].numpy(), batch["j"].numpy()], p, atol=1e-6)
    strip = ("run_time_s", "best_checkpoint")
    assert {k: v for k, v in a.items() if k not in strip} == {
        k: v for k, v in b.items() if k not in strip
    }
    # interrupted after 2 of 4 epochs (one step each), resumed: same numbers as uninterrupted
    first, _ = train(make_cfg("lstm_baseline", *common, "trainer.max_steps=2", out="c"))
    assert len(first["history"]) == 2
    c, _ = train(make_cfg("lstm_baseline", *common, "resume=true", out="c"))
    assert c["history"] == a["history"] and c["test"] == a["test"]
    assert json.loads((tmp_path / "c" / "metrics.json").read_text())["test"] == a["test"]
    assert a["config_id"] == c["config_id"]
    d, _ = train(make_cfg("lstm_baseline", *common, "seed=1", out="d"))
    assert d["config_id"] == a["config_id"] and d["history"] != a["history"]


def test_bad_input_errors(make_cfg, data_dir, tmp_path):
    cfg = make_cfg("lstm_context", "model.net.k_max=3")
    with pytest.raises(DataError, match="k_max=3"):
        train(cfg)
    cfg = make_cfg("transformer", "data.split=bogus")
    with pytest.raises(DataError, match="split 'bogus' does not exist"):
        train(cfg)
    old = tmp_path / "old"
    old.mkdir()
    with h5py.File(data_dir / "fixed.h5") as src, h5py.File(old / "fixed.h5", "w") as dst:
        for k in src:
            src.copy(k, dst)
        dst.attrs["schema_version"] = 99
    cfg = make_cfg("transformer", f"paths.data_dir={old}")
    with pytest.raises(DataError, match="schema_version 99"):
        train(cfg)


def test_missing_dataset_is_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "train.py", f"paths.data_dir={tmp_path}", f"hydra.run.dir={tmp_path}/r"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert lines == [
        f"error: dataset file {tmp_path}/fixed.h5 does not exist; make it with "
        "`make dataset (or: python -m arms dataset=fixed)`"
    ]


def test_resolved_config_is_saved(make_cfg, tmp_path):
    cfg = make_cfg("lstm_jerk", "trainer.fast_dev_run=true", "logger=none")
    train(cfg)
    saved = OmegaConf.load(tmp_path / "run" / "config.yaml")
    assert saved.model.name == "lstm_jerk" and saved.features.nperseg == 16


THESIS_MODELS = ("lstm_baseline", "lstm_jerk", "lstm_freq_jerk", "lstm_context", "transformer")


@pytest.mark.parametrize("model", THESIS_MODELS)
def test_training_starts_at_the_log_odds_of_the_training_links(make_cfg, model):
    """The thesis models start from the class prior: their logit's bias is the log-odds of
    the share of linked pairs in the training part (at bias 0 the pair models spent their
    first epochs moving every pair below 0.5, at validation F1 0)."""
    from structure_learning.models import output_bias

    cfg = make_cfg(model, "trainer.max_epochs=1", "trainer.limit_train_batches=0", "logger=none")
    assert cfg.model.output_bias == "prior"
    _, objects = train(cfg)
    dm = objects["datamodule"]
    adjacency = dm.episodes.arrays["adjacency"][dm.parts["train"]]
    n = dm.episodes.arrays["n_keypoints"][dm.parts["train"]].astype(int)
    links = adjacency.sum() / 2
    pairs = (n * (n - 1) // 2).sum()
    expect = np.log(links / (pairs - links))
    bias = output_bias(objects["module"].net)
    assert float(bias) == pytest.approx(expect, rel=1e-6)
    assert expect < -0.5  # links are the minority class


@pytest.mark.gpu
def test_gpu_trainer_runs_one_batch(data_dir, tmp_path):
    """`trainer=gpu` as a user picks it: one training, validation and test batch on CUDA."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[
                "model=transformer",
                "trainer=gpu",
                "trainer.fast_dev_run=1",
                "logger=none",
                f"paths.data_dir={data_dir}",
                f"paths.output_dir={tmp_path}",
                "features.nperseg=16",
            ],
        )
    metrics, objects = train(cfg)
    assert objects["trainer"].strategy.root_device.type == "cuda"
    assert next(objects["module"].parameters()).is_cuda
    assert 0.0 <= metrics["test"]["f1"] <= 1.0 and (tmp_path / "predictions.h5").is_file()


def test_a_run_prints_one_line_per_epoch_unless_stdout_is_a_terminal(make_cfg, capsys, monkeypatch):
    from structure_learning.training import run as training

    common = ["data=seen", "trainer.max_epochs=3", "logger=none"]
    _, objects = train(make_cfg("lstm_baseline", *common, "trainer.check_val_every_n_epoch=2"))
    name = "[lstm_baseline seen fixed seed 0] "  # runs of a sweep print side by side
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith(f"{name}epoch ")]
    number = r"\d\.\d{4}"
    assert [x.split(":")[0] for x in lines] == [f"{name}epoch {e}" for e in range(3)]
    assert re.fullmatch(
        rf"{re.escape(name)}epoch 0: train loss {number}, val F1 -, val AP -, \d+\.\d s", lines[0]
    )
    assert re.fullmatch(
        rf"{re.escape(name)}epoch 1: train loss {number}, val F1 {number}, val AP {number}, .*",
        lines[1],
    )
    assert objects["trainer"].progress_bar_callback is None
    monkeypatch.setattr(training, "_is_terminal", lambda: True)
    _, objects = train(make_cfg("lstm_baseline", *common, out="tty"))
    assert objects["trainer"].progress_bar_callback is not None
    assert not [x for x in capsys.readouterr().out.splitlines() if " epoch " in x]


def test_help_lists_the_trainer_groups_only():
    proc = subprocess.run(
        [sys.executable, "train.py", "--help"], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    groups = proc.stdout.split("== Configuration groups ==")[1].split("== Config ==")[0]
    listed = [line.split(":")[0] for line in groups.splitlines()[2:] if line.strip()]
    # the groups of train.yaml's defaults list, and no others (not the generator's dataset/)
    defaults = OmegaConf.load(CONF_DIR / "train.yaml").defaults
    own = [next(iter(d)).removeprefix("optional ") for d in defaults if not isinstance(d, str)]
    assert sorted(listed) == sorted(own) and "dataset" not in listed
    models = sorted(p.stem for p in (CONF_DIR / "model").glob("*.yaml"))
    assert "model: " + ", ".join(models) in groups


SPATIAL = ["data.file=spatial_fixed.h5", "data.name=spatial_fixed", "logger=none",
           "trainer=quick", "trainer.max_epochs=1", "trainer.limit_train_batches=2"]  # fmt: skip


def test_relational_and_rigidity_train_on_3d_keypoints(make_cfg, spatial_dir, tmp_path):
    metrics, objects = train(make_cfg("relational", *SPATIAL, data=spatial_dir))
    assert metrics["data"] == "spatial_fixed" and 0.0 <= metrics["test"]["f1"] <= 1.0
    assert objects["datamodule"].tensors.keypoints.shape[-1] == 3
    with h5py.File(tmp_path / "run" / "predictions.h5") as f:
        assert f["keypoints"].shape[-1] == 3
    # fresh 3-D turns, noise and merged scenes per batch; a camera view of each training scene
    aug = ["augment.similarity=true", "augment.noise=0.02", "augment.merge=0.5",
           "augment.camera.enabled=true", "augment.camera.tilt=[0,60]"]  # fmt: skip
    metrics, _ = train(make_cfg("relational", *SPATIAL, *aug, data=spatial_dir, out="aug"))
    assert 0.0 <= metrics["test"]["f1"] <= 1.0
    # the physics baseline measures distances in 3-D: rigid links keep theirs exactly
    metrics, _ = train(make_cfg("rigidity", *SPATIAL, data=spatial_dir, out="rig"))
    assert metrics["test"]["recall"] == 1.0


@pytest.mark.parametrize("model", ["transformer", "lstm_baseline"])
def test_feature_models_refuse_3d_keypoints_in_one_line(make_cfg, spatial_dir, model):
    with pytest.raises(DataError, match="holds 3-D keypoints") as err:
        train(make_cfg(model, *SPATIAL, data=spatial_dir))
    assert "\n" not in str(err.value) and "model=relational" in str(err.value)
    # seen through a camera, the scenes are 2-D images the feature models read
    camera = ["corrupt.camera.enabled=true", "corrupt.camera.tilt=[0,45]",
              "corrupt.parts=[train,val,test]", "trainer.fast_dev_run=true"]  # fmt: skip
    metrics, objects = train(make_cfg(model, *SPATIAL, *camera, data=spatial_dir))
    assert objects["datamodule"].tensors.keypoints.shape[-1] == 2
    assert "camera tilt 0-45" in metrics["corrupt"]


@pytest.mark.parametrize("trainer", ["default", "quick"])
def test_early_stopping_cannot_end_a_default_run_before_its_budget(trainer):
    """Runs that sit on a plateau for 20 epochs leave it later (Table 5.2, lstm_jerk dynamic):
    the default profiles train their whole budget and test the best validation epoch."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[f"trainer={trainer}"])
    assert cfg.callbacks.early_stopping.patience >= cfg.trainer.max_epochs
    assert cfg.callbacks.model_checkpoint.monitor == cfg.callbacks.early_stopping.monitor


def test_the_long_profile_is_the_default_with_more_epochs():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        default = compose("train", overrides=["trainer=default"])
        long = compose("train", overrides=["trainer=long"])
    assert long.trainer.max_epochs > default.trainer.max_epochs
    # it trains at least the default's budget before early stopping can end it
    assert long.callbacks.early_stopping.patience >= default.trainer.max_epochs
    a, b = (OmegaConf.to_container(c.trainer, resolve=False) for c in (long, default))
    assert {k: v for k, v in a.items() if k != "max_epochs"} == {
        k: v for k, v in b.items() if k != "max_epochs"
    }


def test_the_transformer_trains_on_scenes_with_keypoints_left_out(make_cfg):
    """augment.remove (the transformer's recipe): every training batch leaves keypoints out through the mask (a fresh draw
    per batch, at least 3 kept); validation and test scenes stay whole. The options that change
    raw positions still refuse a feature model."""
    from structure_learning.training.run import build_datamodule

    dm = build_datamodule(make_cfg("transformer", "augment.remove=0.5"))
    dm.setup("fit")
    whole = dm.tensors.valid
    kept, total = 0, 0
    for batch in [b for _ in range(3) for b in dm.train_dataloader()]:
        ep = batch["episode"]
        assert (batch["mask"] <= whole[ep]).all()  # only real keypoints are left out
        assert (batch["mask"].sum(1) >= torch.minimum(whole[ep].sum(1), torch.tensor(3))).all()
        kept, total = kept + int(batch["mask"].sum()), total + int(whole[ep].sum())
    assert 0 < kept < total
    for batch in dm.val_dataloader():
        assert torch.equal(batch["mask"], dm.tensors.valid[batch["episode"]])
    dm0 = build_datamodule(make_cfg("transformer", "augment.remove=0"))
    dm0.setup("fit")
    for batch in dm0.train_dataloader():
        assert torch.equal(batch["mask"], dm0.tensors.valid[batch["episode"]])
    for model, option in (
        ("transformer", "augment.noise=0.02"),
        ("transformer", "augment.merge=0.5"),
        ("lstm_baseline", "augment.remove=0.2"),
    ):
        with pytest.raises(DataError, match="reads features") as err:
            build_datamodule(make_cfg(model, option))
        assert "\n" not in str(err.value)


def test_a_model_reads_the_features_its_config_names(make_cfg):
    """model.features goes over `features` for that model only (the transformer's log PSD),
    and reaches the DataModule and so the checkpoint; an unknown setting is one line."""
    from structure_learning.training.run import build_datamodule

    assert build_datamodule(make_cfg("transformer")).features["log_psd"] is True
    assert build_datamodule(make_cfg("lstm_freq_jerk")).features["log_psd"] is False
    with pytest.raises(DataError, match="model.features.psd_log is not a feature setting") as err:
        build_datamodule(make_cfg("transformer", "+model.features.psd_log=true"))
    assert "\n" not in str(err.value)


def test_the_config_id_is_a_hash_of_the_resolved_config():
    """Any setting that changes what a run computes changes the id; the seed, paths, hydra,
    resume and an evaluated checkpoint do not."""
    from structure_learning.training.runs import config_id

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        ids = {
            o: config_id(compose("train", overrides=["model=lstm_context", *o]))
            for o in [(), ("model.net.nearest=3",), ("augment.copies=0",), ("trainer=default",),
                      ("features.stride=4",), ("seed=3",), ("paths.data_dir=/elsewhere",),
                      ("resume=true",), ("checkpoint=/a/run",)]
        }  # fmt: skip
    same = {ids[o] for o in ids if not o or o[0].split("=")[0] in ("seed", "paths.data_dir",
                                                                   "resume", "checkpoint")}  # fmt: skip
    assert len(same) == 1
    changed = [ids[o] for o in ids if ids[o] not in same]
    assert len(set(changed)) == 4


def test_val_threshold_reports_the_test_part_at_the_validation_parts_best_cut(make_cfg, tmp_path):
    fixed, objects = train(make_cfg("lstm_baseline", "data=seen", "trainer.max_epochs=3"))
    cut = fixed["val_threshold"]["threshold"]
    assert fixed["threshold"] == 0.5
    assert fixed["val_threshold"]["test_at_fixed"] == {
        k: fixed["test"][k] for k in ("precision", "recall", "f1")
    }
    # the validation pass is not logged as a test: the one test row is the test part's
    import csv

    (log,) = (tmp_path / "run").rglob("metrics.csv")
    tests = [r for r in csv.DictReader(log.open()) if r.get("test_f1")]
    assert len(tests) == 1
    assert float(tests[0]["test_f1"]) == pytest.approx(fixed["test"]["f1"], abs=1e-6)
    # the cut is the F1-best one of the validation part, from the best checkpoint's weights
    dm, module, trainer = (objects[k] for k in ("datamodule", "module", "trainer"))
    val = dm.parts["val"]
    trainer.test(module, dataloaders=dm.val_dataloader(), verbose=False)
    n_kp = dm.episodes.arrays["n_keypoints"][val].astype(np.int64)
    probs = module.test_probabilities(val, dm.k_max, n_kp)
    adjacency = dm.episodes.arrays["adjacency"][val]
    assert (cut, fixed["val_threshold"]["val_f1"]) == M.f1_best_threshold(probs, adjacency, n_kp)
    with pytest.raises(DataError, match="model.threshold must be a probability, not 'half'"):
        train(make_cfg("lstm_baseline", "model.threshold=half", out="bad"))
