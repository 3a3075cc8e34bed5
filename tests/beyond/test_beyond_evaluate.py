"""`python -m structure_learning.evaluate`: trained runs scored under noise and on other files."""

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from arms.schema import read_episodes
from structure_learning.evaluate import main
from structure_learning.synthetic import write_synthetic_datasets
from structure_learning.training import train

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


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
    from structure_learning.evaluate import EvaluateError, _setting_cfg, _source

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
    from structure_learning.report import build_report

    root, data, out = runs
    main(["noise", str(out["rigidity"]), "--sigmas", "0.1", "--out", str(tmp_path / "ev")])
    doc = build_report([out["rigidity"], tmp_path / "ev"], tmp_path / "report", n_samples=1)
    assert doc["n_runs"] == 1  # the training run only
    assert any("1 evaluations of trained checkpoints" in note for note in doc["skipped"])
