"""The ablation table of docs/results.md is generated from its run records."""

from __future__ import annotations

import json

from structure_learning.reporting import ablation as A
from structure_learning.training.runs import METRICS


def test_the_ablation_table_is_the_records():
    """Fails when the table in docs/results.md differs from what the committed records give:
    run `python -m structure_learning.reporting.ablation --write`."""
    assert A.main(["--check"]) == 0
    assert "<!-- generated:ablation -->" in (A.ROOT / "docs" / "results.md").read_text()


def test_a_row_takes_its_own_config_and_seeds_below_three(tmp_path):
    ids = A.config_ids()
    assert len(ids) == len(A.ROWS) == 8
    assert len({i[k] for i in ids for k in A.KINEMATICS}) == 16  # every row its own config
    for seed, f1 in ((0, 0.70), (1, 0.72), (5, 0.10)):
        for cid in (ids[1]["fixed"], "0123456789ab"):  # row 2's config, and another
            folder = tmp_path / f"unseen-fixed-lstm_baseline-{cid}" / f"seed{seed}"
            folder.mkdir(parents=True)
            metrics = {"model": "lstm_baseline", "data": "unseen", "kinematics": "fixed",
                       "seed": seed, "config_id": cid, "trainer": "quick",
                       "test": {"f1": f1 if cid == ids[1]["fixed"] else 0.2}}  # fmt: skip
            (folder / METRICS).write_text(json.dumps(metrics))
    found = A.cells(tmp_path, ids)
    assert found[0]["fixed"] is None and found[1]["dynamic"] is None
    assert found[1]["fixed"].seeds == [0, 1]  # seed 5 is past the ablation's seeds
    line = next(x for x in A.table_md(tmp_path) if x.startswith("| 2 |"))
    assert "| 71.00 ± 1.41 | not run yet | – / – | 2/0 |" in line


def test_every_row_but_the_recipe_runs_as_one_multirun_into_the_records(tmp_path):
    cmds = A.commands(tmp_path, jobs=2)
    assert len(cmds) == len(A.ROWS) - 1  # the recipe's runs are the thesis tables'
    for cmd, row in zip(cmds, A.ROWS):
        assert cmd[2:5] == ["-m", *A.BASE] and f"records={tmp_path}" in cmd
        assert "kinematics=fixed,dynamic" in cmd and "seed=range(3)" in cmd
        assert all(o in cmd for o in row.overrides)


def test_bad_jobs_is_one_line_and_exit_2(capsys):
    assert A.main(["--run", "--jobs", "0"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
