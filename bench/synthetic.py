"""Packaged models on scenes of a generator they were not trained on, and where they go wrong.

    python -m bench.synthetic [MODEL_FILE ...] [--scenes 10] [--frames 200] [--seed 7]

The scenes are `structure_learning.data.synthetic.synthetic_episodes` (numpy forward
kinematics of chains with and without a fork at the tip, joints as sums of sines; `dynamic`
links each with a sine of their own that does not keep the arm's total length), fixed and
dynamic, 2-D and 3-D, `--scenes` per family. For each file (default: the shipped
`relational.pt`) prints the line `model=FILE`, then per kind pooled F1, false and missed links
and how the false links lie in the true skeleton (how many links apart their keypoints are,
and which are rigid, distance CV below 1e-3, or slide-like: `bench.common.pair_kinds`), then
the figures `f1_<kind>=` (e.g. `f1_fixed_2d=`) and `f1_min=`, the lowest of them.
"""

from __future__ import annotations

import warnings
from collections import Counter

import numpy as np

from bench.common import (
    INPUT_ERRORS,
    classify,
    figure,
    packaged_predictors,
    parser,
    pooled_scores,
    repo_path,
)
from structure_learning import infer_structure
from structure_learning.data.synthetic import synthetic_episodes


def kinds(scenes: int, frames: int, seed: int):
    """(name, episodes) of the four kinds: fixed and dynamic, 2-D and 3-D."""
    for dynamic in (False, True):
        for dim in (2, 3):
            name = f"{'dynamic' if dynamic else 'fixed'}_{dim}d"
            yield name, synthetic_episodes(scenes, frames, seed, dynamic=dynamic, dim=dim)


def score(predictor, ep) -> tuple[dict, Counter]:
    """(pooled scores, false links by (links apart, kind)) of the predictor on episodes `ep`."""
    preds, truths = [], []
    where: Counter = Counter()
    for e in range(len(ep["n_keypoints"])):
        k = int(ep["n_keypoints"][e])
        x = np.asarray(ep["keypoints"][e][:, :k], dtype=np.float64)
        truth = np.asarray(ep["adjacency"][e][:k, :k]) > 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a base keypoint that never moves warns
            pred = np.asarray(infer_structure(x, predictor=predictor).adjacency) > 0
        where.update(classify(truth, pred, x)[3])
        preds.append(pred)
        truths.append(truth)
    return pooled_scores(preds, truths), where


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.synthetic", __doc__)
    ap.add_argument("files", nargs="*", help="packaged model files (.pt)")
    ap.add_argument("--scenes", type=int, default=10, help="scenes per family")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)
    if args.scenes < 1 or args.frames < 1:
        ap.error("--scenes and --frames take 1 or more")
    try:
        files, predictors = packaged_predictors(args.files)
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    for file, predictor in zip(files, predictors):
        figure("model", repo_path(file))
        f1s = {}
        for name, ep in kinds(args.scenes, args.frames, args.seed):
            s, where = score(predictor, ep)
            f1s[name] = s["f1"]
            lay = ", ".join(
                f"{h if h >= 0 else 'other object'} apart{' ' + kind if kind else ''}: {c}"
                for (h, kind), c in sorted(where.items())
            )
            n = len(ep["n_keypoints"])
            print(
                f"  {name}: F1 {s['f1']:.4f} ({s['fp']} false / {s['fn']} missed, {n} scenes)"
                f"  false: {lay or 'none'}",
                flush=True,
            )
        for name, f1 in f1s.items():
            figure(f"f1_{name}", f1, ".4f")
        figure("f1_min", min(f1s.values()), ".4f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
