"""The ablation of docs/results.md: from the first defaults to the recipe, one change a row,
`lstm_baseline` on Table 5.2's unseen split, seeds 0-2, generated from run records.

    python -m structure_learning.reporting.ablation --run [--jobs 2]   # the runs not yet recorded
    python -m structure_learning.reporting.ablation [RECORDS] --write  # the table into the docs
    python -m structure_learning.reporting.ablation [RECORDS] --check  # exit 1 if stale

`ROWS` is the one definition of the rows: each adds its overrides to today's recipe of
`experiment=table_5_2 model=lstm_baseline`, and each row's config id is composed from conf/ the
same way, so a record of another config never reaches the table. `--run` runs every row at both
kinematics (`train.py -m ... records=RECORDS`), skipping a run whose record exists, so it resumes
where it stopped; RECORDS is docs/results/ablation. The last row is the recipe itself, whose runs
are those of the thesis tables (docs/results/records), read from there too.
"""

from __future__ import annotations

import argparse
import functools
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from structure_learning.reporting.cells import Cell, Stat, group_runs
from structure_learning.reporting.docs_tables import RECORDS as THESIS_RECORDS
from structure_learning.reporting.docs_tables import ROOT, blocks_main, percent
from structure_learning.training.runs import find_runs

RECORDS = ROOT / "docs" / "results" / "ablation"
BASE = ("experiment=table_5_2", "model=lstm_baseline")
SEEDS = 3
KINEMATICS = ("fixed", "dynamic")
#: at most 20 epochs of 50 batches, patience 10: the rows that change only inputs and bias
QUICK = ("trainer=quick", "callbacks.early_stopping.patience=10")
FIRST_INPUTS = ("features.range=[0.0,1.0]", "features.stride=4", "model.output_bias=null")


@dataclass(frozen=True)
class AblationRow:
    change: str  # what the row adds to the row above
    overrides: tuple[str, ...]


ROWS = (
    AblationRow(
        "the first defaults: per-signal scaling to [0, 1], every 4th frame, logit bias 0, `quick`",
        QUICK + ("features.scaling=signal",) + FIRST_INPUTS,
    ),
    AblationRow(
        "one range per episode (`features.scaling=episode`)",
        QUICK + ("features.scaling=episode",) + FIRST_INPUTS,
    ),  # fmt: skip
    AblationRow(
        "bias at the log-odds of the training links (`model.output_bias=prior`)",
        QUICK + ("features.scaling=episode", "features.range=[0.0,1.0]", "features.stride=4"),
    ),
    AblationRow(
        "inputs centred (`features.range=[-1,1]`)",
        QUICK + ("features.scaling=episode", "features.stride=4"),
    ),  # fmt: skip
    AblationRow("every 8th frame (`features.stride=8`)", QUICK + ("features.scaling=episode",)),
    AblationRow(
        "one range per signal fitted on the training part (`features.scaling=dataset`)", QUICK
    ),  # fmt: skip
    AblationRow(
        "the `default` profile (up to 60 epochs of the whole training part), patience 20",
        ("trainer=default", "callbacks.early_stopping.patience=20"),
    ),  # fmt: skip
    AblationRow("100 epochs, patience 60 (`trainer=long`): **the recipe**", ()),
)


@functools.cache
def config_ids() -> tuple[dict[str, str], ...]:
    """Per row, kinematics -> the config id of the row's runs (composed from conf/ once)."""
    from hydra import compose, initialize_config_dir

    import structure_learning.training  # noqa: F401  (the structured configs)
    from structure_learning.training.runs import config_id

    out = []
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        for row in ROWS:
            out.append({
                kin: config_id(compose("train", [*BASE, f"kinematics={kin}", *row.overrides]))
                for kin in KINEMATICS
            })  # fmt: skip
    return tuple(out)


def cells(records: str | Path, ids: Sequence[dict[str, str]]) -> list[dict[str, Cell | None]]:
    """Per row, kinematics -> the cell of its records (seeds below SEEDS), or None; `ids` as
    `config_ids` gives them. The recipe's records are read from the thesis tables' too."""
    runs, _ = find_runs([records, THESIS_RECORDS])
    runs = [r for r in runs if r.seed < SEEDS]
    by_key = {c.key: c for c in group_runs(runs)}
    return [{k: by_key.get(("lstm_baseline", "unseen", k, i[k])) for k in KINEMATICS} for i in ids]


def _f1(cell: Cell | None) -> Stat:
    return cell.stat("f1") if cell else Stat(None, None, 0)


def table_md(records: str | Path = RECORDS) -> list[str]:
    head = ["row", "change (each adds to the row above)", "fixed F1 %", "dynamic F1 %"]
    head += ["against the row above", "seeds", "config (fixed, dynamic)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    previous: dict[str, Stat] = {}
    all_ids = config_ids()
    for n, (row, found, ids) in enumerate(zip(ROWS, cells(records, all_ids), all_ids), 1):
        f1 = {kin: _f1(found[kin]) for kin in KINEMATICS}
        shown, deltas = [], []
        for kin in KINEMATICS:
            s = f1[kin]
            shown.append(percent(s))
            before = previous.get(kin)
            if s.mean is not None and before is not None and before.mean is not None:
                deltas.append(f"{100 * (s.mean - before.mean):+.2f}")
            else:
                deltas.append("–")
        seeds = "/".join(str(f1[kin].n) for kin in KINEMATICS)
        config = ", ".join(f"`{ids[kin][:6]}`" for kin in KINEMATICS)
        cols = [str(n), row.change, *shown, " / ".join(deltas) if n > 1 else "–", seeds, config]
        lines.append("| " + " | ".join(cols) + " |")
        previous = f1
    return lines


def commands(records: str | Path = RECORDS, jobs: int = 2) -> list[list[str]]:
    """The train.py multiruns of every row (a recorded run is skipped by train.py itself)."""
    out = []
    for row in ROWS[:-1]:  # the recipe's runs are the thesis tables' (make sweep)
        cmd = [sys.executable, str(ROOT / "train.py"), "-m", *BASE, "kinematics=fixed,dynamic"]
        cmd += [f"seed=range({SEEDS})", *row.overrides, f"records={records}"]
        cmd += ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"]
        out.append(cmd)
    return out


def blocks(records: str | Path = RECORDS) -> dict[str, list[str]]:
    return {"ablation": table_md(records)}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--run" in argv:
        parser = argparse.ArgumentParser(prog="python -m structure_learning.reporting.ablation")
        parser.add_argument("--run", action="store_true", help="the runs not yet recorded")
        parser.add_argument("--jobs", type=int, default=2, help="runs side by side")
        parser.add_argument("--records", default=str(RECORDS))
        args = parser.parse_args(argv)
        if args.jobs < 1:
            print(f"error: --jobs {args.jobs}: give at least 1", file=sys.stderr)
            return 2
        for cmd in commands(args.records, args.jobs):
            print("$ " + " ".join(cmd[1:]), flush=True)
            if subprocess.run(cmd, cwd=ROOT).returncode != 0:
                print("error: a run failed (its command is above)", file=sys.stderr)
                return 1
        return 0
    return blocks_main(
        argv,
        "structure_learning.reporting.ablation",
        __doc__,
        RECORDS,
        "ablation run records",
        blocks,
        (ROOT / "docs" / "results.md",),
        "python -m structure_learning.reporting.ablation --write",
    )


if __name__ == "__main__":
    raise SystemExit(main())
