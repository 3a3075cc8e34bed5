"""A packaged model on the test parts of dataset files, clean and under keypoint noise.

    python -m bench.files FILE.h5[:SPLIT] ... [--noise 0 0.01 0.03] [--episodes 250]
                          [--checkpoint FILE.pt] [--lift] [--seed 0] [--threads 1]

For each file (default: data/fixed.h5; split `unseen` unless `:SPLIT` is given; `:all` for
every episode of a file generated to be held out) the first --episodes test episodes go
through the predictor (default: the shipped model), as `structure-learning predict` runs them
(planar, camera-image or 3-D keypoints alike), with Gaussian noise of sigma = a fraction of
each episode's mean link length added to every coordinate (seeded per episode). `--lift` gives
planar files' scenes as a 3-D tracker would: x-y-z keypoints in the plane of motion, turned by
a random rotation per episode (the noise is then 3-D). Prints pooled F1, false and missed
links, and CPU ms per scene for every (file, noise), then the figure `f1_min=`, the lowest F1
of the table.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from bench.common import (
    CLOCKS,
    INPUT_ERRORS,
    ROOT,
    Scene,
    figure,
    noisy,
    parser,
    pooled_scores,
    read_test_part,
    repo_path,
)
from structure_learning.inference.predictor import load_predictor

CLOCK = CLOCKS["cpu"]


def lifted(scene: Scene, seed: int) -> Scene:
    """A planar scene [T, K, 2] as 3-D keypoints [T, K, 3]: the plane z = 0 turned by a random
    rotation drawn from (seed, episode); a 3-D scene is returned as it is."""
    x = scene.keypoints
    if x.shape[-1] == 3:
        return scene
    q, r = np.linalg.qr(np.random.default_rng([seed, scene.episode, 3]).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    x3 = np.concatenate([x, np.zeros_like(x[..., :1])], -1) @ q.T
    return dataclasses.replace(scene, keypoints=x3)


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.files", __doc__)
    ap.add_argument("files", nargs="*", help="FILE.h5 or FILE.h5:SPLIT")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01, 0.03])
    ap.add_argument("--episodes", type=int, default=250)
    ap.add_argument("--checkpoint", default=None, help="a packaged model (default: shipped)")
    ap.add_argument("--lift", action="store_true", help="planar scenes as turned 3-D keypoints")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    if args.episodes < 1 or args.threads < 1 or min(args.noise) < 0:
        ap.error("--episodes and --threads take 1 or more, --noise 0 or more")
    specs = [s.partition(":")[::2] for s in args.files]
    specs = specs or [(str(ROOT / "data" / "fixed.h5"), "")]
    for path, _ in specs:
        if not Path(path).is_file():
            return ap.fail(f"{path}: no such dataset file")
    torch.set_num_threads(args.threads)
    try:
        predictor = load_predictor(checkpoint=args.checkpoint)
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    print(f"model {predictor.name} ({repo_path(predictor.checkpoint)})")
    print(
        f"{'file':<28} {'split':<7} {'noise':>6} {'n':>5} {'F1':>7} {'false':>6} {'missed':>6} "
        f"{'ms/scene':>9}"
    )
    low = 1.0
    for path, split in specs:
        split = split or "unseen"
        try:
            scenes = read_test_part(path, split, args.episodes)
        except INPUT_ERRORS as err:
            return ap.fail(f"{path}: {err}")
        if args.lift:
            scenes = [lifted(s, args.seed) for s in scenes]
        for noise in args.noise:
            x = [noisy(s, noise, args.seed) for s in scenes]
            t0 = CLOCK()
            probs = predictor.probabilities(x)
            cpu = CLOCK() - t0
            scores = pooled_scores(probs, [s.adjacency for s in scenes])
            low = min(low, scores["f1"])
            print(
                f"{Path(path).name:<28} {split:<7} {noise:6.3f} {len(scenes):5d} "
                f"{scores['f1']:7.4f} {scores['fp']:6d} {scores['fn']:6d} "
                f"{1000 * cpu / max(len(scenes), 1):9.1f}",
                flush=True,
            )
    figure("f1_min", low, ".4f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
