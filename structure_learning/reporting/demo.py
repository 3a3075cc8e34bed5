"""The main job on a small default (`make demo`): data, two models, report with pictures.

    python -m structure_learning.reporting.demo [--episodes-per-structure N] [--out reports/demo]

1. generates a small fixed-length dataset (`python -m arms`, a few hundred episodes) into
   data/demo/fixed.h5;
2. trains `transformer` and `lstm_freq_jerk` with the `quick` trainer profile on its unseen
   split (one Hydra multirun of `train.py`, runs under <out>/runs);
3. writes the report (tables beside the thesis, figures) into <out>/results.md.

The demo's runs live beside its report, not under multirun/ or outputs/, so `make report`
never mixes them with real runs. Run it from a clone of the repository (it calls train.py).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from structure_learning.reporting.report import build_report

ROOT = Path(__file__).resolve().parents[2]
MODELS = ("transformer", "lstm_freq_jerk")


def _run(cmd: list[str], what: str) -> None:
    print(f"demo: {what}\n  $ {' '.join(cmd)}", flush=True)
    tic = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"demo: {what} failed (exit {done.returncode}); see the output above")
    print(f"demo: {what}: {time.perf_counter() - tic:.0f} s", flush=True)


def generate_command(data_file: Path, episodes_per_structure: int, seed: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "arms",
        "dataset=fixed",
        f"episodes_per_structure={episodes_per_structure}",
        f"seed={seed}",
        f"out={data_file}",
        "overwrite=true",
    ]


def train_command(data_dir: Path, runs_dir: Path, seed: int, extra: Sequence[str]) -> list[str]:
    return [
        sys.executable,
        str(ROOT / "train.py"),
        "-m",
        f"model={','.join(MODELS)}",
        "data=unseen",
        "kinematics=fixed",
        "trainer=quick",
        f"seed={seed}",
        f"paths.data_dir={data_dir}",
        f"hydra.sweep.dir={runs_dir}",
        # the two models side by side, one core each: on 2 cores that beats one after the
        # other with two threads each, and keeps torch's threads from fighting
        "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={len(MODELS)}",
        *extra,
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m structure_learning.reporting.demo",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--episodes-per-structure", type=int, default=40, help="per family (default: 40)"
    )
    parser.add_argument("--data-dir", default="data/demo", help="where the dataset goes")
    parser.add_argument(
        "--out", default="reports/demo", help="runs and report (default: %(default)s)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "overrides", nargs="*", help="extra train.py overrides, e.g. trainer.max_epochs=2"
    )
    args = parser.parse_args(argv)
    if not (ROOT / "train.py").is_file():
        print(f"error: {ROOT / 'train.py'} not found; run the demo from a clone", file=sys.stderr)
        return 2
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # one thread per training process
        os.environ.setdefault(var, "1")
    tic = time.perf_counter()
    data_dir = (ROOT / args.data_dir).resolve()
    out = (ROOT / args.out).resolve()
    runs = out / "runs"
    if runs.exists():  # a fresh set of runs, so the report shows this demo only
        shutil.rmtree(runs)
    _run(
        generate_command(data_dir / "fixed.h5", args.episodes_per_structure, args.seed),
        "generate the dataset",
    )
    _run(train_command(data_dir, runs, args.seed, args.overrides), f"train {', '.join(MODELS)}")
    doc = build_report([runs], out)
    cells = doc["tables"]["table_5_2"]["cells"]
    print("demo: test F1 on the unseen 5-link structures (thesis Table 5.2, fixed length):")
    for c in cells:
        f1, ref = c["test"]["f1"]["mean"], c["thesis_f1"]
        ours = "–" if f1 is None else f"{100 * f1:.1f} %"
        theirs = "–" if ref is None else f"{100 * ref:.1f} %"
        print(f"  {c['model']:<16} {ours:>8}   (thesis, full training: {theirs})")
    print(
        f"demo: done in {time.perf_counter() - tic:.0f} s\n"
        f"  report:  {out / 'results.md'} (figures in {out / 'figures'})\n"
        f"  runs:    {runs}\n"
        f"  dataset: {data_dir / 'fixed.h5'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
