"""Finished training runs (`training.runs.find_runs`) grouped into table cells.

Runs are grouped into cells by
(model, data, kinematics, config_id), so runs of different configs never mix; inside a cell the
seeds are aggregated as mean and sample standard deviation (ddof=1).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from structure_learning.training.runs import METRICS, Run

#: the scalar test metrics aggregated per cell (fractions in [0, 1]; None where not defined)
TEST_METRICS = ("f1", "precision", "recall", "ap", "inter_structure_fp_rate")

CellKey = tuple[str, str, str, str]  # (model, data, kinematics, config_id)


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
            copies = sorted(by_key[key][seed], key=lambda r: (r.path / METRICS).stat().st_mtime)
            kept.append(copies[-1])
            dropped.extend(c.path for c in copies[:-1])
        cells.append(Cell(key=key, runs=kept, dropped=dropped))
    return cells
