"""The report's tables: cells equal the mean and sample std of their runs; configs never mix."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers.runs import write_run

from structure_learning.reporting import report, tables
from structure_learning.reporting.cells import Stat, group_runs
from structure_learning.training.runs import find_runs


def _cell(doc: dict, table: str, **match) -> dict:
    found = [c for c in doc["tables"][table]["cells"] if all(c[k] == v for k, v in match.items())]
    assert len(found) == 1, found
    return found[0]


def test_report_cells_are_mean_and_sample_std_of_seeds(tmp_path: Path):
    f1s, precisions = [0.81, 0.77, 0.86], [0.7, 0.75, 0.72]
    for seed, (f1, p) in enumerate(zip(f1s, precisions)):
        write_run(tmp_path / "runs", seed=seed, f1=f1, precision=p, families={"five": f1 - 0.1})
    doc = report.build_report([tmp_path / "runs"], tmp_path / "out")

    cell = _cell(doc, "table_5_2", model="transformer", kinematics="fixed")
    assert cell["n"] == 3 and cell["seeds"] == [0, 1, 2]
    assert cell["test"]["f1"]["mean"] == pytest.approx(np.mean(f1s))
    assert cell["test"]["f1"]["std"] == pytest.approx(np.std(f1s, ddof=1))
    assert cell["test"]["precision"]["mean"] == pytest.approx(np.mean(precisions))
    assert cell["test"]["precision"]["std"] == pytest.approx(np.std(precisions, ddof=1))
    assert cell["per_family_f1"]["five"]["mean"] == pytest.approx(np.mean(f1s) - 0.1)
    assert cell["thesis_f1"] == pytest.approx(0.83)
    assert cell["test"]["inter_structure_fp_rate"]["n"] == 0

    md = (tmp_path / "out" / "results.md").read_text()
    shown = f"{100 * np.mean(f1s):.2f} ± {100 * np.std(f1s, ddof=1):.2f}"
    row = next(line for line in md.splitlines() if line.startswith("| transformer | fixed"))
    assert shown in row and "| 3 |" in row and "83.00" in row
    assert "ddof=1" in md
    assert json.loads((tmp_path / "out" / "results.json").read_text()) == doc


def test_report_never_mixes_configs(tmp_path: Path):
    for seed in range(2):
        write_run(tmp_path / "runs", seed=seed, config_id="aaaaaaaaaaaa", f1=0.5, predictions=False)
        write_run(tmp_path / "runs", seed=seed, config_id="bbbbbbbbbbbb", f1=0.9, predictions=False)
    doc = report.build_report([tmp_path / "runs"], tmp_path / "out")
    a = _cell(doc, "table_5_2", config_id="aaaaaaaaaaaa")
    b = _cell(doc, "table_5_2", config_id="bbbbbbbbbbbb")
    assert (a["test"]["f1"]["mean"], a["n"]) == (pytest.approx(0.5), 2)
    assert (b["test"]["f1"]["mean"], b["n"]) == (pytest.approx(0.9), 2)
    md = (tmp_path / "out" / "results.md").read_text()
    assert "transformer (aaaaaa)" in md and "transformer (bbbbbb)" in md


def test_report_tables_by_data_and_other_models(tmp_path: Path):
    runs = tmp_path / "runs"
    write_run(runs, model="lstm_context", data="seen", kinematics="dynamic", f1=0.93)
    write_run(runs, model="my_gnn", data="seen", kinematics="fixed", f1=0.6, predictions=False)
    write_run(runs, model="transformer", data="multi", kinematics="dynamic", f1=0.7, fp_rate=0.02)
    write_run(runs, model="transformer", data="custom", f1=0.4, predictions=False)
    doc = report.build_report([runs], tmp_path / "out")

    assert _cell(doc, "table_5_1", model="lstm_context")["thesis_f1"] == pytest.approx(0.93)
    assert _cell(doc, "table_5_1", model="my_gnn")["thesis_f1"] is None
    multi = _cell(doc, "table_5_3", model="transformer")
    assert multi["test"]["inter_structure_fp_rate"]["mean"] == pytest.approx(0.02)
    assert multi["thesis_inter_structure_fp_rate"] == pytest.approx(0.025)
    assert _cell(doc, "other", data="custom")["n"] == 1
    assert doc["tables"]["table_5_2"]["cells"] == []
    md = (tmp_path / "out" / "results.md").read_text()
    assert "Inter-structure FP" in md and "| my_gnn | fixed |" in md
    assert md.index("| lstm_context |") < md.index("| my_gnn |")  # thesis models first


def test_report_counts_a_repeated_seed_once(tmp_path: Path):
    write_run(tmp_path / "a", seed=0, f1=0.5, predictions=False)
    write_run(tmp_path / "b", seed=0, f1=0.7, predictions=False)  # written later: kept
    cells = group_runs(find_runs([tmp_path])[0])
    assert len(cells) == 1 and len(cells[0].runs) == 1 and len(cells[0].dropped) == 1
    assert cells[0].stat("f1").mean == pytest.approx(0.7)


def test_report_skips_files_that_are_not_runs(tmp_path: Path):
    write_run(tmp_path, predictions=False)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "metrics.json").write_text('{"val_loss": 1}')
    runs, notes = find_runs([tmp_path, tmp_path / "absent"])
    assert len(runs) == 1 and len(notes) == 1 and "not a training run" in notes[0]


def test_report_without_runs_says_what_to_do(tmp_path: Path, capsys):
    assert report.main([str(tmp_path), "--out", str(tmp_path / "out")]) == 1
    assert "make demo" in capsys.readouterr().err


def test_stat_of_one_value_has_no_std():
    assert Stat.of([0.5]) == Stat(0.5, None, 1)
    assert Stat.of([None, float("nan")]) == Stat(None, None, 0)
    assert tables.pct(Stat(0.5, None, 1)) == "50.00"


def test_report_warns_when_a_cell_mixes_dataset_files(tmp_path: Path):
    import h5py

    for seed in range(2):
        run = write_run(tmp_path / "runs", seed=seed)
        with h5py.File(run / "predictions.h5", "a") as f:
            f.attrs["dataset"] = f"data/set{seed}.h5"
    doc = report.build_report([tmp_path / "runs"], tmp_path / "out")
    assert len(doc["warnings"]) == 1 and "data/set1.h5" in doc["warnings"][0]
    assert (
        "- warning: cell transformer/unseen/fixed" in (tmp_path / "out" / "results.md").read_text()
    )


def test_report_names_runs_relative_to_where_it_runs(tmp_path: Path, monkeypatch):
    """results.json names runs as the repository sees them (relative to the working
    directory), not by absolute paths of the machine that ran them."""
    write_run(tmp_path / "runs", seed=0, f1=0.8)
    monkeypatch.chdir(tmp_path)
    doc = report.build_report([tmp_path / "runs"], tmp_path / "out")
    cell = _cell(doc, "table_5_2", model="transformer", kinematics="fixed")
    assert doc["run_dirs"] == ["runs"]
    assert cell["runs"] and all(r.startswith("runs/") for r in cell["runs"]), cell["runs"]
