"""The thesis tables: which cells go in which table, in which order, beside which thesis
numbers, as JSON (`cell_json`) and as Markdown (`table_md`, `family_md`)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from structure_learning.reporting.cells import TEST_METRICS, Cell, Stat

THESIS_MODELS = ("lstm_baseline", "lstm_jerk", "lstm_freq_jerk", "lstm_context", "transformer")
KINEMATICS = ("fixed", "dynamic")


@dataclass(frozen=True)
class TableSpec:
    name: str
    title: str
    data: str
    thesis_key: str | None


TABLES = (
    TableSpec("table_5_1", "Table 5.1: seen topologies", "seen", "table_5_1_seen"),
    TableSpec("table_5_2", "Table 5.2: unseen topologies", "unseen", "table_5_2_unseen"),
    TableSpec(
        "table_5_3",
        "Table 5.3: two arms per scene (train on 3- and 4-link pairs, test on 5-link pairs)",
        "multi",
        "table_5_3_multi_unseen",
    ),
)


def shown_path(path: str | Path) -> str:
    """A run path as the report shows it: relative to the working directory (the repository,
    where the commands run) when it lies below it, so a report reads the same on any machine."""
    p = Path(path)
    try:
        return p.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(p)


def thesis_results() -> dict:
    """The thesis' published numbers (percent), shipped as package data."""
    return json.loads(files("structure_learning").joinpath("thesis_results.json").read_text())


def order(values: Sequence[str], first: Sequence[str]) -> list[str]:
    return [v for v in first if v in values] + sorted(v for v in set(values) if v not in first)


def sort_cells(cells: Sequence[Cell]) -> list[Cell]:
    """Thesis order: the five thesis models first, then others by name; fixed before dynamic."""
    models = order([c.model for c in cells], THESIS_MODELS)
    kins = order([c.kinematics for c in cells], KINEMATICS)
    return sorted(
        cells,
        key=lambda c: (models.index(c.model), kins.index(c.kinematics), c.data, c.config_id),
    )


def pct(stat: Stat | None, digits: int = 2) -> str:
    """'87.24 ± 1.03' for a fraction's mean ± std in percent; one value alone; '–' for none."""
    if stat is None or stat.mean is None:
        return "–"
    if stat.std is None:
        return f"{100 * stat.mean:.{digits}f}"
    return f"{100 * stat.mean:.{digits}f} ± {100 * stat.std:.{digits}f}"


def _thesis_f1(thesis: dict, spec: TableSpec, cell: Cell) -> float | None:
    """The thesis' F1 of this cell's model and kinematics, in percent, if it published one."""
    table = thesis.get(spec.thesis_key or "", {})
    value = table.get(cell.model, {})
    return value.get(cell.kinematics) if isinstance(value, dict) else None


def _thesis_fp_rate(thesis: dict, spec: TableSpec, cell: Cell) -> float | None:
    table = thesis.get(spec.thesis_key or "", {})
    if cell.model != "transformer":  # the thesis' FP rate belongs to its transformer runs
        return None
    return table.get("inter_structure_fp_rate_percent", {}).get(cell.kinematics)


def cell_json(cell: Cell, spec: TableSpec | None, thesis: dict) -> dict:
    f1 = _thesis_f1(thesis, spec, cell) if spec else None
    fp = _thesis_fp_rate(thesis, spec, cell) if spec else None
    return {
        "model": cell.model,
        "data": cell.data,
        "kinematics": cell.kinematics,
        "config_id": cell.config_id,
        "trainer": cell.trainer,
        "n": len(cell.runs),
        "seeds": cell.seeds,
        "runs": [shown_path(r.path) for r in cell.runs],
        "dropped_repeats": [shown_path(p) for p in cell.dropped],
        "test": {m: cell.stat(m).to_json() for m in TEST_METRICS},
        "per_family_f1": {f: s.to_json() for f, s in cell.per_family_f1().items()},
        "run_time_s": cell.run_time().to_json(),
        "thesis_f1": None if f1 is None else f1 / 100,
        "thesis_inter_structure_fp_rate": None if fp is None else fp / 100,
    }


def row_labels(cells: Sequence[Cell]) -> dict[tuple, str]:
    """Row labels: the model name, with the config id where one model has several configs."""
    counts: dict[tuple, int] = {}
    for c in cells:
        counts[(c.model, c.data, c.kinematics)] = counts.get((c.model, c.data, c.kinematics), 0) + 1
    return {c.key: c.label(counts[(c.model, c.data, c.kinematics)] > 1) for c in cells}


def table_md(spec: TableSpec | None, cells: Sequence[Cell], thesis: dict) -> list[str]:
    multi = spec is not None and spec.data == "multi"
    head = ["Model", "Kinematics"] + ([] if spec else ["Data"])
    head += ["n", "F1 % (ours)", "F1 % (thesis)", "Δ F1", "Precision %", "Recall %", "AP %"]
    if multi:
        head += ["Inter-structure FP % (ours)", "(thesis)"]
    head += ["Time / run (s)", "Trainer", "Config"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    labels = row_labels(cells)
    for c in sort_cells(cells):
        f1 = c.stat("f1")
        ref = _thesis_f1(thesis, spec, c) if spec else None
        delta = "–" if ref is None or f1.mean is None else f"{100 * f1.mean - ref:+.2f}"
        row = [labels[c.key], c.kinematics] + ([] if spec else [c.data])
        row += [
            str(len(c.runs)),
            pct(f1),
            "–" if ref is None else f"{ref:.2f}",
            delta,
            pct(c.stat("precision")),
            pct(c.stat("recall")),
            pct(c.stat("ap")),
        ]
        if multi:
            fp = _thesis_fp_rate(thesis, spec, c)
            row += [pct(c.stat("inter_structure_fp_rate")), "–" if fp is None else f"{fp:.1f}"]
        rt = c.run_time()
        time_s = "–" if rt.mean is None else f"{rt.mean:.{0 if rt.mean >= 10 else 1}f}"
        row += [time_s, c.trainer, f"`{c.config_id}`"]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def family_md(cells: Sequence[Cell]) -> list[str]:
    """Per-family F1 (percent, mean ± std over seeds), one row per cell."""
    fams = sorted({f for c in cells for f in c.per_family_f1()})
    if not fams:
        return []
    labels = row_labels(cells)
    lines = [
        "| Model | Kinematics | " + " | ".join(fams) + " |",
        "|" + "---|" * (len(fams) + 2),
    ]
    for c in sort_cells(cells):
        per = c.per_family_f1()
        lines.append(
            f"| {labels[c.key]} | {c.kinematics} | "
            + " | ".join(pct(per.get(f)) for f in fams)
            + " |"
        )
    return lines
