"""Packaged models on the synthetic chains of the inference tests: how many pairs each gets wrong.

    python -m bench.chains [MODEL_FILE ...]     # default: the shipped relational.pt

The chains are `structure_learning.data.synthetic.planar_chain`, the chain the tests of
tests/test_structure_learning/inference read (numpy forward kinematics, joints turning by tens
of degrees, a drifting base): 20 single chains (3 and 5 links, seeds 0-9) and 10 scenes of two
chains side by side (a 3-link chain at the origin, a 4-link one 6 units away, seeds s and
s + 20), none of them from the generator the models were trained on. This is how the shipped
seed was chosen among the seeds of its recipe (docs/models.md).

Then the crowded scenes of `bench.scale` at small K (`crowded_scene`: K / 10 chains of 10
keypoints side by side whose joints each swing by one sine, K = 10, 20, 50, 100, seeds 0-2):
false and missed links per K. Those are the scenes where a model that reads a smoothly changing
distance as a link (a slide, a link turning out of the image plane) takes the pairs across a
joint; and how many of those false links join the two neighbours of a joint that swings
through straight (its bend changes sign), where the distance across the joint changes as one
sine of twice the joint's frequency, the same trajectories as a sliding link driven by one
sine spanning that joint.

Per file: the line `model=FILE`, the single chains it gets wrong (n_links, seed, wrong
pairs), the wrong pairs over the two-chain scenes, the crowded scenes' false / missed links per
K, then the figures `wrong_pairs=` (over the single chains and the two-chain scenes),
`crowded_false=`, `crowded_missed=` and `crowded_false_through_straight=` (over every K and
seed).
"""

from __future__ import annotations

import warnings

import numpy as np

from bench.common import INPUT_ERRORS, figure, packaged_predictors, parser, pooled_scores, repo_path
from structure_learning import infer_structure
from structure_learning.data.synthetic import chain_adjacency, crowded_scene
from structure_learning.data.synthetic import planar_chain as chain

CROWDED_KS = (10, 20, 50, 100)
CROWDED_SEEDS = 3


def linked(x: np.ndarray, predictor) -> np.ndarray:
    """The adjacency the predictor infers for one scene x [T, K, 2]."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a keypoint that never moves (a chain's base) warns
        return np.asarray(infer_structure(x, predictor=predictor).adjacency)


def wrong_pairs(predictor) -> tuple[list[tuple[int, int, int]], int]:
    """([(n_links, seed, wrong pairs)] of the single chains it gets wrong, wrong pairs over the
    two-chain scenes)."""
    single = []
    for n in (3, 5):
        for seed in range(10):
            s = pooled_scores([linked(chain(n, seed=seed), predictor)], [chain_adjacency(n)])
            if s["fp"] + s["fn"]:
                single.append((n, seed, s["fp"] + s["fn"]))
    truth = np.zeros((9, 9), np.uint8)
    truth[:4, :4], truth[4:, 4:] = chain_adjacency(3), chain_adjacency(4)
    pairs = 0
    for seed in range(10):
        scene = np.concatenate([chain(3, seed=seed), chain(4, seed=seed + 20, base=(6.0, 0.0))], 1)
        s = pooled_scores([linked(scene, predictor)], [truth])
        pairs += s["fp"] + s["fn"]
    return single, pairs


def crowded(predictor, seeds: int = CROWDED_SEEDS) -> list[tuple[int, int, int, int]]:
    """(K, false links, missed links, false links across a straightening joint) over `seeds`
    crowded scenes of each K."""
    out = []
    for k in CROWDED_KS:
        false = missed = straight = 0
        upper = np.triu(np.ones((k, k), bool), 1)
        for seed in range(seeds):
            x, truth = crowded_scene(k, 200, seed=seed)
            pred = linked(x, predictor) > 0
            s = pooled_scores([pred], [truth])
            false, missed = false + s["fp"], missed + s["fn"]
            wrong = pred & ~(truth > 0) & upper
            straight += sum(through_straight(x, truth, i, j) for i, j in np.argwhere(wrong))
        out.append((k, false, missed, straight))
    return out


def through_straight(x: np.ndarray, truth: np.ndarray, i: int, j: int) -> bool:
    """Whether keypoints i and j are the two neighbours of one joint k whose bend changes sign
    over the clip: the joint swings through straight, so the distance i-j peaks twice per swing
    and, for a joint swung by one sine, changes as one sine of twice its frequency, as a sliding
    link driven by one sine across k would."""
    for k in np.flatnonzero((truth[i] > 0) & (truth[j] > 0)):
        u, v = x[:, i] - x[:, k], x[:, j] - x[:, k]
        cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        if cross.min() < 0 < cross.max():
            return True
    return False


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.chains", __doc__)
    ap.add_argument("files", nargs="*", help="packaged model files (.pt)")
    args = ap.parse_args(argv)
    try:
        files, predictors = packaged_predictors(args.files)
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    for file, predictor in zip(files, predictors):
        figure("model", repo_path(file))
        single, pairs = wrong_pairs(predictor)
        print(f"single chains wrong (n_links, seed, pairs): {single or 'none'}")
        print(f"two-chain scenes: {pairs} wrong pairs")
        found = crowded(predictor)
        rows = ", ".join(f"K={k} {f} / {m}" for k, f, m, _ in found)
        print(f"crowded scenes, false / missed links over {CROWDED_SEEDS} seeds: {rows}")
        figure("wrong_pairs", sum(w for _, _, w in single) + pairs)
        figure("crowded_false", sum(f for _, f, _, _ in found))
        figure("crowded_missed", sum(m for _, _, m, _ in found))
        figure("crowded_false_through_straight", sum(a for *_, a in found))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
