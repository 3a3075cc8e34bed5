"""`python -m structure_learning.reporting.robustness`: trained runs scored under noise and on other files."""

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from arms.schema import read_episodes
from structure_learning.data.synthetic import write_synthetic_datasets
from structure_learning.reporting.robustness import main
from structure_learning.training.run import train

CONF_DIR = Path(__file__).resolve().parents[3] / "conf"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    data = root / "data"
    write_synthetic_datasets(data, n_per_family=3, t=60, seed=0)
    out = {}
    for name, extra in [
        ("relational", ["model.net.hidden=8", "model.net.message_layers=1", "trainer=quick",
                        "trainer.max_epochs=2", "trainer.limit_train_batches=2"]),
        ("rigidity", []),
    ]:  # fmt: skip
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(
                "train",
                overrides=[
                    f"model={name}",
                    f"paths.data_dir={data}",
                    f"paths.output_dir={root / name}",
                    "features.nperseg=16",
                    *extra,
                ],
            )
        train(cfg)
        out[name] = root / name
    return root, data, out


def test_noise_sweep_writes_one_run_per_setting_and_a_summary(runs, tmp_path, capsys):
    root, data, out = runs
    assert main(["noise", str(out["relational"]), str(out["rigidity"]),
                 "--sigmas", "0", "0.2", "--out", str(tmp_path)]) == 0  # fmt: skip
    summary = json.loads((tmp_path / "evaluate.json").read_text())
    assert summary["settings"] == ["noise=0", "noise=0.2"]
    rows = {r["model"]: r for r in summary["rows"]}
    clean = json.loads((out["relational"] / "metrics.json").read_text())
    # sigma 0 reproduces the training run's own test score
    assert rows["relational"]["f1"]["noise=0"]["mean"] == pytest.approx(clean["test"]["f1"])
    rig = json.loads((out["rigidity"] / "metrics.json").read_text())
    assert rows["rigidity"]["f1"]["noise=0"]["mean"] == pytest.approx(rig["test"]["f1"])
    noisy = json.loads((tmp_path / "runs" / "rigidity" / "noise=0.2" / "metrics.json").read_text())
    assert noisy["corrupt"] == "noise 0.2 on test" and noisy["cv_threshold"] == rig["cv_threshold"]
    assert (tmp_path / "evaluate.png").is_file() and "noise=0.2" in (
        tmp_path / "evaluate.md"
    ).read_text()
    # the physics baseline refitted on the noisy training part is a row of its own
    main(["noise", str(out["rigidity"]), "--sigmas", "0.2", "--refit-physics",
          "--out", str(tmp_path / "refit")])  # fmt: skip
    refit = json.loads((tmp_path / "refit" / "evaluate.json").read_text())
    assert {r["model"] for r in refit["rows"]} == {"rigidity", "rigidity refit"}
    fitted = json.loads(
        (
            tmp_path
            / "refit"
            / "runs"
            / f"{out['rigidity'].name},refit"
            / "noise=0.2"
            / "metrics.json"
        ).read_text()
    )
    assert fitted["cv_threshold"] > rig["cv_threshold"]  # noise needs a looser threshold
    # a second call finds the finished evaluations and redoes none
    capsys.readouterr()
    main(["noise", str(out["rigidity"]), "--sigmas", "0", "0.2", "--out", str(tmp_path)])
    assert capsys.readouterr().out.count("done before") == 2


def test_size_scores_every_episode_of_other_files_by_k(runs, tmp_path):
    root, data, out = runs
    other = data / "multi_fixed.h5"
    assert main(["size", str(out["relational"]), "--data", str(other), "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "evaluate.json").read_text())
    row = summary["rows"][0]
    n = read_episodes(other)["n_keypoints"]
    assert sorted(int(k) for k in row["f1_by_n_keypoints"]) == sorted(set(n.tolist()))
    # and per structure family of the file, in evaluate.json and evaluate.md
    families = sorted(set(read_episodes(other)["structure"].tolist()))
    assert sorted(row["f1_by_family"]) == families
    md = (tmp_path / "evaluate.md").read_text()
    assert "F1 % against the structure family" in md and all(f in md for f in families)
    run = json.loads(
        (tmp_path / "runs" / "relational" / "data=multi_fixed" / "metrics.json").read_text()
    )
    assert run["data"] == "multi_fixed" and run["test"]["n_pairs"] == int((n * (n - 1) // 2).sum())


def test_missing_and_frames_corrupt_the_test_part_as_asked(runs, tmp_path):
    root, data, out = runs
    assert main(["missing", str(out["relational"]), str(out["rigidity"]),
                 "--rates", "0", "0.3", "--out", str(tmp_path / "m")]) == 0  # fmt: skip
    summary = json.loads((tmp_path / "m" / "evaluate.json").read_text())
    assert summary["settings"] == ["missing=0", "missing=0.3"]
    clean = json.loads((out["relational"] / "metrics.json").read_text())
    rows = {r["model"]: r for r in summary["rows"]}
    assert rows["relational"]["f1"]["missing=0"]["mean"] == pytest.approx(clean["test"]["f1"])
    lost = json.loads(
        (tmp_path / "m" / "runs" / "relational" / "missing=0.3" / "metrics.json").read_text()
    )
    assert lost["corrupt"] == "missing 0.3 on test"
    assert "probability that a keypoint is missing" in (tmp_path / "m" / "evaluate.md").read_text()
    assert main(["frames", str(out["relational"]), "--lengths", "30",
                 "--out", str(tmp_path / "f")]) == 0  # fmt: skip
    short = json.loads(
        (tmp_path / "f" / "runs" / "relational" / "frames=30" / "metrics.json").read_text()
    )
    assert short["corrupt"] == "n_frames 30 on test"
    assert short["test"]["n_pairs"] == clean["test"]["n_pairs"]
    # a model of positions only is scored on clips shorter than the features' Welch segment
    from structure_learning.reporting.robustness import EvaluateError, _setting_cfg, _source

    metrics, cfg = _source(out["relational"])
    cfg.features.nperseg = 58
    c = _setting_cfg(cfg, metrics, out["relational"], tmp_path / "x", "frames", 25)
    assert c.corrupt.n_frames == 25 and c.features.nperseg == 25
    cfg.model.name = "transformer"  # reads the features: its input cannot shrink with T
    with pytest.raises(EvaluateError, match="cannot be scored on clips of 25 frames"):
        _setting_cfg(cfg, metrics, out["relational"], tmp_path / "x", "frames", 25)
    assert _setting_cfg(cfg, metrics, out["relational"], tmp_path / "x", "frames", 58)


def test_bad_input_is_one_line_and_exit_2(runs, tmp_path, capsys):
    root, data, out = runs
    for argv, message in [
        (["noise", str(tmp_path)], "has no config.yaml"),
        (["size", str(out["relational"]), "--data", str(tmp_path / "none.h5")], "does not exist"),
        (["noise", str(out["rigidity"]), "--sigmas", "-1"], "must be >= 0"),
        (["missing", str(out["rigidity"]), "--rates", "1"], "must be in [0, 1)"),
        (["frames", str(out["rigidity"]), "--lengths", "8"], "must be >= 16"),
    ]:
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out", str(tmp_path / "o")])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1


def test_report_leaves_evaluations_out_of_the_tables(runs, tmp_path):
    from structure_learning.reporting.report import build_report

    root, data, out = runs
    main(["noise", str(out["rigidity"]), "--sigmas", "0.1", "--out", str(tmp_path / "ev")])
    doc = build_report([out["rigidity"], tmp_path / "ev"], tmp_path / "report", n_samples=1)
    assert doc["n_runs"] == 1  # the training run only
    assert any("1 evaluations of trained checkpoints" in note for note in doc["skipped"])


@pytest.fixture(scope="module")
def spatial_run(runs):
    """A relational run trained on a 3-D synthetic file (x-y-z keypoints)."""
    from arms.schema import write_episodes
    from structure_learning.data.synthetic import synthetic_episodes

    root, _, _ = runs
    data = root / "spatial_data"
    write_episodes(data / "spatial.h5", synthetic_episodes(3, 60, seed=2, dim=3), overwrite=True)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=["model=relational", f"paths.data_dir={data}", "data.file=spatial.h5",
                       "data.name=spatial", f"paths.output_dir={root / 'relational_3d'}",
                       "features.nperseg=16", "model.net.hidden=8", "model.net.message_layers=1",
                       "trainer=quick", "trainer.max_epochs=2", "trainer.limit_train_batches=2",
                       "augment.camera.enabled=true", "augment.camera.tilt=[0,30]"],
        )  # fmt: skip
    train(cfg)
    return root / "relational_3d"


def test_view_scores_every_tilt_and_perspective_of_planar_and_spatial_runs(
    runs, spatial_run, tmp_path, capsys
):
    import h5py

    root, data, out = runs
    runs_in = [str(out["relational"]), str(out["rigidity"]), str(spatial_run)]
    assert main(["view", *runs_in, "--tilts", "0", "60", "--perspective", "0", "0.3",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    summary = json.loads((tmp_path / "evaluate.json").read_text())
    names = ["tilt=0,perspective=0", "tilt=60,perspective=0",
             "tilt=0,perspective=0.3", "tilt=60,perspective=0.3"]  # fmt: skip
    assert summary["settings"] == names and summary["kind"] == "view"
    assert [(v["tilt"], v["perspective"]) for v in summary["views"]] == [
        (0, 0), (60, 0), (0, 0.3), (60, 0.3)
    ]  # fmt: skip
    rows = {(r["model"], r["data"]): r for r in summary["rows"]}
    # a frontal orthographic view turns and shifts the scene only: the clean scores stay
    for run, key in [(out["rigidity"], ("rigidity", "unseen")),
                     (out["relational"], ("relational", "unseen"))]:  # fmt: skip
        clean = json.loads((run / "metrics.json").read_text())["test"]["f1"]
        assert rows[key]["f1"]["tilt=0,perspective=0"]["mean"] == pytest.approx(clean, abs=0.02)
    # rigid links are no longer rigid in a tilted image: the physics baseline loses links
    rig = rows[("rigidity", "unseen")]["f1"]
    assert rig["tilt=60,perspective=0.3"]["mean"] < rig["tilt=0,perspective=0"]["mean"] - 0.05
    assert rows[("relational", "spatial")]["trained_with"].startswith("augment.camera tilt 0-30")
    one = tmp_path / "runs" / spatial_run.name / "tilt=60,perspective=0.3"
    m = json.loads((one / "metrics.json").read_text())
    clean = json.loads((spatial_run / "metrics.json").read_text())
    assert m["corrupt"].startswith("camera tilt 60 azimuth 0-360 perspective 0.3 roll 0-360")
    assert m["test"]["n_pairs"] == clean["test"]["n_pairs"] and m["data"] == "spatial"
    with h5py.File(one / "predictions.h5") as f:
        assert f["keypoints"].shape[-1] == 2  # the 3-D scenes, projected
    assert (tmp_path / "evaluate.png").is_file()
    assert "camera tilt (deg) and perspective" in (tmp_path / "evaluate.md").read_text()
    capsys.readouterr()
    main(["view", str(out["rigidity"]), "--tilts", "0", "60", "--perspective", "0",
          "--out", str(tmp_path)])  # fmt: skip
    assert capsys.readouterr().out.count("done before") == 2
    for argv, message in [
        (["view", str(out["rigidity"]), "--tilts", "90"], "tilts must be in [0, 90)"),
        (["view", str(out["rigidity"]), "--perspective", "1"], "perspectives must be in [0, 1)"),
    ]:
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip()
        assert exc.value.code == 2 and message in err and len(err.splitlines()) == 1
