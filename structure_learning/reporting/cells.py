"""Finished training runs, found on disk and grouped into table cells.

A run is a directory holding the `metrics.json` that `train.py` writes (see docs/CONTRACTS.md),
usually with a `predictions.h5` beside it. Runs are grouped into cells by
(model, data, kinematics, config_id), so runs of different configs never mix; inside a cell the
seeds are aggregated as mean and sample standard deviation (ddof=1).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

#: the scalar test metrics aggregated per cell (fractions in [0, 1]; None where not defined)
TEST_METRICS = ("f1", "precision", "recall", "ap", "inter_structure_fp_rate")

CellKey = tuple[str, str, str, str]  # (model, data, kinematics, config_id)


class RunError(ValueError):
    """A metrics.json that cannot be read as a training run; the message is one line."""


@dataclass
class Run:
    """One finished training run: its directory and the contents of its metrics.json."""

    path: Path
    metrics: dict

    @property
    def key(self) -> CellKey:
        m = self.metrics
        return (str(m["model"]), str(m["data"]), str(m["kinematics"]), str(m["config_id"]))

    @property
    def seed(self) -> int:
        return int(self.metrics["seed"])

    @property
    def predictions(self) -> Path | None:
        p = self.path / "predictions.h5"
        return p if p.is_file() else None

    def dataset(self) -> str | None:
        """The dataset file the run was tested on (metrics.json or predictions.h5), if known."""
        if self.metrics.get("dataset"):
            return str(self.metrics["dataset"])
        if self.predictions is None:
            return None
        try:
            with h5py.File(self.predictions, "r") as f:
                value = f.attrs.get("dataset")
        except OSError:
            return None
        return None if value is None else str(value)


@dataclass
class Stat:
    """Mean, sample standard deviation (ddof=1; None for one value) and count of some values."""

    mean: float | None
    std: float | None
    n: int

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Stat:
        v = np.array([float(x) for x in values if x is not None and not _isnan(x)], dtype=float)
        if v.size == 0:
            return cls(None, None, 0)
        std = float(np.std(v, ddof=1)) if v.size > 1 else None
        return cls(float(np.mean(v)), std, int(v.size))

    def to_json(self) -> dict:
        return {"mean": self.mean, "std": self.std, "n": self.n}


@dataclass
class Cell:
    """The runs of one (model, data, kinematics, config_id), one per seed."""

    key: CellKey
    runs: list[Run]
    dropped: list[Path] = field(default_factory=list)  # repeated seeds, older copies

    model = property(lambda self: self.key[0])
    data = property(lambda self: self.key[1])
    kinematics = property(lambda self: self.key[2])
    config_id = property(lambda self: self.key[3])

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.runs]

    @property
    def trainer(self) -> str:
        names = sorted({str(r.metrics.get("trainer", "?")) for r in self.runs})
        return ",".join(names)

    def stat(self, name: str) -> Stat:
        """Aggregate of test metric `name` over the seeds."""
        return Stat.of(r.metrics.get("test", {}).get(name) for r in self.runs)

    def run_time(self) -> Stat:
        return Stat.of(r.metrics.get("run_time_s") for r in self.runs)

    def per_family_f1(self) -> dict[str, Stat]:
        families = sorted({f for r in self.runs for f in (r.metrics.get("per_family_f1") or {})})
        return {
            f: Stat.of((r.metrics.get("per_family_f1") or {}).get(f) for r in self.runs)
            for f in families
        }

    def val_f1_curve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Epochs, mean and sample std of `val_f1` over the seeds that reached each epoch."""
        by_epoch: dict[int, list[float]] = {}
        for r in self.runs:
            for row in r.metrics.get("history") or []:
                v = row.get("val_f1")
                if v is not None and "epoch" in row and not _isnan(v):
                    by_epoch.setdefault(int(row["epoch"]), []).append(float(v))
        epochs = np.array(sorted(by_epoch), dtype=int)
        stats = [Stat.of(by_epoch[e]) for e in epochs]
        mean = np.array([s.mean for s in stats], dtype=float)
        std = np.array([s.std if s.std is not None else 0.0 for s in stats], dtype=float)
        return epochs, mean, std

    def datasets(self) -> list[str]:
        """The distinct dataset files of the cell's runs (more than one deserves a warning:
        the config id leaves paths out, so runs on different data files can share a cell)."""
        return sorted({d for d in (r.dataset() for r in self.runs) if d is not None})

    def label(self, with_config: bool = False) -> str:
        return f"{self.model} ({self.config_id[:6]})" if with_config else self.model


def _isnan(x: object) -> bool:
    return isinstance(x, float) and math.isnan(x)


def load_run(metrics_path: Path) -> Run:
    """Read one metrics.json; raises RunError when it lacks the fields a cell needs."""
    try:
        metrics = json.loads(metrics_path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise RunError(f"{metrics_path} is not readable JSON ({err})") from None
    if not isinstance(metrics, dict):
        raise RunError(f"{metrics_path} does not hold a JSON object")
    missing = [k for k in ("model", "data", "kinematics", "seed", "config_id") if k not in metrics]
    if missing:
        raise RunError(f"{metrics_path} lacks {', '.join(missing)}; it is not a training run")
    return Run(path=metrics_path.parent, metrics=metrics)


def find_runs(dirs: Sequence[str | os.PathLike]) -> tuple[list[Run], list[str]]:
    """Every run under `dirs` (searched recursively), and one-line notes on files skipped."""
    runs, notes = [], []
    seen: set[Path] = set()
    for d in dirs:
        d = Path(d)
        if not d.exists():
            continue
        paths = [d] if d.is_file() else sorted(d.rglob("metrics.json"))
        for p in paths:
            p = p.resolve()
            if p in seen:
                continue
            seen.add(p)
            try:
                runs.append(load_run(p))
            except RunError as err:
                notes.append(str(err))
    return runs, notes


def group_runs(runs: Iterable[Run]) -> list[Cell]:
    """Cells of runs sharing (model, data, kinematics, config_id), sorted by key.

    A seed that appears twice in a cell (a rerun of the same config) counts once: the newest
    metrics.json is kept and the others are listed in `Cell.dropped`.
    """
    by_key: dict[CellKey, dict[int, list[Run]]] = {}
    for r in runs:
        by_key.setdefault(r.key, {}).setdefault(r.seed, []).append(r)
    cells = []
    for key in sorted(by_key):
        kept, dropped = [], []
        for seed in sorted(by_key[key]):
            copies = sorted(
                by_key[key][seed], key=lambda r: (r.path / "metrics.json").stat().st_mtime
            )
            kept.append(copies[-1])
            dropped.extend(c.path for c in copies[:-1])
        cells.append(Cell(key=key, runs=kept, dropped=dropped))
    return cells
