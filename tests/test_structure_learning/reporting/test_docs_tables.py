"""The thesis tables in docs/results.md and the README are generated from the run records."""

from __future__ import annotations

import json

from structure_learning.reporting import docs_tables as D
from structure_learning.training.runs import METRICS


def test_the_docs_tables_are_the_records():
    """Fails when a table in the docs differs from what the committed records give: run
    `make report` (python -m structure_learning.reporting.docs_tables --write)."""
    assert D.main(["--check"]) == 0
    for doc in D.DOCS:
        assert "<!-- generated:" in doc.read_text(), doc


def test_a_record_of_the_recipe_fills_its_cell_and_others_do_not(tmp_path):
    rows = D.rows(tmp_path)  # no records: 22 cells, none run
    assert len(rows) == 22 and all(r.cell is None for r in rows)
    cell = next(
        r for r in rows if (r.table, r.model, r.kinematics) == ("5.2", "lstm_jerk", "fixed")
    )
    for seed, f1 in ((0, 0.80), (1, 0.82)):
        for cid in (cell.config_id, "0123456789ab"):  # the recipe's id, and another recipe's
            folder = tmp_path / f"unseen-fixed-lstm_jerk-{cid}" / f"seed{seed}"
            folder.mkdir(parents=True)
            metrics = {"model": "lstm_jerk", "data": "unseen", "kinematics": "fixed",
                       "seed": seed, "config_id": cid, "trainer": "long", "run_time_s": 100.0,
                       "test": {"f1": f1 if cid == cell.config_id else 0.1}}  # fmt: skip
            (folder / METRICS).write_text(json.dumps(metrics))
    got = next(r for r in D.rows(tmp_path) if r.config_id == cell.config_id)
    assert got.f1.n == 2 and abs(got.f1.mean - 0.81) < 1e-12 and got.lowest == 80.0
    assert got.met is True  # thesis 73.11: above it, std 1.41, lowest seed above 63.11
    table = "\n".join(D.cells_md(D.rows(tmp_path)))
    assert "81.00 ± 1.41" in table and "10.00" not in table
    assert "| 5.2 | 1 of 10 (2) | 1 |" in "\n".join(D.headline_md(D.rows(tmp_path)))


def test_table_5_3_rows_carry_the_inter_structure_false_positive_rate(tmp_path):
    cell = next(r for r in D.rows(tmp_path) if r.table == "5.3" and r.kinematics == "fixed")
    for seed, rate in ((0, 0.0002), (1, 0.0006)):
        folder = tmp_path / f"multi-fixed-transformer-{cell.config_id}" / f"seed{seed}"
        folder.mkdir(parents=True)
        metrics = {"model": "transformer", "data": "multi", "kinematics": "fixed",
                   "seed": seed, "config_id": cell.config_id, "trainer": "default",
                   "test": {"f1": 0.81, "inter_structure_fp_rate": rate}}  # fmt: skip
        (folder / METRICS).write_text(json.dumps(metrics))
    table = "\n".join(D.cells_md(D.rows(tmp_path)))
    assert "| 5.3 | transformer (inter-structure FP 0.04 %) | fixed | 2 |" in table
    assert "| 5.3 | transformer | dynamic | 0 |" in table  # no record: no rate


def test_blocks_are_replaced_between_their_markers():
    text = "a\n<!-- generated:x -->\nold\n<!-- /generated:x -->\nb\n"
    new, changed = D.replace_blocks(text, {"x": ["new"], "y": ["unused"]})
    assert new == "a\n<!-- generated:x -->\nnew\n<!-- /generated:x -->\nb\n" and changed == ["x"]
    assert D.replace_blocks(new, {"x": ["new"]})[1] == []


def test_a_missing_records_folder_is_one_line_and_exit_2(tmp_path, capsys):
    assert D.main([str(tmp_path / "none"), "--check"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
