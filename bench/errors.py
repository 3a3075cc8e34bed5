"""Where a run's false and missed links lie: false links by their distance in the skeleton.

    python bench/errors.py RUN_DIR [RUN_DIR ...] [--threshold T]

Reads each run's predictions.h5 (the test part it was scored on) and prints, pooled over its
test episodes: true, false and missed links at the threshold (default: the run's own), the
false links counted by the number of links between their two keypoints in the true skeleton
(2: two keypoints joined through a third), and how many false links are rigid pairs (the
coefficient of variation of their distance below 1e-3).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import h5py
import numpy as np
from scipy.sparse.csgraph import shortest_path


def classify(truth: np.ndarray, linked: np.ndarray, x: np.ndarray) -> tuple[int, int, int, Counter]:
    """(tp, fp, fn, false links by (links apart, rigid)) of one scene: `truth`, `linked` [k, k]
    bool, keypoints `x` [T, k, D]; "links apart" is -1 between keypoints of different objects,
    rigid means the distance's coefficient of variation is below 1e-3."""
    k = len(truth)
    hops = shortest_path(truth.astype(float), unweighted=True)
    d = np.linalg.norm(x[:, :k, None] - x[:, None, :k], axis=-1)
    cv = np.nanstd(d, 0) / np.maximum(np.nanmean(d, 0), 1e-12)
    i, j = np.triu_indices(k, 1)
    a, p = truth[i, j], linked[i, j]
    wrong = ~a & p
    kinds = Counter(
        (int(h) if np.isfinite(h) else -1, bool(r))
        for h, r in zip(hops[i, j][wrong], cv[i, j][wrong] < 1e-3)
    )
    return int((a & p).sum()), int(wrong.sum()), int((a & ~p).sum()), kinds


def errors(run: Path, threshold: float | None = None) -> dict:
    with h5py.File(run / "predictions.h5", "r") as f:
        t = float(f.attrs.get("threshold", 0.5)) if threshold is None else threshold
        probs, truth, n_kp = f["probs"][:], f["adjacency"][:], f["n_keypoints"][:]
        keypoints = f["keypoints"][:]
    tp = fp = fn = rigid = 0
    apart: Counter = Counter()
    for p, a, k, x in zip(probs, truth, n_kp, keypoints):
        k = int(k)
        t_, f_, n_, kinds = classify(a[:k, :k] > 0, p[:k, :k] >= t, x[:, :k])
        tp, fp, fn = tp + t_, fp + f_, fn + n_
        for (h, r), c in kinds.items():
            apart[h] += c
            rigid += c if r else 0
    return {"threshold": t, "tp": tp, "fp": fp, "fn": fn, "rigid_fp": rigid, "fp_hops": apart}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", help="run directories holding predictions.h5")
    ap.add_argument("--threshold", type=float, default=None)
    args = ap.parse_args(argv)
    if not args.runs:  # `make bench` runs every script without arguments
        print(
            "bench/errors.py: no run directory given (python bench/errors.py RUN_DIR ...); skipped"
        )
        return 0
    for run in map(Path, args.runs):
        if not (run / "predictions.h5").is_file():
            print(f"{run}: no predictions.h5", file=sys.stderr)
            return 2
        e = errors(run, args.threshold)
        hops = ", ".join(
            f"{'other object' if h < 0 else h}: {n}" for h, n in sorted(e["fp_hops"].items())
        )
        print(
            f"{run}: true {e['tp']}, false {e['fp']} (rigid {e['rigid_fp']}), "
            f"missed {e['fn']}; false links by links apart: {hops}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
