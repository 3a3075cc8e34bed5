"""False links where there is no structure, or only independent structure.

    python -m bench.structureless [--model NAME|FILE.pt ...] [--scenes 20] [--keypoints 6]
                                  [--frames 200] [--dim 2 3] [--kinds KIND ...]
                                  [--threshold 0.5] [--seed 0] [--threads 1] [--json OUT]

Scene kinds (structure_learning.data.synthetic.STRUCTURELESS_SCENES, fixed seeds: scene i of
a kind from seed [1000 seed + 10 place + dim, i], `place` the kind's place in that dict, the
same for every model): `iid_noise` (every keypoint drawn
uniformly anew in every frame), `random_walks`, `smooth_paths` (independent sines),
`still_points` (still, 1 % jitter), `single_keypoints` (each one joint of an arm of its own),
`rigid_bars` (K / 2 bars moving independently: K / 2 true links) and `rigid_bodies` (small
rigid bodies of 2-3 keypoints, each on its own; every pair within a body is a link). Every
scene has `--keypoints` keypoints and `--frames` frames, in 2-D and in 3-D (`--dim`).

Printed per model, kind and dimension (name=value lines, `MODEL.KIND_Dd.METRIC=`):
`false_links`, the false links per scene (mean; the links are those the API claims,
`StructureResult.adjacency` at `--threshold`); `max_p_nonlink`, the highest probability the
model gives a pair that is no link (over all scenes); `f1`, pooled over the scenes, for the
kinds with links; and per model `MODEL.false_links_nolinks=`, the mean false links per scene
over the kinds with no links at all. The default models are the shipped default and
`rigidity`. `--json` writes these and each scene's probabilities.

Bad input (an unknown model or kind): one line on stderr, exit 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from bench.common import load_model


def scene_set(kind: str, n: int, k: int, t: int, dim: int, seed: int):
    """(keypoints [n, T, K, dim], adjacency [n, K, K]) of one kind; the seed depends on the
    kind's place in STRUCTURELESS_SCENES and the dimension, so kinds and dimensions draw
    apart and a kind draws the same scenes whichever others run beside it."""
    from structure_learning.data import synthetic

    place = list(synthetic.STRUCTURELESS_SCENES).index(kind)
    return synthetic.structureless_scenes(
        kind, n=n, k=k, t=t, dim=dim, seed=1000 * seed + 10 * place + dim
    )


def kind_metrics(probs: np.ndarray, links: np.ndarray, adjacency: np.ndarray) -> dict:
    """False links per scene, highest non-link probability, pooled F1 (None without links) of
    probabilities and predicted links [N, K, K] against the true adjacency [N, K, K]."""
    from structure_learning.metrics import precision_recall_f1

    k = adjacency.shape[-1]
    iu = np.triu_indices(k, 1)
    p = probs[:, iu[0], iu[1]]
    y = adjacency[:, iu[0], iu[1]] > 0
    pred = links[:, iu[0], iu[1]] > 0
    out = {
        "false_links": float((pred & ~y).sum(1).mean()),
        "max_p_nonlink": float(p[~y].max()) if (~y).any() else None,
        "f1": precision_recall_f1(pred, y)["f1"] if y.any() else None,
    }
    return out


def main(argv=None) -> int:
    from structure_learning.data.synthetic import STRUCTURELESS_SCENES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", nargs="+", default=None, help="names or .pt files")
    ap.add_argument("--scenes", type=int, default=20, help="scenes per kind and dimension")
    ap.add_argument("--keypoints", type=int, default=6)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--dim", type=int, nargs="+", default=[2, 3], choices=(2, 3))
    ap.add_argument("--kinds", nargs="+", default=list(STRUCTURELESS_SCENES))
    ap.add_argument("--threshold", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--json", default=None, help="write the numbers and probabilities here")
    args = ap.parse_args(argv)
    unknown = [k for k in args.kinds if k not in STRUCTURELESS_SCENES]
    if unknown:
        print(
            f"structureless.py: unknown kind '{unknown[0]}' (known: "
            f"{', '.join(STRUCTURELESS_SCENES)})",
            file=sys.stderr,
        )
        return 2
    if args.scenes < 1 or args.keypoints < 2 or args.frames < 2:
        print(
            "structureless.py: need --scenes >= 1, --keypoints >= 2, --frames >= 2", file=sys.stderr
        )
        return 2

    import torch

    from structure_learning import infer_structure
    from structure_learning.inference.packaged import ModelFileError
    from structure_learning.inference.predictor import default_model
    from structure_learning.inference.readers import InputError

    torch.set_num_threads(args.threads)
    names = args.model or [default_model(), "rigidity"]
    try:
        predictors = [load_model(n) for n in names]
    except (InputError, ModelFileError, OSError) as e:
        print(f"structureless.py: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2
    sets = {
        (kind, dim): scene_set(kind, args.scenes, args.keypoints, args.frames, dim, args.seed)
        for kind in args.kinds
        for dim in args.dim
    }
    lines, doc = {}, {"settings": vars(args), "models": {}}
    for pred in predictors:
        doc["models"][pred.name] = {}
        nolink = []
        for (kind, dim), (x, adj) in sets.items():
            try:
                res = infer_structure(list(x), predictor=pred, threshold=args.threshold)
            except InputError as e:
                print(f"structureless.py: {str(e).splitlines()[0]}", file=sys.stderr)
                return 2
            probs = np.stack([r.probabilities for r in res])
            m = kind_metrics(probs, np.stack([r.adjacency for r in res]), adj)
            tag = f"{pred.name}.{kind}_{dim}d"
            for key, value in m.items():
                if value is not None:
                    lines[f"{tag}.{key}"] = round(value, 4)
            if not adj.any():
                nolink.append(m["false_links"])
            doc["models"][pred.name][f"{kind}_{dim}d"] = m | {
                "probabilities": np.round(probs, 4).tolist()
            }
        if nolink:
            lines[f"{pred.name}.false_links_nolinks"] = round(float(np.mean(nolink)), 4)
    for key, value in lines.items():
        print(f"{key}={value}")
    if args.json:
        doc["summary"] = lines
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
