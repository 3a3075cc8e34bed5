"""A packaged model on the test parts of dataset files, clean and under keypoint noise.

    python bench/files.py FILE.h5[:SPLIT] ... [--noise 0 0.01 0.03] [--episodes 250]
                          [--checkpoint FILE.pt] [--seed 0] [--threads 1]

For each file (split `unseen` unless `:SPLIT` is given) the first --episodes test episodes go
through the predictor, as `structure-learning predict` runs them (planar, camera-image or 3-D
keypoints alike), with Gaussian noise of sigma = a fraction of each episode's mean link length
added to every coordinate (seeded per episode). Prints pooled F1, false and missed links, and
CPU ms per scene for every (file, noise); the last line `f1_min=` is the lowest F1 of the table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from arms.schema import read_episodes  # noqa: E402
from structure_learning.data import transforms  # noqa: E402
from structure_learning.inference.predictor import load_predictor  # noqa: E402
from structure_learning.metrics import precision_recall_f1  # noqa: E402


def test_scenes(path: Path, split: str, n: int, noise: float, seed: int):
    ep = read_episodes(path)
    out = []
    for e in ep.split(split, "test")[:n]:
        k = int(ep["n_keypoints"][e])
        x = np.asarray(ep["keypoints"][e][:, :k], dtype=np.float64)
        if noise:
            links = ep["links"][e]
            links = links[(links >= 0).all(1)]
            scale = transforms.mean_link_length(x, links)
            x = transforms.add_noise(x, noise, scale, np.random.default_rng([seed, int(e)]))
        out.append((x, np.asarray(ep["adjacency"][e][:k, :k])))
    return out


def pooled(probs, truths, threshold: float = 0.5) -> dict[str, float]:
    """precision_recall_f1 over the pairs i < j of every scene together."""
    pred, labels = [], []
    for p, a in zip(probs, truths):
        iu = np.triu_indices(len(a), 1)
        pred.append(p[iu] >= threshold)
        labels.append(a[iu] > 0)
    return precision_recall_f1(np.concatenate(pred), np.concatenate(labels))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", help="FILE.h5 or FILE.h5:SPLIT")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01, 0.03])
    ap.add_argument("--episodes", type=int, default=250)
    ap.add_argument("--checkpoint", default=None, help="a packaged model (default: shipped)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    files = args.files or [str(ROOT / "data" / "fixed.h5")]
    torch.set_num_threads(args.threads)
    predictor = load_predictor(checkpoint=args.checkpoint)
    print(f"model {predictor.name} ({predictor.checkpoint})")
    print(
        f"{'file':<28} {'split':<7} {'noise':>6} {'n':>5} {'F1':>7} {'false':>6} {'missed':>6} {'ms/scene':>9}"
    )
    low = 1.0
    for spec in files:
        path, _, split = spec.partition(":")
        if not Path(path).is_file():
            print(f"{path}: no such file (make dataset); skipped")
            continue
        for noise in args.noise:
            scenes = test_scenes(Path(path), split or "unseen", args.episodes, noise, args.seed)
            t0 = time.process_time()
            probs = predictor.probabilities([x for x, _ in scenes])
            cpu = time.process_time() - t0
            scores = pooled(probs, [a for _, a in scenes])
            f1, fp, fn = scores["f1"], scores["fp"], scores["fn"]
            low = min(low, f1)
            print(
                f"{Path(path).name:<28} {split or 'unseen':<7} {noise:6.3f} {len(scenes):5d} "
                f"{f1:7.4f} {fp:6d} {fn:6d} {1000 * cpu / max(len(scenes), 1):9.1f}"
            )
    print(f"f1_min={low:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
