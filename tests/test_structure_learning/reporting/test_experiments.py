"""Every conf/experiment/* file runs through the multirun path with fast_dev_run, and the
report builds its table from the runs it leaves."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from arms.schema import write_episodes

ROOT = Path(__file__).resolve().parents[3]
EXPERIMENTS = sorted((ROOT / "conf" / "experiment").glob("*.yaml"))
DATA = {"table_5_1": "seen", "table_5_2": "unseen", "table_5_3": "multi"}


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> Path:
    """Tiny synthetic datasets of the four settings the experiments read."""
    from structure_learning.data.synthetic import synthetic_episodes

    d = tmp_path_factory.mktemp("data")
    for name, dynamic, objects in (
        ("fixed", False, 1),
        ("dynamic", True, 1),
        ("multi_fixed", False, 2),
        ("multi_dynamic", True, 2),
    ):
        eps = synthetic_episodes(n_per_family=2, t=64, seed=1, dynamic=dynamic, n_objects=objects)
        write_episodes(d / f"{name}.h5", eps)
    return d


def _sweep_params(path: Path) -> dict:
    return yaml.safe_load(path.read_text())["hydra"]["sweeper"]["params"]


def test_report_experiment_files_span_their_table():
    assert [p.stem for p in EXPERIMENTS] == ["table_5_1", "table_5_2", "table_5_3"]
    for path in EXPERIMENTS:
        text = path.read_text()
        assert text.startswith("# @package _global_")
        params = _sweep_params(path)
        assert params["kinematics"] == "fixed,dynamic" and params["seed"] == "range(10)"
        expected = {"table_5_3": "transformer"}.get(
            path.stem, "lstm_baseline,lstm_jerk,lstm_freq_jerk,lstm_context,transformer"
        )
        assert params.get("model", "transformer") == expected
        assert f"override /data: {DATA[path.stem]}" in text


def _run_sweep(experiment: str, narrow: list[str], data_dir: Path, tmp_path: Path) -> None:
    """Run the experiment's sweep (narrowed by `narrow`), one seed, fast_dev_run; check that
    one run per (model, kinematics) came out and that the report tabulates them."""
    logs = tmp_path / "logs"
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        "-m",
        f"experiment={experiment}",
        "seed=0",
        "++trainer.fast_dev_run=true",  # ++: set whether the profile names it or not
        f"paths.data_dir={data_dir}",
        f"paths.log_dir={logs}",
        f"paths.sweep_dir={logs / 'multirun'}",
        "logger=none",
        *narrow,
    ]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = [json.loads(p.read_text()) for p in sorted(logs.rglob("metrics.json"))]
    params = _sweep_params(ROOT / "conf" / "experiment" / f"{experiment}.yaml")
    params.update(dict(o.split("=", 1) for o in narrow))
    models = params.get("model", "transformer").split(",")
    got = sorted((m["model"], m["kinematics"]) for m in metrics)
    assert got == sorted((m, k) for m in models for k in ("fixed", "dynamic"))
    assert {m["data"] for m in metrics} == {DATA[experiment]}

    from structure_learning.reporting.report import build_report

    doc = build_report([logs], tmp_path / "report")
    table = doc["tables"][experiment]
    assert len(table["cells"]) == len(got) and all(c["n"] == 1 for c in table["cells"])
    assert (tmp_path / "report" / "results.md").is_file()


#: the fast test narrows each sweep to one model (both kinematics); the slow one runs it all
NARROW = {"table_5_1": ["model=lstm_context"], "table_5_2": ["model=transformer"]}


@pytest.mark.parametrize("experiment", [p.stem for p in EXPERIMENTS])
def test_report_experiment_runs_as_multirun(experiment: str, data_dir: Path, tmp_path: Path):
    _run_sweep(experiment, NARROW.get(experiment, []), data_dir, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("experiment", [p.stem for p in EXPERIMENTS])
def test_report_experiment_full_sweep(experiment: str, data_dir: Path, tmp_path: Path):
    """Every model x kinematics of the file, one seed, fast_dev_run."""
    _run_sweep(experiment, [], data_dir, tmp_path)
