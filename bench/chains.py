"""Packaged models on the synthetic chains of tests/predict: how many pairs each gets wrong.

    python bench/chains.py [MODEL_FILE ...]     # default: the shipped relational.pt

The chains are those of the test suite, `structure_learning.data.synthetic.planar_chain` (numpy forward kinematics, joints
turning by tens of degrees, a drifting base): 20 single chains (3 and 5 links, seeds 0-9) and
10 scenes of two chains side by side (a 3-link chain at the origin, a 4-link one 6 units away,
seeds s and s + 20), none of them from the generator the models were trained on. Prints, per
file, the single chains it gets wrong (n_links, seed, wrong pairs) and the wrong pairs over the
two-chain scenes; the last line `wrong_pairs=` is the total of the first file. This is how the
shipped seed was chosen among the seeds of its recipe (docs/models.md).

Then, per file, the crowded scenes of `bench/scale.py` at small K (`crowded_scene`: K / 10
chains of 10 keypoints side by side whose joints each swing by one sine, K = 10, 20, 50, 100,
seeds 0-2): false and missed links per K. Those are the scenes where a model that reads a
smoothly changing distance as a link (a slide, a link turning out of the image plane) takes the
pairs across a joint. Last per file: how many of those false links join the two neighbours
of a joint that swings through straight (its bend changes sign), where the distance across the
joint changes as one sine of twice the joint's frequency, the same trajectories as a sliding
link driven by one sine spanning that joint.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from structure_learning import infer_structure
from structure_learning.data.synthetic import chain_adjacency, crowded_scene
from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.packaged import pretrained_files


def wrong_pairs(file: str) -> tuple[list[tuple[int, int, int]], int]:
    single = []
    for n in (3, 5):
        for seed in range(10):
            a = np.asarray(infer_structure(chain(n, seed=seed), checkpoint=file).adjacency)
            wrong = int((a != chain_adjacency(n)).sum() // 2)
            if wrong:
                single.append((n, seed, wrong))
    truth = np.zeros((9, 9), np.uint8)
    truth[:4, :4], truth[4:, 4:] = chain_adjacency(3), chain_adjacency(4)
    pairs = 0
    for seed in range(10):
        scene = np.concatenate([chain(3, seed=seed), chain(4, seed=seed + 20, base=(6.0, 0.0))], 1)
        a = np.asarray(infer_structure(scene, checkpoint=file).adjacency)
        pairs += int((a != truth).sum() // 2)
    return single, pairs


CROWDED_KS = (10, 20, 50, 100)


def crowded(file: str, seeds: int = 3) -> list[tuple[int, int, int, int]]:
    """(K, false links, missed links, false links across a straightening joint) over `seeds`
    crowded scenes of each K."""
    out = []
    for k in CROWDED_KS:
        false = missed = straight = 0
        upper = np.triu(np.ones((k, k), bool), 1)
        for seed in range(seeds):
            x, truth = crowded_scene(k, 200, seed=seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # each chain's base keypoint never moves
                pred = np.asarray(infer_structure(x, checkpoint=file).adjacency) > 0
            wrong = pred & ~(truth > 0) & upper
            false += int(wrong.sum())
            missed += int((~pred & (truth > 0) & upper).sum())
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", help="packaged model files (.pt)")
    args = parser.parse_args()
    files = args.files or [str(pretrained_files()["relational"])]
    totals = []
    for file in files:
        single, pairs = wrong_pairs(file)
        print(f"{file}: single chains wrong {single or 'none'}; two-chain scenes: {pairs} pairs")
        found = crowded(file)
        rows = ", ".join(f"K={k} {f} / {m}" for k, f, m, _ in found)
        print(f"{file}: crowded scenes, false / missed links over 3 seeds: {rows}")
        across = sum(a for *_, a in found)
        print(
            f"{file}: crowded scenes, false links across a joint swinging through straight: "
            f"{across} of {sum(f for _, f, _, _ in found)}"
        )
        totals.append(sum(w for _, _, w in single) + pairs)
    print(f"wrong_pairs={totals[0]}")


if __name__ == "__main__":
    main()
