"""Validation against test, per cell: what a model learnt on the training topologies and how
much of it carries over to the test split.

    python bench/val_test.py [RUN_DIR ...]      # default: multirun/

Finds every finished run (metrics.json) under the given directories, groups them into cells
(model, data, kinematics, config id) as the report does, and prints per cell the mean over its
seeds of F1 and recall at the best validation epoch (the epoch whose weights are tested) and on
the test split, the recall lost between the two, and the range of the tested epochs. On `data=unseen` the validation split holds
the training topologies and the test split the unseen 5-link arm.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from structure_learning.reporting.cells import group_runs
from structure_learning.training.runs import find_runs


def cell_rows(dirs: list[Path]) -> list[dict]:
    """One row per cell: its key, seeds and the mean validation / test F1 and recall (%)."""
    runs, _notes = find_runs(dirs)
    rows = []
    for cell in group_runs(runs):
        val_f1, val_r, test_f1, test_r, epochs = [], [], [], [], []
        for run in cell.runs:
            m = run.metrics
            hist = {h["epoch"]: h for h in m.get("history", [])}
            best = hist.get(m.get("best_epoch"))
            if best is None or "val_recall" not in best:
                continue
            epochs.append(int(m["best_epoch"]))
            val_f1.append(best["val_f1"])
            val_r.append(best["val_recall"])
            test_f1.append(m["test"]["f1"])
            test_r.append(m["test"]["recall"])
        if not val_f1:
            continue
        rows.append(
            {
                "model": cell.model,
                "data": cell.data,
                "kinematics": cell.kinematics,
                "config": cell.config_id[:6],
                "n": len(val_f1),
                "val_f1": 100 * float(np.mean(val_f1)),
                "test_f1": 100 * float(np.mean(test_f1)),
                "val_recall": 100 * float(np.mean(val_r)),
                "test_recall": 100 * float(np.mean(test_r)),
                "best_epochs": (min(epochs), max(epochs)),
            }
        )
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="*", default=["multirun"], help="directories of runs")
    args = ap.parse_args(argv)
    dirs = [Path(d) for d in args.runs]
    if not any(d.exists() for d in dirs):
        print(f"no runs: none of {', '.join(map(str, dirs))} exists")
        return 0
    rows = cell_rows(dirs)
    if not rows:
        print("no finished runs with a validation history")
        return 0
    print(
        "| model | data | kinematics | config | n | val F1 | test F1 "
        "| val recall | test recall | recall lost | best epochs |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['model']} | {r['data']} | {r['kinematics']} | `{r['config']}` | {r['n']} "
            f"| {r['val_f1']:.2f} | {r['test_f1']:.2f} | {r['val_recall']:.2f} "
            f"| {r['test_recall']:.2f} | {r['val_recall'] - r['test_recall']:.2f} "
            f"| {r['best_epochs'][0]}-{r['best_epochs'][1]} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
