"""Does the sparse inference path of `relational` change any answer? Dense against sparse,
episode by episode, through the prediction path of `structure-learning predict`.

    python bench/sparse_check.py [--data data/fixed.h5 ...] [--candidates 16] [--checkpoint F]

Every test episode of each file (each split that has a `test` part: seen, unseen) goes through
the packaged model (default: the shipped `relational.pt`) twice: the dense path (every pair,
as trained) and the edge list of each keypoint's `--candidates` nearest partners, forced on
whatever K (`sparse_from = 0`; by default only scenes of `SPARSE_FROM` keypoints or more take
it). Prints per file and split the episodes, pairs, pairs whose prediction at threshold 0.5
differs, the largest change of a probability and the largest dense probability of a pair the
edge list leaves out; the last lines are `max_dp=` and `disagreements=` (total over all files).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import h5py
import numpy as np

from structure_learning.inference.predictor import load_predictor

ROOT = Path(__file__).resolve().parents[1]
DATA = [
    "fixed",
    "dynamic",
    "multi_fixed",
    "multi_dynamic",
    "scaling",
    "multi3_fixed",
    "multi4_fixed",
    "fixed_free",
]


def episodes(path: Path, split: str) -> list[np.ndarray]:
    """The test episodes of one split as clean [T, K, 2] arrays (padding dropped)."""
    with h5py.File(path, "r") as f:
        idx = np.sort(f["splits"][split]["test"][:])
        n_kp = f["n_keypoints"][:][idx]
        kp = f["keypoints"][idx]  # [N, T, K_max, 2]
    return [x[:, :n].astype(np.float64) for x, n in zip(kp, n_kp)]


def compare(predictor, eps: list[np.ndarray], candidates: int, threshold: float = 0.5) -> dict:
    net = predictor.network
    saved = net.sparse_from, net.candidates
    try:
        net.sparse_from = None
        dense = predictor.probabilities(eps)
        net.sparse_from, net.candidates = 0, candidates
        sparse = predictor.probabilities(eps)
    finally:
        net.sparse_from, net.candidates = saved
    pairs = wrong = 0
    max_dp = max_left = 0.0
    for p, q in zip(dense, sparse):
        iu = np.triu_indices(len(p), 1)
        p, q = p[iu], q[iu]
        pairs += len(p)
        wrong += int(((p >= threshold) != (q >= threshold)).sum())
        kept = q > 0
        if kept.any():
            max_dp = max(max_dp, float(np.abs(p - q)[kept].max()))
        if (~kept).any():
            max_left = max(max_left, float(p[~kept].max()))
    return {
        "episodes": len(eps),
        "pairs": pairs,
        "wrong": wrong,
        "max_dp": max_dp,
        "max_left": max_left,
    }


def _shown(path) -> str:
    """A checkpoint's path relative to the repository when it lies inside it."""
    p = Path(str(path)).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", nargs="+", help="HDF5 files (default: those in data/)")
    parser.add_argument("--candidates", type=int, default=None, help="default: the model's")
    parser.add_argument("--checkpoint", help="packaged model file (default: shipped relational)")
    args = parser.parse_args(argv)
    predictor = load_predictor(
        model=None if args.checkpoint else "relational", checkpoint=args.checkpoint
    )
    m = args.candidates or predictor.network.candidates
    files = (
        [Path(p) for p in args.data]
        if args.data
        else [p for p in (Path("data") / f"{n}.h5" for n in DATA) if p.exists()]
    )
    if not files:  # `make bench` on a fresh checkout: nothing to compare yet
        print("sparse_check: no dataset files in data/ (make dataset dataset-extra); skipped")
        return 0
    print(f"{_shown(predictor.checkpoint)}, {m} candidate partners per keypoint, threshold 0.5")
    print(
        f"{'file':<20} {'split':<7} {'episodes':>8} {'pairs':>8} {'differ':>6} "
        f"{'max |dp|':>9} {'max p left out':>14}"
    )
    total, worst = 0, 0.0
    for path in files:
        with h5py.File(path, "r") as f:
            splits = [s for s in f["splits"] if "test" in f["splits"][s]]
        for split in splits:
            r = compare(predictor, episodes(path, split), m)
            total += r["wrong"]
            worst = max(worst, r["max_dp"])
            print(
                f"{path.name:<20} {split:<7} {r['episodes']:>8} {r['pairs']:>8} "
                f"{r['wrong']:>6} {r['max_dp']:>9.2e} {r['max_left']:>14.2e}",
                flush=True,
            )
    print(f"max_dp={worst:.2e}")
    print(f"disagreements={total}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
