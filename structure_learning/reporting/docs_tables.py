"""The thesis tables of docs/results.md and the README's headline, generated from run records.

    python -m structure_learning.reporting.docs_tables [RECORDS] --write   # into the docs
    python -m structure_learning.reporting.docs_tables [RECORDS] --check   # exit 1 if stale

RECORDS (default docs/results/records, what `make sweep` writes) holds one folder per run
(`training.runs.write_record`). Every cell of Tables 5.1-5.3 is the recipe of today's configs:
its config id is composed from conf/ (`experiment=<table> model=<m> kinematics=<k>`), so a
record of another recipe never reaches the tables. A block of a doc lies between the lines
`<!-- generated:NAME -->` and `<!-- /generated:NAME -->`; `--write` replaces what is between
them and `--check` says which blocks differ from the records.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from structure_learning.reporting.cells import Cell, Stat, group_runs
from structure_learning.reporting.tables import KINEMATICS, TABLES, THESIS_MODELS, thesis_results
from structure_learning.training.runs import find_runs

ROOT = Path(__file__).resolve().parents[2]
RECORDS = ROOT / "docs" / "results" / "records"
DOCS = (ROOT / "docs" / "results.md", ROOT / "README.md")
#: the goals of a cell: mean >= thesis - 2, sample std <= 3, no seed below thesis - 10 (points)
GOAL_MEAN, GOAL_STD, GOAL_LOWEST = 2.0, 3.0, 10.0


@dataclass
class Row:
    table: str  # "5.1"
    model: str
    kinematics: str
    config_id: str
    thesis: float  # percent
    cell: Cell | None

    @property
    def f1(self) -> Stat:
        return self.cell.stat("f1") if self.cell else Stat(None, None, 0)

    @property
    def lowest(self) -> float | None:
        if not self.cell:
            return None
        return min(100 * r.metrics["test"]["f1"] for r in self.cell.runs)

    @property
    def met(self) -> bool | None:
        f1 = self.f1
        if f1.mean is None:
            return None
        return (
            100 * f1.mean >= self.thesis - GOAL_MEAN
            and (f1.std is None or 100 * f1.std <= GOAL_STD)
            and self.lowest >= self.thesis - GOAL_LOWEST
        )


def recipe_ids() -> dict[tuple[str, str, str], str]:
    """(table, model, kinematics) -> the config id of today's recipe of that cell."""
    from hydra import compose, initialize_config_dir

    import structure_learning.training  # noqa: F401  (the structured configs)
    from structure_learning.training.runs import config_id

    out = {}
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        for spec in TABLES:
            models = ("transformer",) if spec.data == "multi" else THESIS_MODELS
            for model in models:
                for kin in KINEMATICS:
                    overrides = [f"experiment={spec.name}", f"model={model}", f"kinematics={kin}"]
                    out[(spec.name, model, kin)] = config_id(compose("train", overrides))
    return out


def rows(records: str | Path = RECORDS) -> list[Row]:
    """The 22 cells of Tables 5.1-5.3, each with its records' cell (None where none ran)."""
    runs, _ = find_runs([records])
    cells = {c.key: c for c in group_runs(runs)}
    thesis = thesis_results()
    out = []
    for (table, model, kin), cid in recipe_ids().items():
        spec = next(s for s in TABLES if s.name == table)
        out.append(
            Row(
                table=table.removeprefix("table_").replace("_", "."),
                model=model,
                kinematics=kin,
                config_id=cid,
                thesis=float(thesis[spec.thesis_key][model][kin]),
                cell=cells.get((model, spec.data, kin, cid)),
            )
        )
    return out


def percent(stat: Stat) -> str:
    if stat.mean is None:
        return "not run yet"
    return f"{100 * stat.mean:.2f}" + ("" if stat.std is None else f" ± {100 * stat.std:.2f}")


def cells_md(all_rows: Sequence[Row]) -> list[str]:
    head = ["Table", "Model", "Kinematics", "Seeds", "F1 % (ours)", "F1 % (thesis)", "Δ F1"]
    head += ["Lowest seed", "Goals met", "Time / run (s)", "Trainer", "Config"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in all_rows:
        f1 = r.f1
        delta = "–" if f1.mean is None else f"{100 * f1.mean - r.thesis:+.2f}"
        lowest = "–" if r.lowest is None else f"{r.lowest:.2f}"
        met = {None: "–", True: "yes", False: "no"}[r.met]
        time_s = r.cell.run_time().mean if r.cell else None
        model = r.model
        fp = r.cell.stat("inter_structure_fp_rate") if r.cell else None
        if fp is not None and fp.mean is not None:  # Table 5.3: false links between the arms
            model += f" (inter-structure FP {100 * fp.mean:.2f} %)"
        cells = [r.table, model, r.kinematics, str(f1.n), percent(f1), f"{r.thesis:.2f}", delta]
        cells += [lowest, met, "–" if time_s is None else f"{time_s:.0f}"]
        cells += [r.cell.trainer if r.cell else "–", f"`{r.config_id[:6]}`"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def headline_md(all_rows: Sequence[Row]) -> list[str]:
    """The README's summary: per table, the cells run and the cells at their goals."""
    lines = ["| Table | Cells run (seeds) | Cells at their goals | Mean Δ F1 against the thesis |"]
    lines.append("|---|---|---|---|")
    for table in ("5.1", "5.2", "5.3"):
        group = [r for r in all_rows if r.table == table]
        ran = [r for r in group if r.f1.mean is not None]
        seeds = sum(r.f1.n for r in ran)
        met = sum(1 for r in ran if r.met)
        delta = f"{sum(100 * r.f1.mean - r.thesis for r in ran) / len(ran):+.2f}" if ran else "–"
        lines.append(f"| {table} | {len(ran)} of {len(group)} ({seeds}) | {met} | {delta} |")
    return lines


def blocks(records: str | Path = RECORDS) -> dict[str, list[str]]:
    all_rows = rows(records)
    return {"thesis-cells": cells_md(all_rows), "thesis-headline": headline_md(all_rows)}


def replace_blocks(text: str, generated: dict[str, list[str]]) -> tuple[str, list[str]]:
    """`text` with every generated block it holds replaced; and the names of those that
    changed."""
    changed = []
    for name, lines in generated.items():
        start, end = f"<!-- generated:{name} -->", f"<!-- /generated:{name} -->"
        if start not in text:
            continue
        head, rest = text.split(start, 1)
        old, tail = rest.split(end, 1)
        new = "\n" + "\n".join(lines) + "\n"
        if old != new:
            changed.append(name)
        text = head + start + new + end + tail
    return text, changed


def blocks_main(
    argv: Sequence[str] | None,
    module: str,
    doc: str,
    source: Path,
    what: str,
    make_blocks,
    docs: Sequence[Path],
    fix: str,
) -> int:
    """The command line of a generator of doc blocks: `python -m MODULE [SOURCE] --write |
    --check`, SOURCE a folder (`what` names it in the error) that `make_blocks` reads; `fix`
    is what the stale message tells to run."""
    parser = argparse.ArgumentParser(prog=f"python -m {module}", description=doc.split("\n")[0])
    parser.add_argument("source", nargs="?", default=str(source))
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="replace the blocks in the docs")
    mode.add_argument("--check", action="store_true", help="exit 1 where a block is stale")
    args = parser.parse_args(argv)
    if not Path(args.source).is_dir():
        print(f"error: {args.source} is not a folder of {what}", file=sys.stderr)
        return 2
    generated = make_blocks(args.source)
    stale = []
    for path in docs:
        text, changed = replace_blocks(path.read_text(), generated)
        if args.write and changed:
            path.write_text(text)
        stale += [f"{path.relative_to(ROOT)}: {name}" for name in changed]
    if args.check and stale:
        print(f"stale generated blocks (run {fix}): " + ", ".join(stale), file=sys.stderr)
        return 1
    for line in stale:
        print(f"wrote {line}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return blocks_main(
        argv,
        "structure_learning.reporting.docs_tables",
        __doc__,
        RECORDS,
        "run records",
        blocks,
        DOCS,
        "`make report`",
    )


if __name__ == "__main__":
    sys.exit(main())
