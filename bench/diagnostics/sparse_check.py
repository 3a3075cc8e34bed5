"""Does the sparse inference path of `relational` change any answer? Dense against sparse,
episode by episode, through the prediction path of `structure-learning predict`.

    python -m bench.diagnostics.sparse_check [--data data/fixed.h5 ...] [--candidates 16]
                                             [--checkpoint F]

Every test episode of each file (default: those of `make dataset dataset-extra` that exist in
data/; each split that has a test part: seen, unseen) goes through the packaged model (default:
the shipped `relational.pt`) twice: the dense path (every pair, as trained) and the edge list
of each keypoint's `--candidates` nearest partners, forced on whatever K (`sparse_from = 0`; by
default only scenes of `SPARSE_FROM` keypoints or more take it). 2-D scenes go through the
first weight set of a joined file in both (a small 2-D scene with a rigid part is read by two
sets, a crowded one by the first alone: the check compares the paths of one set). Prints per
file and split the episodes, pairs, pairs whose prediction at threshold 0.5 differs, the largest change of a
probability and the largest dense probability of a pair the edge list leaves out; then the
figures, over all files: `max_dp=`, `max_p_left_out=` and `disagreements=`. Run it again when
the shipped file or the constants behind the edge list (structure_learning/models/relational.py:
SPARSE_FROM, CANDIDATES) change.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.common import INPUT_ERRORS, ROOT, all_test_parts, figure, parser, repo_path, upper
from structure_learning.inference.predictor import load_predictor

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


def compare(predictor, eps: list[np.ndarray], candidates: int, threshold: float = 0.5) -> dict:
    """Episodes, pairs, pairs whose call at `threshold` differs between the dense path and the
    edge list of `candidates` partners per keypoint, the largest change of a probability on the
    candidate edges and the largest dense probability of a pair off them."""
    net = predictor.network
    saved = net.sparse_from, net.candidates, getattr(net, "projected", None)
    try:
        net.projected = None  # one set's two paths
        net.sparse_from = None
        dense = predictor.probabilities(eps)
        net.sparse_from, net.candidates = 0, candidates
        sparse = predictor.probabilities(eps)
    finally:
        net.sparse_from, net.candidates, net.projected = saved
    pairs = wrong = 0
    max_dp = max_left = 0.0
    for p, q in zip(dense, sparse):
        p, q = upper(p), upper(q)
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


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.diagnostics.sparse_check", __doc__)
    ap.add_argument("--data", nargs="+", help="dataset files (default: those in data/)")
    ap.add_argument("--candidates", type=int, default=None, help="default: the model's")
    ap.add_argument("--checkpoint", help="packaged model file (default: shipped relational)")
    args = ap.parse_args(argv)
    if args.candidates is not None and args.candidates < 1:
        ap.error("--candidates takes 1 or more")
    if args.data:
        files = [Path(p) for p in args.data]
    else:
        files = [p for p in (ROOT / "data" / f"{n}.h5" for n in DATA) if p.is_file()]
        if not files:
            return ap.fail("no dataset files in data/ (make dataset dataset-extra, or --data)")
    try:
        predictor = load_predictor(
            model=None if args.checkpoint else "relational", checkpoint=args.checkpoint
        )
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    if not hasattr(predictor.network, "sparse_from"):
        return ap.fail(f"{repo_path(predictor.checkpoint)}: not a relational model")
    m = args.candidates or predictor.network.candidates
    print(f"{repo_path(predictor.checkpoint)}, {m} candidate partners per keypoint, threshold 0.5")
    print(
        f"{'file':<20} {'split':<7} {'episodes':>8} {'pairs':>8} {'differ':>6} "
        f"{'max |dp|':>9} {'max p left out':>14}"
    )
    total, worst, left = 0, 0.0, 0.0
    for path in files:
        try:
            parts = all_test_parts(path)
        except INPUT_ERRORS as err:
            return ap.fail(f"{path}: {err}")
        for split, scenes in parts.items():
            r = compare(predictor, [s.keypoints for s in scenes], m)
            total += r["wrong"]
            worst, left = max(worst, r["max_dp"]), max(left, r["max_left"])
            print(
                f"{path.name:<20} {split:<7} {r['episodes']:>8} {r['pairs']:>8} "
                f"{r['wrong']:>6} {r['max_dp']:>9.2e} {r['max_left']:>14.2e}",
                flush=True,
            )
    figure("max_dp", worst, ".2e")
    figure("max_p_left_out", left, ".2e")
    figure("disagreements", total)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
