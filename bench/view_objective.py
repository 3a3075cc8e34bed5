"""How rigid the view search leaves each scene, per file and noise: its objective at the chosen
map, and the cue that sends a scene to the default model's projected weights.

    python bench/view_objective.py [FILE.h5 ...] [--noise 0 0.01 0.03] [--episodes 125]

For each 2-D file (the test part of its unseen split, noise as in `bench/files.py`):
- `objective`: that of `structure_learning.views.search` at the map it picks, the mean of
  log(var_t log d_ij + eps) over the most rigid quarter of each keypoint's pairs with its nearest
  partners (lower: more rigid; -13.8 is the floor eps);
- `excess`: `views.planar_excess` of the rectified scene, the most rigid near pair's
  log(var_t log d / what the scene's own jitter gives a rigid pair); a scene above
  `views.PROJECTED_FROM` goes to the projected weights of a joined relational file.
Prints the 5 %, 50 % and 95 % quantiles of both over the scenes, and the share of scenes above
PROJECTED_FROM (docs/results.md, "Projected spatial arms in training" and "One file for
planar and projected scenes").

    python bench/view_objective.py FILES --smooth 1 15 --rank 1 2 3

prints, instead, a variant of the cue tried on 2026-12-18 (session 10) for noisy scenes: the
log lengths averaged over W frames before their variance (white noise's variance falls by W,
a smooth change of length does not), against 2 sigma^2 / (W mean(d)^2), at the R-th most rigid
near pair (R = 1, W = 1 is `planar_excess`). Its 5 / 50 / 95 % quantiles and the share above
PROJECTED_FROM, per (W, R).

    python bench/view_objective.py FILES --rigid-set 3

prints, instead, a cue measured on 2026-12-22 (session 16) and not used yet: at the map the
search picks, the near pairs whose var_t log d is within a factor F of the most rigid one's,
per keypoint of the scene. One view of a plane makes every link of a planar scene rigid at
once; no map does that for a 3-D arm seen through one camera. Its 5 / 25 / 50 / 75 / 95 %
quantiles per file and noise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from files import test_scenes  # noqa: E402

from structure_learning import views  # noqa: E402

DATA = Path(__file__).resolve().parent.parent / "data"
DEFAULT_FILES = [DATA / n for n in ("fixed.h5", "fixed_tilted.h5", "spatial_fixed_tilted.h5")]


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


def near_pair_lengths(y: torch.Tensor, mask: torch.Tensor):
    """One scene y [1, K, T, 2] (NaN where missing) -> (positions float64, zero where unseen;
    seen [1, K, T]; ok [1, P] of its near pairs `views.near_pairs`; w [1, P, T] 1.0 where both
    ends are seen; d [1, P, T] their distances)."""
    x = y.double()
    seen = torch.isfinite(x).all(-1) & mask[:, :, None]
    x = torch.where(seen[..., None], x, torch.zeros_like(x))
    i, j, ok = views.near_pairs(x, seen, mask)
    rows = torch.arange(1)[:, None]
    w = (seen[rows, i] & seen[rows, j] & ok[..., None]).double()
    u = x[rows, i] - x[rows, j]
    return x, seen, ok, w, (u * u).sum(-1).clamp(min=1e-300).sqrt()


def smoothed_excess(y: torch.Tensor, mask: torch.Tensor, window: int, rank: int) -> float:
    """`views.planar_excess` of one rectified scene y [1, K, T, 2] (NaN where missing) with the
    log lengths averaged over `window` frames first, read at the `rank`-th most rigid near pair."""
    t = y.shape[2]
    x, seen, ok, w, d = near_pair_lengths(y, mask)
    sigma2 = views.jitter_variance(x, seen)
    mean_d = (d * w).sum(-1) / w.sum(-1).clamp(min=1.0)
    kernel = torch.ones(1, 1, window, dtype=torch.float64)
    p = w.shape[1]
    s = torch.nn.functional.conv1d((d.log() * w).reshape(-1, 1, t), kernel).reshape(1, p, -1)
    c = torch.nn.functional.conv1d(w.reshape(-1, 1, t), kernel).reshape(1, p, -1)
    full = (c >= window - 0.5).double()  # windows with every frame seen
    s = s / c.clamp(min=1.0)
    n = full.sum(-1)
    m = (s * full).sum(-1) / n.clamp(min=1.0)
    var = (((s - m[..., None]) ** 2) * full).sum(-1) / (n - 1).clamp(min=1.0)
    expected = 2.0 * sigma2[:, None] / mean_d.clamp(min=1e-300) ** 2 / window
    ratio = ((var + 1e-14) / (expected + 1e-14)).log()
    ratio = torch.where((n >= views.JITTER_FRAMES) & ok, ratio, torch.full_like(ratio, np.inf))
    value = float(ratio.sort(-1).values[0, min(rank, p) - 1])
    return value if np.isfinite(value) else -np.inf


def rigid_set_share(x: np.ndarray, factor: float) -> float:
    """x [T, K, 2] -> at the search's map, the near pairs whose var_t log d is within `factor`
    of the most rigid near pair's, per keypoint."""
    y, mask = rectified_scene(x)
    _, _, ok, w, d = near_pair_lengths(y, mask)
    w, log_d = w[0][ok[0]], d[0][ok[0]].log()  # [P, T] of the scene's near pairs
    n = w.sum(-1).clamp(min=2.0)
    m = (log_d * w).sum(-1) / n
    var = (((log_d - m[:, None]) ** 2) * w).sum(-1) / (n - 1)
    return float((var <= factor * var.min()).sum()) / int(mask.sum())


def rigid_sets(files: list[str], args) -> int:
    print(
        f"{'file':28s} noise  near pairs within {args.rigid_set:g}x the most rigid, per keypoint:"
    )
    print(f"{'':28s}        q05   q25   q50   q75   q95")
    for name, noise, scenes in planar_scenes(files, args):
        v = np.array([rigid_set_share(x, args.rigid_set) for x, _ in scenes])
        q = np.quantile(v, [0.05, 0.25, 0.5, 0.75, 0.95])
        print(f"{name:28s} {noise:5.3f} " + " ".join(f"{a:5.2f}" for a in q))
    return 0


def planar_scenes(files: list[str], args):
    """(file name, noise, test scenes) of each 2-D file and noise level; 3-D files are skipped."""
    for f in files:
        for noise in args.noise:
            scenes = test_scenes(Path(f), "unseen", args.episodes, noise, 0)
            if scenes[0][0].shape[-1] != 2:
                print(f"{Path(f).name:28s} 3-D keypoints: no view search; skipped")
                break
            yield Path(f).name, noise, scenes


def smoothed(files: list[str], args) -> int:
    print(f"{'file':28s} noise  (W, R): excess q05 q50 q95, share above {views.PROJECTED_FROM}")
    for name, noise, scenes in planar_scenes(files, args):
        rect = [rectified_scene(x) for x, _ in scenes]
        cells = []
        for w in args.smooth:
            for r in args.rank:
                v = np.array([smoothed_excess(y, m, w, r) for y, m in rect])
                q = np.quantile(v, [0.05, 0.5, 0.95])
                share = 100 * float((v > views.PROJECTED_FROM).mean())
                cells.append(f"({w},{r}) {q[0]:.2f} {q[1]:.2f} {q[2]:.2f} {share:.0f} %")
        print(f"{name:28s} {noise:5.3f}  " + " | ".join(cells))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", help="default: the camera files of data/ that exist")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01, 0.03])
    ap.add_argument("--episodes", type=int, default=125)
    ap.add_argument("--smooth", type=int, nargs="+", default=None, help="windows W (frames)")
    ap.add_argument("--rank", type=int, nargs="+", default=[1], help="R-th most rigid pair")
    ap.add_argument(
        "--rigid-set", type=float, default=None, help="factor F of the rigid-set cue (above 1)"
    )
    args = ap.parse_args(argv)
    if args.rigid_set is not None and args.rigid_set <= 1:
        ap.error("--rigid-set takes a factor above 1")
    if args.smooth and (min(args.smooth) < 1 or min(args.rank) < 1):
        ap.error("--smooth and --rank take whole numbers from 1")
    torch.set_num_threads(1)
    files = args.files or [str(f) for f in DEFAULT_FILES if f.is_file()]
    if not files:
        print("bench/view_objective.py: no dataset files (make dataset); skipped")
        return 0
    if args.smooth:
        return smoothed(files, args)
    if args.rigid_set is not None:
        return rigid_sets(files, args)
    print(f"{'file':28s} noise  objective q05 q50 q95    excess q05 q50 q95   projected")
    for name, noise, scenes in planar_scenes(files, args):
        v = np.array([scene_objective(x) for x, _ in scenes])
        q = np.quantile(v[:, 0], [0.05, 0.5, 0.95])
        e = np.quantile(v[:, 1], [0.05, 0.5, 0.95])
        share = float((v[:, 1] > views.PROJECTED_FROM).mean())
        print(
            f"{name:28s} {noise:5.3f} {q[0]:7.2f} {q[1]:6.2f} {q[2]:6.2f}   "
            f"{e[0]:7.2f} {e[1]:6.2f} {e[2]:6.2f}   {100 * share:6.1f} %"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
