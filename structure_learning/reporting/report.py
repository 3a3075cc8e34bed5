"""The thesis tables and figures from finished training runs (`make report`'s second line).

    python -m structure_learning.reporting.report [RUN_DIRS...] --out reports/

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
from pathlib import Path

from structure_learning.reporting import figures as figs
from structure_learning.reporting.cells import Cell, group_runs
from structure_learning.reporting.tables import (
    KINEMATICS,
    TABLES,
    cell_json,
    family_md,
    order,
    row_labels,
    shown_path,
    sort_cells,
    table_md,
    thesis_results,
)
from structure_learning.training.runs import find_runs

DEFAULT_DIRS = ("multirun", "outputs")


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
    datas = order([c.data for c in cells], [t.data for t in TABLES])
    kins = order([c.kinematics for c in cells], KINEMATICS)
    settings = sorted(
        {(c.data, c.kinematics) for c in cells},
        key=lambda s: (datas.index(s[0]), kins.index(s[1])),
    )
    out: dict[str, dict] = {}
    for data, kin in settings:
        group = sort_cells([c for c in cells if (c.data, c.kinematics) == (data, kin)])
        labels = row_labels(group)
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


@dataclass
class Gathered:
    """What a report is made of: the table cells of the runs found, the figures drawn, notes."""

    run_dirs: Sequence[str | Path]
    out_dir: Path
    cells: list[Cell]
    figures: dict[str, dict]
    skipped: list[str]
    warnings: list[str]
    dropped: list[str]
    thesis: dict
    generated: str


def gather(run_dirs: Sequence[str | Path], out_dir: Path, n_samples: int = 4) -> Gathered:
    """Find the runs, group them into cells and draw the figures into `out_dir`/figures."""
    runs, skipped = find_runs(run_dirs)
    if not runs:
        where = ", ".join(str(d) for d in run_dirs)
        raise FileNotFoundError(
            f"no training runs (metrics.json) under {where}: run `make demo` or `make sweep` first"
        )
    # scores of trained checkpoints under other conditions (reporting.robustness) are not
    # training runs of a table cell: counted, left out of the tables
    evaluations = [r for r in runs if _is_evaluation(r.metrics)]
    runs = [r for r in runs if not _is_evaluation(r.metrics)]
    if evaluations:
        skipped = [
            *skipped,
            f"{len(evaluations)} evaluations of trained checkpoints (checkpoint= or corrupt=; "
            f"summarised by structure_learning.reporting.robustness) left out of the tables",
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
    dropped = [shown_path(p) for c in cells for p in c.dropped]
    generated = datetime.now(timezone.utc).isoformat(timespec="seconds")
    return Gathered(
        run_dirs, out_dir, cells, figures, skipped, warnings, dropped, thesis, generated
    )


def _others(cells: Sequence[Cell]) -> list[Cell]:
    """The cells of no thesis table."""
    known = {spec.data for spec in TABLES}
    return [c for c in cells if c.data not in known]


def report_json(g: Gathered) -> dict:
    """results.json: every table's cells (fractions), the figures' paths, the notes."""
    tables: dict = {}
    for spec in TABLES:
        group = [c for c in g.cells if c.data == spec.data]
        tables[spec.name] = {
            "title": spec.title,
            "data": spec.data,
            "cells": [cell_json(c, spec, g.thesis) for c in sort_cells(group)],
        }
    others = _others(g.cells)
    if others:
        tables["other"] = {
            "title": "Other settings",
            "data": None,
            "cells": [cell_json(c, None, g.thesis) for c in sort_cells(others)],
        }
    return {
        "generated": g.generated,
        "run_dirs": [shown_path(d) for d in g.run_dirs],
        "n_runs": sum(len(c.runs) for c in g.cells),
        "aggregation": "mean and sample standard deviation (ddof=1) over seeds; std null for n=1",
        "units": "fractions in [0, 1], thesis values included",
        "skipped": g.skipped,
        "warnings": g.warnings,
        "dropped_repeats": g.dropped,
        "tables": tables,
        "figures": {
            s: {
                k: (v.relative_to(g.out_dir).as_posix() if isinstance(v, Path) else v)
                for k, v in made.items()
            }
            for s, made in g.figures.items()
        },
    }


def report_markdown(g: Gathered) -> list[str]:
    """results.md, line by line: the notes, the tables (percent), the figures."""
    n_runs = sum(len(c.runs) for c in g.cells)
    md = [
        "# Results: the thesis tables reproduced",
        "",
        f"Generated {g.generated} by `python -m structure_learning.reporting.report "
        f"{' '.join(str(d) for d in g.run_dirs)} --out {g.out_dir}` from {n_runs} runs.",
        "",
        "Each row is one cell: the runs of one (model, data, kinematics, config_id), which "
        "differ only in their seed. Values are the link-present class at threshold 0.5 on the "
        "test split, in percent, as **mean ± sample standard deviation (ddof=1) over the n "
        "seeds** (a single value where n = 1). Thesis figures are the means over its 10 runs; "
        "Δ F1 is ours minus the thesis', in percentage points. `Trainer` is the training "
        "profile (`quick` is the short CPU demo profile, not the thesis' training).",
        "",
    ]
    md += [f"- skipped: {note}" for note in g.skipped]
    md += [f"- warning: {note}" for note in g.warnings]
    if g.dropped:
        md.append(f"- {len(g.dropped)} repeated (cell, seed) runs counted once (newest kept).")
    if g.skipped or g.warnings or g.dropped:
        md.append("")
    missing: list[str] = []
    for spec in TABLES:
        group = [c for c in g.cells if c.data == spec.data]
        if not group:
            missing.append(f"{spec.title.split(':')[0]} (data={spec.data})")
            continue
        md += [f"## {spec.title}", ""] + table_md(spec, group, g.thesis) + [""]
        if spec.data in ("unseen", "multi"):
            fam = family_md(group)
            if fam:
                md += [f"Per-family F1 % on the {spec.data} test split:", ""] + fam + [""]
    others = _others(g.cells)
    if others:
        md += ["## Other settings", ""] + table_md(None, others, g.thesis) + [""]
        fam = family_md(others)
        if fam:
            md += ["Per-family F1 %:", ""] + fam + [""]
    if missing:
        md += [f"No runs yet for {', '.join(missing)}.", ""]
    md += ["## Figures", ""]
    for kind, (title, text) in FIGURE_TEXT.items():
        shown = [(s, made[kind]) for s, made in g.figures.items() if kind in made]
        if not shown:
            continue
        md += [f"### {title}", "", text, ""]
        for setting, path in shown:
            rel = path.relative_to(g.out_dir).as_posix()
            md += [f"**{setting}**", "", f"![{title}, {setting}]({rel})", ""]
    return md


def build_report(run_dirs: Sequence[str | Path], out_dir: str | Path, n_samples: int = 4) -> dict:
    """Write results.md, results.json and figures/ into `out_dir`; return the JSON document."""
    g = gather(run_dirs, Path(out_dir), n_samples)
    doc = report_json(g)
    (g.out_dir / "results.md").write_text("\n".join(report_markdown(g)).rstrip() + "\n")
    (g.out_dir / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m structure_learning.reporting.report",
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
