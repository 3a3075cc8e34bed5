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


def scene_objective(x: np.ndarray) -> tuple[float, float]:
    """x [T, K, 2] -> (the search's objective at its chosen map, planar_excess there)."""
    kp = torch.as_tensor(x, dtype=torch.float64).permute(1, 0, 2)[None]
    mask = torch.ones(1, kp.shape[1], dtype=torch.bool)
    y, seen = views.normalised(kp, mask)
    theta = views.search(y, seen, mask)
    ends = views.search_ends(y, seen, mask)
    rectified = views.apply(theta[:, None], y[:, None])[:, 0]
    rectified = torch.where(seen[..., None], rectified, torch.full_like(rectified, np.nan))
    excess = float(views.planar_excess(rectified, mask)[0])
    return float(views.objective(theta[:, None], ends)[0, 0]), excess


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", help="default: the camera files of data/ that exist")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01, 0.03])
    ap.add_argument("--episodes", type=int, default=125)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    files = args.files or [str(f) for f in DEFAULT_FILES if f.is_file()]
    if not files:
        print("bench/view_objective.py: no dataset files (make dataset); skipped")
        return 0
    print(f"{'file':28s} noise  objective q05 q50 q95    excess q05 q50 q95   projected")
    for f in files:
        for noise in args.noise:
            scenes = test_scenes(Path(f), "unseen", args.episodes, noise, 0)
            if scenes[0][0].shape[-1] != 2:
                print(f"{Path(f).name:28s} 3-D keypoints: no view search; skipped")
                break
            v = np.array([scene_objective(x) for x, _ in scenes])
            q = np.quantile(v[:, 0], [0.05, 0.5, 0.95])
            e = np.quantile(v[:, 1], [0.05, 0.5, 0.95])
            share = float((v[:, 1] > views.PROJECTED_FROM).mean())
            print(
                f"{Path(f).name:28s} {noise:5.3f} {q[0]:7.2f} {q[1]:6.2f} {q[2]:6.2f}   "
                f"{e[0]:7.2f} {e[1]:6.2f} {e[2]:6.2f}   {100 * share:6.1f} %"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
