"""bench/val_test.py: validation against test per cell, from the runs' metrics.json."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from helpers.runs import write_run

ROOT = Path(__file__).resolve().parents[3]


def _bench():
    spec = importlib.util.spec_from_file_location("val_test", ROOT / "bench" / "val_test.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _with_best(run: Path, best: int, val_f1: float, val_recall: float) -> None:
    p = run / "metrics.json"
    m = json.loads(p.read_text())
    m["best_epoch"] = best
    m["history"][best].update(val_f1=val_f1, val_recall=val_recall)
    p.write_text(json.dumps(m))


def test_cells_average_the_best_epoch_against_the_test_split(tmp_path, capsys):
    val_test = _bench()
    a = write_run(tmp_path, seed=0, f1=0.70, recall=0.80, predictions=False)
    b = write_run(tmp_path, seed=1, f1=0.80, recall=0.90, predictions=False)
    other = write_run(tmp_path, config_id="bbbbbbbbbbbb", seed=0, predictions=False)
    _with_best(a, 1, 0.90, 0.96)  # the tested epoch, not the last one
    _with_best(b, 2, 0.80, 0.94)
    _with_best(other, 0, 0.5, 0.5)
    rows = {r["config"]: r for r in val_test.cell_rows([tmp_path])}
    assert set(rows) == {"aaaaaa", "bbbbbb"}
    r = rows["aaaaaa"]
    assert r["n"] == 2
    assert r["val_f1"] == pytest.approx(85.0) and r["test_f1"] == pytest.approx(75.0)
    assert r["val_recall"] == pytest.approx(95.0) and r["test_recall"] == pytest.approx(85.0)
    assert r["best_epochs"] == (1, 2)
    assert val_test.main([str(tmp_path)]) == 0
    assert "| 95.00 | 85.00 | 10.00 | 1-2 |" in capsys.readouterr().out


def test_runs_without_a_validation_history_are_left_out(tmp_path, capsys):
    val_test = _bench()
    write_run(tmp_path, predictions=False)  # history without val_recall or best_epoch
    assert val_test.cell_rows([tmp_path]) == []
    assert val_test.main([str(tmp_path / "missing")]) == 0
    assert "no runs" in capsys.readouterr().out
