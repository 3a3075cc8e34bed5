"""Packaged models on scenes of a generator they were not trained on, and which pairs they miss.

    python bench/synthetic.py [MODEL_FILE ...] [--scenes 10] [--frames 200] [--seed 7]

The scenes are `structure_learning.data.synthetic.synthetic_episodes` (numpy forward
kinematics of chains with and without a fork at the tip, joints as sums of sines; `dynamic`
links each with a sine of their own that does not keep the arm's total length), fixed and
dynamic, 2-D and 3-D, `--scenes` per family. For each file (default: the shipped
`relational.pt`) prints pooled F1, false and missed links per kind, and how the false links lie
in the true skeleton (how many links apart their keypoints are, and how many are rigid: distance
CV below 1e-3). The last line `f1_min=` is the lowest F1 of the first file.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.errors import classify  # noqa: E402
from structure_learning import infer_structure  # noqa: E402
from structure_learning.data.synthetic import synthetic_episodes  # noqa: E402
from structure_learning.inference.packaged import pretrained_files  # noqa: E402


def kinds(scenes: int, frames: int, seed: int):
    for dynamic in (False, True):
        for dim in (2, 3):
            name = f"{'dynamic' if dynamic else 'fixed'} {dim}-D"
            yield name, synthetic_episodes(scenes, frames, seed, dynamic=dynamic, dim=dim)


def score(file: str, ep) -> tuple[float, int, int, Counter]:
    tp = fp = fn = 0
    where: Counter = Counter()
    for e in range(len(ep["n_keypoints"])):
        k = int(ep["n_keypoints"][e])
        x = np.asarray(ep["keypoints"][e][:, :k], dtype=np.float64)
        truth = np.asarray(ep["adjacency"][e][:k, :k]) > 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a base keypoint that never moves warns
            pred = np.asarray(infer_structure(x, checkpoint=file).adjacency) > 0
        t_, f_, n_, kinds = classify(truth, pred, x)
        tp, fp, fn = tp + t_, fp + f_, fn + n_
        where.update(kinds)
    return 2 * tp / max(2 * tp + fp + fn, 1), fp, fn, where


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", help="packaged model files (.pt)")
    parser.add_argument("--scenes", type=int, default=10, help="scenes per family")
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    files = args.files or [str(pretrained_files()["relational"])]
    first_min = None
    for file in files:
        print(file)
        f1s = []
        for name, ep in kinds(args.scenes, args.frames, args.seed):
            f1, fp, fn, where = score(file, ep)
            f1s.append(f1)
            lay = ", ".join(
                f"{h if h >= 0 else 'other object'} apart{' ' + kind if kind else ''}: {c}"
                for (h, kind), c in sorted(where.items())
            )
            n = len(ep["n_keypoints"])
            print(f"  {name}: F1 {f1:.4f} ({fp} false / {fn} missed, {n} scenes)  false: {lay}")
        first_min = min(f1s) if first_min is None else first_min
    print(f"f1_min={first_min:.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
