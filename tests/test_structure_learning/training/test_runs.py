"""No code from a foreign file runs. A crafted, truncated or foreign checkpoint at every entry
point (train.py checkpoint=, resume=true, evaluate, export, predict --checkpoint) ends in one
line on stderr that names the file, exit status 2, no traceback, and its payload never runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import numpy.testing._private.utils as numpy_testing_utils
import pytest
import torch
import yaml
from helpers.configs import SMALL_NETS, compose_train

from structure_learning.data import DataError
from structure_learning.inference.cli import main as cli
from structure_learning.reporting import robustness as evaluate
from structure_learning.training.run import train
from structure_learning.training.runs import load_training_checkpoint

ROOT = Path(__file__).resolve().parents[3]
MODEL = ["model=lstm_baseline", *SMALL_NETS["lstm_baseline"]]


class _Shell:
    """Unpickled, this runs a shell command (what a crafted checkpoint did before)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


class _NumpyExec(_Shell):
    """The same through a NumPy function that `exec`s its argument: trusting a library by its
    module name (as export once did for numpy) is not enough."""

    def __reduce__(self):
        code = f"open({str(self.marker)!r}, 'w').close()"
        return (numpy_testing_utils.runstring, (code, {}))


def write_bad(path: Path, kind: str, marker: Path, real: Path) -> str:
    """A bad checkpoint of `kind` at `path`; returns the words its error must hold."""
    if kind in ("shell", "numpy"):
        payload = (_Shell if kind == "shell" else _NumpyExec)(marker)
        info = {"model": "lstm_baseline", "model_kwargs": {}, "level": "pair"}
        torch.save({"structure_learning": info, "state_dict": {}, "callbacks": payload}, path)
        return "posix.system" if kind == "shell" else "numpy.testing._private.utils.runstring"
    if kind == "truncated":
        data = real.read_bytes()
        path.write_bytes(data[: len(data) // 2])
        return "cannot be read"
    torch.save({"weights": torch.zeros(3)}, path)  # foreign: a torch file, not ours
    return "no 'structure_learning' entry"


KINDS = ["shell", "numpy", "truncated", "foreign"]


def assert_refused(rc: int, err: str, path: Path, words: str, marker: Path) -> None:
    assert not marker.exists(), "the file's payload ran"
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and str(path) in lines[0] and words in lines[0], err
    assert "Traceback" not in err


@pytest.fixture(scope="module")
def trained(data_dir, tmp_path_factory) -> Path:
    """A finished one-epoch run directory (config.yaml, metrics.json, checkpoints)."""
    out = tmp_path_factory.mktemp("trained") / "run"
    train(
        compose_train([*MODEL, "data=seen", "trainer.max_epochs=1", "logger=none"], data_dir, out)
    )
    return out


def _train_py(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "train.py", *args], cwd=ROOT, capture_output=True, text=True, timeout=300
    )


def test_train_py_checkpoint(data_dir, trained, tmp_path):
    marker, bad = tmp_path / "ran", tmp_path / "bad.ckpt"
    words = write_bad(bad, "shell", marker, trained / "checkpoints" / "best.ckpt")
    common = [*MODEL, "data=seen", f"paths.data_dir={data_dir}", "features.nperseg=16"]
    proc = _train_py([*common, f"checkpoint={bad}", f"hydra.run.dir={tmp_path / 'r'}"])
    assert_refused(proc.returncode, proc.stderr, bad, words, marker)


def test_train_py_resume_over_a_tampered_last_ckpt(data_dir, trained, tmp_path):
    marker, run = tmp_path / "ran", tmp_path / "r"
    (run / "checkpoints").mkdir(parents=True)
    last = run / "checkpoints" / "last.ckpt"
    words = write_bad(last, "shell", marker, trained / "checkpoints" / "best.ckpt")
    common = [*MODEL, "data=seen", f"paths.data_dir={data_dir}", "features.nperseg=16"]
    proc = _train_py([*common, "resume=true", f"hydra.run.dir={run}"])
    assert_refused(proc.returncode, proc.stderr, last, words, marker)
    assert "remove it to start afresh" in proc.stderr


@pytest.mark.parametrize("kind", KINDS)
def test_train_checkpoint_and_resume_in_process(data_dir, trained, tmp_path, kind):
    marker, run = tmp_path / "ran", tmp_path / "r"
    (run / "checkpoints").mkdir(parents=True)
    bad = run / "checkpoints" / "last.ckpt"
    words = write_bad(bad, kind, marker, trained / "checkpoints" / "best.ckpt")
    for extra in ([f"checkpoint={bad}"], ["resume=true"]):
        cfg = compose_train([*MODEL, "data=seen", "logger=none", *extra], data_dir, run)
        with pytest.raises(DataError) as err:
            train(cfg)
        assert str(bad) in str(err.value) and words in str(err.value)
    assert not marker.exists()


@pytest.mark.parametrize("kind", KINDS)
def test_evaluate(trained, tmp_path, capsys, kind):
    marker, run = tmp_path / "ran", tmp_path / "run"
    shutil.copytree(trained, run)
    best = run / "checkpoints" / "best.ckpt"
    words = write_bad(best, kind, marker, trained / "checkpoints" / "best.ckpt")
    with pytest.raises(SystemExit) as done:
        evaluate.main(["noise", str(run), "--sigmas", "0", "--out", str(tmp_path / "e")])
    assert_refused(done.value.code, capsys.readouterr().err, best, words, marker)


def test_evaluate_builds_nothing_a_run_config_names(trained, tmp_path, capsys):
    """A run's config.yaml is read from someone else's folder too; `_target_` is a call."""
    marker, run = tmp_path / "ran", tmp_path / "run"
    shutil.copytree(trained, run)
    config = run / "config.yaml"
    cfg = yaml.safe_load(config.read_text())
    code = f"open({str(marker)!r}, 'w').close()"
    cfg["trainer"]["plugins"] = {"_target_": "builtins.exec", "_args_": [code]}
    config.write_text(yaml.safe_dump(cfg))
    with pytest.raises(SystemExit) as done:
        evaluate.main(["noise", str(run), "--sigmas", "0", "--out", str(tmp_path / "e")])
    assert_refused(done.value.code, capsys.readouterr().err, config, "builtins.exec", marker)
    config.write_text("model: [unclosed\n")
    with pytest.raises(SystemExit) as done:
        evaluate.main(["noise", str(run), "--sigmas", "0", "--out", str(tmp_path / "e")])
    assert_refused(done.value.code, capsys.readouterr().err, config, "not the config", marker)


@pytest.mark.parametrize("kind", KINDS)
def test_export(trained, tmp_path, capsys, kind):
    marker = tmp_path / "ran"
    bad = tmp_path / "run" / "checkpoints" / "last.ckpt"  # a run folder: its best is looked up
    bad.parent.mkdir(parents=True)
    words = write_bad(bad, kind, marker, trained / "checkpoints" / "best.ckpt")
    for source in (bad, bad.parent.parent):
        rc = cli(["export", str(source), "--out", str(tmp_path / "m.pt")])
        assert_refused(rc, capsys.readouterr().err, bad, words, marker)
    assert not (tmp_path / "m.pt").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_predict_checkpoint(trained, tmp_path, capsys, kind):
    marker, bad = tmp_path / "ran", tmp_path / "model.pt"
    write_bad(bad, kind, marker, trained / "checkpoints" / "best.ckpt")
    words = "is not a structure-learning model file"
    t = np.linspace(0, 1, 80)[:, None]
    np.save(
        tmp_path / "k.npy",
        np.stack([np.cos(3 * t + np.arange(3)), np.sin(2 * t + np.arange(3))], -1),
    )
    rc = cli(["predict", str(tmp_path / "k.npy"), "--checkpoint", str(bad)])
    assert_refused(rc, capsys.readouterr().err, bad, words, marker)


def test_checkpoints_hold_plain_python_and_older_ones_still_load(trained, tmp_path):
    """What train.py writes needs no allowed class at all; a checkpoint of the earlier format
    (NumPy's RNG state, NumPy floats) loads through the short list of NumPy classes."""
    for ckpt in (trained / "checkpoints").glob("*.ckpt"):
        assert torch.serialization.get_unsafe_globals_in_checkpoint(ckpt) == []
        torch.load(ckpt, weights_only=True)
    old = torch.load(trained / "checkpoints" / "last.ckpt", weights_only=True)
    old["rng"]["numpy"] = np.random.get_state()
    old["optimizer_states"][0]["param_groups"][0]["lr"] = np.float64(1e-3)
    torch.save(old, tmp_path / "old.ckpt")
    assert load_training_checkpoint(tmp_path / "old.ckpt")["rng"]["numpy"][0] == "MT19937"


def test_a_run_leaves_its_record_and_a_second_run_skips(make_cfg, tmp_path, capsys):
    """records=DIR: the run's resolved config (no paths) and metrics.json (with its git commit)
    land in one small folder per run; the same run again is skipped and returns the record."""
    from structure_learning.training.run import train

    records = tmp_path / "records"
    cfg = make_cfg("lstm_baseline", "trainer.max_epochs=1", f"records={records}")
    first, objects = train(cfg)
    (folder,) = [p.parent for p in records.rglob("metrics.json")]
    assert folder.name == "seed0"
    assert folder.parent.name == f"unseen-fixed-lstm_baseline-{first['config_id']}"
    assert json.loads((folder / "metrics.json").read_text()) == json.loads(json.dumps(first))
    assert "paths" not in (folder / "config.yaml").read_text().split("\nmodel:")[0]
    assert "git_commit" in first and objects
    assert sum(p.stat().st_size for p in folder.iterdir()) < 64_000
    again, objects = train(make_cfg("lstm_baseline", "trainer.max_epochs=1", f"records={records}"))
    assert objects == {} and again == json.loads(json.dumps(first))
    assert "run skipped" in capsys.readouterr().out
    # another seed or setting is another run
    other, objects = train(
        make_cfg("lstm_baseline", "trainer.max_epochs=1", f"records={records}", "seed=1")
    )
    assert objects and len(list(records.rglob("metrics.json"))) == 2
