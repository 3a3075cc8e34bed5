"""How rigid the view search leaves each scene, per file and noise: its objective at the chosen
map, and the cue that sends a scene to the default model's projected weights.

    python -m bench.diagnostics.view_objective [FILE.h5 ...] [--noise 0 0.01 0.03]
                                               [--episodes 125] [--rigid-set F]

For each 2-D file (default: data/fixed.h5, data/fixed_tilted.h5 and
data/spatial_fixed_tilted.h5 where they exist; the test part of its unseen split, noise as in
`bench.files`; 3-D files have no view search and are skipped):
- `objective`: that of `structure_learning.views.search` at the map it picks, the mean of
  log(var_t log d_ij + eps) over the most rigid quarter of each keypoint's pairs with its nearest
  partners (lower: more rigid; -13.8 is the floor eps);
- `excess`: `views.planar_excess` of the rectified scene, the most rigid near pair's
  log(var_t log d / what the scene's own jitter gives a rigid pair); a scene above
  `views.PROJECTED_FROM` goes to the projected weights of a joined relational file.
Prints the 5 %, 50 % and 95 % quantiles of both over the scenes, and the share of scenes above
PROJECTED_FROM; its figures are `projected_share_<file stem>_n<noise>=` (%). Run it again when
the view search, the cue or PROJECTED_FROM change (docs/results.md, "One file for planar and
projected scenes").

With `--rigid-set F` it prints, instead, a cue measured and not used: at the map the search
picks, the near pairs whose var_t log d is within a factor F of the most rigid one's, per
keypoint of the scene. One view of a plane makes every link of a planar scene rigid at once;
no map does that for a 3-D arm seen through one camera. Its 5 / 25 / 50 / 75 / 95 % quantiles
per file and noise; figures `rigid_set_median_<file stem>_n<noise>=`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from bench.common import INPUT_ERRORS, ROOT, figure, noisy, parser, read_test_part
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


def rigid_set_share(x: np.ndarray, factor: float) -> float:
    """x [T, K, 2] -> at the search's map, the near pairs (`views.near_pairs`) whose
    var_t log d is within `factor` of the most rigid near pair's, per keypoint."""
    y, mask = rectified_scene(x)
    x = y.double()
    seen = torch.isfinite(x).all(-1) & mask[:, :, None]
    x = torch.where(seen[..., None], x, torch.zeros_like(x))
    i, j, ok = views.near_pairs(x, seen, mask)
    i, j = i[0][ok[0]], j[0][ok[0]]
    w = (seen[0, i] & seen[0, j]).double()  # [P, T] of the scene's near pairs
    log_d = (x[0, i] - x[0, j]).pow(2).sum(-1).clamp(min=1e-300).sqrt().log()
    n = w.sum(-1).clamp(min=2.0)
    m = (log_d * w).sum(-1) / n
    var = (((log_d - m[:, None]) ** 2) * w).sum(-1) / (n - 1)
    return float((var <= factor * var.min()).sum()) / int(mask.sum())


def planar_scenes(files: list[Path], noise_levels: list[float], episodes: int):
    """(file, noise, test scenes [T, K, 2]) of each 2-D file and noise level."""
    for f in files:
        scenes = read_test_part(f, "unseen", episodes)
        if not scenes or scenes[0].keypoints.shape[-1] != 2:
            print(f"{f.name:28s} no 2-D test scenes (3-D keypoints: no view search); skipped")
            continue
        for noise in noise_levels:
            yield f, noise, [noisy(s, noise) for s in scenes]


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.diagnostics.view_objective", __doc__)
    ap.add_argument("files", nargs="*", help="default: the camera files of data/ that exist")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01, 0.03])
    ap.add_argument("--episodes", type=int, default=125)
    ap.add_argument(
        "--rigid-set", type=float, default=None, help="factor F of the rigid-set cue (above 1)"
    )
    args = ap.parse_args(argv)
    if args.rigid_set is not None and args.rigid_set <= 1:
        ap.error("--rigid-set takes a factor above 1")
    if args.episodes < 1 or min(args.noise) < 0:
        ap.error("--episodes takes 1 or more, --noise 0 or more")
    torch.set_num_threads(1)
    files = [Path(f) for f in args.files] or [f for f in DEFAULT_FILES if f.is_file()]
    if not files:
        return ap.fail("no dataset files in data/ (make dataset); name them")
    for f in files:
        if not f.is_file():
            return ap.fail(f"{f}: no such dataset file")
    if args.rigid_set is None:
        print(f"{'file':28s} noise  objective q05 q50 q95    excess q05 q50 q95   projected")
    else:
        print(
            f"{'file':28s} noise  near pairs within {args.rigid_set:g}x the most rigid, per keypoint:"
        )
        print(f"{'':28s}        q05   q25   q50   q75   q95")
    figures = []
    try:
        for f, noise, scenes in planar_scenes(files, args.noise, args.episodes):
            name = f"{f.stem}_n{noise:.3f}"
            if args.rigid_set is not None:
                v = np.array([rigid_set_share(x, args.rigid_set) for x in scenes])
                q = np.quantile(v, [0.05, 0.25, 0.5, 0.75, 0.95])
                print(f"{f.name:28s} {noise:5.3f} " + " ".join(f"{a:5.2f}" for a in q), flush=True)
                figures.append((f"rigid_set_median_{name}", q[2], ".2f"))
                continue
            v = np.array([scene_objective(x) for x in scenes])
            q = np.quantile(v[:, 0], [0.05, 0.5, 0.95])
            e = np.quantile(v[:, 1], [0.05, 0.5, 0.95])
            share = 100 * float((v[:, 1] > views.PROJECTED_FROM).mean())
            print(
                f"{f.name:28s} {noise:5.3f} {q[0]:7.2f} {q[1]:6.2f} {q[2]:6.2f}   "
                f"{e[0]:7.2f} {e[1]:6.2f} {e[2]:6.2f}   {share:6.1f} %",
                flush=True,
            )
            figures.append((f"projected_share_{name}", share, ".1f"))
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    for name, value, fmt in figures:
        figure(name, value, fmt)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
