"""The thesis tables and figures from finished training runs: `python -m structure_learning.report`.

    python -m structure_learning.report [RUN_DIRS...] --out reports/

reads every `metrics.json` (and the `predictions.h5` beside it) under RUN_DIRS (default:
multirun/ and outputs/) and writes `results.md` (tables, embedded PNG figures) and
`results.json` (the same numbers, as fractions) into --out. Runs are grouped into cells by
(model, data, kinematics, config_id); seeds are aggregated as mean and sample std (ddof=1).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib.resources import files
from pathlib import Path

from structure_learning.reporting import figures as figs
from structure_learning.reporting.cells import TEST_METRICS, Cell, Stat, group_runs
from structure_learning.training.runs import find_runs

DEFAULT_DIRS = ("multirun", "outputs")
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


def _shown_path(path: str | Path) -> str:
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


def _order(values: Sequence[str], first: Sequence[str]) -> list[str]:
    return [v for v in first if v in values] + sorted(v for v in set(values) if v not in first)


def sort_cells(cells: Sequence[Cell]) -> list[Cell]:
    """Thesis order: the five thesis models first, then others by name; fixed before dynamic."""
    models = _order([c.model for c in cells], THESIS_MODELS)
    kins = _order([c.kinematics for c in cells], KINEMATICS)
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


def _cell_json(cell: Cell, spec: TableSpec | None, thesis: dict) -> dict:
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
        "runs": [_shown_path(r.path) for r in cell.runs],
        "dropped_repeats": [_shown_path(p) for p in cell.dropped],
        "test": {m: cell.stat(m).to_json() for m in TEST_METRICS},
        "per_family_f1": {f: s.to_json() for f, s in cell.per_family_f1().items()},
        "run_time_s": cell.run_time().to_json(),
        "thesis_f1": None if f1 is None else f1 / 100,
        "thesis_inter_structure_fp_rate": None if fp is None else fp / 100,
    }


def _labels(cells: Sequence[Cell]) -> dict[tuple, str]:
    """Row labels: the model name, with the config id where one model has several configs."""
    counts: dict[tuple, int] = {}
    for c in cells:
        counts[(c.model, c.data, c.kinematics)] = counts.get((c.model, c.data, c.kinematics), 0) + 1
    return {c.key: c.label(counts[(c.model, c.data, c.kinematics)] > 1) for c in cells}


def _table_md(spec: TableSpec | None, cells: Sequence[Cell], thesis: dict) -> list[str]:
    multi = spec is not None and spec.data == "multi"
    head = ["Model", "Kinematics"] + ([] if spec else ["Data"])
    head += ["n", "F1 % (ours)", "F1 % (thesis)", "Δ F1", "Precision %", "Recall %", "AP %"]
    if multi:
        head += ["Inter-structure FP % (ours)", "(thesis)"]
    head += ["Time / run (s)", "Trainer", "Config"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    labels = _labels(cells)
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


def _family_md(cells: Sequence[Cell]) -> list[str]:
    """Per-family F1 (percent, mean ± std over seeds), one row per cell."""
    fams = sorted({f for c in cells for f in c.per_family_f1()})
    if not fams:
        return []
    labels = _labels(cells)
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


def _slug(*parts: str) -> str:
    return "_".join(re.sub(r"[^A-Za-z0-9.-]+", "-", p) for p in parts)


def draw_figures(
    cells: Sequence[Cell], fig_dir: Path, n_samples: int = 4, notes: list[str] | None = None
) -> dict[str, dict]:
    """Every figure of every (data, kinematics) setting; {setting: {figure kind: path}}.

    A setting's figures use the lowest seed with a predictions.h5 of each cell for the sample
    predictions and the PSD distribution, and every seed for the missed-link curve. A figure
    that cannot be drawn (say, a predictions.h5 still being written) is left out with a line
    in `notes`.
    """
    notes = [] if notes is None else notes

    def attempt(kind: str, setting: str, fn, *args):
        try:
            return fn(*args)
        except (OSError, KeyError, ValueError, IndexError) as err:
            notes.append(f"figure {kind} of {setting} left out: {type(err).__name__}: {err}")
            return None

    fig_dir.mkdir(parents=True, exist_ok=True)
    datas = _order([c.data for c in cells], [t.data for t in TABLES])
    kins = _order([c.kinematics for c in cells], KINEMATICS)
    settings = sorted(
        {(c.data, c.kinematics) for c in cells},
        key=lambda s: (datas.index(s[0]), kins.index(s[1])),
    )
    out: dict[str, dict] = {}
    for data, kin in settings:
        group = sort_cells([c for c in cells if (c.data, c.kinematics) == (data, kin)])
        labels = _labels(group)
        name = f"{data} / {kin}"
        made: dict = {}
        curves = [(labels[c.key], *c.val_f1_curve()) for c in group]
        path = attempt(
            "val_f1",
            name,
            figs.val_f1_figure,
            curves,
            fig_dir / f"val_f1_{_slug(data, kin)}.png",
            f"Validation F1 per epoch, {name} (mean ± std over seeds)",
        )
        if path:
            made["val_f1"] = path
        with_preds = [
            (labels[c.key], [r.predictions for r in c.runs if r.predictions]) for c in group
        ]
        with_preds = [(label, paths) for label, paths in with_preds if paths]
        if with_preds:
            first = [(label, paths[0]) for label, paths in with_preds]
            path = attempt(
                "samples",
                name,
                figs.sample_predictions_figure,
                first,
                fig_dir / f"samples_{_slug(data, kin)}.png",
                f"Sample test predictions, {name} (first seed of each model)",
                n_samples,
            )
            if path:
                made["samples"] = path
            path = attempt(
                "psd_rmse",
                name,
                figs.psd_rmse_figure,
                first[0][1],
                fig_dir / f"psd_rmse_{_slug(data, kin)}.png",
                f"RMSE between the Welch PSDs of keypoint pairs, {name} test episodes",
            )
            if path:
                made["psd_rmse"] = path
            result = attempt(
                "missed_by_length",
                name,
                figs.missed_by_length_figure,
                with_preds,
                fig_dir / f"missed_by_length_{_slug(data, kin)}.png",
                f"True links missed per link-length bin, {name} (mean over seeds)",
            )
            if result:
                made["missed_by_length"], made["missed_by_length_numbers"] = result
        out[f"{data}/{kin}"] = made
    return out


FIGURE_TEXT = {
    "samples": (
        "Sample predictions (thesis Fig. 5.1, 5.2)",
        "True skeleton (top row) and each model's prediction of the same test episodes at "
        "their first frame: green links are right, red dashed links are false, orange dotted "
        "links are missed. Keypoint colours tell the objects apart.",
    ),
    "psd_rmse": (
        "PSD similarity of linked and unlinked pairs (thesis Fig. 5.3)",
        "Distribution of the RMSE between the PSD signals the models read (Welch PSD of each "
        "keypoint coordinate, min-max scaled, `structure_learning.features`) of the x and of "
        "the y coordinates of every keypoint pair of the test episodes.",
    ),
    "missed_by_length": (
        "Missed links per link length (thesis Fig. 5.4)",
        "Percentage of the true links predicted absent, per bin of the link's mean length; "
        "each line is a model's mean over its seeds.",
    ),
    "val_f1": (
        "Validation F1 per epoch",
        "Mean over seeds, shaded ± one sample std, from each run's metrics.json history.",
    ),
}


def _is_evaluation(metrics: dict) -> bool:
    """A scored checkpoint, or a run whose test part alone was corrupted (its training was
    clean: its score belongs to a robustness table, not to the clean cell)."""
    corrupt = str(metrics.get("corrupt", "none"))
    parts = corrupt.rsplit(" on ", 1)[-1].split("/") if corrupt != "none" else []
    return bool(metrics.get("evaluated_checkpoint")) or (bool(parts) and "train" not in parts)


def build_report(run_dirs: Sequence[str | Path], out_dir: str | Path, n_samples: int = 4) -> dict:
    """Write results.md, results.json and figures/ into `out_dir`; return the JSON document."""
    out_dir = Path(out_dir)
    runs, skipped = find_runs(run_dirs)
    if not runs:
        where = ", ".join(str(d) for d in run_dirs)
        raise FileNotFoundError(
            f"no training runs (metrics.json) under {where}: run `make demo` or `make sweep` first"
        )
    # scores of trained checkpoints under other conditions (structure_learning.evaluate) are
    # not training runs of a table cell: counted, left out of the tables
    evaluations = [r for r in runs if _is_evaluation(r.metrics)]
    runs = [r for r in runs if not _is_evaluation(r.metrics)]
    if evaluations:
        skipped = [
            *skipped,
            f"{len(evaluations)} evaluations of trained checkpoints (checkpoint= or corrupt=; "
            f"summarised by structure_learning.evaluate) left out of the tables",
        ]
    cells = group_runs(runs)
    thesis = thesis_results()
    out_dir.mkdir(parents=True, exist_ok=True)
    figure_notes: list[str] = []
    figures = draw_figures(cells, out_dir / "figures", n_samples, figure_notes)
    warnings = [
        f"cell {'/'.join(c.key)} holds runs on different dataset files: {', '.join(c.datasets())}"
        for c in cells
        if len(c.datasets()) > 1
    ] + figure_notes
    dropped = [_shown_path(p) for c in cells for p in c.dropped]

    doc: dict = {
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "run_dirs": [_shown_path(d) for d in run_dirs],
        "n_runs": sum(len(c.runs) for c in cells),
        "aggregation": "mean and sample standard deviation (ddof=1) over seeds; std null for n=1",
        "units": "fractions in [0, 1], thesis values included",
        "skipped": skipped,
        "warnings": warnings,
        "dropped_repeats": dropped,
        "tables": {},
        "figures": {
            s: {
                k: (v.relative_to(out_dir).as_posix() if isinstance(v, Path) else v)
                for k, v in made.items()
            }
            for s, made in figures.items()
        },
    }
    md = [
        "# Results: the thesis tables reproduced",
        "",
        f"Generated {doc['generated']} by `python -m structure_learning.report "
        f"{' '.join(str(d) for d in run_dirs)} --out {out_dir}` from {doc['n_runs']} runs.",
        "",
        "Each row is one cell: the runs of one (model, data, kinematics, config_id), which "
        "differ only in their seed. Values are the link-present class at threshold 0.5 on the "
        "test split, in percent, as **mean ± sample standard deviation (ddof=1) over the n "
        "seeds** (a single value where n = 1). Thesis figures are the means over its 10 runs; "
        "Δ F1 is ours minus the thesis', in percentage points. `Trainer` is the training "
        "profile (`quick` is the short CPU demo profile, not the thesis' training).",
        "",
    ]
    md += [f"- skipped: {note}" for note in skipped]
    md += [f"- warning: {note}" for note in warnings]
    if dropped:
        md.append(f"- {len(dropped)} repeated (cell, seed) runs counted once (newest kept).")
    if skipped or warnings or dropped:
        md.append("")

    known = {spec.data for spec in TABLES}
    missing: list[str] = []
    for spec in TABLES:
        group = [c for c in cells if c.data == spec.data]
        doc["tables"][spec.name] = {
            "title": spec.title,
            "data": spec.data,
            "cells": [_cell_json(c, spec, thesis) for c in sort_cells(group)],
        }
        if not group:
            missing.append(f"{spec.title.split(':')[0]} (data={spec.data})")
            continue
        md += [f"## {spec.title}", ""] + _table_md(spec, group, thesis) + [""]
        if spec.data in ("unseen", "multi"):
            fam = _family_md(group)
            if fam:
                md += [f"Per-family F1 % on the {spec.data} test split:", ""] + fam + [""]
    others = [c for c in cells if c.data not in known]
    if others:
        doc["tables"]["other"] = {
            "title": "Other settings",
            "data": None,
            "cells": [_cell_json(c, None, thesis) for c in sort_cells(others)],
        }
        md += ["## Other settings", ""] + _table_md(None, others, thesis) + [""]
        fam = _family_md(others)
        if fam:
            md += ["Per-family F1 %:", ""] + fam + [""]

    if missing:
        md += [f"No runs yet for {', '.join(missing)}.", ""]
    md += ["## Figures", ""]
    for kind, (title, text) in FIGURE_TEXT.items():
        shown = [(s, made[kind]) for s, made in figures.items() if kind in made]
        if not shown:
            continue
        md += [f"### {title}", "", text, ""]
        for setting, path in shown:
            rel = path.relative_to(out_dir).as_posix()
            md += [f"**{setting}**", "", f"![{title}, {setting}]({rel})", ""]

    (out_dir / "results.md").write_text("\n".join(md).rstrip() + "\n")
    (out_dir / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m structure_learning.report",
        description="Tables (mean ± std over seeds, beside the thesis) and figures from runs.",
    )
    parser.add_argument(
        "run_dirs",
        nargs="*",
        default=list(DEFAULT_DIRS),
        help="directories searched for metrics.json (default: multirun outputs)",
    )
    parser.add_argument("--out", default="reports", help="output directory (default: reports)")
    parser.add_argument(
        "--samples", type=int, default=4, help="test episodes in the sample figure (default: 4)"
    )
    args = parser.parse_args(argv)
    try:
        doc = build_report(args.run_dirs, args.out, args.samples)
    except FileNotFoundError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    n_cells = sum(len(t["cells"]) for t in doc["tables"].values())
    print(
        f"report: {doc['n_runs']} runs in {n_cells} cells -> {Path(args.out) / 'results.md'}"
        f" and {Path(args.out) / 'results.json'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
