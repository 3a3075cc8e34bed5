"""Train and test one model: `python train.py model=transformer data=unseen` (Hydra).

Sweeps: `python train.py -m model=lstm_baseline,transformer data=seen,unseen seed='range(2)'`.
The work is `structure_learning.training.run.train(cfg)`; this file only adds the command line.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from arms.schema import SchemaError
from structure_learning.data import DataError
from structure_learning.training.run import train

__all__ = ["main", "train"]


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    try:
        metrics, _ = train(cfg)
    except (DataError, SchemaError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    return metrics["best_val_f1"]  # what a sweeper would maximise


if __name__ == "__main__":
    main()
