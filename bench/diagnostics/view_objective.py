"""How rigid the view search leaves each scene, per file and noise: its objective at the chosen
map, and the cue that sends a scene to the default model's projected weights.

    python -m bench.diagnostics.view_objective [FILE.h5 ...] [--noise 0 0.01 0.03]
                                               [--episodes 125] [--f1 [--checkpoint F]]

For each 2-D file (default: data/fixed.h5, data/fixed_tilted.h5 and
data/spatial_fixed_tilted.h5 where they exist; the test part of its unseen split, noise as in
`bench.files`; 3-D files have no view search and are skipped):
- `objective`: that of `structure_learning.views.search` at the map it picks, the mean of
  log(var_t log d_ij + eps) over the most rigid quarter of each keypoint's pairs with its nearest
  partners (lower: more rigid; -13.8 is the floor eps);
- `excess`: `views.planar_excess` of the rectified scene: each keypoint's most rigid near pair,
  its log(var_t log d / what the scene's own jitter gives a rigid pair) in standard errors, at
  the lower quartile over the scene's keypoints; a scene above `views.PROJECTED_FROM` goes to
  the projected weights of a joined relational file.
Prints the 5 %, 50 % and 95 % quantiles of both over the scenes, and the share of scenes above
PROJECTED_FROM; its figures are `projected_share_<file stem>_n<noise>=` (%). With `--f1` it
also prints the pooled F1 of a joined relational file (default: the shipped one) with every
scene read as a scene with a rigid part (its first and second weights together, the mean of
their logits), by its second weights alone, and as the cue sends them (figures `f1_both_`,
`f1_second_`, `f1_cue_<file stem>_n<noise>=`): what the cue gains or costs. Run it again when
the view search, the cue or PROJECTED_FROM change (docs/results.md, "One file for planar and
projected scenes").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from bench.common import (
    INPUT_ERRORS,
    ROOT,
    figure,
    load_model,
    noisy,
    parser,
    pooled_scores,
    read_test_part,
)
from structure_learning import views

DEFAULT_FILES = [
    ROOT / "data" / n for n in ("fixed.h5", "fixed_tilted.h5", "spatial_fixed_tilted.h5")
]


def rectified_scene(x: np.ndarray, ends: bool = False):
    """x [T, K, 2] -> the scene after `rectify_plane`'s search, [1, K, T, 2] (NaN where
    missing), and its mask; with `ends`, also the map found and the search's pair ends."""
    kp = torch.as_tensor(x, dtype=torch.float64).permute(1, 0, 2)[None]
    mask = torch.ones(1, kp.shape[1], dtype=torch.bool)
    y, seen = views.normalised(kp, mask)
    theta = views.search(y, seen, mask)
    r = views.apply(theta[:, None], y[:, None])[:, 0]
    r = torch.where(seen[..., None], r, torch.full_like(r, np.nan))
    return (r, mask, theta, views.search_ends(y, seen, mask)) if ends else (r, mask)


def scene_objective(x: np.ndarray) -> tuple[float, float]:
    """x [T, K, 2] -> (the search's objective at its chosen map, planar_excess there)."""
    rectified, mask, theta, ends = rectified_scene(x, ends=True)
    excess = float(views.planar_excess(rectified, mask)[0])
    return float(views.objective(theta[:, None], ends)[0, 0]), excess


def planar_scenes(files: list[Path], noise_levels: list[float], episodes: int):
    """(file, noise, test scenes [T, K, 2], their adjacencies) of each 2-D file and noise."""
    for f in files:
        scenes = read_test_part(f, "unseen", episodes)
        if not scenes or scenes[0].keypoints.shape[-1] != 2:
            print(f"{f.name:28s} no 2-D test scenes (3-D keypoints: no view search); skipped")
            continue
        for noise in noise_levels:
            yield f, noise, [noisy(s, noise) for s in scenes], [s.adjacency for s in scenes]


def routed_f1(predictor, scenes: list[np.ndarray], truths: list[np.ndarray]) -> dict:
    """Pooled F1 of a joined relational predictor with every scene read as one with a rigid
    part (both weight sets), by its second weights alone, and as `views.PROJECTED_FROM` sends
    them."""
    from unittest import mock

    from structure_learning.models import relational

    out = {}
    for name, cut in (("both", np.inf), ("second", -np.inf), ("cue", views.PROJECTED_FROM)):
        with mock.patch.object(relational, "PROJECTED_FROM", cut):
            out[name] = pooled_scores(predictor.probabilities(scenes), truths)["f1"]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.diagnostics.view_objective", __doc__)
    ap.add_argument("files", nargs="*", help="default: the camera files of data/ that exist")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01, 0.03])
    ap.add_argument("--episodes", type=int, default=125)
    ap.add_argument("--f1", action="store_true", help="also F1 per weight set and with the cue")
    ap.add_argument(
        "--checkpoint", default=None, help="a joined relational file (default: shipped)"
    )
    args = ap.parse_args(argv)
    if args.episodes < 1 or min(args.noise) < 0:
        ap.error("--episodes takes 1 or more, --noise 0 or more")
    torch.set_num_threads(1)
    predictor = None
    if args.f1:
        try:
            predictor = load_model(args.checkpoint)
        except INPUT_ERRORS as err:
            return ap.fail(str(err))
        if getattr(predictor.network, "projected", None) is None:
            return ap.fail(f"{predictor.checkpoint}: not a joined relational file (--f1)")
    files = [Path(f) for f in args.files] or [f for f in DEFAULT_FILES if f.is_file()]
    if not files:
        return ap.fail("no dataset files in data/ (make dataset); name them")
    for f in files:
        if not f.is_file():
            return ap.fail(f"{f}: no such dataset file")
    head = f"{'file':28s} noise  objective q05 q50 q95    excess q05 q50 q95   projected"
    print(head + ("    F1 both second    cue" if args.f1 else ""))
    figures = []
    try:
        for f, noise, scenes, truths in planar_scenes(files, args.noise, args.episodes):
            name = f"{f.stem}_n{noise:.3f}"
            v = np.array([scene_objective(x) for x in scenes])
            q = np.quantile(v[:, 0], [0.05, 0.5, 0.95])
            e = np.quantile(v[:, 1], [0.05, 0.5, 0.95])
            share = 100 * float((v[:, 1] > views.PROJECTED_FROM).mean())
            line = (
                f"{f.name:28s} {noise:5.3f} {q[0]:7.2f} {q[1]:6.2f} {q[2]:6.2f}   "
                f"{e[0]:7.2f} {e[1]:6.2f} {e[2]:6.2f}   {share:6.1f} %"
            )
            figures.append((f"projected_share_{name}", share, ".1f"))
            if predictor is not None:
                f1 = routed_f1(predictor, scenes, truths)
                line += f"   {f1['both']:8.4f} {f1['second']:6.4f} {f1['cue']:6.4f}"
                figures += [(f"f1_{k}_{name}", f1[k], ".4f") for k in ("both", "second", "cue")]
            print(line, flush=True)
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    for name, value, fmt in figures:
        figure(name, value, fmt)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
